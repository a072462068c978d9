"""A gymnasium environment of the hexapod, for users who bring their own learners.

## Description
The LpzRobots-style hexapod (sim.hexapod) on a plane: 12 position servos, two per leg (lift, swing).
One `step` is one control interval (default 0.02 s = 2 physics steps of 0.01 s).

## Action space
`Box(-1, 1, (12,))`: motor commands y, ordered [lift0, swing0, …, lift5, swing5], legs numbered back
to front, even = right (0 RR, 1 RL, 2 MR, 3 ML, 4 FR, 5 FL). Servo set-point = y·limit (lift ±π/8,
swing ±π/4); + lift = foot up, + swing = foot forward.

## Observation space
`Box(-1, 1, (12,))`: joint angles / limit in the same order, plus Gaussian noise of std
`sensor_noise` drawn from the environment's `np_random`, clipped to [−1, 1].

## Reward
r = (trunk x after the step − trunk x before) / control interval: forward speed in m/s.

## Starting state
The robot at rest after settling 1 s with zero commands (restored from a snapshot at every reset).

## Episode end
Terminated when the trunk is upside down (its up axis points below the horizon); truncated after
`max_steps` steps (default 3000 = 60 s).

## Arguments
`robot` (RobotParams), `physics` (PhysicsParams), `control_interval` (s), `max_steps`,
`render_mode` (None or "rgb_array").

## Version history
v0: first version.
"""

import gymnasium as gym
import numpy as np

from homeo.errors import HomeoError
from sim.hexapod import N_JOINTS, Hexapod, PhysicsParams, RobotParams, check_interval


class HexapodEnv(gym.Env):
    """The hexapod as a gymnasium `Env` (see the module docstring for spaces, reward and ending)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        robot=RobotParams(),
        physics=PhysicsParams(),
        control_interval=0.02,
        max_steps=3000,
        render_mode=None,
    ):
        if render_mode not in (None, "rgb_array"):
            raise HomeoError(f"HexapodEnv: render_mode {render_mode!r}; expected None or 'rgb_array'")
        self.substeps = check_interval("HexapodEnv", control_interval, physics.dt)
        self.h, self.max_steps, self.render_mode = control_interval, int(max_steps), render_mode
        self.action_space = gym.spaces.Box(-1.0, 1.0, (N_JOINTS,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (N_JOINTS,), dtype=np.float32)
        self.hexapod = Hexapod(robot, physics)
        self._snapshot = self.hexapod.client.saveState()
        self._k = 0

    def _observe(self):
        noise = self.np_random.normal(0.0, self.hexapod.robot.sensor_noise, N_JOINTS)
        return self.hexapod.sensors(noise).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.hexapod.client.restoreState(self._snapshot)
        self.hexapod.set_motors(np.zeros(N_JOINTS))
        self._k = 0
        return self._observe(), {"trunk": self.hexapod.pose()}

    def step(self, action):
        y = np.asarray(action, dtype=float)
        if y.shape != (N_JOINTS,):
            raise HomeoError(f"HexapodEnv.step: action of shape {y.shape}; expected ({N_JOINTS},)")
        x0 = self.hexapod.trunk_position()[0]
        self.hexapod.set_motors(y)
        for _ in range(self.substeps):
            self.hexapod.step()
        self._k += 1
        reward = (self.hexapod.trunk_position()[0] - x0) / self.h
        terminated = self.hexapod.upside_down()
        truncated = self._k >= self.max_steps
        return (
            self._observe(),
            float(reward),
            bool(terminated),
            bool(truncated),
            {"trunk": self.hexapod.pose()},
        )

    def render(self):
        if self.render_mode == "rgb_array":
            return self.hexapod.render()
        return None

    def close(self):
        if getattr(self, "hexapod", None) is not None:
            self.hexapod.client.removeState(self._snapshot)
            self.hexapod.close()
            self.hexapod = None
