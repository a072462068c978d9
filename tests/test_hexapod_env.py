"""The gymnasium environment: passes check_env, and two identically seeded instances driven by the
same actions agree exactly."""

import numpy as np
from gymnasium.utils.env_checker import check_env

from sim.env import HexapodEnv


def test_check_env_passes():
    env = HexapodEnv(max_steps=50)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def rollout(seed, actions):
    env = HexapodEnv(max_steps=len(actions))
    try:
        obs, _ = env.reset(seed=seed)
        out = [obs]
        rewards = []
        for a in actions:
            obs, r, term, trunc, info = env.step(a)
            out.append(obs)
            rewards.append(r)
        return np.array(out), np.array(rewards), trunc, info["trunk"]
    finally:
        env.close()


def test_same_seed_same_actions_identical_and_reset_restores_rest():
    actions = np.random.default_rng(5).uniform(-1, 1, (150, 12)).astype(np.float32)
    a, ra, trunc, pose_a = rollout(7, actions)
    b, rb, _, pose_b = rollout(7, actions)
    assert np.array_equal(a, b) and np.array_equal(ra, rb) and pose_a == pose_b
    assert trunc  # truncated at max_steps
    c, _, _, _ = rollout(8, actions)
    assert not np.array_equal(a[0], c[0])  # another seed, other sensor noise
    env = HexapodEnv()
    try:
        env.reset(seed=1)
        for act in actions[:50]:
            env.step(act)
        env.reset(seed=1)
        pos = np.array(env.hexapod.trunk_position())
        fresh = HexapodEnv()
        fresh.reset(seed=1)
        assert np.array_equal(pos, np.array(fresh.hexapod.trunk_position()))
        fresh.close()
    finally:
        env.close()


def test_reward_is_forward_displacement_over_the_interval():
    env = HexapodEnv()
    try:
        env.reset(seed=0)
        x0 = env.hexapod.trunk_position()[0]
        _, r, _, _, _ = env.step(np.full(12, 0.5, dtype=np.float32))
        assert r == (env.hexapod.trunk_position()[0] - x0) / 0.02
    finally:
        env.close()
