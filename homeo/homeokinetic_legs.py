"""Homeokinesis per leg: one 2 × 2 homeokinetic controller for each leg's (lift, swing) pair.

The 12 × 12 controller of `homeo.homeokinetic` sees every joint and learns one C for all of
them; on this robot its exploration is bounded but uncoordinated (docs/results.md, the exploration
study). Here the same rule (seed Eqs. 6–12, `homeo.homeokinetic.Homeokinetic`) runs once per leg,
on that leg's two joints only:

    x = (x_0, x_1, …, x_{2L−1}),  leg l owns the pair (x_{2l}, x_{2l+1}) = (lift_l, swing_l)
    y_l = tanh(C_l x_l + c_l),  C_l, c_l, D_l, d_l learned by Eqs. 8–12 from leg l's own
          (x_{l,t−1}, y_{l,t−1}, x_{l,t}) alone

so C, c, D, d of the whole are block-diagonal with 2 × 2 blocks. Nothing couples the legs but
the body: a leg's sensors feel the others only through the trunk and the ground. The legs' order
is the robot's (`sim.hexapod.lift_index(l) = 2l`, `swing_index(l) = 2l + 1`), so the blocks lie
on the diagonal. This is a prior about the body's modules (each leg is one controller), not
about their phases: no leg is told to move with or against another.

With C and D block-diagonal, the vectors of Eqs. 8–12 (ξ, η, ζ, χ, ν, μ) are computed leg by leg,
so this is the 12 × 12 rule with ΔC and ΔD kept on the blocks: it drops the off-block entries of
the outer products (one leg's error times another leg's x_{t−1} or y_{t−1}), the only terms
through which the full rule couples the legs. tests/test_homeokinetic_legs.py checks this against
`homeo.homeokinetic.regularised_update` on the full matrices.

Leg l's C₀ perturbation (`C_init_noise` > 0) is drawn from seed `seed + l`.

One parameter of its own, `C_max`: after every step each element of every C_l is clipped to
±C_max (default 1e3: never active). It bounds a leg whose joint cannot follow its command — a
compliant servo under load, a foot pressed into the ground — where the rule raises the feedback
strength without limit to keep the loop sensitive.
"""

import numpy as np

from homeo.errors import HomeoError, check_array
from homeo.homeokinetic import PARAMS, Homeokinetic
from homeo.params import Param, resolve_params

PAIR = 2  # joints per leg: lift, swing
LEG_PARAMS = (
    Param(
        "C_max",
        1e3,
        0.0,
        1e3,
        "after every step each element of every leg's C_l is clipped to ±C_max (1e3: never active)",
    ),
)
ALL_PARAMS = PARAMS + LEG_PARAMS


def blocks(n):
    """The index pairs (2l, 2l + 1) of the legs of an n-joint robot."""
    return [np.array([PAIR * leg, PAIR * leg + 1]) for leg in range(n // PAIR)]


def block_diagonal(mats):
    """The square matrix with the 2 × 2 `mats` on its diagonal."""
    out = np.zeros((PAIR * len(mats), PAIR * len(mats)))
    for leg, a in enumerate(mats):
        out[PAIR * leg : PAIR * leg + PAIR, PAIR * leg : PAIR * leg + PAIR] = a
    return out


class HomeokineticLegs:
    """Homeokinesis per leg (the module docstring): `step(x) -> y` learns, `step_no_learning`
    does not. n = m, an even number (two joints per leg); parameters are `homeo.homeokinetic.PARAMS`,
    the same for every leg. `legs` holds the per-leg `Homeokinetic(2, 2)` controllers."""

    def __init__(self, n_sensors, n_motors, **params):
        n, m = int(n_sensors), int(n_motors)
        if n != m or n < PAIR or n % PAIR:
            raise HomeoError(
                f"HomeokineticLegs: expected n_sensors = n_motors, an even number ≥ 2 (two joints a leg), "
                f"got {n_sensors}, {n_motors}"
            )
        self.n = self.m = n
        self.params = resolve_params(ALL_PARAMS, params, "HomeokineticLegs")
        seed = self.params["seed"]
        self.idx = blocks(n)
        rule = {p.name: self.params[p.name] for p in PARAMS}
        self.legs = [Homeokinetic(PAIR, PAIR, **{**rule, "seed": seed + leg}) for leg in range(n // PAIR)]

    def set_param(self, name, value):
        """Change one parameter during a run, for every leg."""
        params = resolve_params(ALL_PARAMS, {**self.params, name: value}, "HomeokineticLegs")
        if name != "C_max":
            for leg in self.legs:
                leg.set_param(name, value)
        self.params = params

    def step(self, x, y=None, r=0.0):
        """One control step of every leg with learning; returns y_t (no reward is used)."""
        x = check_array("x", x, (self.n,))
        out = np.empty(self.m)
        bound = self.params["C_max"]
        for leg, i in zip(self.legs, self.idx):
            out[i] = leg.step(x[i])
            leg.C = np.clip(leg.C, -bound, bound)
        return out

    def step_no_learning(self, x, y=None, r=0.0):
        """y_t = tanh(C_l x_l + c_l) for every leg, without learning."""
        x = check_array("x", x, (self.n,))
        out = np.empty(self.m)
        for leg, i in zip(self.legs, self.idx):
            out[i] = leg.step_no_learning(x[i])
        return out

    def inspect(self):
        """C, c, D, d of the whole (block-diagonal C and D), by name."""
        parts = [leg.inspect() for leg in self.legs]
        return {
            "C": block_diagonal([p["C"] for p in parts]),
            "c": np.concatenate([p["c"] for p in parts]),
            "D": block_diagonal([p["D"] for p in parts]),
            "d": np.concatenate([p["d"] for p in parts]),
        }

    def get_state(self):
        """Every leg's state (`Homeokinetic.get_state`), as a list of dicts."""
        return {"legs": [leg.get_state() for leg in self.legs]}

    def set_state(self, state):
        """Restore a state from `get_state` exactly."""
        if len(state["legs"]) != len(self.legs):
            raise HomeoError(
                f"HomeokineticLegs.set_state: expected {len(self.legs)} legs, got {len(state['legs'])}"
            )
        for leg, s in zip(self.legs, state["legs"]):
            leg.set_state(s)
