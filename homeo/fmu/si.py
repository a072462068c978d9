"""Unit strings (the syntax Modelica and FMI share) as exponents of the SI base units.

A unit string is factors joined by '.', each a symbol with an optional prefix and an integer
exponent, optionally over a denominator after '/': "m/s2", "N.m", "kg.m2", "rad/s", "1/s",
"N.m.s/rad". `base_units(text)` returns the FMI <BaseUnit> attributes: the exponents of kg, m, s, A,
K, mol, cd, rad (only those ≠ 0) and `factor` when the unit is a multiple of its SI form (g, mm,
deg, min, …), as in `{"kg": 1, "m": 1, "s": -2}` for "N".
"""

import math
import re

from homeo.errors import HomeoError

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# symbol -> (factor, exponents)
SYMBOLS = {
    "1": (1.0, {}),
    "kg": (1.0, {"kg": 1}),
    "g": (1e-3, {"kg": 1}),
    "m": (1.0, {"m": 1}),
    "s": (1.0, {"s": 1}),
    "A": (1.0, {"A": 1}),
    "K": (1.0, {"K": 1}),
    "mol": (1.0, {"mol": 1}),
    "cd": (1.0, {"cd": 1}),
    "rad": (1.0, {"rad": 1}),
    "sr": (1.0, {"rad": 2}),
    "deg": (math.pi / 180.0, {"rad": 1}),
    "rev": (2 * math.pi, {"rad": 1}),
    "min": (60.0, {"s": 1}),
    "h": (3600.0, {"s": 1}),
    "Hz": (1.0, {"s": -1}),
    "N": (1.0, {"kg": 1, "m": 1, "s": -2}),
    "J": (1.0, {"kg": 1, "m": 2, "s": -2}),
    "W": (1.0, {"kg": 1, "m": 2, "s": -3}),
    "Pa": (1.0, {"kg": 1, "m": -1, "s": -2}),
    "bar": (1e5, {"kg": 1, "m": -1, "s": -2}),
    "C": (1.0, {"A": 1, "s": 1}),
    "V": (1.0, {"kg": 1, "m": 2, "s": -3, "A": -1}),
    "Ohm": (1.0, {"kg": 1, "m": 2, "s": -3, "A": -2}),
    "F": (1.0, {"kg": -1, "m": -2, "s": 4, "A": 2}),
    "H": (1.0, {"kg": 1, "m": 2, "s": -2, "A": -2}),
    "T": (1.0, {"kg": 1, "s": -2, "A": -1}),
    "Wb": (1.0, {"kg": 1, "m": 2, "s": -2, "A": -1}),
    "l": (1e-3, {"m": 3}),
    "L": (1e-3, {"m": 3}),
}
PREFIXES = {
    "G": 1e9,
    "M": 1e6,
    "k": 1e3,
    "h": 1e2,
    "d": 1e-1,
    "c": 1e-2,
    "m": 1e-3,
    "u": 1e-6,
    "n": 1e-9,
    "p": 1e-12,
}
_FACTOR = re.compile(r"([A-Za-z]+|1)([+-]?\d+)?")


def _operand(symbol, text):
    """(factor, exponents) of a symbol, with a prefix when it is not a symbol itself."""
    if symbol in SYMBOLS:
        return SYMBOLS[symbol]
    if len(symbol) > 1 and symbol[0] in PREFIXES and symbol[1:] in SYMBOLS and symbol[1:] != "kg":
        factor, exps = SYMBOLS[symbol[1:]]
        return PREFIXES[symbol[0]] * factor, exps
    raise HomeoError(
        f"unit {text!r}: unknown symbol {symbol!r}; expected SI symbols such as m, kg, s, N, rad"
    )


def _product(part, text, sign, total):
    """Multiply the exponents of the '.'-separated factors of `part` (power `sign`) into `total`."""
    factor = 1.0
    for item in part.split("."):
        m = _FACTOR.fullmatch(item.strip())
        if m is None:
            raise HomeoError(f"unit {text!r}: cannot read {item!r}; expected e.g. m, s2, kg.m2, m/s2")
        f, exps = _operand(m[1], text)
        power = sign * int(m[2] or 1)
        factor *= f**power
        for k, e in exps.items():
            total[k] = total.get(k, 0) + e * power
    return factor


def base_units(text):
    """The FMI <BaseUnit> attributes of a unit string (see the module docstring)."""
    if not isinstance(text, str) or not text.strip():
        raise HomeoError(f"unit {text!r}: expected a unit string such as m/s2")
    numerator, _, denominator = text.strip().partition("/")
    exps = {}
    factor = _product(numerator.strip("()"), text, 1, exps)
    if denominator:
        factor *= _product(denominator.strip("()"), text, -1, exps)
    out = {k: exps[k] for k in BASE if exps.get(k)}
    if abs(factor - 1.0) > 1e-15:
        out["factor"] = repr(factor)
    return out
