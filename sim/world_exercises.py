"""Checks for the exercises of the lessons about the world (notebooks 00, 02, 04 and 13): a learner's
function against sim's own on a few draws, with the same messages as `homeo.exercises` (which holds
the checks of the maths and `check_values`, the comparison they all use).

And the learner's functions in the loop (notebooks 03, 06 and 08): the reader's Eq. 11/12 as the
learning rule of a numpy homeokinetic unit on the hexapod, the reader's TD error in the
actor-critic on the lag plant, the reader's Eq. 14 turned into a gait matrix that drives the robot.
Whatever the reader's function does — return nothing, raise, return the wrong shape or NaN — the
loop stops with one named line (`LoopRun.stopped`) and keeps what it computed up to there.
"""

from dataclasses import dataclass, field

import numpy as np

from homeo.exercises import check_values

# 00 · closing a loop ---------------------------------------------------------------------------


def _close_loop_draws():
    return [(2, 60, 0), (3, 40, 1), (1, 30, 2)]


def check_close_loop(fn):
    """Check `fn(controller, plant, steps) -> ys` (steps × n motor commands) against
    `sim.lag_plant.close_loop`: each draw gives the learner a fresh controller and plant."""
    from homeo.homeokinetic import Homeokinetic
    from sim.lag_plant import LagPlant, close_loop

    def fresh(n, steps, seed):
        return Homeokinetic(n, n, seed=seed), LagPlant(n=n, h=0.02, seed=seed), steps

    def learner(n, steps, seed):
        ctrl, plant, steps = fresh(n, steps, seed)
        return fn(ctrl, plant, steps)

    def reference(n, steps, seed):
        return close_loop(*fresh(n, steps, seed))[1]

    def sense_after_advance(n, steps, seed):
        ctrl, plant, steps = fresh(n, steps, seed)
        ys, y = [], np.zeros(n)
        for _ in range(steps):
            plant.advance(y)
            y = ctrl.step(plant.sense())
            ys.append(y)
        return np.array(ys)

    def no_learning(n, steps, seed):
        ctrl, plant, steps = fresh(n, steps, seed)
        ys = []
        for _ in range(steps):
            y = ctrl.step_no_learning(plant.sense())
            plant.advance(y)
            ys.append(y)
        return np.array(ys)

    return check_values(
        learner,
        _close_loop_draws(),
        reference,
        "ys",
        dims=lambda n, steps, seed: f"rows: {steps} steps, columns: n = {n} motors",
        slips=[
            (
                "the plant moves before it is read: sense first, then step the controller, then advance",
                sense_after_advance,
            ),
            ("the controller did not learn: use step(x), not step_no_learning(x)", no_learning),
        ],
        what="the motor commands of sense → step → advance",
    )


# 02 · the virtual leg ----------------------------------------------------------------------------


def check_virtual_leg(fn):
    """Check `fn() -> M` (12 × 2): y = M @ [lift, swing] drives all six legs as a tripod gait,
    against `sim.wiring.wiring_matrices("virtual_leg", 2, 2)`."""
    from sim.wiring import wiring_matrices

    M = wiring_matrices("virtual_leg", 2, 2)[1]
    return check_values(
        fn,
        [()],
        lambda: M,
        "M",
        dims=lambda: "rows: 12 motors lift0, swing0, …, columns: the virtual leg's (lift, swing)",
        slips=[
            ("every leg gets the same sign: the two tripods must move in anti-phase", lambda: np.abs(M)),
            (
                "this is the averaging matrix S = Mᵀ/6 transposed; M copies, it does not average",
                lambda: M / 6,
            ),
        ],
        what="the virtual-leg wiring",
    )


# 04 · the share of the first principal component -----------


def check_pc1_share(fn, trials=4, seed=4):
    """Check `fn(q) -> share` (a number) against `sim.metrics.pc1_share` on records q (T × 12)."""
    from sim.metrics import pc1_share

    rng = np.random.default_rng(seed)
    draws = []
    for k in range(trials):
        T = 300 + 50 * k
        mode = np.sin(np.linspace(0, 20, T))[:, None] * rng.normal(size=12)
        draws.append(((0.3 + 0.5 * k) * mode + 0.3 * rng.normal(size=(T, 12)) + rng.normal(size=12),))

    def no_centring(q):
        s = np.linalg.svd(q, compute_uv=False) ** 2
        return s[0] / s.sum()

    return check_values(
        fn,
        draws,
        pc1_share,
        "share",
        slips=[
            (
                "subtract each joint's mean first (a principal component is a direction of variance)",
                no_centring,
            ),
            (
                "this is the share of the standard deviation, √λ₁/Σ√λ; the share of the variance is λ₁/Σλ",
                lambda q: (
                    np.sqrt(np.linalg.eigvalsh(np.cov(q, rowvar=False)))[-1]
                    / np.sqrt(np.clip(np.linalg.eigvalsh(np.cov(q, rowvar=False)), 0, None)).sum()
                ),
            ),
            (
                "this is the smallest eigenvalue's share; the first component has the largest",
                lambda q: np.linalg.eigvalsh(np.cov(q, rowvar=False))[0] / np.trace(np.cov(q, rowvar=False)),
            ),
        ],
        what="λ₁/Σλ of the joints' covariance",
        rtol=1e-6,
    )


# The learner's functions in the loop -----------------------------------------------------------


class _Stop(Exception):
    """The learner's function gave something the loop cannot use (the message names it)."""


def _guarded(fn, what, accept, label="your"):
    """`fn` wrapped for the loop: `accept(out, args) -> (value, message)` turns its result into the
    value the loop needs, or a message; an exception or a message stops the loop with a named line
    (about "your" function, or the one of the run `label` names)."""
    whose = "your" if label.startswith("your") else "the"
    calls = [0]

    def call(*args):
        calls[0] += 1
        try:
            with np.errstate(all="ignore"):  # a NaN is named below, not warned about
                out = fn(*args)
        except Exception as e:  # the learner's code: name what it raised, at which call
            raise _Stop(f"{whose} {what} raised {type(e).__name__} at call {calls[0]}: {e}") from None
        if out is None or out is Ellipsis:
            raise _Stop(f"{whose} {what} returned nothing yet — fill it in above (nothing ran)")
        value, message = accept(out, args)
        if message:
            raise _Stop(f"{whose} {what}, call {calls[0]}: {message}")
        return value

    call.calls = calls
    return call


def _array(out, shape, name):
    """`out` as a finite float array of `shape`, or a message."""
    try:
        a = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        return None, f"{name} should be an array of shape {shape}, got {type(out).__name__}"
    if a.shape != tuple(shape):
        return None, f"{name} has shape {a.shape}, expected {tuple(shape)}"
    if not np.all(np.isfinite(a)):
        return None, f"{name} has {int(np.sum(~np.isfinite(a)))} NaN or Inf entries"
    return a, None


@dataclass
class LoopRun:
    """What a learner's function did in the loop: `label`, the time `t` of the steps that ran, the
    series recorded (`series`, name → array), the numbers that sum it up (`numbers`), and
    `stopped`: None, or the line that says why the loop stopped early."""

    label: str
    t: np.ndarray
    series: dict = field(default_factory=dict)
    numbers: dict = field(default_factory=dict)
    stopped: str = None

    def describe(self):
        """One line: the label, the numbers, and where and why it stopped if it did."""
        numbers = ", ".join(f"{k} {v:.3g}" for k, v in self.numbers.items())
        if self.stopped and len(self.t) == 0:
            return f"{self.label}: {self.stopped}"
        if self.stopped:
            steps = len(self.t)
            ran = f"stopped after {steps} step{'s' * (steps != 1)}: {self.stopped}"
            return f"{self.label}: {ran}" + (f" ({numbers})" if numbers and steps > 1 else "")
        return f"{self.label}: {numbers}"


def _update_out(out, args):
    C, c = args[0], args[1]
    if not isinstance(out, (tuple, list)) or len(out) != 2:
        return None, f"expected the pair (dC, dc), got {type(out).__name__}"
    dC, msg = _array(out[0], C.shape, "dC")
    if msg:
        return None, msg
    dc, msg = _array(out[1], c.shape, "dc")
    return (None, msg) if msg else ((dC, dc), None)


def activity(q, h):
    """The joint activity of lesson 04: the standard deviation of each joint over each one-second
    window of `q` (steps × joints), averaged over the joints; one number per window."""
    w = int(round(1.0 / h))
    windows = len(q) // w
    return q[: windows * w].reshape(windows, w, q.shape[1]).std(axis=1).mean(axis=1)


def homeokinesis_on_the_hexapod(update, seconds, seed=0, label="your Eq. 11/12"):
    """The hexapod from rest with a numpy homeokinetic unit whose learning rule is `update(C, c, D,
    x, eta) -> (dC, dc)` (lesson 03's exercise; `homeo.homeokinetic.closed_form_update` is the
    reference), with the rates, safeguards, sensor noise and control interval of environment.toml.
    Returns a LoopRun: the joint angles `q`, the commands `y`, the mean diagonal of C over time;
    numbers: the activity's growth (last 5 one-second windows over the first) and C's mean
    diagonal at the end."""
    from homeo.homeokinetic import Homeokinetic
    from sim.config import load_config, physics_params, robot_params
    from sim.demo import DEFAULT_ENVIRONMENT
    from sim.master import COLUMNS
    from sim.runner import drive, hexapod_loop
    from sim.units import NumpyUnit

    config = load_config(DEFAULT_ENVIRONMENT, duration=seconds)
    h = config["control_interval"]
    params = {**config["units"]["controller"]["parameters"], "seed": seed}
    rule = Homeokinetic(12, 12, update=_guarded(update, "update", _update_out, label), **params)
    steps = int(round(seconds / h))
    diagonal = np.full(steps, np.nan)

    def record(i):
        diagonal[i] = np.mean(np.diag(rule.C))

    noise = config["robot"]["sensor_noise"]
    stopped = None
    with hexapod_loop(
        [(NumpyUnit(rule), "direct")],
        h,
        noise,
        seed,
        robot=robot_params(config),
        physics=physics_params(config),
    ) as master:
        rows = np.zeros((steps, len(master.columns)))
        try:
            drive(master, steps, rows, on_step=record)
        except _Stop as e:
            stopped = str(e)
        done = master.completed
    rows = rows[:done]
    q = rows[:, [COLUMNS.index(f"q{i}") for i in range(1, 13)]]
    y = rows[:, [COLUMNS.index(f"y{i}") for i in range(1, 13)]]
    numbers = {}
    a = activity(q, h)
    if len(a) >= 6:
        numbers["activity growth"] = float(a[-5:].mean() / a[0])
    if done:
        numbers["mean diagonal of C"] = float(diagonal[done - 1])
    return LoopRun(label, rows[:, 0], {"q": q, "y": y, "diagonal": diagonal[:done]}, numbers, stopped)


def _scalar_out(out, args):
    try:
        value = float(np.asarray(out, dtype=float).reshape(()))
    except (TypeError, ValueError):
        return None, f"δ should be one number, got {type(out).__name__}"
    return (None, f"δ is {value}") if not np.isfinite(value) else (value, None)


def actor_critic_on_the_lag_plant(td, seconds, label="your TD error"):
    """Lesson 06's small task — one lag-plant joint, reward r = 1 − 4(x − 0.5)² for holding it at
    0.5, the actor-critic from a random actor — with the learner's `td(r, V, V_prev, dt, tau) -> δ`
    as the actor-critic's TD error (`homeo.actor_critic.td_error` is the reference). Returns a
    LoopRun with the sensor `x`, the reward `r` and δ per step; numbers: the mean reward over the
    first 2 s and the last 10 s."""
    from homeo.actor_critic import ActorCritic
    from sim.lag_plant import LagPlant

    plant = LagPlant(n=1, h=0.02, noise=0.02, seed=0)
    ac = ActorCritic(1, 1, td=_guarded(td, "TD error", _scalar_out, label), dt=plant.h, grid=15, seed=1)
    steps = int(round(seconds / plant.h))
    xs, rs, ds = np.zeros(steps), np.zeros(steps), np.zeros(steps)
    stopped, k = None, 0
    for k in range(steps):
        x = plant.sense()
        r = 1.0 - 4.0 * (x[0] - 0.5) ** 2
        try:
            u = ac.step(x, r=r)
        except _Stop as e:
            stopped = str(e)
            break
        plant.advance(u)
        xs[k], rs[k], ds[k] = x[0], r, ac.delta
    else:
        k = steps
    numbers = {}
    if k >= 600:
        numbers = {
            "mean reward, first 2 s": float(rs[:100].mean()),
            "last 10 s": float(rs[k - 500 : k].mean()),
        }
    t = np.arange(k) * plant.h
    return LoopRun(label, t, {"x": xs[:k], "r": rs[:k], "delta": ds[:k]}, numbers, stopped)


def correlation_gait(correlation, config, walk_seconds, label="your Eq. 14"):
    """Lesson 08's Eq. 14 in the loop: the designed gait P walks for `walk_seconds`; the learner's
    `correlation(x, y, r) -> W` (n × m, over the whole record) turns that walk, weighted by its
    reward along the heading, into W; H = g·Wᵀ/ρ(W) then drives the robot alone for
    `config.eval_seconds`. Returns a LoopRun with `W`, `H` and the closed loop's trunk x; numbers:
    its net speed and H's rotation sense (+1: P's sense, forward)."""
    from homeo.correlation import rotation_sense
    from homeo.linear_controller import closed_loop_matrix
    from sim.experiments import correlation as cx
    from sim.rollout import rewards

    walk = cx.run_designed(config, cx.streams(config.seed)["designed"], walk_seconds)
    fn = _guarded(correlation, "correlation", lambda out, args: _array(out, (12, 12), "W"), label)
    try:
        W = fn(walk.x, walk.y, rewards(walk, "heading"))
    except _Stop as e:
        return LoopRun(label, np.zeros(0), {}, {}, str(e))
    if not np.any(W):
        return LoopRun(label, np.zeros(0), {"W": W}, {}, "W is all zeros: there is no gait in it")
    H = closed_loop_matrix(W, config.gain)
    loop = cx.run_matrix(config, H, cx.streams(config.seed)["eval_from_P"], config.eval_seconds)
    speed = cx.measure(loop, config)["mean_speed"]
    numbers = {"net speed (m/s)": float(speed), "rotation sense": float(rotation_sense(H))}
    return LoopRun(label, loop.t, {"W": W, "H": H, "trunk_x": loop.trunk[:, 0]}, numbers)


# 13 · the commands the world gets under each coupling ---------------------------------------------


def check_world_commands(fn):
    """Check `fn(ys, coupling) -> commands` (K × m) against `sim.master.world_commands` on a few
    controller records ys (K × m) and the three couplings."""
    from sim.master import world_commands

    rng = np.random.default_rng(13)
    draws = [
        (rng.uniform(-1, 1, (7, 3)), "jacobi"),
        (rng.uniform(-1, 1, (9, 2)), "gauss-seidel"),
        (rng.uniform(-1, 1, (5, 4)), "jacobi-from-zero"),
    ]

    def one_step_early(ys, coupling):  # y_{k+1} in place of y_{k−1}
        ys = np.asarray(ys, dtype=float)
        return ys.copy() if coupling == "gauss-seidel" else np.vstack([ys[1:], np.zeros((1, ys.shape[1]))])

    def wrapped_around(ys, coupling):  # the last command in place of the rest command 0
        ys = np.asarray(ys, dtype=float)
        return ys.copy() if coupling == "gauss-seidel" else np.roll(ys, 1, axis=0)

    return check_values(
        fn,
        draws,
        world_commands,
        "commands",
        dims=lambda ys, coupling: f"rows: {len(ys)} control steps, columns: {np.shape(ys)[1]} motors",
        slips=[
            ("shifted the wrong way: under jacobi step k gets y_{k−1}, the command before", one_step_early),
            ("the first command under jacobi is the rest command 0, not the last one", wrapped_around),
        ],
        what="the commands the world steps with",
    )
