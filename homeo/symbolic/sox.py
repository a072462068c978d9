"""The Sox rule (`homeo.sox`) derived with CasADi: the sensor-space time-loop error of the extended
world model and its exact gradient by automatic differentiation.

ξ, A, S and x are inputs of the error, so differentiating with respect to C and h holds them fixed,
as the numpy rule does. `kind` selects the symbol type, "MX" or "SX" (see `homeo.symbolic.homeokinetic`).
"""

import casadi as ca

from homeo.symbolic.homeokinetic import _solve, _sym

INPUTS = ("C", "h", "A", "S", "x", "xi", "lam")


def _symbols(n, m, kind, clipped):
    s = _sym(kind)
    ins = [s("C", m, n), s("h", m), s("A", n, m), s("S", n, n), s("x", n), s("xi", n), s("lam")]
    names = list(INPUTS)
    if clipped:
        ins, names = ins + [s("z_clip")], names + ["z_clip"]
    return ins, names


def _error(C, h, A, S, x, xi, lam, z_clip=None):
    """E_λ = ‖Lᵀ(LLᵀ + λI)⁻¹ξ‖², L = A G′ C + S, G′ = diag(1 − tanh²z), z = Cx + h (clipped to
    ±z_clip when given)."""
    z = C @ x + h
    if z_clip is not None:
        z = ca.fmin(ca.fmax(z, -z_clip), z_clip)
    g = ca.tanh(z)
    L = A @ ca.diag(1 - g * g) @ C + S
    v = L.T @ _solve(L @ L.T + lam * ca.DM.eye(L.shape[0]), xi)
    return ca.sumsqr(v)


def time_loop_error(n, m, kind="MX", clipped=False):
    """`E_lambda(C, h, A, S, x, xi, lam[, z_clip]) -> E`: the error the Sox controller descends."""
    ins, names = _symbols(n, m, kind, clipped)
    return ca.Function("E_lambda", ins, [_error(*ins)], names, ["E"])


def exact_update(n, m, kind="MX", clipped=False):
    """`dE_lambda(C, h, A, S, x, xi, lam[, z_clip]) -> (dC, dh)` = −½ ∂E_λ/∂C, −½ ∂E_λ/∂h."""
    ins, names = _symbols(n, m, kind, clipped)
    E = _error(*ins)
    C, h = ins[0], ins[1]
    return ca.Function(
        "dE_lambda", ins, [-0.5 * ca.gradient(E, C), -0.5 * ca.gradient(E, h)], names, ["dC", "dh"]
    )
