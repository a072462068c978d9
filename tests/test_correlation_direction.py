"""The mechanism by which the reward chooses the direction, on a synthetic exploration (no physics).

Episodes of a tripod-wired rotation in every leg's (lift, swing) plane alternate between the two
senses; the sensors follow the commands with a two-step delay. Forward — P's sense, lift leading
swing — is the paid sense. From such a record the reward-weighted correlation (Eq. 14, the lag
turning the rotation into H's leading angle) must give an H whose closed loop turns the paid way.

The failure the direction study found on the hexapod is reproduced too: a robot that has turned
around walks +x in the world while its legs turn backward, so a world-frame reward pays both senses;
uncentred r⁺ then keeps the sense of the *last* paid episode (W̄ remembers ~1/ε_W steps), whatever
the robot's own forward is.
"""

import numpy as np
import pytest

from homeo.correlation import CorrelationLearner, leading_angle, rotation_sense
from homeo.linear_controller import closed_loop_matrix
from sim.wiring import wiring_matrices

OMEGA, DELAY, EPISODE = 0.19, 2, 2500  # rad per step, sensor delay (steps), steps per episode
SENSES = (+1, -1, +1, -1)  # the last episode turns backward


def exploration(seed=0):
    """(x, y, sense per step): commands rotating at ±ω per step, tripod-wired, sensors delayed."""
    rng = np.random.default_rng(seed)
    _, M = wiring_matrices("virtual_leg", 2, 2)
    sense = np.repeat(SENSES, EPISODE)
    phase = np.cumsum(OMEGA * sense)
    v = 0.8 * np.stack([np.cos(phase), np.sin(phase)], axis=1)  # (lift, swing) of the virtual leg
    y = np.clip(v @ M.T + 0.05 * rng.standard_normal((len(v), 12)), -1, 1)
    x = np.clip(np.roll(y, DELAY, axis=0) + 0.05 * rng.standard_normal(y.shape), -1, 1)
    x[:DELAY] = 0.0
    return x, y, sense


def learned_H(x, y, r, **options):
    learner = CorrelationLearner(12, 12, lag=2, eps_W=1e-3, **options)
    for k in range(len(x)):
        learner.step(x[k], y[k], r[k])
    return closed_loop_matrix(learner.W_bar, 2.0)


def closed_loop_sense(H, steps=400, seed=1):
    """The sign of the signed area leg 0's (lift, swing) sweeps under x ← tanh(Hx): +1 forward."""
    z = 0.01 * np.random.default_rng(seed).standard_normal(12)
    area = 0.0
    for k in range(steps):
        z_next = np.tanh(H @ z)
        if k > steps // 2:
            area += z[0] * z_next[1] - z[1] * z_next[0]
        z = z_next
    return np.sign(area)


@pytest.mark.parametrize("unpaid", [0.0, -1.0], ids=["unpaid", "penalised"])
def test_the_reward_in_the_robots_own_frame_chooses_the_paid_sense(unpaid):
    x, y, sense = exploration()
    r = np.where(sense > 0, 1.0, unpaid) + 0.1 * np.random.default_rng(2).standard_normal(len(x))
    H = learned_H(x, y, r)
    assert 0.4 < leading_angle(H) < 1.2  # a rotation the loop can follow
    assert rotation_sense(H) > 0.5
    assert closed_loop_sense(H) == +1


def test_without_the_reward_the_last_episode_decides():
    x, y, _ = exploration()
    H = learned_H(x, y, np.ones(len(x)), reward_weighted=0)
    assert rotation_sense(H) < -0.5 and closed_loop_sense(H) == -1


def test_a_world_frame_reward_that_pays_both_senses_keeps_the_last_one():
    """The failure of uncentred r⁺ with a world-x reward: the backward episodes happen facing −x,
    so they move the trunk +x and are paid like the forward ones; the learned H turns backward."""
    x, y, sense = exploration()
    r_world = 1.0 + 0.1 * np.random.default_rng(2).standard_normal(len(x))  # +x in every episode
    H = learned_H(x, y, r_world)
    assert rotation_sense(H) < -0.5 and closed_loop_sense(H) == -1


def test_rotation_sense_is_the_sign_of_the_antisymmetric_part():
    from homeo.linear_controller import designed_matrix

    P = designed_matrix()
    assert rotation_sense(P) == pytest.approx(1.0)
    assert rotation_sense(P.T) == pytest.approx(-1.0)
    assert rotation_sense(np.eye(12)) == 0.0
    H = closed_loop_matrix(P.T, 2.0)  # W̄ = Pᵀ gives H = P scaled to ρ = 2
    assert closed_loop_sense(H) == +1 and closed_loop_sense(H.T) == -1


def test_sense_and_displacement_tells_the_frames_apart():
    """A synthetic exploration: the legs turn forward and backward in turn, and the trunk, which
    faces +x in the first half and −x in the second, moves along its heading in the legs' sense.
    Along the heading the sense and the displacement agree in every window; along world x they
    agree in the first half only."""
    from sim.experiments.direction import sense_and_displacement
    from sim.rollout import Record

    x, _, sense = exploration()
    N, h = len(x), 0.02
    yaw = np.where(np.arange(N + 1) < N // 2, 0.0, np.pi)
    heading_speed = 1.0 * np.append(sense, sense[-1])
    px = np.concatenate([[0.0], np.cumsum(heading_speed[:-1] * np.cos(yaw[:-1]) * h)])
    pose = np.zeros((N + 1, 6))
    pose[:, 0], pose[:, 5] = px, yaw
    rec = Record(
        h, np.arange(N) * h, x, x, np.zeros(N), pose[1:, :3], np.ones(N), np.zeros((N, 3)), None, pose
    )
    d = sense_and_displacement(rec, window=10.0)
    assert d["windows"] == (N - 1) // 500
    assert d["heading"] > 0.9
    assert abs(d["forward_x"]) < 0.5
