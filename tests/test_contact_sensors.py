"""The hexapod's foot-contact sensors (sim.hexapod.Hexapod.foot_contacts, the `contact` world of
sim.world): a foot on the floor reads 1 and a lifted one 0, checked against the foot's height in
real PyBullet; the world then offers 18 sensors to an 18-input unit, and the 18 × 12 Homeokinetic
unit the generator builds passes `homeo fmu check` and runs on it as its numpy rule does."""

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.homeokinetic import Homeokinetic
from sim.hexapod import N_JOINTS, N_LEGS, Hexapod, RobotParams, lift_index
from sim.rollout import rollout


def foot_height(bot, leg):
    """The lowest point of the foot above the floor: its tibia end's world z minus the capsule's radius."""
    return bot.foot_position(leg, "world")[2] - bot.robot.tibia_radius


@pytest.mark.parametrize("knee", ["rigid", "spring"])
def test_feet_at_rest_touch_and_a_lifted_foot_does_not(knee):
    with Hexapod(RobotParams(knee=knee)) as bot:
        assert list(bot.foot_contacts()) == [1.0] * N_LEGS
        assert all(abs(foot_height(bot, leg)) < 2e-3 for leg in range(N_LEGS))
        for leg in (0, 4):
            y = np.zeros(N_JOINTS)
            y[lift_index(leg)] = 1.0  # +lift: foot up (the others stand)
            bot.set_motors(y)
            for _ in range(100):
                bot.step()
            c = bot.foot_contacts()
            assert foot_height(bot, leg) > 0.05  # well above Bullet's contact threshold (0.02 m)
            assert c[leg] == 0.0 and np.sum(c) == N_LEGS - 1
            bot.set_motors(np.zeros(N_JOINTS))
            for _ in range(100):
                bot.step()
            assert list(bot.foot_contacts()) == [1.0] * N_LEGS


def test_the_contact_world_gives_an_18_input_unit_the_joints_then_the_feet():
    rule = Homeokinetic(18, 12, eps_C=0.1, seed=1)
    rec = rollout(rule, 4.0, 2, noise=0.05, keep_rows=True, contact=True)
    cols = rec.columns
    x = rec.rows[:, [cols.index(f"x{i}") for i in range(1, 19)]]
    q = rec.rows[:, [cols.index(f"q{i}") for i in range(1, 19)]]
    assert np.array_equal(rec.x, x[:, :12]) and np.array_equal(rec.contact, q[:, 12:])
    assert set(np.unique(rec.contact)) <= {0.0, 1.0} and rec.contact[0].tolist() == [1.0] * N_LEGS
    noise = (x - q)[np.abs(x) < 1.0]  # unclipped entries: x = q + noise on all 18 sensors
    assert 0.04 < np.std(noise) < 0.06
    assert rule.C.shape == (12, 18) and rec.y.shape[1] == 12


def test_a_unit_of_the_wrong_size_is_refused_in_one_line():
    with pytest.raises(HomeoError) as e:
        rollout(Homeokinetic(12, 12), 0.1, 0, contact=True)
    assert "18 inputs" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(HomeoError, match="12 inputs"):
        rollout(Homeokinetic(18, 12), 0.1, 0)


def test_the_18_by_12_homeokinetic_unit_passes_the_check_and_runs_as_its_numpy_rule(tmp_path):
    from homeo.fmu.build import build_unit
    from homeo.fmu.check import check_fmu
    from homeo.units import homeokinetic
    from sim.backends import make_unit

    built = build_unit(homeokinetic.declare("HomeokineticContact", 18, 12), 2, tmp_path, tmp_path / "build")
    verdict = check_fmu(built.path)
    assert verdict.ok, verdict.line()
    params = {"eps_C": 0.1, "seed": 3}
    unit = make_unit("homeokinetic", 18, 12, params, "fmu", fmu=str(built.path))
    try:  # it runs on the contact world
        rec = rollout(unit, 6.0, 4, noise=0.05, keep_rows=True, contact=True)
    finally:
        unit.close()
    assert np.any(rec.contact == 0.0) and np.any(rec.contact == 1.0)  # feet left and met the floor
    # and computes its numpy rule's commands from that run's 18 inputs (the closed loop itself
    # parts once a rounding difference flips a foot's contact)
    x = rec.rows[:, [rec.columns.index(f"x{i}") for i in range(1, 19)]]
    fmu, ref = (
        make_unit("homeokinetic", 18, 12, params, "fmu", fmu=str(built.path)),
        Homeokinetic(18, 12, **params),
    )
    try:
        for k, xk in enumerate(x):
            fmu.set_inputs(xk)
            fmu.do_step(k * rec.h, rec.h)
            assert np.allclose(fmu.outputs, ref.step(xk), rtol=1e-9, atol=1e-12)
        assert np.allclose(fmu.read_local("C"), ref.C, rtol=1e-9, atol=1e-12)
    finally:
        fmu.close()
