"""The seed's low-dimensional task: a 2-DoF virtual leg learns to walk by actor-critic RL, from a
random actor or after homeokinetic pre-training (seed Figs. 2 and 3).

The virtual leg (`sim.wiring`, wiring 'virtual_leg'): one (lift, swing) command drives all six legs,
tripod {0, 3, 4} in phase and {1, 2, 5} in anti-phase; its two sensors are the sign-corrected mean
(lift, swing) over the six legs. Everything runs through the co-simulation master:

- condition R (random init): the ActorCritic unit is the controller from t = 0;
- condition H (pre-trained): the 2 × 2 Homeokinetic unit drives while the ActorCritic unit observes
  (it sees x, r and the driver's last command y, fits its actor to the driver's pre-activation and
  learns the critic on-policy); at the switch the actor is propagated (keep where V > 0, negate where
  V < 0) and the ActorCritic unit becomes the controller, on the same time axis.

Rewards given to the critic: 'speed' = |forward speed| (the seed's walking reward; the master's r
is the trunk's forward displacement over the control interval / h), 'lift' = the virtual leg's lift
sensor x₁ (the seed's Fig. 2 toy reward, "related to the vertical position of one leg").

Progress is measured as the net speed over `window`-second windows (|displacement| / window): a
per-step |v| also pays for shuffling in place.
"""

import math
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from homeo.actor_critic import PARAMS as AC_PARAMS
from homeo.actor_critic import ActorCritic, NGnet
from homeo.errors import HomeoError
from homeo.fmu.build import DIST
from homeo.homeokinetic import PARAMS as HK_PARAMS
from homeo.params import resolve_params
from sim.backends import make_unit
from sim.config import check_interval
from sim.experiment_file import defaults, parameter_check
from sim.hexapod import Hexapod, PhysicsParams, RobotParams
from sim.runner import drive, open_master
from sim.seeds import spawn
from sim.units import NumpyUnit
from sim.world import HexapodWorld

HOMEOKINETIC = {"eps_C": 0.2, "eps_A": 0.1}
# The prototype's working settings (width 1: ρ = one grid spacing, its "width = grid spacing"),
# except the probe amplitude: σ₀ = 0.5 of a low-pass filter of unit white noise discretised by an
# Euler step, n ← n + (Δt/τ_n)(ξ − n), has the standard deviation 0.5·√((Δt/τ_n)/(2 − Δt/τ_n)) =
# 0.115 at Δt 0.01, τ_n 0.1; homeo's probe is a unit-variance OU process, so the same effective
# amplitude is σ₀ = 0.115. (σ₀ = 0.5 on the unit-variance probe: see docs/results.md.)
SIGMA_EULER_EQUIVALENT = 0.5 * (0.1 / (2.0 - 0.1)) ** 0.5
ACTOR_CRITIC = {
    "grid": 7,
    "width": 1.0,
    "tau": 1.0,
    "eta_V": 1.0,
    "eta_A": 5.0,
    "sigma0": round(SIGMA_EULER_EQUIVALENT, 3),
    "tau_n": 0.1,
    "actor_init": 0.1,
    "eps_H": 0.02,
    "schedule": 0,
    "output": 0,
}
CRITIC_REWARDS = ("speed", "lift")  # what the critic is paid: |forward speed| or the lift sensor
HOMEOKINETIC2_FMU = DIST / "fmi2" / "Homeokinetic2.fmu"
ACTOR_CRITIC2_FMU = DIST / "fmi2" / "ActorCritic2.fmu"


@dataclass
class LowDimConfig:
    """One low-dimensional run. Times in seconds; `homeokinetic` and `actor_critic` are parameter
    dicts for `homeo.homeokinetic.PARAMS` and `homeo.actor_critic.PARAMS` (merged over the defaults
    above, the prototype's working settings); `switch` is 'fixed' (at `pretrain`) or 'rule' (the
    ActorCritic switch rule, checked every window, at the latest at `pretrain`).

    `virtual_noise` is the std of the sensor noise on the virtual leg's two sensors: the master adds
    Gaussian noise of std virtual_noise·√6 to each of the 12 joints, and the sign-corrected mean over
    six legs brings it back to virtual_noise (0.05: the prototype's setting; with 0.05 per joint,
    i.e. 0.02 on the virtual leg, homeokinesis found no limit cycle).

    `backends` says how each unit runs: the homeokinetic controller of condition H 'fmu' (the
    Homeokinetic2 unit, FMI 2.0, from fmus/dist) or 'numpy' (homeo.homeokinetic in a
    `sim.units.NumpyUnit`, the reference); the actor-critic likewise, 'fmu' (the ActorCritic2 unit)
    or 'numpy' (homeo.actor_critic) — the experiment file's `[units.<unit>] backend`.

    `robot` and `physics` (every `robot.*` / `physics.*` key of the environment schema, defaults
    filled) are the hexapod the runs build; its sensor noise is always `joint_noise` (the task's
    own setting wins over robot.sensor_noise). `homeokinetic_fmu`, `actor_critic_fmu` ("" = homeo's
    units of fmus/dist) are the experiment file's `[units.<unit>] fmu`.

    `reset_up`: when the trunk's up axis has a world z component below this at the end of a window
    (0.5: tilted more than 60°, on its side or back), the robot is put back to its settled rest
    posture at the origin (a PyBullet snapshot taken after settling) and the run continues — the
    learners keep what they learned. −1 switches resets off. The reset times are recorded."""

    duration: float = 2400.0
    pretrain: float = 600.0
    switch: str = "fixed"
    window: float = 5.0
    control_interval: float = 0.01
    virtual_noise: float = 0.05
    reward: str = "speed"
    homeokinetic: dict = field(default_factory=dict)
    actor_critic: dict = field(default_factory=dict)
    backends: dict = field(default_factory=lambda: {"homeokinetic": "fmu", "actor_critic": "fmu"})
    reset_up: float = 0.5
    root_seed: int = 0
    robot: dict = field(default_factory=lambda: defaults("robot"))
    physics: dict = field(default_factory=lambda: defaults("physics"))
    homeokinetic_fmu: str = ""  # another FMU with the port convention for the driver ("" = homeo's)
    actor_critic_fmu: str = ""  # … for the actor-critic (its ports and parameters as ActorCritic2's)

    @property
    def joint_noise(self):
        """The sensor-noise std the master adds to each of the 12 joints: virtual_noise·√6 (the
        sign-corrected mean over six legs brings it back to virtual_noise)."""
        return self.virtual_noise * math.sqrt(6.0)

    def robot_params(self):
        """The hexapod's `RobotParams`: `robot`, its sensor noise `joint_noise`."""
        return RobotParams(**{**self.robot, "sensor_noise": self.joint_noise})

    def physics_params(self):
        """The hexapod's `PhysicsParams`."""
        return PhysicsParams(**self.physics)

    def check(self):
        """Refuse inconsistent settings with one line naming the key."""
        for unit, backend in self.backends.items():
            if unit not in ("homeokinetic", "actor_critic") or backend not in ("fmu", "numpy"):
                raise HomeoError(f"units.{unit}.backend: expected 'fmu' or 'numpy', got {backend!r}")
        if self.switch not in ("fixed", "rule"):
            raise HomeoError(f"switch: expected 'fixed' or 'rule', got {self.switch!r}")
        if self.reward not in CRITIC_REWARDS:
            raise HomeoError(f"reward: expected one of {CRITIC_REWARDS}, got {self.reward!r}")
        if not 0 < self.window <= self.duration:
            raise HomeoError(f"window: expected 0 < window ≤ duration ({self.duration}), got {self.window}")
        if not 0 <= self.pretrain < self.duration:
            raise HomeoError(
                f"pretrain: expected 0 ≤ pretrain < duration ({self.duration}), got {self.pretrain}"
            )
        check_interval("low-dimensional task", self.control_interval, self.physics["dt"])
        steps = self.window / self.control_interval
        if abs(steps - round(steps)) > 1e-9:
            raise HomeoError(
                f"window: expected a whole number of control intervals "
                f"({self.control_interval}), got {self.window}"
            )
        return self


# ---------------------------------------------------------------------------------------------
# the units: FMUs by default, numpy rules (sim.units.NumpyUnit) as the reference
# ---------------------------------------------------------------------------------------------


def critic_reward(kind):
    """r for the critic from the virtual sensors x and the master's forward speed v."""
    if kind == "speed":
        return lambda x, v: abs(v)
    return lambda x, v: float(x[0])


def component_seeds(root_seed, seed):
    """Seeds of one run from SeedSequence([root, seed]), spawned in a fixed order:
    (sensor-noise Generator seed sequence, homeokinetic seed, actor-critic seed). The two conditions
    of one seed share them: same noise stream, same initial actor."""
    noise, homeo, ac = spawn([int(root_seed), int(seed)], 3)
    return noise, int(homeo.generate_state(1)[0] >> 1), int(ac.generate_state(1)[0] >> 1)


def homeokinetic_driver(config, seed):
    """The 2 × 2 homeokinetic controller as the driving unit: the Homeokinetic2 FMU or numpy
    (`sim.backends.make_unit`)."""
    params = {**HOMEOKINETIC, **config.homeokinetic, "seed": seed % 2**31}
    fmu = config.homeokinetic_fmu or None
    return make_unit(
        "homeokinetic", 2, 2, params, config.backends["homeokinetic"], name="homeokinetic", fmu=fmu
    )


def learner(config, seed, phase, reward, role, name="actor_critic"):
    """The actor-critic for a run: a numpy ActorCritic (wrapped later) or the ActorCritic2 unit."""
    if config.backends["actor_critic"] == "numpy":
        return _actor_critic(config, seed, phase=phase)
    params = {
        **ACTOR_CRITIC,
        **config.actor_critic,
        "dt": config.control_interval,
        "seed": seed,
        "phase": phase,
    }
    if params.pop("grid") != 7:
        raise HomeoError(
            f"actor_critic.grid: the ActorCritic2 unit is built for a 7 × 7 grid, got {config.actor_critic['grid']}"
        )
    fmu = config.actor_critic_fmu or None
    return make_unit("actor_critic", 2, 2, params, "fmu", name=name, role=role, fmu=fmu, reward=reward)


def as_unit(config, ac, reward, role, name="actor_critic"):
    """The actor-critic `ac` from `learner` as a unit of the master: the ActorCritic2 unit as it is,
    a numpy ActorCritic in a `sim.units.NumpyUnit` with its reward."""
    return ac if config.backends["actor_critic"] == "fmu" else NumpyUnit(ac, name, role=role, reward=reward)


def actor_critic_params(config):
    """Every ActorCritic parameter of `config` (homeo.actor_critic.PARAMS defaults filled in)."""
    return resolve_params(AC_PARAMS, {**ACTOR_CRITIC, **config.actor_critic}, "ActorCritic")


def actor_net(config):
    """The actor's and critic's NGnet (basis centres and widths) for `config`'s parameters."""
    p = actor_critic_params(config)
    return NGnet(2, p["grid"], p["x_low"], p["x_high"], p["width"])


def _actor_critic(config, seed, **extra):
    params = {**ACTOR_CRITIC, **config.actor_critic, "dt": config.control_interval, "seed": seed, **extra}
    return ActorCritic(2, 2, **params)


# ---------------------------------------------------------------------------------------------
# One run of condition R or H
# ---------------------------------------------------------------------------------------------


@dataclass
class RunOutcome:
    """What one run of one condition produced (small: summaries per window, weights at key times)."""

    condition: str
    seed: int
    t: np.ndarray  # window end times (s)
    v5: np.ndarray  # signed net forward speed per window (m/s)
    reward: np.ndarray  # mean critic reward per window
    up_min: np.ndarray  # lowest up-axis z per window (< 0: upside down)
    switch_time: float  # s; 0 for R
    flipped: int  # centres the propagation negated (−1 for R)
    fit_error: float  # low-passed fit error at the switch (nan for R)
    W_A_init: np.ndarray
    W_A_switch: np.ndarray  # before propagation (H) / = init (R)
    W_A_final: np.ndarray
    w_V_switch: np.ndarray
    w_V_final: np.ndarray
    C_switch: np.ndarray  # homeokinetic C at the switch (zeros for R)
    resets: tuple = ()  # times (s) at which the tipped robot was put back to rest


def _run_windows(master, n_windows, window_steps, out, reset, stop=None):
    """Run `n_windows` whole windows of `window_steps` control steps of `master` (one
    `sim.runner.drive`); after each, append (t_end, v5, mean r, min up) to `out`, ask `reset(t)`
    whether the robot had to be put back (then the master restarts at t), and stop early when
    stop() is true. Returns the end time."""
    hexapod = master.world.hexapod
    rows = np.zeros((n_windows * window_steps, len(master.columns)))
    r, up = master.columns.index("r"), master.columns.index("up")
    state = {"x0": hexapod.trunk_position()[0], "t": master.t0 + master.k * master.h, "stop": False}

    def on_window(done):
        w = rows[done - window_steps : done]
        t = master.t0 + master.k * master.h
        v5 = (hexapod.trunk_position()[0] - state["x0"]) / (window_steps * master.h)
        out.append((t, v5, float(np.mean(w[:, r])), float(np.min(w[:, up]))))
        if reset(t):
            master.restart(t)
        state.update(x0=hexapod.trunk_position()[0], t=t, stop=stop is not None and stop())

    drive(
        master,
        n_windows * window_steps,
        rows,
        window=window_steps,
        on_window=on_window,
        should_stop=lambda: state["stop"],
    )
    return state["t"]


def run_condition(config, seed, condition):
    """Run condition 'R' or 'H' of `config` (a LowDimConfig) for seed `seed`; returns a RunOutcome."""
    config.check()
    if condition not in ("R", "H"):
        raise HomeoError(f"condition: expected 'R' or 'H', got {condition!r}")
    noise_ss, homeo_seed, ac_seed = component_seeds(config.root_seed, seed)
    h = config.control_interval
    window_steps = int(round(config.window / h))
    n_windows = int(round(config.duration / config.window))
    rng = np.random.default_rng(noise_ss)
    reward = critic_reward(config.reward)
    out = []
    noise = config.joint_noise
    resets = []
    with Hexapod(config.robot_params(), config.physics_params()) as hexapod:
        snapshot = hexapod.client.saveState()

        def reset(t):
            if hexapod.up_z() >= config.reset_up:
                return False
            hexapod.client.restoreState(snapshot)
            resets.append(t)
            return True

        if condition == "R":
            ac = learner(config, ac_seed, 1, reward, "controller")
            W_init = ac.W_A.copy()
            units = [(as_unit(config, ac, reward, "controller"), "virtual_leg")]
            _run_windows(
                open_master(HexapodWorld(hexapod), units, h, noise, rng), n_windows, window_steps, out, reset
            )
            W_switch, w_V_switch, C_switch, t_switch, fit = (
                W_init,
                ac.w_V * 0,
                np.zeros((2, 2)),
                0.0,
                math.nan,
            )
        else:
            ac = learner(config, ac_seed, 0, reward, "observer")
            W_init = ac.W_A.copy()
            driver = homeokinetic_driver(config, homeo_seed)
            units = [(driver, "virtual_leg"), (as_unit(config, ac, reward, "observer"), "virtual_leg")]
            pre_windows = int(round(config.pretrain / config.window))
            stop = ac.switch_ready if config.switch == "rule" else None
            master = open_master(HexapodWorld(hexapod), units, h, noise, rng)
            t_switch = _run_windows(master, pre_windows, window_steps, out, reset, stop)
            W_switch, w_V_switch, C_switch, fit = (
                ac.W_A.copy(),
                ac.w_V.copy(),
                driver.read_local("C"),
                ac.fit_error,
            )
            driver.close()
            if config.backends["actor_critic"] == "fmu":
                ac.switch()  # propagates at the unit's next step
                ac.role = "controller"
                unit = ac
            else:
                ac.switch_to_rl()
                unit = as_unit(config, ac, reward, "controller")
            units = [(unit, "virtual_leg")]
            master = open_master(HexapodWorld(hexapod), units, h, noise, rng, t0=t_switch)
            _run_windows(master, n_windows - len(out), window_steps, out, reset)
        W_final, w_V_final = ac.W_A.copy(), ac.w_V.copy()
        flipped = ac.flipped if condition == "H" else -1
        if config.backends["actor_critic"] == "fmu":
            ac.close()
        hexapod.client.removeState(snapshot)
    t, v5, r, up = (np.array(c) for c in zip(*out))
    return RunOutcome(
        condition,
        int(seed),
        t,
        v5,
        r,
        up,
        float(t_switch),
        int(flipped),
        float(fit),
        W_init,
        W_switch,
        W_final,
        w_V_switch,
        w_V_final,
        C_switch,
        tuple(resets),
    )


def run_task(task):
    """Sweep entry point: task = (config as dict, seed, condition) → RunOutcome (picklable)."""
    config, seed, condition = task
    return run_condition(LowDimConfig(**config), seed, condition)


def config_dict(config):
    """A LowDimConfig as a plain dict (for sweeps and summary.json)."""
    return asdict(config)


# ---------------------------------------------------------------------------------------------
# Experiment files (sim.experiment_file): the task's keys
# ---------------------------------------------------------------------------------------------

# LowDimConfig fields an experiment file holds elsewhere than in [experiment]: the shared keys and
# the units' tables.
UNIT_FIELDS = {
    "homeokinetic_fmu": "units.homeokinetic.fmu",
    "actor_critic_fmu": "units.actor_critic.fmu",
    "homeokinetic": "units.homeokinetic.parameters.",
    "actor_critic": "units.actor_critic.parameters.",
}
NOT_EXPERIMENT = ("control_interval", "robot", "physics", "backends", *UNIT_FIELDS)


def task_keys():
    """The [experiment] keys of the task: every LowDimConfig field but the shared and unit ones."""
    return tuple(f.name for f in fields(LowDimConfig) if f.name not in NOT_EXPERIMENT)


PARAMETERS = {
    "homeokinetic": parameter_check(HK_PARAMS, "Homeokinetic"),
    "actor_critic": parameter_check(AC_PARAMS, "ActorCritic"),
}


def with_task_settings(task, settings):
    """`task` with the canonical settings (`sim.experiment_file`) that concern it: control_interval,
    robot.*, physics.* (merged into the task's), the units' FMUs, backends and parameters (merged
    into the task's parameter dicts) and the `[experiment]` keys that are task fields."""
    from sim.experiment_file import section

    changes = {k: settings[k] for k in ("control_interval",) if k in settings}
    for table in ("robot", "physics", "homeokinetic", "actor_critic"):  # merged into the task's
        prefix = UNIT_FIELDS.get(table, table + ".")
        if section(settings, prefix):
            changes[table] = {**getattr(task, table), **section(settings, prefix)}
    for unit in ("homeokinetic", "actor_critic"):
        if f"units.{unit}.backend" in settings:
            changes.setdefault("backends", dict(task.backends))[unit] = settings[f"units.{unit}.backend"]
    for name, own in (("homeokinetic_fmu", HOMEOKINETIC2_FMU), ("actor_critic_fmu", ACTOR_CRITIC2_FMU)):
        if UNIT_FIELDS[name] in settings:
            path = settings[UNIT_FIELDS[name]]
            changes[name] = "" if path == str(own.resolve()) else path  # homeo's own unit: ""
    keys = task_keys()
    changes.update({k: v for k, v in section(settings, "experiment.").items() if k in keys})
    return replace(task, **changes)


def task_tables(task):
    """The task's parts of an experiment file: (shared keys, [units] tables, [experiment] keys) —
    the units' parameters as the task sets them over the defaults (HOMEOKINETIC, ACTOR_CRITIC)."""
    d = asdict(task)
    shared = {
        "control_interval": d.pop("control_interval"),
        "physics": d.pop("physics"),
        "robot": d.pop("robot"),
    }
    units = {}
    backends = d.pop("backends")
    for unit, backend in backends.items():
        fmu = d.pop(f"{unit}_fmu")
        table = {"backend": backend, "parameters": d.pop(unit)}
        if backend == "fmu":
            table["fmu"] = fmu or str(
                (HOMEOKINETIC2_FMU if unit == "homeokinetic" else ACTOR_CRITIC2_FMU).resolve()
            )
        units[unit] = table
    return shared, units, d
