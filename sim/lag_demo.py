"""The homeokinetic controller closing a loop with the small lag plant, plotted."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from homeo.homeokinetic import Homeokinetic
from sim.lag_plant import LagPlant, close_loop


def run_lag_demo(out_dir, n=4, seconds=120.0, seed=0):
    """Run the controller on an n-joint lag plant for `seconds` at 50 Hz; write plots and a summary.

    Returns the path of the figure."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plant = LagPlant(n=n, h=0.02, seed=seed)
    ctrl = Homeokinetic(n, n, seed=seed)
    steps = int(round(seconds / plant.h))
    xs, ys, Cs = close_loop(ctrl, plant, steps)
    t = np.arange(steps) * plant.h

    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
    ax[0].plot(t, ys[:, :2], lw=0.6)
    ax[0].set(xlabel="time (s)", ylabel="motor command y", title="motor outputs (first two)")
    ax[1].plot(t, Cs.reshape(steps, -1)[:, :: n + 1], lw=0.8)
    ax[1].set(xlabel="time (s)", ylabel="C_ii", title="diagonal of C")
    im = ax[2].imshow(ctrl.C, cmap="RdBu_r", vmin=-2, vmax=2)
    ax[2].set(title="C at the end", xlabel="sensor j", ylabel="motor i")
    fig.colorbar(im, ax=ax[2])
    fig.tight_layout()
    path = out / "homeokinetic_lag_plant.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    np.savetxt(out / "C_final.txt", ctrl.C)
    return path
