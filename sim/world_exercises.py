"""Checks for the exercises of the lessons about the world (notebooks 00, 02, 04 and 13): a learner's
function against sim's own on a few draws, with the same messages as `homeo.exercises` (which holds
the checks of the maths and `check_values`, the comparison they all use)."""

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
                "this is the smallest eigenvalue's share; the first component has the largest",
                lambda q: np.linalg.eigvalsh(np.cov(q, rowvar=False))[0] / np.trace(np.cov(q, rowvar=False)),
            ),
        ],
        what="λ₁/Σλ of the joints' covariance",
        rtol=1e-6,
    )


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
