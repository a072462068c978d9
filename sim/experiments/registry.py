"""The experiments `homeo reproduce` runs, registered once.

Each entry names its figure module — a leaf: nothing in homeo or sim imports it but this registry,
by name, when the experiment runs — and the functions it provides: for the high-dimensional family
(`sim.experiments.correlation`'s `Config`) `run(cfg) -> {"summary": …}`, `plot(result, folder) ->
path` and `describe(summary) -> text`; the low-dimensional figures (fig2, fig3) keep their own
config classes and are run by `sim.experiments.reproduce`. An experiment that runs several tasks
(seeds, conditions, candidates: `sweeps`) takes a `sim.sweep.Sweep` and dispatches them through
`sim.sweep.map_tasks`; the others are one task, which `reproduce` dispatches the same way. The
command line takes its choices from `EXPERIMENTS`; importing this module imports no experiment.
"""

import importlib
from dataclasses import dataclass
from pathlib import Path

from homeo.errors import HomeoError


@dataclass(frozen=True)
class Experiment:
    """One experiment: `name` (the command's argument), its `module`, its `family` ('low_dim' or
    'correlation'), the name of its plotting function, a one-line description, and whether it
    `sweeps` several tasks (its run takes a `sim.sweep.Sweep`)."""

    name: str
    module: str
    family: str
    what: str
    plot_name: str = "plot"
    units: tuple = ()  # (rule, size) of every unit it runs (sim.backends), for meta.json
    reads: tuple | None = None  # the [experiment] keys its run reads (None: every key of its family)
    sweeps: bool = False  # several tasks: `run(cfg, sweep)` spreads them (sim.sweep.map_tasks)

    @property
    def settings_file(self):
        """The experiment's own experiment file (`sim/experiments/<module>.toml`, read by
        `sim.experiment_file`), or None."""
        path = Path(__file__).parent / f"{self.module.rpartition('.')[2]}.toml"
        return path if path.is_file() else None

    def load(self):
        """The figure module (imported on first use)."""
        return importlib.import_module(self.module)

    @property
    def run(self):
        return self.load().run

    @property
    def plot(self):
        return getattr(self.load(), self.plot_name)

    def describe(self, summary):
        """The lines a person reads after the experiment ran."""
        text = self.load().describe(summary)
        return text if self.name == "direction" or self.family == "low_dim" else f"{self.name}:\n{text}"


LOW_DIM = (("homeokinetic", 2), ("actor_critic", 2))
ALL = (("linear_controller", 12), ("homeokinetic", 12), ("homeokinetic", 2), ("correlation", 12))
# The [experiment] keys each high-dimensional experiment reads (sim.experiments.correlation.Config's
# fields; tests/test_settings_keys.py checks them against the figure modules' source): a key another
# experiment reads is refused, not recorded and ignored.
LEARN = ("gain", "theta", "c", "eval_noise", "tau_W", "eps_W", "window")
EVALUATE = ("explore_seconds", "eval_seconds", "eval_skip", "lag_candidates", "target_angle")
GAITS = LEARN + EVALUATE + ("reward", "lag", "hk_noise", "vl_noise")
SWEEP = ("seeds",)
EXPERIMENTS = {
    e.name: e
    for e in (
        Experiment(
            "fig2", "sim.experiments.fig2", "low_dim", "pre-training's actor and critic", units=LOW_DIM
        ),
        Experiment(
            "fig3",
            "sim.experiments.fig3",
            "low_dim",
            "RL from random vs pre-trained",
            units=LOW_DIM,
            sweeps=True,
        ),
        Experiment(
            "pretraining",
            "sim.experiments.pretraining",
            "low_dim",
            "how the switch from pre-training to RL is made",
            units=LOW_DIM,
            sweeps=True,
        ),
        Experiment(
            "fig4",
            "sim.experiments.fig4",
            "correlation",
            "designed, learned, variant",
            units=ALL,
            reads=GAITS + ("P_seconds",),
        ),
        Experiment("fig5", "sim.experiments.fig5_7", "correlation", "gait trajectories", "plot", ALL, GAITS),
        Experiment(
            "fig6", "sim.experiments.fig5_7", "correlation", "gait joint angles", "plot_fig6", ALL, GAITS
        ),
        Experiment(
            "fig7", "sim.experiments.fig5_7", "correlation", "gait tripod phase", "plot_fig7", ALL, GAITS
        ),
        Experiment(
            "fig8",
            "sim.experiments.fig8",
            "correlation",
            "speeds over seeds",
            units=ALL,
            reads=GAITS + SWEEP + ("closed_loop_seconds",),
            sweeps=True,
        ),
        Experiment(
            "fig9",
            "sim.experiments.fig9",
            "correlation",
            "blending P into H",
            units=(("linear_controller", 12), ("correlation", 12)),
            reads=LEARN + ("reward", "gamma0", "blend_learn_steps", "blend_end_steps", "blend_after_steps"),
        ),
        Experiment(
            "direction",
            "sim.experiments.direction",
            "correlation",
            "which reward walks forward",
            units=(("linear_controller", 12), ("homeokinetic", 2), ("correlation", 12)),
            reads=LEARN + EVALUATE + SWEEP + ("vl_noise",),
            sweeps=True,
        ),
        Experiment(
            "exploration",
            "sim.experiments.exploration",
            "correlation",
            "coherent 12-DoF exploration: candidates, Eq. 14, closed loop",
            units=(("linear_controller", 12), ("homeokinetic", 12), ("correlation", 12)),
            reads=LEARN + EVALUATE + SWEEP + ("hk_noise", "candidates", "long_lags"),
            sweeps=True,
        ),
    )
}
CORRELATION = tuple(name for name, e in EXPERIMENTS.items() if e.family == "correlation")


def experiment(name):
    """The registered experiment `name`; an unknown name is a one-line `HomeoError`."""
    if name not in EXPERIMENTS:
        raise HomeoError(f"figure {name!r}: expected one of {', '.join(EXPERIMENTS)}")
    return EXPERIMENTS[name]
