"""The one FMU access layer: reading a modelDescription, resolving ports, the FMI callbacks, the
status gate. Everything in homeo and sim that opens an FMU goes through these functions and the
one instance class built on them, `homeo.fmu.instance.Instance`; the master's hot path
(`sim.units.FmuUnit`) keeps its raw pointers but resolves its ports and gates its statuses here.

- `read_description(folder, path)`: FMPy's read of an extracted unit, its refusal as one line.
- `find_port(md, name, causality)`: the value references and element count of a variable `name`
  — one FMI 3.0 array variable, one scalar, or the FMI 2.0 elements `name[1]`, `name[2]`, …
- `find_matrix(md, name)`: the same for a matrix or vector (`C[i,j]` / `c[i]`), with its shape.
- `fmi2_callbacks(log)`, `fmi3_logger(log)`: the unit's log messages handed to
  `log(status, category, text)` (decoded text; FMPy's native proxy formats FMI 2.0's variadic
  arguments). Keep the returned object referenced while the instance lives.
- `check_status(function, status, call_log=None)`: the status gate, as FMPy's wrappers: worse
  than warning raises FMPy's `FMICallException`; `call_log(function, status)` sees every call.
- `integer_range(type_name, fmi3)`, `check_integer(what, value, type_name, fmi3)`: the C range of an
  FMI integer type, and the refusal of a value outside it (ctypes would wrap it silently).
"""

import ctypes
import re

import numpy as np

from homeo.errors import HomeoError

FLOAT_TYPES = ("Real", "Float64")
# The C types of the FMI integer types: FMI 2.0 Integer and Enumeration are fmi2Integer (a C int);
# FMI 3.0 has IntN/UIntN, and its Enumeration is an fmi3Int64.
_INTEGER_BITS = {
    "Integer": (32, True),
    "Int8": (8, True),
    "UInt8": (8, False),
    "Int16": (16, True),
    "UInt16": (16, False),
    "Int32": (32, True),
    "UInt32": (32, False),
    "Int64": (64, True),
    "UInt64": (64, False),
}


def read_description(folder, path=None):
    """The modelDescription of the unit extracted in `folder` (FMPy's reader); a refusal is a
    `HomeoError` naming `path` (default `folder`) and FMPy's first reason."""
    from fmpy import read_model_description

    try:
        return read_model_description(str(folder))
    except Exception as e:  # FMPy's validation of the modelDescription
        first = str(e).strip().splitlines()
        raise HomeoError(
            f"{path or folder}: modelDescription.xml refused by FMPy: "
            f"{' '.join(s.strip('- ') for s in first[1:3] or first)}"
        ) from None


def find_port(md, name, causality=None, types=FLOAT_TYPES):
    """(value references, element count) of variable `name` with `causality` (None: any) and a type
    in `types` (None: any), or None when the unit has no such variable.

    FMI 3.0 arrays and scalars are one variable; FMI 2.0 arrays are the elements name[1], name[2], …
    (the port convention's x[1..n], y[1..m])."""

    def fits(v):
        return v is not None and causality in (None, v.causality) and (types is None or v.type in types)

    by_name = {v.name: v for v in md.modelVariables}
    v = by_name.get(name)
    if fits(v):
        return [v.valueReference], int(np.prod(v.shape)) if v.shape else 1
    refs, k = [], 1
    while fits(v := by_name.get(f"{name}[{k}]")):
        refs.append(v.valueReference)
        k += 1
    return (refs, len(refs)) if refs else None


def find_matrix(md, name):
    """(refs, shape, fmi3_array) of a matrix or vector `name` (a learned local or a matrix
    parameter), or None. FMI 2.0: scalars `C[i,j]` (1-based) or `c[i]`; FMI 3.0: one array `C`."""
    by_name = {v.name: v for v in md.modelVariables}
    v = by_name.get(name)
    if v is not None and v.shape:
        return [v.valueReference], tuple(v.shape), True
    cells = {}
    pat = re.compile(rf"^{re.escape(name)}\[(\d+)(?:,(\d+))?\]$")
    matrix = False
    for var in md.modelVariables:
        m = pat.match(var.name)
        if m and var.type in FLOAT_TYPES:
            cells[(int(m[1]), int(m[2] or 1))] = var.valueReference
            matrix = matrix or m[2] is not None
    if not cells:
        return None
    rows, cols = max(i for i, _ in cells), max(j for _, j in cells)
    try:
        refs = [cells[(i, j)] for i in range(1, rows + 1) for j in range(1, cols + 1)]
    except KeyError:
        return None
    return refs, (rows, cols) if matrix else (rows,), False


def _text(s):
    return s.decode("utf-8", "replace") if isinstance(s, bytes) else str(s or "")


def fmi2_callbacks(log):
    """FMI 2.0 callbacks whose logger hands (status, category, text) to `log`."""
    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )

    def logger(env, name, status, category, message):
        log(int(status), _text(category), _text(message))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # no native proxy for this platform: messages keep their format string
        pass
    return cb


def fmi3_logger(log):
    """The FMI 3.0 log function handing (status, category, text) to `log`."""
    return lambda env, status, category, message: log(int(status), _text(category), _text(message))


def check_status(function, status, call_log=None):
    """The status gate of every FMI call made outside FMPy's wrappers: `call_log(function,
    status)` when given, then FMPy's FMICallException when the status is worse than warning."""
    if call_log is not None:
        call_log(function, status)
    if status > 1:
        from fmpy.fmi1 import FMICallException

        raise FMICallException(function=function, status=status)


def _integer_type(type_name, fmi3):
    """(bits, signed) of the FMI integer type `type_name`, or None for a type that is not an integer."""
    if type_name == "Enumeration":  # fmi3: None when the version is not known: the narrower range
        return (64, True) if fmi3 else (32, True)
    return _INTEGER_BITS.get(type_name)


def integer_range(type_name, fmi3):
    """(lowest, highest) value of the FMI integer type `type_name` ('Integer', 'Int32', 'UInt8', …,
    'Enumeration': an Int64 in FMI 3.0 (`fmi3` true), a C int in FMI 2.0 or when `fmi3` is None),
    or None for a type that is not an integer."""
    kind = _integer_type(type_name, fmi3)
    if kind is None:
        return None
    bits, signed = kind
    return (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)


def check_integer(what, value, type_name, fmi3):
    """Refuse (one-line HomeoError naming `what`) an integer `value` that the C type of the FMI
    variable type `type_name` cannot hold — ctypes would wrap it silently (99999999999 becomes
    1215752191 in a C int). Returns `value` (an int for integer types); other types pass."""
    kind = _integer_type(type_name, fmi3)
    if kind is None:
        return value
    lo, hi = integer_range(type_name, fmi3)
    if not lo <= value <= hi:
        bits, signed = kind
        c_type = "a C int" if bits == 32 and signed else f"{bits}-bit {'signed' if signed else 'unsigned'}"
        raise HomeoError(
            f"{what}: {value!r} is outside the range of the unit's {type_name} variable ({c_type}): "
            f"expected an integer in [{lo}, {hi}]"
        )
    return int(value)
