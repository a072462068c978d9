"""Soak: the full loop (hexapod physics, units, master, CSV streaming) for a long simulated time,
with resident memory, wall time and finiteness sampled along the way.

Unlike `sim.run.run_environment`, which keeps every row in memory for the summary (45 floats =
360 bytes per control step, by design), the soak reuses one block of rows and streams it to a CSV
file, so any growth it measures belongs to the loop itself (units, FMPy, PyBullet, numpy).

    python -m sim.soak [environment.toml] --duration 1800 --sample 60
"""

import argparse
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim.config import load_config, physics_params, robot_params
from sim.master import COLUMNS
from sim.results import CSV_FORMAT
from sim.run import component_seeds, load_units
from sim.runner import drive, hexapod_loop


def rss_mb():
    """Resident set size of this process (MiB), from /proc/self/statm."""
    with open("/proc/self/statm") as f:
        resident = int(f.read().split()[1])
    return resident * os.sysconf("SC_PAGE_SIZE") / 2**20


@dataclass
class SoakResult:
    """Per block of `sample` simulated seconds: end time (s), RSS (MiB), wall and CPU time (s).

    The CPU time (this process) does not depend on what else the machine is running, so its
    real-time factor is the one to judge steadiness by; the wall-clock factor is shown beside it.
    """

    h: float
    sim_time: list = field(default_factory=list)
    rss: list = field(default_factory=list)
    wall: list = field(default_factory=list)
    cpu: list = field(default_factory=list)
    finite: bool = True
    steps: int = 0

    def rtf(self, clock="cpu"):
        """Real-time factor of each block: simulated seconds per CPU (or wall) second."""
        dt = np.diff([0.0, *self.sim_time])
        return dt / np.asarray(self.cpu if clock == "cpu" else self.wall)

    def growth_mb(self):
        """RSS growth from the end of the first block (warm-up: caches, first allocations) to the end."""
        return self.rss[-1] - self.rss[0]

    def table(self):
        lines = ["  sim time (s)   RSS (MiB)   CPU (s)   wall (s)   real-time factor CPU / wall"]
        for t, m, c, w, fc, fw in zip(
            self.sim_time, self.rss, self.cpu, self.wall, self.rtf(), self.rtf("wall")
        ):
            lines.append(f"  {t:12.0f}   {m:9.1f}   {c:7.2f}   {w:8.2f}   {fc:10.1f} / {fw:.1f}")
        r, rw = self.rtf(), self.rtf("wall")
        lines.append(
            f"RSS growth after the first block: {self.growth_mb():+.2f} MiB over "
            f"{self.sim_time[-1] - self.sim_time[0]:.0f} simulated s; all values finite: "
            f"{'yes' if self.finite else 'NO'}"
        )
        lines.append(
            f"real-time factor (CPU): min {r.min():.1f}, median {np.median(r):.1f}, max {r.max():.1f}, "
            f"last/first {r[-1] / r[0]:.2f}; (wall clock, depends on machine load): median "
            f"{np.median(rw):.1f}, min {rw.min():.1f}"
        )
        return "\n".join(lines)


def soak(config, duration, sample=60.0, csv_path=None, where="environment.toml"):
    """Run the loop of `config` for `duration` simulated seconds; sample every `sample` seconds."""
    h = config["control_interval"]
    block = max(1, int(round(sample / h)))
    n_blocks = max(1, int(round(duration / h)) // block)
    noise_ss, unit_seeds = component_seeds(config)
    units = load_units(config, unit_seeds, where)
    own_csv = csv_path is None
    if own_csv:
        fd, csv_path = tempfile.mkstemp(suffix=".csv", prefix="homeo_soak_")
        os.close(fd)
    result = SoakResult(h=h)
    try:
        loop = hexapod_loop(
            units,
            h,
            noise_std=config["robot"]["sensor_noise"],
            seed=noise_ss,
            robot=robot_params(config),
            physics=physics_params(config),
        )
        rows = np.zeros((block, len(COLUMNS)))
        with loop as master, open(csv_path, "w", encoding="utf-8") as csv:
            csv.write(",".join(COLUMNS) + "\n")
            for _ in range(n_blocks):
                start, cpu = time.perf_counter(), time.process_time()
                drive(master, block, rows)
                np.savetxt(csv, rows, fmt=CSV_FORMAT, delimiter=",")
                csv.flush()
                result.wall.append(time.perf_counter() - start)
                result.cpu.append(time.process_time() - cpu)
                result.finite &= bool(np.all(np.isfinite(rows)))
                result.steps += block
                result.sim_time.append(result.steps * h)
                result.rss.append(rss_mb())
    finally:
        for unit, _ in units:
            unit.close()
        if own_csv:
            Path(csv_path).unlink(missing_ok=True)
    return result


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m sim.soak", description=__doc__.split("\n")[0])
    p.add_argument("config", nargs="?", default="environment.toml")
    p.add_argument("--duration", type=float, default=1800.0, help="simulated seconds (default 30 min)")
    p.add_argument("--sample", type=float, default=60.0, help="simulated seconds between samples")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = p.parse_args(argv)
    config = load_config(a.config, overrides=a.set)
    print(
        f"soak: {a.config}, {a.duration:g} s simulated at h = {config['control_interval']} s, "
        f"units {', '.join('/'.join(Path(u['fmu']).parts[-2:]) for u in config['units'].values())}",
        flush=True,
    )
    r = soak(config, a.duration, a.sample, where=a.config)
    print(r.table())
    return 0 if r.finite else 1


if __name__ == "__main__":
    sys.exit(main())
