"""The pieces of the high-dimensional experiment (seed Figs. 4–9), shared by the figure modules.

The pipeline: a controller drives the hexapod (the designed matrix P, the 12-DoF homeokinetic
controller, or the 2-DoF virtual-leg homeokinetic controller, wired by `sim.wiring`) while the 12-D sensors x, motors y
and forward reward r are recorded → a `CorrelationLearner` reads the record (Eqs. 13–15; the same
numbers as if it had observed live, since it never acts) → H = g·W̄ᵀ/ρ(W̄) closes the loop
y = tanh(Hx) → forward speed and tripod phase metrics.

Three ways of learning, each a set of `CorrelationLearner` parameters:

- `PRINTED`: Eq. 14 as the seed prints it (x_t with y_t, uncentred r⁺).
- the variant (`learn_variant`): the same with the sensors lagged `lag` steps behind the motors
  (x_{t−lag} with y_t), on a virtual-leg exploration. The lag is either fixed (`Config.lag` ≥ 0) or
  chosen per exploration from the data alone: the candidate whose H has its leading-eigenvalue
  angle nearest `target_angle` (no closed-loop trial, no reward beyond the learner's own).
- `NO_REWARD`: Eq. 13 (no reward weighting), x_t with y_t.

Seeds flow from one root: `streams(seed)` spawns one numpy `SeedSequence` per named phase (`sim.seeds`).
"""

from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from homeo.correlation import describe, leading_angle, sign_agreement
from homeo.errors import HomeoError
from homeo.homeokinetic import PARAMS as HK_PARAMS
from homeo.linear_controller import closed_loop_matrix, designed_matrix, normalise
from sim import results
from sim.backends import make_unit
from sim.config import check_interval
from sim.experiment_file import CORRELATION_KEYS, Keys, defaults, parameter_check, section
from sim.hexapod import PhysicsParams, RobotParams
from sim.rollout import FEET, rollout
from sim.seeds import spawn
from sim.sweep import map_tasks
from sim.world import REWARDS

# The units of the family, by the name their `[units.<unit>]` table has, and the parameters the
# homeokinetic ones run with over homeo.homeokinetic.PARAMS: 12-DoF ε_C·f_ctrl = 5 s⁻¹, the stable
# limit; the virtual leg's 0.2.
UNITS = ("linear_controller", "homeokinetic", "virtual_leg", "correlation")
UNIT_PARAMETERS = {"homeokinetic": {"eps_C": 0.1}, "virtual_leg": {"eps_C": 0.2}}


@dataclass(frozen=True)
class Config:
    """Every number of the experiment (times in simulated seconds unless `_steps`).

    `seed`, `control_interval`, `robot` and `physics` are the experiment file's shared keys (the
    environment schema's; `robot` and `physics` hold every `robot.*` / `physics.*` key, defaults
    filled); `backends` and `parameters` its `[units.<unit>] backend` and `[units.<unit>.parameters]`,
    `fmu_<unit>` its `[units.<unit>] fmu`; the others are its `[experiment]` table."""

    seed: int = 0  # root seed (one SeedSequence per component)
    seeds: int = 1  # how many seeds (seed, seed + 1, …) the multi-seed figures run
    control_interval: float = 0.02  # h (s): 50 Hz control, a whole multiple of physics.dt
    robot: dict = field(default_factory=lambda: defaults("robot"))  # the robot every phase runs on
    physics: dict = field(default_factory=lambda: defaults("physics"))
    gain: float = 2.0  # closed-loop gain g: spectral radius of every H and of P/ρ(P)·g
    theta: float = 0.8  # designed P: rotation per step of each leg's (lift, swing)
    c: float = 0.5  # designed P: strength of the tripod couplings
    eval_noise: float = 0.05  # sensor noise in closed loop (kicks the loop off the rest state)
    eval_seconds: float = 60.0  # closed-loop evaluation of a learned matrix
    eval_skip: float = 20.0  # start-up excluded from speed measurements
    explore_seconds: float = 1200.0  # exploration recorded for learning (the seed's 20 minutes)
    hk_noise: float = 0.05  # its sensor noise (without noise nothing is learned)
    vl_noise: float = 0.1  # its sensor noise (0.05 gave no cycles at 50 Hz here)
    tau_W: float = 500.0  # Eq. 13 time constant (control steps)
    eps_W: float = 1e-4  # Eq. 15 rate
    # Each unit's backend, "fmu" (fmus/dist or its fmu_<unit>) or "numpy" (the reference rule), and
    # the parameters it is given over its rule's defaults (`[units.<unit>]` of the experiment file).
    backends: dict = field(default_factory=lambda: dict.fromkeys(UNITS, "fmu"))
    parameters: dict = field(default_factory=lambda: {u: dict(p) for u, p in UNIT_PARAMETERS.items()})
    # Another FMU in place of a unit of fmus/dist ("" = homeo's): the port convention, and the
    # parameters homeo's unit takes (e.g. the LinearController's tunable H[i,j]); see docs/backends.md.
    fmu_linear_controller: str = ""
    fmu_homeokinetic: str = ""  # the 12 × 12 homeokinetic controller
    fmu_virtual_leg: str = ""  # the 2 × 2 homeokinetic controller
    fmu_correlation: str = ""
    reward: str = "heading"  # the learner's r: along the trunk's heading, or "forward_x" (world +x)
    lag: int = -1  # the variant's sensor lag (steps); −1: chosen per exploration
    lag_candidates: tuple = (3, 4, 5, 6, 8, 10)  # lags tried when lag = −1
    target_angle: float = 0.8  # the chosen lag's H has its leading angle nearest this (rad)
    P_seconds: float = 300.0  # P's own walk, learned from without reward (fig4)
    closed_loop_seconds: float = 1200.0  # fig8: each condition's closed loop
    window: float = 5.0  # speed windows for confidence intervals
    blend_learn_steps: int = 1000  # fig9: learn from P alone
    blend_end_steps: int = 20000  # fig9: γ reaches 1 here
    blend_after_steps: int = 20000  # fig9: closed loop after the ramp
    gamma0: float = 0.05  # fig9: γ at the start of the ramp
    candidates: str = ""  # exploration study: comma-separated candidate keys ("" = all)
    # exploration study, second readout: lags added to lag_candidates for slower explorations
    long_lags: tuple = (12, 15, 20, 25, 30)
    rounds: int = 4  # guided study: rounds of exploration and exploitation

    def robot_params(self, sensor_noise):
        """The `RobotParams` of `robot`, its sensor noise that of the phase (hk_noise, vl_noise,
        eval_noise: the phase's own setting wins over robot.sensor_noise)."""
        return RobotParams(**{**self.robot, "sensor_noise": sensor_noise})

    def physics_params(self):
        """The `PhysicsParams` of `physics`."""
        return PhysicsParams(**self.physics)


def fast_config(**changes):
    """The same pipeline in seconds, for the test suite: short records, one seed."""
    short = dict(
        explore_seconds=60.0,
        eval_seconds=26.0,
        eval_skip=6.0,
        P_seconds=30.0,
        closed_loop_seconds=26.0,
        blend_learn_steps=200,
        blend_end_steps=800,
        blend_after_steps=300,
    )
    return replace(Config(), **{**short, **changes})


def make_config(fast=False, backend=None, **changes):
    """`Config` (the fast one with `fast`) with `changes`; `robot`, `physics`, `backends` and each
    unit's `parameters` changes are merged into the defaults; `backend` (like `--set backend=…`)
    sets every unit's; unknown names are a `HomeoError` naming them."""
    known = {f.name for f in fields(Config)}
    for table in ("robot", "physics"):
        if table in changes:
            changes[table] = {**defaults(table), **changes[table]}
    if backend is not None:
        changes["backends"] = {**dict.fromkeys(UNITS, backend), **changes.get("backends", {})}
    if "backends" in changes:
        changes["backends"] = {**Config().backends, **changes["backends"]}
    if "parameters" in changes:
        given = changes["parameters"]
        changes["parameters"] = {u: {**p, **given.get(u, {})} for u, p in Config().parameters.items()}
        changes["parameters"].update({u: p for u, p in given.items() if u not in UNIT_PARAMETERS})
    unknown = sorted(set(changes) - known) or sorted(set(changes.get("backends", {})) - set(UNITS))
    if unknown:
        raise HomeoError(f"experiment config: unknown key {unknown[0]!r}; expected one of {sorted(known)}")
    for unit, b in changes.get("backends", {}).items():
        if b not in ("fmu", "numpy"):
            raise HomeoError(f"experiment config: units.{unit}.backend {b!r}; expected fmu or numpy")
    if changes.get("reward", "heading") not in REWARDS:
        raise HomeoError(
            f"experiment config: reward {changes['reward']!r}; expected one of {', '.join(REWARDS)}"
        )
    cfg = fast_config(**changes) if fast else replace(Config(), **changes)
    check_interval("experiment config", cfg.control_interval, cfg.physics["dt"])  # else one line
    return cfg


PRINTED = dict(lag=0, reward_weighted=1, rectify=1, centre_reward=0)
NO_REWARD = dict(lag=0, reward_weighted=0)


def variant(lag):
    """The learner options of the variant: x_{t−lag} with y_t, uncentred r⁺."""
    return dict(lag=int(lag), reward_weighted=1, rectify=1, centre_reward=0)


STREAMS = (
    "designed",
    "homeokinetic",
    "virtual_leg",
    "eval_printed",
    "eval_variant",
    "eval_no_reward",
    "eval_from_P",
    "closed_designed",
    "closed_learned",
    "closed_printed",
    "blend",
    "spare",
)


def streams(seed):
    """One SeedSequence per named component, spawned from the root `seed` in a fixed order."""
    return dict(zip(STREAMS, spawn(seed, len(STREAMS))))


# ---------------------------------------------------------------------------------------------
# Controllers and runs
# ---------------------------------------------------------------------------------------------


def designed(cfg):
    """P at the configured θ, c, scaled to spectral radius g (the matrix the loop runs)."""
    return normalise(designed_matrix(cfg.theta, cfg.c), cfg.gain)


FMU_KEYS = {
    ("linear_controller", 12): "fmu_linear_controller",
    ("homeokinetic", 12): "fmu_homeokinetic",
    ("homeokinetic", 2): "fmu_virtual_leg",
    ("correlation", 12): "fmu_correlation",
}


def unit_name(rule, size):
    """The name of the family's unit that runs `rule` of `size` (its `[units.<unit>]` table)."""
    return FMU_KEYS[(rule, size)].removeprefix("fmu_")


def unit_fmu(cfg, rule, size):
    """The FMU `cfg` names for `rule` of `size` (its `fmu_*` key), or None for homeo's own."""
    return getattr(cfg, FMU_KEYS[(rule, size)]) or None


def unit_backend(cfg, rule, size):
    """The backend ('fmu' or 'numpy') `cfg` runs `rule` of `size` on."""
    return cfg.backends[unit_name(rule, size)]


def config_unit(cfg, rule, size, params, role="controller"):
    """`rule` (n = m = `size`) as a unit of its backend: its FMU (homeo's or the one `cfg` names) or
    its numpy rule (`sim.backends.make_unit`), with the unit's `cfg.parameters` and then `params`."""
    params = {**cfg.parameters.get(unit_name(rule, size), {}), **params}
    return make_unit(
        rule, size, size, params, unit_backend(cfg, rule, size), role=role, fmu=unit_fmu(cfg, rule, size)
    )


def run_unit(cfg, rule, size, params, seed, seconds, noise, robot=None, **kw):
    """`rollout` of `rule` (n = m = `size`) with `params`, as a unit of its backend: its FMU
    (default) or its numpy rule (`config_unit`), on `cfg`'s robot (or `robot`, a dict of changes
    to it) and physics with sensor noise `noise`; the unit is closed afterwards."""
    unit = config_unit(cfg, rule, size, params)
    try:
        return rollout(unit, seconds, seed, noise=noise, **rollout_world(cfg, noise, robot), **kw)
    finally:
        unit.close()


def rollout_world(cfg, noise, robot=None):
    """The keywords of `sim.rollout.rollout` that `cfg` fixes: the control step, the robot (the
    phase's sensor noise `noise`, `robot` changes on top of `cfg.robot`) and the physics."""
    return {
        "control_interval": cfg.control_interval,
        "robot": replace(cfg.robot_params(noise), **(robot or {})),
        "physics": cfg.physics_params(),
    }


def run_designed(cfg, seed, seconds, **kw):
    """The LinearController on the designed P (y = tanh(Px)) for `seconds`."""
    return run_unit(
        cfg, "linear_controller", 12, {"H": designed(cfg)}, seed, seconds, noise=cfg.eval_noise, **kw
    )


def run_homeokinetic(cfg, seed, seconds):
    """The 12 × 12 homeokinetic controller on the robot's joints for `seconds`."""
    return run_unit(cfg, "homeokinetic", 12, {}, seed, seconds, noise=cfg.hk_noise, reward=cfg.reward)


def run_virtual_leg(cfg, seed, seconds):
    """The 2 × 2 homeokinetic controller on the virtual leg (`sim.wiring` 'virtual_leg': one (lift,
    swing) for all legs, tripod {0, 3, 4} in phase, {1, 2, 5} in anti-phase, sensors the
    sign-corrected mean leg); the record holds the robot's 12-D x and y."""
    return run_unit(
        cfg,
        "homeokinetic",
        2,
        {},
        seed,
        seconds,
        noise=cfg.vl_noise,
        wiring="virtual_leg",
        reward=cfg.reward,
    )


def run_matrix(cfg, H, seed, seconds):
    """The LinearController on H (y = tanh(Hx)) for `seconds`."""
    return run_unit(cfg, "linear_controller", 12, {"H": H}, seed, seconds, noise=cfg.eval_noise)


def learn(record, cfg, options, r=None):
    """Feed a record's (x_k, y_k, r_k) to a fresh correlation learner; return what it learned
    (`.W`, `.W_bar`, `.W_best`, n × m arrays). `r` replaces the record's rewards (e.g. measured
    another way, `sim.rollout.rewards`); `options` may override τ_W and ε_W.

    The correlation unit's backend 'fmu' runs the CorrelationLearner FMU (FMI 2.0, built by `homeo fmu build`) as an
    observer unit; 'numpy' the numpy rule `homeo.correlation.CorrelationLearner` through the same
    adapter (the reference; both give the same numbers, tests/test_fmu_correlation.py)."""
    params = {"tau_W": cfg.tau_W, "eps_W": cfg.eps_W, **options}
    r = record.r if r is None else r
    unit = config_unit(cfg, "correlation", 12, params, role="observer")
    try:
        h = record.h
        for k, (x, y, rk) in enumerate(zip(record.x, record.y, r)):
            unit.set_inputs(x, y, rk)
            unit.do_step(k * h, h)
        return Learned(*(unit.read_local(name) for name in ("W", "W_bar", "W_best")))
    finally:
        unit.close()


@dataclass(frozen=True)
class Learned:
    """The correlation learner's matrices after a record (n × m, rows sensors)."""

    W: np.ndarray
    W_bar: np.ndarray
    W_best: np.ndarray


def learn_variant(record, cfg, r=None):
    """The variant's W̄ from a (virtual-leg) exploration record: returns (W̄, lag, per-lag table).

    With `cfg.lag` ≥ 0 that lag is used. With −1 every lag in `cfg.lag_candidates` is learned and
    the one whose H = g·W̄ᵀ/ρ has its leading-eigenvalue angle nearest `cfg.target_angle` is kept:
    the lag turns the exploration's rotation of ω per step into an angle ≈ ω(lag + servo delay),
    and 0.5–1.0 rad oscillates (docs/theory/correlation.md). The table maps each lag tried to
    {"leading_angle", "W_bar"}. `r` replaces the record's rewards (as in `learn`).
    """
    lags = (cfg.lag,) if cfg.lag >= 0 else tuple(cfg.lag_candidates)
    table = {}
    for lag in lags:
        W_bar = learn(record, cfg, variant(lag), r=r).W_bar
        table[int(lag)] = {
            "leading_angle": leading_angle(closed_loop_matrix(W_bar, cfg.gain)),
            "W_bar": W_bar,
        }
    lag = min(table, key=lambda k: abs(table[k]["leading_angle"] - cfg.target_angle))
    return table[lag]["W_bar"], lag, table


# ---------------------------------------------------------------------------------------------
# Measurements
# ---------------------------------------------------------------------------------------------


def speed_ci(record, skip, window):
    """Mean forward speed after `skip` seconds and a 95 % interval from `window`-second windows.

    The interval is mean ± 1.96·sd/√n over the n windowed speeds (normal approximation; windows
    of a periodic gait are nearly independent at 5 s).
    """
    k0 = int(np.searchsorted(record.t, skip))
    per = max(1, int(round(window / record.h)))
    xs = record.trunk[k0::per, 0]
    v = np.diff(xs) / (per * record.h)
    mean = record.mean_speed(skip)
    half = float(1.96 * np.std(v, ddof=1) / np.sqrt(len(v))) if len(v) > 1 else float("nan")
    return {"mean_speed": mean, "ci95": [mean - half, mean + half], "windows": int(len(v))}


def tripod_phase(record, skip):
    """Correlations of the feet's horizontal positions: FR with ML (same tripod, +1 in a tripod
    gait) and FR with FL (other tripod, −1)."""
    k0 = int(np.searchsorted(record.t, skip))
    f = record.feet[k0:]
    fr, ml, fl = (f[:, FEET.index(leg)] for leg in (4, 3, 5))

    def corr(a, b):
        if np.std(a) < 1e-9 or np.std(b) < 1e-9:
            return 0.0
        return float(np.corrcoef(a, b)[0, 1])

    return {"corr_FR_ML": corr(fr, ml), "corr_FR_FL": corr(fr, fl)}


def measure(record, cfg, skip=None):
    """Speed with CI, tripod phase metrics, and whether the robot stayed upright."""
    skip = cfg.eval_skip if skip is None else skip
    return {
        **speed_ci(record, skip, cfg.window),
        **tripod_phase(record, skip),
        "upright": bool(np.min(record.up) > 0.0),
    }


WALKS = 0.1  # m/s: a closed loop "walks" when its net forward speed exceeds this in magnitude


def walk_verdict(v):
    """'walks forward', 'walks backward' or 'does not walk' for a net forward speed v (m/s)."""
    return "walks forward" if v > WALKS else ("walks backward" if v < -WALKS else "does not walk")


def matrix_report(H, cfg, P=None):
    """`describe(H)` plus, when P is given, the fraction of P's non-zero entries whose sign H shares."""
    d = describe(H)
    if P is not None:
        d["sign_agreement_with_P"] = sign_agreement(H, P)
    return d


def learned_and_evaluated(record, cfg, options, seed, P=None):
    """Learn from `record` with `options`, close the loop, measure: (H, W̄, report dict)."""
    return evaluated(learn(record, cfg, options).W_bar, cfg, options, seed, P)


def evaluated(W_bar, cfg, options, seed, P=None):
    """H = g·W̄ᵀ/ρ(W̄) in closed loop for `eval_seconds`: (H, W̄, report dict)."""
    H = closed_loop_matrix(W_bar, cfg.gain)
    ev = run_matrix(cfg, H, seed, cfg.eval_seconds)
    return H, W_bar, {"learner": options, **matrix_report(H, cfg, P), **measure(ev, cfg)}


# ---------------------------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------------------------


def write_summary(out_dir, name, cfg, summary):
    """Write summary.json (config and results) into `out_dir`; return its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return results.write_summary(out, {"figure": name, "config": asdict(cfg), **summary})


# ---------------------------------------------------------------------------------------------
# Settings and the lines a person reads
# ---------------------------------------------------------------------------------------------


# The keys of an experiment file of this family (sim.experiment_file): the shared keys, the units'
# tables (`fmu`, `backend`, the homeokinetic ones' `parameters`) and [experiment] = every other
# Config field; a flat `--set KEY=VALUE` shorthand (gain=2.5, fmu_correlation=…, backend=numpy,
# virtual_leg.eps_C=0.1) stands for its canonical key or keys.
SHARED_FIELDS = ("seed", "control_interval", "robot", "physics")
UNIT_FIELDS = ("backends", "parameters")
UNIT_NAMES = tuple(FMU_KEYS.values())


KEYS = Keys(
    experiment={
        f.name: CORRELATION_KEYS[f.name]
        for f in fields(Config)
        if f.name not in SHARED_FIELDS + UNIT_FIELDS and not f.name.startswith("fmu_")
    },
    units=UNITS,
    parameters={unit: parameter_check(HK_PARAMS, "Homeokinetic") for unit in UNIT_PARAMETERS},
    aliases={
        **{name: f"units.{name.removeprefix('fmu_')}.fmu" for name in UNIT_NAMES},
        "backend": tuple(f"units.{u}.backend" for u in UNITS),
    },
)


def config_changes(settings):
    """The `Config` changes (for `make_config`) of canonical settings (`sim.experiment_file`):
    'seed' → seed, 'robot.servo' → robot['servo'], 'units.correlation.fmu' → fmu_correlation,
    'units.virtual_leg.backend' → backends['virtual_leg'], 'units.homeokinetic.parameters.eps_C' →
    parameters['homeokinetic']['eps_C'], 'experiment.gain' → gain."""
    out = {k: settings[k] for k in ("seed", "control_interval") if k in settings}
    for table in ("robot", "physics"):
        if section(settings, table + "."):
            out[table] = section(settings, table + ".")
    for unit in UNITS:
        own = section(settings, f"units.{unit}.")
        if "fmu" in own:
            name = f"fmu_{unit}"
            out[name] = "" if own["fmu"] == homeo_fmu(name) else own["fmu"]  # homeo's own unit: ""
        if "backend" in own:
            out.setdefault("backends", {})[unit] = own["backend"]
        if section(own, "parameters."):
            out.setdefault("parameters", {})[unit] = section(own, "parameters.")
    out.update(section(settings, "experiment."))
    return out


def homeo_fmu(name):
    """The resolved path of homeo's own FMU for the `fmu_<unit>` field `name` (built or not)."""
    from sim.backends import fmu_path

    rule, size = next(k for k, v in FMU_KEYS.items() if v == name)
    return str(fmu_path(rule, size, size).resolve())


def experiment_file(cfg, units):
    """`cfg` as an experiment file's tables (written as the result folder's config.toml, which
    `--config` reads back): the shared keys, `[units.<unit>]` of every (rule, size) in `units` (its
    backend; its FMU, homeo's own or the one `cfg` names, on the FMU backend; its parameters) and
    `[experiment]`."""
    d = asdict(cfg)
    out = {k: d.pop(k) for k in SHARED_FIELDS}
    for name in UNIT_NAMES + UNIT_FIELDS:
        d.pop(name)
    out["units"] = {}
    for rule, size in units:
        unit = unit_name(rule, size)
        table = out["units"][unit] = {"backend": unit_backend(cfg, rule, size)}
        if table["backend"] == "fmu":
            table["fmu"] = unit_fmu(cfg, rule, size) or homeo_fmu(FMU_KEYS[(rule, size)])
        if cfg.parameters.get(unit):
            table["parameters"] = dict(cfg.parameters[unit])
    out["experiment"] = d
    return out


def named_candidates(spec, candidates):
    """The candidates (each with a `key`) that `spec` names, comma-separated keys in its order
    ("" = all); an unknown key is one line."""
    by_key = {c.key: c for c in candidates}
    keys = [k.strip() for k in spec.split(",") if k.strip()] or list(by_key)
    unknown = [k for k in keys if k not in by_key]
    if unknown:
        raise HomeoError(f"candidates: unknown {unknown[0]!r}; expected some of {', '.join(by_key)}")
    return [by_key[k] for k in keys]


def candidate_sweep(cfg, candidates, task, sweep=None):
    """`task((cfg at seed s, candidate key))` for every candidate and seed cfg.seed … cfg.seed +
    seeds − 1, one task each, where `sweep` says (`sim.sweep.map_tasks`): (the seeds, {key:
    {str(seed): result}})."""
    seeds = [cfg.seed + i for i in range(cfg.seeds)]
    tasks = [(replace(cfg, seed=s), c.key) for c in candidates for s in seeds]
    results = map_tasks(task, tasks, sweep, labels=[f"{k} seed {c.seed}" for c, k in tasks])
    per = {c.key: {} for c in candidates}
    for (c, key), res in zip(tasks, results):
        per[key][str(c.seed)] = res
    return seeds, per


def describe_condition(label, d):
    """One line of a measured closed loop: speed, its interval, the leading angle and the rotation
    sense when known."""
    lo, hi = d["ci95"]
    ci = f"[{lo:+.3f}, {hi:+.3f}]" if np.isfinite(lo) else f"(no interval: {d['windows']} window)"
    extra = f", ∠λ₁ {d['leading_angle']:.2f} rad" if "leading_angle" in d else ""
    extra += f", rotation sense {d['rotation_sense']:+.2f}" if "rotation_sense" in d else ""
    return f"  {label:28s} v = {d['mean_speed']:+.3f} m/s {ci}{extra}"
