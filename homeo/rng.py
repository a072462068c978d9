"""A tiny, portable random number generator shared by the numpy rules and the C units.

Everything stochastic in the project is seeded from one root `numpy.random.SeedSequence`; the
learning rules draw from SplitMix64 (Steele, Lea & Flood 2014) — the homeokinetic rule only at
construction (an optional perturbation of C₀), the actor-critic every step (its probe noise) —
because the same dozen lines in C give the same numbers bit for bit inside an FMU.
"""

import math

MASK64 = (1 << 64) - 1


def splitmix64(state):
    """Advance a SplitMix64 state; return (new_state, 64-bit output)."""
    state = (state + 0x9E3779B97F4A7C15) & MASK64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return state, z ^ (z >> 31)


def uniform_pm1(seed, count):
    """`count` numbers in [−1, 1) from SplitMix64 seeded with the integer `seed`.

    u = (output >> 11)·2⁻⁵³ ∈ [0, 1), returned as 2u − 1.
    """
    state = int(seed) & MASK64
    out = []
    for _ in range(count):
        state, z = splitmix64(state)
        out.append(2.0 * ((z >> 11) * 2.0**-53) - 1.0)
    return out


class SplitMix64:
    """A stateful SplitMix64 stream for the rules that draw every step (the actor's probe noise).

    `uniform()` is u = (output >> 11)·2⁻⁵³ ∈ [0, 1). `normal()` is one standard Gaussian by the
    Box–Muller transform from two consecutive draws u₁, u₂:

        g = √(−2 ln(1 − u₁)) · cos(2π u₂)

    (1 − u₁ ∈ (0, 1] keeps the logarithm finite; the sine half is not used, so each Gaussian
    costs exactly two outputs and the stream has no hidden cache). Python's `math.log`, `math.cos`
    and `math.sqrt` are the C library's, so a C unit doing the same arithmetic gets the same bits.
    """

    def __init__(self, seed):
        self.state = int(seed) & MASK64

    def uniform(self):
        """One number in [0, 1)."""
        self.state, z = splitmix64(self.state)
        return (z >> 11) * 2.0**-53

    def normal(self):
        """One standard Gaussian (Box–Muller, cosine half)."""
        u1 = self.uniform()
        u2 = self.uniform()
        return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)
