"""Named, bounded, described parameters of a controller.

A controller lists its parameters once as `Param`s; the same list validates keyword arguments in
numpy and becomes the tunable parameters of the controller's FMU.
"""

from dataclasses import dataclass

from homeo.errors import HomeoError, check_scalar


@dataclass(frozen=True)
class Param:
    """One tunable parameter: its name, default, closed range [low, high] and meaning."""

    name: str
    default: float
    low: float
    high: float
    description: str
    integer: bool = False


def resolve_params(specs, given, owner):
    """Merge `given` keyword values into the defaults of `specs`; refuse unknown or out-of-range values.

    Returns a dict name -> float (int for integer parameters).
    """
    by_name = {p.name: p for p in specs}
    unknown = sorted(set(given) - set(by_name))
    if unknown:
        raise HomeoError(f"{owner}: unknown parameter {unknown[0]!r}; expected one of {sorted(by_name)}")
    values = {}
    for p in specs:
        v = check_scalar(f"{owner} parameter {p.name}", given.get(p.name, p.default), p.low, p.high)
        if p.integer:
            if v != int(v):
                raise HomeoError(f"{owner} parameter {p.name}: expected an integer, got {v!r}")
            v = int(v)
        values[p.name] = v
    return values
