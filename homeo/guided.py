"""Guided homeokinesis: the homeokinetic rule steered by a learned matrix and by the reward.

A base rule (`homeo.homeokinetic.Homeokinetic` on all joints, or `homeo.homeokinetic_legs`, one
2 × 2 controller per leg) keeps learning by its own Eqs. 8–12. Two things act on it, each optional:

- **blending** (the seed's Fig. 9): the command is y_t = tanh((1 − γ) z_t + γ H x_t) with
  z_t = C x_t + c the base rule's pre-activation and H a closed-loop matrix learned before (Eq. 14,
  `homeo.correlation`); the base rule's model then learns from the command actually sent
  (its y_{t−1} is this y);
- **reward modulation** (guided self-organisation, Martius & Herrmann 2012; the reward-modulated
  error E_r = (1 − tanh a)·E of LpzRobots): the base rule's ε_C is scaled every step by
  1 − tanh(β a_t), so that its gradient step is that of E_r. a_t is the running mean r̄ of the
  reward over `tau_fast` steps, or, with `advantage`, r̄ minus its mean over `tau_slow` steps.
  Moving forward slows the learning of C (what moves the robot is kept), standing still or going
  backward keeps it learning (up to twice ε_C).

Neither puts in a coupling between legs: H is whatever Eq. 14 read out of the robot's own record,
and the reward is one number for the whole body.
"""

import numpy as np

from homeo.errors import HomeoError, check_array
from homeo.homeokinetic import Homeokinetic
from homeo.homeokinetic_legs import HomeokineticLegs

BASES = {"homeokinetic": Homeokinetic, "homeokinetic_legs": HomeokineticLegs}


class GuidedHomeokinetic:
    """A base homeokinetic rule (`BASES[base]`, n = m joints, `params` its parameters) with the
    blend γ, H and the reward modulation β of the module docstring; the step contract of every
    rule, `step(x, y, r) -> y` (r: the reward of the previous command)."""

    def __init__(
        self,
        n_sensors,
        n_motors,
        base="homeokinetic",
        params=None,
        *,
        H=None,
        gamma=0.0,
        beta=0.0,
        advantage=False,
        tau_fast=50.0,
        tau_slow=3000.0,
    ):
        if base not in BASES:
            raise HomeoError(f"GuidedHomeokinetic: base {base!r}; expected one of {', '.join(BASES)}")
        if not 0.0 <= gamma <= 1.0:
            raise HomeoError(f"GuidedHomeokinetic: gamma {gamma!r}; expected a value in [0, 1]")
        self.rule = BASES[base](n_sensors, n_motors, **(params or {}))
        self.n, self.m = self.rule.n, self.rule.m
        self.params = dict(self.rule.params)
        self.eps_C = self.params["eps_C"]
        self.set_blend(H, gamma)
        self.beta, self.advantage = float(beta), bool(advantage)
        self.tau_fast, self.tau_slow = float(tau_fast), float(tau_slow)
        self.r_fast = self.r_slow = 0.0

    def set_blend(self, H, gamma):
        """Blend γ·H into the command from the next step on (H None: γ must be 0)."""
        if gamma > 0 and H is None:
            raise HomeoError("GuidedHomeokinetic: gamma > 0 needs a matrix H")
        self.H = None if H is None else check_array("H", H, (self.m, self.n)).copy()
        self.gamma = float(gamma)

    def modulation(self, r):
        """1 − tanh(β a_t) after the reward r (the factor on ε_C); 1 when β = 0."""
        self.r_fast += (r - self.r_fast) / self.tau_fast
        self.r_slow += (r - self.r_slow) / self.tau_slow
        a = self.r_fast - (self.r_slow if self.advantage else 0.0)
        return 1.0 - float(np.tanh(self.beta * a))

    def step(self, x, y=None, r=0.0):
        """One step: ε_C modulated, the base rule learns and acts, its command blended with γHx."""
        x = check_array("x", x, (self.n,))
        if self.beta:
            self.rule.set_param("eps_C", self.eps_C * self.modulation(r))
        out = self.rule.step(x)
        if self.gamma == 0.0:
            return out
        parts = self.rule.inspect()
        z = parts["C"] @ x + parts["c"]
        out = np.tanh((1.0 - self.gamma) * z + self.gamma * (self.H @ x))
        self._sent(out)
        return out

    def _sent(self, y):
        """The base rule's y_{t−1} becomes the command actually sent."""
        if isinstance(self.rule, HomeokineticLegs):
            for leg, i in zip(self.rule.legs, self.rule.idx):
                leg.y_prev = y[i].copy()
        else:
            self.rule.y_prev = y.copy()

    def set_param(self, name, value):
        """A parameter of the base rule (ε_C is the base value the modulation scales)."""
        self.rule.set_param(name, value)
        self.params = dict(self.rule.params)
        if name == "eps_C":
            self.eps_C = float(value)

    def inspect(self):
        """The base rule's C, c, D, d."""
        return self.rule.inspect()
