"""The hexapod's documented conventions: each motor moves the documented joint in the documented
direction, sensors come in the same order and are normalised by the limits, the servo is the
15 s⁻¹ lag at any physics step, and the robot stands still at rest."""

import math

import numpy as np
import pytest

from sim.hexapod import (
    LEG_NAMES,
    N_JOINTS,
    Hexapod,
    PhysicsParams,
    RobotParams,
    hexapod_urdf,
    leg_frames,
    lift_index,
    swing_index,
)


@pytest.fixture(scope="module")
def hung():
    """The hexapod with its trunk fixed 0.3 m above the ground (legs in the air)."""
    h = Hexapod(fixed_base=True)
    yield h
    h.close()


def command_one(h, i, value, seconds=1.0):
    """Hold motor i at `value`, all others at 0, for `seconds`; return (x, foot displacement of leg i//2)."""
    leg = i // 2
    h.set_motors(np.zeros(N_JOINTS))
    for _ in range(100):
        h.step()
    foot0 = h.foot_position(leg)
    y = np.zeros(N_JOINTS)
    y[i] = value
    h.set_motors(y)
    for _ in range(int(round(seconds / h.physics.dt))):
        h.step()
    return h.sensors(), h.foot_position(leg) - foot0


def test_leg_numbering_back_to_front_even_right():
    frames = leg_frames(RobotParams())
    xs = [f[0][0] for f in frames]
    ys = [f[0][1] for f in frames]
    assert LEG_NAMES == ("RR", "RL", "MR", "ML", "FR", "FL")
    assert xs[0] == xs[1] < xs[2] == xs[3] < xs[4] == xs[5]  # back to front
    assert all(ys[leg] < 0 for leg in (0, 2, 4)) and all(
        ys[leg] > 0 for leg in (1, 3, 5)
    )  # even = right (−y)


@pytest.mark.parametrize("leg", range(6))
def test_plus_lift_raises_the_foot_and_moves_only_that_sensor(hung, leg):
    i = lift_index(leg)
    x, d = command_one(hung, i, 1.0)
    assert x[i] > 0.95  # sensor i follows motor i to the set-point y·limit, normalised to ~1
    assert np.max(np.abs(np.delete(x, i))) < 0.02  # no other joint moved
    assert d[2] > 0.1  # foot up (trunk frame z) by ~ (0.3 + 0.3)·sin(π/8)·…
    assert abs(d[0]) < 0.05  # not a swing


@pytest.mark.parametrize("leg", range(6))
def test_plus_swing_moves_the_foot_forward(hung, leg):
    i = swing_index(leg)
    x, d = command_one(hung, i, 1.0)
    assert x[i] > 0.95
    assert np.max(np.abs(np.delete(x, i))) < 0.02
    assert d[0] > 0.15  # foot toward +x (forward)
    assert abs(d[2]) < 0.02


def test_negative_commands_and_normalisation(hung):
    """y = −0.5 on lift 2 → angle −0.5·π/8 and sensor −0.5; the raw angle matches the limit scaling."""
    x, d = command_one(hung, lift_index(2), -0.5, seconds=1.5)
    assert x[lift_index(2)] == pytest.approx(-0.5, abs=0.02)
    assert hung.joint_angles()[lift_index(2)] == pytest.approx(-0.5 * math.pi / 8, abs=0.01)
    assert d[2] < -0.03  # foot down
    x, d = command_one(hung, swing_index(3), -0.5, seconds=1.5)
    assert hung.joint_angles()[swing_index(3)] == pytest.approx(-0.5 * math.pi / 4, abs=0.01)
    assert d[0] < -0.1  # foot backward


def test_sensor_noise_and_clipping(hung):
    hung.set_motors(np.zeros(N_JOINTS))
    for _ in range(100):
        hung.step()
    x0 = hung.sensors()
    noise = np.full(N_JOINTS, 0.05)
    noise[0] = 5.0
    x = hung.sensors(noise)
    assert x[0] == 1.0  # clipped to [−1, 1]
    np.testing.assert_allclose(x[1:], x0[1:] + 0.05, atol=1e-12)


@pytest.mark.parametrize("dt", [0.01, 1 / 240])
def test_servo_is_a_15_per_second_lag_at_any_dt(dt):
    """kp = 15·dt makes the time constant ≈ 1/15 s whatever the physics step (63 % of a step)."""
    h = Hexapod(physics=PhysicsParams(dt=dt), fixed_base=True)
    try:
        i = swing_index(2)
        y = np.zeros(N_JOINTS)
        y[i] = 0.5
        h.set_motors(y)
        t, reached = 0.0, None
        while t < 1.0:
            h.step()
            t += dt
            if reached is None and h.sensors()[i] >= 0.5 * (1 - math.exp(-1)):
                reached = t
        assert reached == pytest.approx(1 / 15, rel=0.15)
    finally:
        h.close()


def test_rest_posture_is_still_and_upright():
    h = Hexapod()
    try:
        p0 = np.array(h.trunk_position())
        for _ in range(200):
            h.step()
        assert np.max(np.abs(np.array(h.trunk_position()) - p0)) < 1e-3
        assert h.up_z() > 0.999
        assert np.max(np.abs(h.sensors())) < 0.02
    finally:
        h.close()


def test_urdf_has_back_box_only_when_asked_and_mass_is_one_kilogram():
    with_box = hexapod_urdf(RobotParams(back_box=True))
    without = hexapod_urdf(RobotParams(back_box=False))
    assert '<box size="2.0 1.0 1.0"/>' in with_box and '<box size="2.0 1.0 1.0"/>' not in without
    h = Hexapod()
    try:
        c = h.client
        total = sum(c.getDynamicsInfo(h.body, link)[0] for link in range(-1, c.getNumJoints(h.body)))
        assert total == pytest.approx(1.0, abs=1e-9)
    finally:
        h.close()


def test_passive_knee_spring_returns_a_displaced_tibia():
    h = Hexapod(RobotParams(knee="spring"), fixed_base=True)
    try:
        knee = h.knees[2]
        h.client.resetJointState(h.body, knee, 0.3)
        angles = []
        for _ in range(300):
            h.step()
            angles.append(h.client.getJointState(h.body, knee)[0])
        assert abs(angles[-1]) < 0.1 < 0.3  # pulled back toward 0 by −k·θ − d·θ̇ (with gravity's sag)
        assert min(angles) < 0.25  # it moved
    finally:
        h.close()
    assert Hexapod(RobotParams(knee="rigid")).knees == []


def test_floor_has_no_edge():
    """A long walk must not fall off the world: 150 m out (beyond plane.urdf's 100 m half-width)
    the robot still stands at its rest height."""
    h = Hexapod()
    try:
        x0, y0, z0 = h.trunk_position()
        _, orn = h.client.getBasePositionAndOrientation(h.body)
        h.client.resetBasePositionAndOrientation(h.body, [150.0, -150.0, z0], orn)
        for _ in range(100):
            h.step()
        x, y, z = h.trunk_position()
        assert abs(x - 150.0) < 0.01 and abs(z - z0) < 0.01
    finally:
        h.close()
