"""The servo laws of the hexapod (`robot.servo`): the compliant ones give where gravity says they
must, the stiff one does not; bad values are one-line errors; the laws are deterministic."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from homeo.errors import HomeoError
from sim.config import load_config
from sim.hexapod import HIP_MASS, Hexapod, RobotParams, lift_index

ROOT = Path(__file__).resolve().parent.parent
G = 9.81


def gravity_torque(rb, theta):
    """The torque gravity puts on a free-hanging leg's lift axis at lift angle θ (+ = foot up): the
    coxa's centre at L_c/2 along (cos θ, sin θ), the tibia's hanging from its tip along (sin θ, −cos θ)."""
    m_c = rb.coxa_mass - HIP_MASS
    arm_c = rb.coxa_length / 2 * math.cos(theta)
    arm_t = rb.coxa_length * math.cos(theta) + rb.tibia_length / 2 * math.sin(theta)
    return G * (m_c * arm_c + rb.tibia_mass * arm_t)


def hanging_lift(rb, seconds=4.0):
    """Mean lift angle of leg 2 over the last second of `seconds`, with the trunk held in the air and
    every command 0 (the weak lpz servo hunts around its equilibrium: ±0.004 rad at damp 0)."""
    with Hexapod(rb, fixed_base=True) as h:
        h.set_motors(np.zeros(12))
        steps, last = int(seconds / h.physics.dt), int(1.0 / h.physics.dt)
        angles = []
        for k in range(steps):
            h.step()
            if k >= steps - last:
                angles.append(h.joint_angles()[lift_index(2)])
        return float(np.mean(angles))


def test_pd_servo_sags_by_gravity_over_stiffness():
    rb = RobotParams(servo="pd", servo_kp=1.0, servo_kd=0.05)
    theta = 0.0
    for _ in range(50):  # the equilibrium kp·(0 − θ) = τ_g(θ), by fixed-point iteration
        theta = -gravity_torque(rb, theta) / rb.servo_kp
    assert theta == pytest.approx(-0.099, abs=0.003)
    assert hanging_lift(rb) == pytest.approx(theta, rel=0.05)


def test_lpz_servo_holds_only_as_hard_as_its_error_asks():
    # torque cap max_torque·tanh(|e|/limit + damp) = τ_g at the equilibrium error e
    rb = RobotParams(servo="lpz", max_torque=3.0, servo_damp=0.0)
    e = rb.lift_limit * math.atanh(gravity_torque(rb, 0.0) / rb.max_torque)
    assert hanging_lift(rb) == pytest.approx(-e, rel=0.1)
    # more damp: more torque at the set-point, a smaller sag
    assert abs(hanging_lift(RobotParams(servo="lpz", servo_damp=0.2))) < 0.2 * e


def test_position_servo_is_stiff():
    assert abs(hanging_lift(RobotParams())) < 1e-3


@pytest.mark.parametrize("servo", ["lpz", "pd"])
def test_compliant_servos_are_deterministic(servo):
    ys = np.random.default_rng(0).uniform(-1, 1, size=(100, 12))

    def run():
        with Hexapod(RobotParams(servo=servo)) as h:
            out = []
            for y in ys:
                h.set_motors(y)
                h.step()
                h.step()
                out.append(h.joint_angles())
            return np.array(out), h.trunk_position()

    (a, pa), (b, pb) = run(), run()
    assert np.array_equal(a, b) and pa == pb
    assert np.ptp(a) > 0.1  # the joints moved


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"servo": "soft"}, "RobotParams.servo: expected one of 'position', 'lpz', 'pd', got 'soft'"),
        ({"knee": "bent"}, "RobotParams.knee: expected one of 'rigid', 'spring', got 'bent'"),
        ({"servo_kp": -1.0}, "RobotParams.servo_kp: expected a value in [0, inf), got -1.0"),
        ({"servo_damp": 1.5}, "RobotParams.servo_damp: expected a value in [0, 1], got 1.5"),
        ({"servo_kd": float("nan")}, "RobotParams.servo_kd: expected a finite number"),
        ({"max_torque": 0.0}, "RobotParams.max_torque: expected a value in (0, inf), got 0.0"),
    ],
)
def test_bad_robot_params_are_one_line_errors(kw, needle):
    with pytest.raises(HomeoError) as e:
        RobotParams(**kw)
    assert needle in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize(
    "setting, needle",
    [
        ('robot.servo="soft"', "robot.servo: expected one of 'position', 'lpz', 'pd', got 'soft'"),
        ("robot.servo_kp=-2", "robot.servo_kp: expected a value in [0, 1000], got -2"),
        ("robot.servo_damp=3", "robot.servo_damp: expected a value in [0, 1], got 3"),
        ('robot.servo_kd="x"', "robot.servo_kd: expected a number, got 'x'"),
    ],
)
def test_bad_servo_keys_of_set_are_one_line_errors_naming_the_set(setting, needle):
    with pytest.raises(HomeoError) as e:
        load_config(ROOT / "environment.toml", overrides=[setting])
    msg = str(e.value)
    assert msg.startswith(f"--set {setting!r}: ") and needle in msg and "\n" not in msg


def test_the_command_line_reports_a_bad_servo_in_one_line():
    r = subprocess.run(
        [sys.executable, "-m", "sim.cli", "run", "--set", "robot.servo=soft", "--duration", "0.1"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "robot.servo: expected one of" in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr


def test_the_shipped_environment_keeps_the_stiff_servo():
    c = load_config(ROOT / "environment.toml")
    assert c["robot"]["servo"] == "position" and RobotParams(**c["robot"]) == RobotParams()
