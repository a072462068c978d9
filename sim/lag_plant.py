"""A small simulated plant for closing a loop without physics: coupled first-order lags.

Each of the n joints follows its motor command with time constant `tau` (like a position servo),
plus a weak coupling between neighbours and Gaussian sensor noise:

    x_{t+1} = x_t + (h/tau)·(M y_t − x_t),   sensed x̃ = x + σ·N(0, 1),

with M = I + coupling·(shift + shiftᵀ). The lessons and the tests close a controller's loop through it
in seconds (`close_loop`), e.g. the long-run test of the homeokinetic controller.
"""

import numpy as np


class LagPlant:
    """n coupled first-order lags with sensor noise; deterministic for a given seed."""

    def __init__(self, n=2, h=0.02, tau=0.07, coupling=0.1, noise=0.05, seed=0):
        self.n, self.h, self.tau, self.noise = n, h, tau, noise
        shift = np.eye(n, k=1) + np.eye(n, k=-1)
        self.M = np.eye(n) + coupling * shift
        self.rng = np.random.default_rng(seed)
        self.x = np.zeros(n)

    def sense(self):
        """The noisy sensor reading x̃_t."""
        return self.x + self.noise * self.rng.standard_normal(self.n)

    def advance(self, y):
        """Move the joints one step h towards M y."""
        self.x = self.x + (self.h / self.tau) * (self.M @ y - self.x)


def close_loop(controller, plant, steps):
    """Run `controller.step` against `plant` for `steps` steps; returns (x, y, C) histories."""
    xs, ys, Cs = [], [], []
    for _ in range(steps):
        x = plant.sense()
        y = controller.step(x)
        plant.advance(y)
        xs.append(x)
        ys.append(y)
        Cs.append(controller.C.copy())
    return np.array(xs), np.array(ys), np.array(Cs)
