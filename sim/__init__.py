"""The world room: the PyBullet hexapod, the co-simulation master, the experiments, run folders.
`sim` imports `homeo`; never the other way round. The command line (`sim.cli`) lives here: it is the
one place that wires every room together."""
