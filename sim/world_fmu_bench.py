"""`homeo bench world-fmu`: the cost per control step of the hexapod world FMU (sim.hexapod_fmu,
`[world] fmu`) against the native hexapod world, the same environment, seed and rows.

The two runs alternate (native, FMU, native, FMU, …) so that a change of machine load falls on
both; each pair gives one ratio of CPU time per control step of the loop's thread (FMU / native),
and the rows of each pair are checked to be identical (the benchmark measures the same work).
"""

import numpy as np

from homeo.errors import HomeoError


def _run(config):
    from sim.run import run_environment

    result = run_environment(config, None, progress=False)
    return result.rows, result.summary["cpu_time"] / result.summary["steps"]


def bench_world_fmu(config_path="environment.toml", duration=20.0, repeats=3):
    """{'native': [s/step…], 'fmu': [s/step…], 'ratios': [FMU/native per pair], 'steps': n}."""
    from sim.config import load_config
    from sim.hexapod_fmu import build_hexapod

    fmu = build_hexapod().path
    quiet = ["output.gif=false", "output.plots=false"]
    native = load_config(config_path, overrides=quiet, duration=duration)
    world = load_config(config_path, overrides=[*quiet, f'world.fmu="{fmu}"'], duration=duration)
    out = {"native": [], "fmu": [], "ratios": []}
    for _ in range(repeats):
        rows_a, a = _run(native)
        rows_b, b = _run(world)
        if not np.array_equal(rows_a, rows_b):
            raise HomeoError(f"{config_path}: the hexapod FMU's rows differ from the native world's")
        out["native"].append(a)
        out["fmu"].append(b)
        out["ratios"].append(b / a)
    out["steps"] = rows_a.shape[0]
    return out


def format_world_fmu(r):
    """The benchmark's lines: per pair, native and FMU µs per step and their ratio; then the median."""
    lines = [f"hexapod world FMU vs native world, {r['steps']} control steps per run (CPU time per step):"]
    for a, b, q in zip(r["native"], r["fmu"], r["ratios"], strict=True):
        lines.append(f"  native {a * 1e6:7.1f} µs   FMU {b * 1e6:7.1f} µs   ratio {q:.2f}")
    lines.append(
        f"  median ratio {np.median(r['ratios']):.2f} (range {min(r['ratios']):.2f}–{max(r['ratios']):.2f}); "
        "rows identical in every pair"
    )
    return "\n".join(lines)
