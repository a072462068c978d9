"""Sliders that rerun a short closed loop and redraw it (lessons 02 and 03).

`explorer(run, draw, describe, sliders)` shows ipywidgets sliders above one figure and one line
of text. Each slider change reruns `run(**values)`, redraws the figure in place, and rewrites the
line. The figure and the line are shown through IPython display handles, not an `Output` widget.
The first run uses the sliders' defaults and happens while the cell runs. So without a browser
(nbclient, the test suite, the site) the figure and the line are ordinary cell outputs: only the
sliders need a live kernel. `explorer` returns the first run's result, so the cell after it can
assert what the text says about the defaults.

The two lessons' loops are cheap (a fraction of a second each): `designed_loop` puts the designed
matrix P on the hexapod, y = tanh(g P x / ρ(P)), and `homeokinetic_loop` runs the homeokinetic
rule on the 2-joint lag plant. `gain_explorer` and `learning_rate_explorer` put sliders on them.
"""

import io
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from homeo.homeokinetic import Homeokinetic
from homeo.linear_controller import LinearController, normalise
from sim import metrics, progress
from sim.hexapod import N_LEGS, TRIPODS, swing_index
from sim.lag_plant import LagPlant, close_loop
from sim.master import COLUMNS
from sim.runner import drive, hexapod_loop
from sim.units import NumpyUnit


def png(fig):
    """The figure as an IPython PNG image. It is drawn here, whatever matplotlib's backend is."""
    from IPython.display import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    return Image(data=buf.getvalue(), format="png")


def explorer(run, draw, describe, sliders):
    """Show `sliders` (a dict: keyword of `run` → ipywidgets slider), the figure `draw(result)` and
    the line `describe(result)`. Changing a slider reruns `run` and replaces both. Returns the
    result of the first run, at the sliders' values."""
    import ipywidgets as widgets
    from IPython.display import DisplayHandle, Pretty, display

    def values():
        return {name: s.value for name, s in sliders.items()}

    first = run(**values())
    figure, line = DisplayHandle(), DisplayHandle()
    display(widgets.HBox(list(sliders.values())))
    figure.display(png(draw(first)))
    line.display(Pretty(describe(first)))

    def rerun(_change):
        result = run(**values())
        figure.update(png(draw(result)))
        line.update(Pretty(describe(result)))

    for s in sliders.values():
        s.observe(rerun, names="value")
    return first


NOISE_LEVELS = [0.01, 0.02, 0.05, 0.1, 0.2]  # the sensor noise's standard deviation (normalised units)


def _slider(kind, description, value, **kw):
    import ipywidgets as widgets

    style = {"description_width": "initial"}
    return getattr(widgets, kind)(
        value=value, description=description, continuous_update=False, style=style, **kw
    )


# ---------------------------------------------------------------------------------------------
# Lesson 02: the designed matrix on the hexapod, y = tanh(g P x / ρ(P))
# ---------------------------------------------------------------------------------------------


@dataclass
class DesignedLoop:
    """A run of y = tanh(g P x / ρ(P)) from rest. The numbers are taken over its second half."""

    gain: float
    noise: float
    rows: np.ndarray  # the master's rows (columns sim.master.COLUMNS)
    speed: float  # forward speed, m/s
    tripod_index: float  # +2 for a clean tripod gait
    joint_std: float  # standard deviation of the 12 normalised joint angles


def designed_loop(P, gain=2.0, noise=0.05, seconds=4.0, h=0.02, seed=0):
    """Run y = tanh(g P x / ρ(P)) on the hexapod for `seconds` from rest, with sensor noise."""
    ctrl = LinearController(12, 12, P=normalise(P, gain), gamma=0.0)
    with hexapod_loop([(NumpyUnit(ctrl), "direct")], h, noise_std=noise, seed=seed) as master:
        with progress.forced(False):  # a few seconds: a progress bar would only flicker
            rows = drive(master, int(round(seconds / h)))
    t, px = rows[:, 0], rows[:, COLUMNS.index("px")]
    q = rows[:, [COLUMNS.index(f"q{i}") for i in range(1, 13)]]
    late = t >= t[-1] / 2
    speed = (px[-1] - px[late][0]) / (t[-1] - t[late][0])
    return DesignedLoop(gain, noise, rows, float(speed), metrics.tripod_index(q[late]), float(q[late].std()))


def draw_designed(run):
    """The trunk's forward distance, and the swing angles of the six legs."""
    rows = run.rows
    t, px = rows[:, 0], rows[:, COLUMNS.index("px")]
    fig = Figure(figsize=(11, 3.0), layout="constrained")
    ax = fig.subplots(1, 2)
    ax[0].plot(t, px - px[0])
    ax[0].set(xlabel="time (s)", ylabel="trunk x (m)", title="distance walked", ylim=(-0.5, 5.0))
    for leg in range(N_LEGS):
        style = "-" if leg in TRIPODS[0] else "--"
        ax[1].plot(t, rows[:, COLUMNS.index(f"q{swing_index(leg) + 1}")], style, lw=0.8)
    ax[1].set(
        xlabel="time (s)",
        ylabel="swing (normalised)",
        ylim=(-1.05, 1.05),
        title="swing: solid {0,3,4}, dashed {1,2,5}",
    )
    fig.suptitle(f"g = {run.gain:g}, sensor noise {run.noise:g}")
    return fig


def describe_designed(run):
    """One line: the run's numbers over its second half."""
    return (
        f"g = {run.gain:g}, noise {run.noise:g} → speed {run.speed:+.2f} m/s, "
        f"tripod index {run.tripod_index:+.2f}, joint std {run.joint_std:.3f}"
    )


def gain_explorer(P, gain=2.0, noise=0.05, seconds=4.0):
    """Sliders for the gain g and the sensor noise of the designed loop; returns the first run."""
    sliders = {
        "gain": _slider("FloatSlider", "gain g", gain, min=0.5, max=3.0, step=0.1),
        "noise": _slider("SelectionSlider", "sensor noise", noise, options=NOISE_LEVELS),
    }
    return explorer(
        lambda gain, noise: designed_loop(P, gain, noise, seconds),
        draw_designed,
        describe_designed,
        sliders,
    )


# ---------------------------------------------------------------------------------------------
# Lesson 03: the homeokinetic rule on the lag plant
# ---------------------------------------------------------------------------------------------


@dataclass
class HomeokineticLoop:
    """A run of the homeokinetic rule on the 2-joint lag plant from C = I."""

    eps_C: float
    noise: float
    h: float
    x: np.ndarray  # sensor values, one row per step
    C: np.ndarray  # C after each step
    sensor_std: float  # over the second half
    diagonal: float  # mean diagonal of C at the end


def homeokinetic_loop(eps_C=0.1, noise=0.05, seconds=20.0, h=0.02, seed=0):
    """Run `Homeokinetic(2, 2)` with learning rate `eps_C` on `LagPlant(2)` with sensor noise."""
    plant = LagPlant(n=2, h=h, noise=noise, seed=seed)
    ctrl = Homeokinetic(2, 2, eps_C=eps_C, seed=seed)
    xs, _, Cs = close_loop(ctrl, plant, int(round(seconds / h)))
    half = len(xs) // 2
    return HomeokineticLoop(eps_C, noise, h, xs, Cs, float(xs[half:].std()), float(np.mean(np.diag(Cs[-1]))))


def draw_homeokinetic(run):
    """C over time, the sensors over time, and where the sensors spend the second half."""
    t = np.arange(len(run.x)) * run.h
    fig = Figure(figsize=(13, 3.0), layout="constrained")
    ax = fig.subplots(1, 3)
    for (i, j), label in zip(((0, 0), (1, 1), (0, 1), (1, 0)), ("C₁₁", "C₂₂", "C₁₂", "C₂₁")):
        ax[0].plot(t, run.C[:, i, j], lw=1.2 if i == j else 0.8, label=label)
    ax[0].set(xlabel="time (s)", title="C from the identity", ylim=(-0.6, 2.0))
    ax[0].legend(ncol=4, fontsize=8, loc="center right")
    ax[1].plot(t, run.x, lw=0.6)
    ax[1].set(xlabel="time (s)", ylabel="x", ylim=(-1.3, 1.3), title="the two sensors")
    ax[2].hist(run.x[len(t) // 2 :].ravel(), bins=np.linspace(-1.3, 1.3, 53))
    ax[2].set(xlabel="sensor value", title="where they spend the second half")
    fig.suptitle(f"ε_C = {run.eps_C:g}, sensor noise {run.noise:g}")
    return fig


def describe_homeokinetic(run):
    """One line: C at the end, and the sensors' spread over the second half."""
    return (
        f"ε_C = {run.eps_C:g}, noise {run.noise:g} → C {np.round(run.C[-1], 2).tolist()}, "
        f"sensor std {run.sensor_std:.3f} ({run.sensor_std / run.noise:.1f} × the noise)"
    )


def learning_rate_explorer(eps_C=0.1, noise=0.05, seconds=20.0):
    """Sliders for ε_C and the sensor noise of the homeokinetic loop; returns the first run."""
    sliders = {
        "eps_C": _slider("SelectionSlider", "ε_C", eps_C, options=[0.0, 0.001, 0.003, 0.01, 0.03, 0.1]),
        "noise": _slider("SelectionSlider", "sensor noise", noise, options=NOISE_LEVELS),
    }
    return explorer(
        lambda eps_C, noise: homeokinetic_loop(eps_C, noise, seconds),
        draw_homeokinetic,
        describe_homeokinetic,
        sliders,
    )
