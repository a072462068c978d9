"""The world room: the PyBullet hexapod, the co-simulation master, the experiments, run folders.
`sim` imports `homeo`; never the other way round."""
