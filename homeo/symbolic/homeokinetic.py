"""The homeokinetic rule derived with CasADi: the time-loop error, its exact gradient by automatic
differentiation, the seed's closed form, and the full controller step that the FMU code-generates.

Every builder returns a named `casadi.Function` with named inputs and outputs (they become C symbols
and documentation). The seed's approximations are explicit in the signatures: η, D and x are inputs
of the error, so differentiating with respect to C and c holds them fixed (∂η/∂C = 0 in the seed).

`kind` selects the symbol type: "MX" (compact generated C, linear solves stay solves) or "SX"
(fully expanded scalar graph).
"""

import casadi as ca


def _sym(kind):
    if kind not in ("MX", "SX"):
        raise ValueError(f"kind: expected 'MX' or 'SX', got {kind!r}")
    return getattr(ca, kind).sym


def _symbols(n, m, kind):
    s = _sym(kind)
    return s("C", m, n), s("c", m), s("D", n, m), s("x", n), s("eta", m)


def _zeta(C, c, x, eta, z_clip=None):
    """ζ = η ⊘ g′(z) with z = Cx + c (Eq. 10); g, g′ at clip(z, ±z_clip) when z_clip is given."""
    z = C @ x + c
    if z_clip is not None:
        z = ca.fmin(ca.fmax(z, -z_clip), z_clip)
    g = ca.tanh(z)
    return eta / (1 - g * g)


def _solve(A, b, linsol=None):
    """A⁻¹b; `linsol` names a CasADi linear solver plugin for MX (e.g. "ldl" for the symmetric
    positive definite matrices of the regularised rule), None keeps CasADi's default."""
    return ca.solve(A, b) if linsol is None else ca.solve(A, b, linsol)


def _error(C, c, D, x, eta, lam=None, z_clip=None, linsol=None):
    """E = ‖R⁻¹ζ‖² (λ = None) or E_λ = ‖Rᵀ(RRᵀ + λI)⁻¹ζ‖², R = CD."""
    zeta = _zeta(C, c, x, eta, z_clip)
    R = C @ D
    if lam is None:
        nu = _solve(R, zeta, linsol)
    else:
        m = R.shape[0]
        nu = R.T @ _solve(R @ R.T + lam * ca.DM.eye(m), zeta, linsol)
    return ca.sumsqr(nu)


def time_loop_error(n, m, kind="MX"):
    """`E(C, c, D, x, eta) -> E`: the time-loop error νᵀν with exact inverses (Eq. 10)."""
    C, c, D, x, eta = _symbols(n, m, kind)
    return ca.Function("E", [C, c, D, x, eta], [_error(C, c, D, x, eta)], ["C", "c", "D", "x", "eta"], ["E"])


def regularised_time_loop_error(n, m, kind="MX"):
    """`E_lambda(C, c, D, x, eta, lam) -> E`: ‖Rᵀ(RRᵀ + λI)⁻¹ζ‖², the error the controller descends."""
    C, c, D, x, eta = _symbols(n, m, kind)
    lam = _sym(kind)("lam")
    return ca.Function(
        "E_lambda",
        [C, c, D, x, eta, lam],
        [_error(C, c, D, x, eta, lam)],
        ["C", "c", "D", "x", "eta", "lam"],
        ["E"],
    )


def exact_update(n, m, kind="MX", regularised=False):
    """`dE(C, c, D, x, eta[, lam]) -> (dC, dc)` = −½ ∂E/∂C, −½ ∂E/∂c by automatic differentiation."""
    C, c, D, x, eta = _symbols(n, m, kind)
    ins, names = [C, c, D, x, eta], ["C", "c", "D", "x", "eta"]
    lam = None
    if regularised:
        lam = _sym(kind)("lam")
        ins, names = ins + [lam], names + ["lam"]
    E = _error(C, c, D, x, eta, lam)
    return ca.Function(
        "dE_lambda" if regularised else "dE",
        ins,
        [-0.5 * ca.gradient(E, C), -0.5 * ca.gradient(E, c)],
        names,
        ["dC", "dc"],
    )


def seed_closed_form(n, m, kind="MX"):
    """`closed_form(C, c, D, x, eta) -> (dC, dc)`: the seed's Eq. 11/12 typed as expressions,
    dC = χ(Dν)ᵀ − 2(χ∘g∘ζ)xᵀ, dc = −2χ∘g∘ζ, ν = R⁻¹ζ, χ = R⁻ᵀν."""
    C, c, D, x, eta = _symbols(n, m, kind)
    g = ca.tanh(C @ x + c)
    zeta = eta / (1 - g * g)
    R = C @ D
    nu = ca.solve(R, zeta)
    chi = ca.solve(R.T, nu)
    rho = chi * g * zeta
    dC = chi @ (D @ nu).T - 2 * rho @ x.T
    return ca.Function(
        "closed_form", [C, c, D, x, eta], [dC, -2 * rho], ["C", "c", "D", "x", "eta"], ["dC", "dc"]
    )


# The controller step's parameter inputs, in order; names match homeo.homeokinetic.PARAMS.
STEP_PARAMS = ("eps_C", "eps_A", "lam", "eta_clip", "z_clip", "dC_clip", "dc_clip", "dD_clip")


def controller_step(n, m, kind="MX", linsol=None):
    """`homeokinetic_step` — one full control step of `homeo.homeokinetic.Homeokinetic`.

    Inputs: C, c, D, d, x_prev, y_prev, x, the parameters of STEP_PARAMS, and `gate` (1 learns,
    0 does not). Outputs: C, c, D, d after learning and y = tanh(C x + c) with the new C, c.

    The update of C, c is −½ ∂E_λ/∂(C, c) by automatic differentiation of the regularised error with
    g′ at clip(z, ±z_clip), holding η, D, x_prev fixed; the increments are scaled by the rates and
    the gate and clipped element-wise, as in the numpy controller.

    `linsol` (MX only) selects the linear solver of the two regularised solves, (DᵀD + λI)⁻¹ and
    (RRᵀ + λI)⁻¹, both symmetric positive definite for λ > 0: "ldl" generates C about twice as fast
    as the default QR (docs/fmu_reference.md has the figures).
    """
    if linsol is not None and kind != "MX":
        raise ValueError(f"linsol: only for kind='MX', got kind={kind!r}")
    s = _sym(kind)
    C, c, D, d = s("C", m, n), s("c", m), s("D", n, m), s("d", n)
    x_prev, y_prev, x = s("x_prev", n), s("y_prev", m), s("x", n)
    p = {name: s(name) for name in STEP_PARAMS}
    gate = s("gate")

    def clip(a, b):
        return ca.fmin(ca.fmax(a, -b), b)

    xi = x - (D @ y_prev + d)  # Eq. 8, actual − predicted
    eta = _solve(D.T @ D + p["lam"] * ca.DM.eye(m), D.T @ xi, linsol)  # Eq. 9, regularised D⁺
    eta = clip(eta, p["eta_clip"])

    # The error as a function of fresh symbols, so that its gradient holds η, D, x_prev fixed.
    Cs, cs, Ds, xs, etas = _symbols(n, m, kind)
    lams, zcs = s("lam_"), s("z_clip_")
    E = _error(Cs, cs, Ds, xs, etas, lams, zcs, linsol)
    # One reverse sweep for C and c together (the gradient with respect to [vec(C); c]): the
    # adjoint solve and the backward pass through tanh are shared instead of done once per
    # gradient; the generated step is the same arithmetic, bit for bit, with one LDL solve fewer
    # (docs/benchmarks.md).
    g = -0.5 * ca.gradient(E, ca.vertcat(ca.vec(Cs), cs))
    grad = ca.Function(
        "dE_lambda_clipped",
        [Cs, cs, Ds, xs, etas, lams, zcs],
        [ca.reshape(g[: m * n], m, n), g[m * n :]],
    )
    # Inlined (not a call node): the generated step is one function whose work vectors the
    # gradient's temporaries share with the rest of the step (13 KB of work memory instead of 17,
    # the same operations, bit for bit; docs/benchmarks.md).
    dC, dc = grad.call([C, c, D, x_prev, eta, p["lam"], p["z_clip"]], True, False)

    C_new = C + clip(gate * p["eps_C"] * dC, p["dC_clip"])
    c_new = c + clip(gate * p["eps_C"] * dc, p["dc_clip"])
    D_new = D + clip(gate * p["eps_A"] * (xi @ y_prev.T), p["dD_clip"])
    d_new = d + clip(gate * p["eps_A"] * xi, p["dD_clip"])
    y = ca.tanh(C_new @ x + c_new)  # Eq. 6

    ins = [C, c, D, d, x_prev, y_prev, x] + [p[k] for k in STEP_PARAMS] + [gate]
    in_names = ["C", "c", "D", "d", "x_prev", "y_prev", "x", *STEP_PARAMS, "gate"]
    return ca.Function(
        "homeokinetic_step",
        ins,
        [C_new, c_new, D_new, d_new, y],
        in_names,
        ["C_next", "c_next", "D_next", "d_next", "y"],
    )
