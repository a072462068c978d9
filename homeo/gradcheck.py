"""Verification of the homeokinetic gradient against independent computations.

For each shape (n, m), a well-conditioned random draw (C, c, D, x, η) is made and three numbers are
compared: the closed form of the seed's Eq. 11/12 (`closed_form_update`), −½ CasADi's automatic
gradient of E = νᵀν, and −½ central finite differences of E (a fourth-order stencil). The same is
done for the regularised rule (`regularised_update`) against CasADi's gradient of E_λ.

Relative error = max |a − b| / max |b| over all entries of (dC, dc).
"""

from dataclasses import dataclass

import numpy as np

from homeo import homeokinetic as hk
from homeo.symbolic import homeokinetic as sym

DEFAULT_SHAPES = ((2, 2), (12, 12), (18, 12), (5, 3))


def random_draw(n, m, rng, max_cond=50.0):
    """A draw with C = I + 0.3·N, D = I + 0.3·N (rectangular identities), small c, x, η,
    redrawn until cond(CD) ≤ max_cond."""
    while True:
        C = np.eye(m, n) + 0.3 * rng.standard_normal((m, n))
        D = np.eye(n, m) + 0.3 * rng.standard_normal((n, m))
        if np.linalg.cond(C @ D) <= max_cond:
            break
    c = 0.2 * rng.standard_normal(m)
    x = 0.5 * rng.standard_normal(n) / np.sqrt(n)
    eta = 0.1 * rng.standard_normal(m)
    return C, c, D, x, eta


def relative_error(a, b):
    """max |a − b| / max |b| over the concatenated entries of the tuples a and b."""
    a = np.concatenate([np.ravel(v) for v in a])
    b = np.concatenate([np.ravel(v) for v in b])
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def finite_difference_update(C, c, D, x, eta, lam=0.0, h=1e-3):
    """−½ ∂E/∂C and −½ ∂E/∂c by the central stencil (−f₂ + 8f₁ − 8f₋₁ + f₋₂)/(12h)."""

    def E(Cv, cv):
        return hk.time_loop_error(Cv, cv, D, x, eta, lam)

    def derivative(f, v):
        grad = np.zeros_like(v)
        for i in np.ndindex(v.shape):

            def at(t, i=i):
                w = v.copy()
                w[i] += t
                return f(w)

            grad[i] = (-at(2 * h) + 8 * at(h) - 8 * at(-h) + at(-2 * h)) / (12 * h)
        return grad

    dC = -0.5 * derivative(lambda w: E(w, c), C)
    dc = -0.5 * derivative(lambda w: E(C, w), c)
    return dC, dc


@dataclass
class GradcheckRow:
    n: int
    m: int
    closed_vs_casadi: float
    closed_vs_fd: float
    casadi_vs_fd: float
    regularised_vs_casadi: float


def gradcheck(shapes=DEFAULT_SHAPES, seed=0, lam=1e-3):
    """Run the comparison for every (n, m) in `shapes`; returns a list of `GradcheckRow`."""
    rng = np.random.default_rng(seed)
    rows = []
    for n, m in shapes:
        C, c, D, x, eta = random_draw(n, m, rng)
        closed = hk.closed_form_update(C, c, D, x, eta)
        auto = tuple(v.full() for v in sym.exact_update(n, m)(C, c, D, x, eta))
        auto = (auto[0], auto[1].ravel())
        fd = finite_difference_update(C, c, D, x, eta)
        reg = hk.regularised_update(C, c, D, x, eta, lam)
        reg_auto = tuple(v.full() for v in sym.exact_update(n, m, regularised=True)(C, c, D, x, eta, lam))
        reg_auto = (reg_auto[0], reg_auto[1].ravel())
        rows.append(
            GradcheckRow(
                n,
                m,
                relative_error(closed, auto),
                relative_error(closed, fd),
                relative_error(auto, fd),
                relative_error(reg, reg_auto),
            )
        )
    return rows


def format_table(rows):
    """The rows as a plain-text table."""
    head = ("(n, m)", "closed vs CasADi", "closed vs FD", "CasADi vs FD", "regularised vs CasADi")
    lines = ["  ".join(f"{h:>22}" for h in head)]
    for r in rows:
        cells = (
            f"({r.n}, {r.m})",
            *(
                f"{v:.2e}"
                for v in (r.closed_vs_casadi, r.closed_vs_fd, r.casadi_vs_fd, r.regularised_vs_casadi)
            ),
        )
        lines.append("  ".join(f"{c:>22}" for c in cells))
    return "\n".join(lines)
