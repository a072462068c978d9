"""Seeds flow from one root: a numpy `SeedSequence` of the root entropy is spawned into one child per
named component, in a fixed order, so that adding a component never changes another's stream.

`homeo run` spawns [sensor noise, every unit in the order of the environment file] from `seed`; the
high-dimensional experiments spawn their phases (`sim.experiments.correlation.STREAMS`) from `seed`;
the low-dimensional task spawns [sensor noise, homeokinetic, actor-critic] from the pair
[root_seed, seed], so that run `seed` of a multi-seed figure is the same run whatever the number of
seeds.
"""

import numpy as np


def spawn(entropy, n):
    """The `n` children of `SeedSequence(entropy)`, one per component, in the components' order."""
    return np.random.SeedSequence(entropy).spawn(n)
