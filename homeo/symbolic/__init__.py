"""CasADi derivations of the learning rules: the same expressions the tests verify are the ones the
FMU builder code-generates."""
