"""`homeo reproduce figN`: run one of the seed's figures, write its folder, describe it.

Each figure folder is `<out>/<figN>/<stamp>/` with summary.json (the numbers and the resolved
configuration) and figN.png. `fast=True` (or HOMEO_FAST=1) runs the short version of the same code.
"""

import datetime
import time
from pathlib import Path

from homeo.errors import HomeoError
from homeo.fast import fast as fast_env


def _folder(out, name):
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    folder = Path(out) / name / stamp
    folder.mkdir(parents=True, exist_ok=False)
    return folder


def reproduce_fig2(out="runs", fast=False, seed=0):
    from sim.experiments.fig2 import Fig2Config, describe, fig2, write_fig2

    config = Fig2Config.fast(seed=seed) if (fast or fast_env()) else Fig2Config(seed=seed)
    start = time.perf_counter()
    result = fig2(config)
    summary, path = write_fig2(result, _folder(out, "fig2"))
    return f"{describe(summary)}\nwall {time.perf_counter() - start:.1f} s; figure {path}"


def reproduce_fig3(out="runs", fast=False, seeds=None, workers=2, scheduler=None):
    from sim.experiments.fig3 import Fig3Config, describe, fig3, write_fig3

    kw = {"workers": workers, "scheduler": scheduler}
    if seeds is not None:
        if seeds < 2:
            raise HomeoError(f"--seeds: expected at least 2 seeds per condition, got {seeds}")
        kw["seeds"] = seeds
    config = Fig3Config.fast(**kw) if (fast or fast_env()) else Fig3Config(**kw)
    start = time.perf_counter()
    result = fig3(config)
    summary, path = write_fig3(result, _folder(out, "fig3"))
    return f"{describe(summary)}\nwall {time.perf_counter() - start:.1f} s; figure {path}"


FIGURES = {"fig2": reproduce_fig2, "fig3": reproduce_fig3}
