"""Wiring between the robot's 12 signals and a unit's ports, as two fixed matrices.

A unit with n inputs and m outputs sees x_unit = S·x (S: n × 12) and drives the motors with
y_motor = M·y_unit (M: 12 × m).

- `direct` (the port convention): S = M = I₁₂, x[i] ← sensor i, y[j] → motor j.
- `virtual_leg` (a 2 × 2 unit, the low-dimensional task): one (lift, swing) pair for all legs, tripod
  {0, 3, 4} in phase and tripod {1, 2, 5} in anti-phase: with σ_l = +1 on the first tripod and −1 on
  the second, x_unit = (1/6)·Σ_l σ_l·(lift_l, swing_l) (the sign-corrected mean leg) and
  (lift_l, swing_l) = σ_l·y_unit.
"""

import numpy as np

from homeo.errors import HomeoError
from sim.hexapod import N_JOINTS, N_LEGS, TRIPODS, lift_index, swing_index


def tripod_sign(leg):
    """σ_l = +1 for the tripod {0, 3, 4}, −1 for {1, 2, 5}."""
    return 1.0 if leg in TRIPODS[0] else -1.0


def wiring_matrices(kind, n_inputs, n_outputs, where="wiring"):
    """(S, M) for wiring `kind` and a unit of `n_inputs` inputs and `n_outputs` outputs (0: none)."""
    if kind == "direct":
        if n_inputs != N_JOINTS or n_outputs not in (0, N_JOINTS):
            raise HomeoError(
                f"{where}: wiring 'direct' needs a unit with 12 inputs x and 12 outputs y "
                f"(the hexapod's sensors and motors), got {n_inputs} inputs, {n_outputs} outputs"
                + ("; a 2 × 2 unit needs wiring = 'virtual_leg'" if n_inputs == 2 else "")
            )
        return np.eye(N_JOINTS), np.eye(N_JOINTS)
    if kind == "virtual_leg":
        if n_inputs != 2 or n_outputs not in (0, 2):
            raise HomeoError(
                f"{where}: wiring 'virtual_leg' needs a 2 × 2 unit, got {n_inputs} inputs, "
                f"{n_outputs} outputs"
            )
        M = np.zeros((N_JOINTS, 2))
        for leg in range(N_LEGS):
            M[lift_index(leg), 0] = M[swing_index(leg), 1] = tripod_sign(leg)
        return M.T / N_LEGS, M
    raise HomeoError(f"{where}: unknown wiring {kind!r}; expected 'direct' or 'virtual_leg'")
