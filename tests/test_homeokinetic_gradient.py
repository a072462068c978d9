"""The homeokinetic update against independent computations: CasADi's automatic gradient and
central finite differences of the time-loop error (seed Eq. 10–12)."""

import numpy as np
import pytest

from homeo import homeokinetic as hk
from homeo.gradcheck import finite_difference_update, random_draw, relative_error
from homeo.symbolic import homeokinetic as sym

SHAPES = [(2, 2), (12, 12), (18, 12), (5, 3)]


def casadi_update(f, *args):
    dC, dc = f(*args)
    return dC.full(), dc.full().ravel()


@pytest.mark.parametrize("n,m", SHAPES)
def test_closed_form_is_minus_half_casadi_gradient(n, m):
    rng = np.random.default_rng(100 + n * m)
    for _ in range(3):
        C, c, D, x, eta = random_draw(n, m, rng)
        dC, dc = hk.closed_form_update(C, c, D, x, eta)
        gC, gc = casadi_update(sym.exact_update(n, m), C, c, D, x, eta)
        np.testing.assert_allclose(dC, gC, rtol=1e-8, atol=1e-12 * np.abs(gC).max())
        np.testing.assert_allclose(dc, gc, rtol=1e-8, atol=1e-12 * np.abs(gc).max())


@pytest.mark.parametrize("n,m", SHAPES)
def test_closed_form_matches_finite_differences(n, m):
    C, c, D, x, eta = random_draw(n, m, np.random.default_rng(7 + n))
    closed = hk.closed_form_update(C, c, D, x, eta)
    fd = finite_difference_update(C, c, D, x, eta)
    assert relative_error(closed, fd) < 1e-8


@pytest.mark.parametrize("n,m", SHAPES)
def test_seed_closed_form_in_casadi_equals_numpy(n, m):
    C, c, D, x, eta = random_draw(n, m, np.random.default_rng(3))
    ours = hk.closed_form_update(C, c, D, x, eta)
    typed = casadi_update(sym.seed_closed_form(n, m), C, c, D, x, eta)
    assert relative_error(ours, typed) < 1e-12


@pytest.mark.parametrize("n,m", SHAPES)
@pytest.mark.parametrize("lam", [1e-3, 0.1])
def test_regularised_update_is_exact_gradient_of_E_lambda(n, m, lam):
    C, c, D, x, eta = random_draw(n, m, np.random.default_rng(11 * n + m))
    ours = hk.regularised_update(C, c, D, x, eta, lam)
    auto = casadi_update(sym.exact_update(n, m, regularised=True), C, c, D, x, eta, lam)
    assert relative_error(ours, auto) < 1e-8
    fd = finite_difference_update(C, c, D, x, eta, lam=lam)
    assert relative_error(ours, fd) < 1e-7


def test_regularised_update_differs_from_plain_formula_with_lambda():
    """With λ > 0 the plain Eq. 11 formula is no longer the exact gradient (why both exist)."""
    C, c, D, x, eta = random_draw(12, 12, np.random.default_rng(5))
    exact = hk.regularised_update(C, c, D, x, eta, 0.1)
    plain = hk.closed_form_update(C, c, D, x, eta)
    assert relative_error(plain, exact) > 1e-3
    assert relative_error(hk.regularised_update(C, c, D, x, eta, 0.0), plain) < 1e-10


def test_z_clip_keeps_the_exact_gradient_of_the_clipped_error():
    n = m = 4
    rng = np.random.default_rng(2)
    C, c, D, x, eta = random_draw(n, m, rng)
    c = np.array([2.0, -2.0, 0.1, 0.0])  # two units beyond the clip
    z_clip = 1.0
    ours = hk.regularised_update(C, c, D, x, eta, 1e-3, z_clip)
    import casadi as ca

    Cs, cs = ca.MX.sym("C", m, n), ca.MX.sym("c", m)
    E = sym._error(Cs, cs, ca.DM(D), ca.DM(x), ca.DM(eta), 1e-3, z_clip)
    f = ca.Function("g", [Cs, cs], [-0.5 * ca.gradient(E, Cs), -0.5 * ca.gradient(E, cs)])
    auto = casadi_update(f, C, c)
    assert relative_error(ours, auto) < 1e-10
    assert ours[1][0] == 0.0 and ours[1][1] == 0.0 and ours[1][2] != 0.0


def test_update_is_even_and_quadratic_in_eta():
    C, c, D, x, eta = random_draw(12, 12, np.random.default_rng(9))
    dC, dc = hk.closed_form_update(C, c, D, x, eta)
    nC, nc = hk.closed_form_update(C, c, D, x, -eta)
    np.testing.assert_allclose(nC, dC, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(nc, dc, rtol=1e-12, atol=1e-15)
    for alpha in (0.5, 3.0):
        aC, ac = hk.closed_form_update(C, c, D, x, alpha * eta)
        np.testing.assert_allclose(aC, alpha**2 * dC, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(ac, alpha**2 * dc, rtol=1e-10, atol=1e-14)


def test_one_dimensional_sign_law():
    """m = n = 1, c = 0: ΔC ∝ ν²(1/C − 2Cx²) — C grows near rest and shrinks in saturation."""
    D = np.array([[1.0]])
    eta = np.array([0.1])
    C = np.array([[1.0]])
    near_rest, _ = hk.closed_form_update(C, [0.0], D, [0.05], eta)
    saturated, _ = hk.closed_form_update(C, [0.0], D, [2.0], eta)
    assert near_rest[0, 0] > 0
    assert saturated[0, 0] < 0
    # the exact 1-D expression, written out independently
    for xv in (0.05, 0.3, 2.0):
        Cv = 1.3
        g = np.tanh(Cv * xv)
        zeta = 0.1 / (1 - g * g)
        nu = zeta / Cv
        chi = nu / Cv
        expected = chi * nu - 2 * chi * g * zeta * xv
        got, _ = hk.closed_form_update([[Cv]], [0.0], D, [xv], eta)
        assert got[0, 0] == pytest.approx(expected, rel=1e-12)


def test_time_loop_error_agrees_with_casadi():
    n, m = 18, 12
    C, c, D, x, eta = random_draw(n, m, np.random.default_rng(4))
    assert hk.time_loop_error(C, c, D, x, eta) == pytest.approx(
        float(sym.time_loop_error(n, m)(C, c, D, x, eta)), rel=1e-10
    )
    assert hk.time_loop_error(C, c, D, x, eta, 1e-2) == pytest.approx(
        float(sym.regularised_time_loop_error(n, m)(C, c, D, x, eta, 1e-2)), rel=1e-10
    )


def test_sx_and_mx_derivations_agree():
    n, m = 5, 3
    C, c, D, x, eta = random_draw(n, m, np.random.default_rng(8))
    a = casadi_update(sym.exact_update(n, m, "MX"), C, c, D, x, eta)
    b = casadi_update(sym.exact_update(n, m, "SX"), C, c, D, x, eta)
    assert relative_error(a, b) < 1e-12
