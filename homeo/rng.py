"""A tiny, portable random number generator shared by the numpy rules and the C units.

Everything stochastic in the project is seeded from one root `numpy.random.SeedSequence`; the
learning rules themselves draw only at construction (an optional perturbation of C₀), and for that
they use SplitMix64 (Steele, Lea & Flood 2014), because the same dozen lines in C give the same
numbers bit for bit inside an FMU.
"""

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
