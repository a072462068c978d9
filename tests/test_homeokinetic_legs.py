"""Homeokinesis per leg (homeo.homeokinetic_legs): its step against the full 12 × 12 rule's
equations on block-diagonal matrices, and its bookkeeping."""

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.homeokinetic import motor_error, prediction_error, regularised_update
from homeo.homeokinetic_legs import HomeokineticLegs, block_diagonal

N = 12


def _mask():
    return block_diagonal([np.ones((2, 2))] * (N // 2))


def test_one_learning_step_is_the_full_rule_kept_on_the_blocks():
    """From a block-diagonal state, the 12 × 12 Eqs. 8–12 (homeo.homeokinetic's functions on the
    whole matrices, no per-leg code) give ΔC, Δc, ΔD whose blocks are the per-leg step's. Their
    off-block entries (the outer products χ(DRᵀμ)ᵀ, ρx_{t−1}ᵀ, ξy_{t−1}ᵀ pair one leg's error with
    another leg's signals) are what the per-leg rule leaves out, and they are not small."""
    rng = np.random.default_rng(3)
    ctl = HomeokineticLegs(N, N, eps_C=0.1, eps_A=0.1, dC_clip=1e3, dc_clip=1e3, dD_clip=1e3, eta_clip=1e3)
    for leg in ctl.legs:  # a generic block-diagonal state
        leg.C = np.eye(2) + 0.3 * rng.standard_normal((2, 2))
        leg.D = np.eye(2) + 0.2 * rng.standard_normal((2, 2))
        leg.c, leg.d = 0.1 * rng.standard_normal(2), 0.1 * rng.standard_normal(2)
    x0, x1 = rng.uniform(-0.8, 0.8, N), rng.uniform(-0.8, 0.8, N)
    y0 = ctl.step(x0)
    before = ctl.inspect()
    ctl.step(x1)
    after = ctl.inspect()

    p = ctl.params
    C, c, D, d = before["C"], before["c"], before["D"], before["d"]
    xi = prediction_error(D, d, x1, y0)
    eta = motor_error(D, xi, p["lam"])
    dC, dc = regularised_update(C, c, D, x0, eta, p["lam"], p["z_clip"])
    off = 1 - _mask()
    assert np.max(np.abs(dC * off)) > 0.1 * np.max(np.abs(dC))  # the full rule would couple the legs
    np.testing.assert_allclose(after["C"], C + p["eps_C"] * dC * _mask(), rtol=0, atol=1e-13)
    np.testing.assert_allclose(after["c"], c + p["eps_C"] * dc, rtol=0, atol=1e-13)
    np.testing.assert_allclose(after["D"], D + p["eps_A"] * np.outer(xi, y0) * _mask(), rtol=0, atol=1e-13)
    np.testing.assert_allclose(after["d"], d + p["eps_A"] * xi, rtol=0, atol=1e-13)


def test_the_legs_do_not_see_each_other():
    """Changing one leg's sensors changes only that leg's commands, now and later."""
    rng = np.random.default_rng(0)
    xs = rng.uniform(-0.5, 0.5, (50, N))
    a, b = HomeokineticLegs(N, N), HomeokineticLegs(N, N)
    for x in xs:
        x2 = x.copy()
        x2[4:6] = -x[4:6]  # leg 2 sees something else
        ya, yb = a.step(x), b.step(x2)
    np.testing.assert_array_equal(np.delete(ya, [4, 5]), np.delete(yb, [4, 5]))
    assert not np.allclose(ya[4:6], yb[4:6])


def test_state_round_trip_and_params():
    rng = np.random.default_rng(1)
    a = HomeokineticLegs(N, N, C_init_noise=0.1, seed=7)
    assert not np.allclose(a.legs[0].C, a.legs[1].C)  # each leg its own seed (seed + l)
    for x in rng.uniform(-0.5, 0.5, (20, N)):
        a.step(x)
    b = HomeokineticLegs(N, N, C_init_noise=0.1, seed=7)
    b.set_state(a.get_state())
    x = rng.uniform(-0.5, 0.5, N)
    np.testing.assert_array_equal(a.step(x), b.step(x))
    a.set_param("eps_C", 0.05)
    assert all(leg.params["eps_C"] == 0.05 for leg in a.legs) and a.params["seed"] == 7


def test_bad_sizes_are_one_line():
    with pytest.raises(HomeoError, match="even number"):
        HomeokineticLegs(3, 3)
    with pytest.raises(HomeoError, match="n_sensors = n_motors"):
        HomeokineticLegs(12, 10)


def test_C_max_clips_after_every_step_and_is_inactive_by_default():
    """Clipping at the default 1e3 changes nothing (the same outputs bit for bit as the legs'
    own 2 × 2 rules); a binding C_max keeps every element of C in ±C_max."""
    from homeo.homeokinetic import Homeokinetic

    rng = np.random.default_rng(2)
    xs = rng.uniform(-0.6, 0.6, (300, N))
    ctl, bounded = HomeokineticLegs(N, N, eps_C=0.2), HomeokineticLegs(N, N, eps_C=0.2, C_max=1.02)
    legs = [Homeokinetic(2, 2, eps_C=0.2, seed=leg) for leg in range(N // 2)]
    for x in xs:
        y = ctl.step(x)
        np.testing.assert_array_equal(
            y, np.concatenate([c.step(x[2 * i : 2 * i + 2]) for i, c in enumerate(legs)])
        )
        bounded.step(x)
    assert np.max(np.abs(ctl.inspect()["C"])) > 1.02
    assert np.max(np.abs(bounded.inspect()["C"])) == 1.02
    bounded.set_param("C_max", 2.0)
    assert bounded.params["C_max"] == 2.0 and "C_max" not in bounded.legs[0].params
