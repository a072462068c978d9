"""`homeo demo` / `make demo`: build the units if needed, then run the default environment.

The default environment (environment.toml at the top of the checkout) is the homeokinetic FMU on
the hexapod, from rest, sensor noise on, for a minute of simulated time.
"""

import subprocess
import sys
from pathlib import Path

from homeo.errors import HomeoError
from sim.config import flatten, load_config, read_toml

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_ENVIRONMENT = ROOT / "environment.toml"


def missing_units(path):
    """FMU paths named in the environment file at `path` that do not exist (relative to its folder)."""
    try:
        values = flatten(read_toml(path))
    except HomeoError:
        return []  # load_config reports it properly
    folder = Path(path).resolve().parent
    named = (v for k, v in values.items() if k.startswith("units.") and k.endswith(".fmu"))
    fmus = [folder / Path(v).expanduser() for v in named if isinstance(v, str)]
    return [p for p in fmus if not p.is_file()]


def build_units():
    """Run `homeo fmu build` (the unit builder) in a subprocess; raise HomeoError if it fails."""
    r = subprocess.run([sys.executable, "-m", "sim.cli", "fmu", "build", "--quiet"], cwd=ROOT)
    if r.returncode != 0:
        raise HomeoError(f"building the units failed (`homeo fmu build` exited with {r.returncode})")


def demo(out=None, environment=DEFAULT_ENVIRONMENT, overrides=(), duration=None, progress=None):
    """Build missing units, run `environment`, return the RunResult."""
    if missing_units(environment):
        print("demo: building the units (homeo fmu build) ...", flush=True)
        build_units()
    config = load_config(environment, overrides=overrides, duration=duration)
    from sim.run import run

    return run(
        config,
        out=out,
        progress=progress,
        where=str(environment),
        on_start=lambda folder: print(f"writing {folder}", flush=True),
    )


def describe(result):
    """A few lines a user reads after a run: where the results are and what emerged."""
    if "px" not in result.columns:  # a plant FMU as the world (the hexapod FMU's rows are the hexapod's)
        from sim.plant import describe_plant

        return describe_plant(result)
    s = result.summary
    lines = [
        f"run folder: {Path(result.folder).resolve()}",
        f"  {s['steps']} control steps, {s['sim_time']:g} s simulated in {s['wall_time']:.1f} s "
        f"(real-time factor {s['real_time_factor']:.0f}×){'' if s['complete'] else ' — INCOMPLETE'}",
        f"  forward distance {s['distance']:+.3f} m, mean speed {s['mean_speed']:+.3f} m/s, "
        f"joint std over the last 20 s {s['joint_std_last_20s']:.3f} (first second {s['joint_std_first_1s']:.3f})",
        f"  coordination over {s['coordination_window'][0]:g}-{s['coordination_window'][1]:g} s: "
        f"PC1 share {s.get('pc1_share', 0):.3f} (independent joints 0.083, one shared mode 1), "
        f"tripod index {s.get('tripod_index', 0):+.2f} (clean tripod +2), "
        f"dominant frequency {s.get('dominant_frequency', 0):.2f} Hz",
        f"  upright at the end: {'no' if s['upside_down_at_end'] else 'yes'}; all values finite: "
        f"{'yes' if s['finite'] else 'NO'}",
    ]
    for name, d in s.get("learned", {}).items():
        lines.append(
            f"  unit {name}: mean diagonal of C {d['C_diag_mean']:.3f}, mean |off-diagonal| "
            f"{d['C_offdiag_abs_mean']:.3f}"
        )
    lines.append(f"  files: {', '.join(sorted(p.name for p in Path(result.folder).iterdir()))}")
    lines.append("  what the files are: docs/environment.md (run folder), docs/hexapod.md (what emerges)")
    return "\n".join(lines)
