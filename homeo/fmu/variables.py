"""The declaration of a unit: its variables, once, and what the generator needs besides.

A unit is a `Unit` holding `Variable`s. Everything that must agree — both modelDescription.xml
files, the C header with value references and sizes, the build description and the unit's table in
docs/fmu_reference.md — is written from this one declaration by `homeo.fmu.generate`.

Value references: FMI 3.0 numbers the variables 1, 2, … in declaration order (an array is one
variable); FMI 2.0 numbers the scalar elements 1, 2, … in the same order, arrays in row-major order
with names `x[1]`, `C[1,2]`.
"""

import math
import re
from dataclasses import dataclass, field

from homeo.errors import HomeoError

CAUSALITIES = ("parameter", "input", "output", "local")
VARIABILITIES = ("fixed", "tunable", "discrete", "continuous")
TYPES = ("Float64", "Int32")
# How a unit treats the communication step size h (docs/fmu_reference.md, "Communication step"):
# "any": its outputs do not depend on h; "substeps": h is a whole multiple n of the model step (the
# step parameter, or the h of the first doStep) and one doStep takes n model steps, its inputs held.
STEP_RULES = ("any", "substeps")
# Physical units the generator can declare (UnitDefinitions): name -> SI base-unit exponents.
UNITS = {"s": {"s": 1}, "Hz": {"s": -1}, "1/s": {"s": -1}, "rad": {"rad": 1}}
_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*$")


def base_units(name):
    """The SI base-unit exponents of unit `name`: from `UNITS`, else read as a Modelica/FMI unit
    string such as "N.m" or "m/s2" (homeo.fmu.si, for the units of Modelica plants)."""
    if name in UNITS:
        return UNITS[name]
    from homeo.fmu.si import base_units as parse

    return parse(name)


@dataclass(frozen=True)
class Variable:
    """One variable of a unit (scalar when `shape` is (), else an array in row-major order).

    `start`: the start value (parameters and inputs; a number fills an array); None for outputs
    and locals, whose values are calculated (outputs are 0 until the first step), except a plant's
    continuous states (`state`), which may start at their start value (initial="exact"). `equation`: where
    its meaning comes from (cited in the docs table). `low`/`high`: the accepted range of a
    parameter or input; the unit refuses values outside it. `unit`: physical unit (one of `UNITS`),
    written to the model descriptions and the docs.
    """

    name: str
    causality: str
    variability: str
    description: str
    shape: tuple = ()
    start: float | None = None
    equation: str = ""
    type: str = "Float64"
    low: float = -math.inf
    high: float = math.inf
    unit: str = ""
    state: bool = False  # a plant's continuous state (output or local): starts at `start`, initial="exact"

    @property
    def count(self):
        """Number of scalar elements."""
        return math.prod(self.shape)

    def element_names(self):
        """FMI 2.0 names of the elements: `x` for a scalar, `x[1]`… or `C[1,1]`… (row-major)."""
        if not self.shape:
            return [self.name]
        if len(self.shape) == 1:
            return [f"{self.name}[{i + 1}]" for i in range(self.shape[0])]
        rows, cols = self.shape
        return [f"{self.name}[{i + 1},{j + 1}]" for i in range(rows) for j in range(cols)]


@dataclass(frozen=True)
class Unit:
    """A unit: model identifier `name`, its model folder `fmus/<model>/`, variables, sizes, and the
    CasADi functions to code-generate (callables returning a `casadi.Function`, called at build).

    `step_rule` (one of `STEP_RULES`) and `step_parameter` (a fixed Float64 parameter in seconds,
    whose start is `step_size`) say what the unit does with the communication step size h;
    `step_size` is also the default experiment's step size.
    """

    name: str
    model: str
    description: str
    variables: tuple
    sizes: dict = field(default_factory=dict)
    functions: tuple = ()
    step_size: float = 0.01
    step_rule: str = "substeps"
    step_parameter: str = ""

    def __post_init__(self):
        check_unit(self)

    def variable(self, name):
        """The variable called `name`."""
        for v in self.variables:
            if v.name == name:
                return v
        raise HomeoError(f"unit {self.name}: no variable {name!r}")

    def value_references(self, fmi_version):
        """Dict name -> value reference (FMI 3.0) or name -> first element's reference (FMI 2.0)."""
        refs, next_ref = {}, 1
        for v in self.variables:
            refs[v.name] = next_ref
            next_ref += v.count if fmi_version == 2 else 1
        return refs


def parameter_variable(p, equation, fixed=(), unit=""):
    """The unit variable of a rule's parameter `p` (a `homeo.params.Param`): causality parameter,
    variability 'fixed' when its name is in `fixed` (used only at initialisation) else 'tunable',
    Int32 for integer parameters else Float64, with the parameter's default, range and description."""
    return Variable(
        p.name,
        "parameter",
        "fixed" if p.name in fixed else "tunable",
        p.description,
        start=p.default,
        equation=equation,
        type="Int32" if p.integer else "Float64",
        low=p.low,
        high=p.high,
        unit=unit,
    )


def check_unit(unit):
    """Refuse a declaration the generator cannot turn into a valid unit, naming what is wrong."""
    if not _IDENTIFIER.match(unit.name):
        raise HomeoError(f"unit name {unit.name!r}: expected a C identifier")
    seen = set()
    for v in unit.variables:
        where = f"unit {unit.name}, variable {v.name!r}"
        if not _IDENTIFIER.match(v.name) or v.name in seen:
            raise HomeoError(f"{where}: expected a unique C identifier")
        seen.add(v.name)
        if v.causality not in CAUSALITIES:
            raise HomeoError(f"{where}: causality {v.causality!r}, expected one of {CAUSALITIES}")
        if v.variability not in VARIABILITIES:
            raise HomeoError(f"{where}: variability {v.variability!r}, expected one of {VARIABILITIES}")
        if v.type not in TYPES:
            raise HomeoError(f"{where}: type {v.type!r}, expected one of {TYPES}")
        if (v.causality == "parameter") != (v.variability in ("fixed", "tunable")):
            raise HomeoError(
                f"{where}: parameters are fixed or tunable, other variables discrete or continuous"
            )
        needs_start = v.causality in ("parameter", "input")
        if needs_start and v.start is None:
            raise HomeoError(f"{where}: {v.causality}s need a start value")
        if v.state and (v.causality not in ("output", "local") or v.variability != "continuous"):
            raise HomeoError(f"{where}: a state is a continuous output or local variable")
        if not needs_start and not v.state and v.start is not None:
            raise HomeoError(f"{where}: {v.causality}s are calculated and take no start value")
        if needs_start and not (v.low <= v.start <= v.high):
            raise HomeoError(f"{where}: start {v.start} outside [{v.low}, {v.high}]")
        if len(v.shape) > 2 or any(int(s) < 1 for s in v.shape):
            raise HomeoError(f"{where}: shape {v.shape}, expected () or 1 or 2 positive sizes")
        if not v.description:
            raise HomeoError(f"{where}: expected a description")
        if v.unit:
            try:
                base_units(v.unit)
            except HomeoError as e:
                raise HomeoError(f"{where}: {e}") from None
    _check_step(unit)


def _check_step(unit):
    """Refuse a step rule the glue cannot honour, naming what is wrong."""
    where = f"unit {unit.name}"
    if unit.step_rule not in STEP_RULES:
        raise HomeoError(f"{where}: step_rule {unit.step_rule!r}, expected one of {STEP_RULES}")
    if not unit.step_parameter:
        return
    if unit.step_rule == "any":
        raise HomeoError(f"{where}: step_rule 'any' takes no step_parameter")
    p = next((v for v in unit.variables if v.name == unit.step_parameter), None)
    if p is None or p.causality != "parameter" or p.variability != "fixed" or p.type != "Float64" or p.shape:
        raise HomeoError(
            f"{where}: step_parameter {unit.step_parameter!r}: expected a fixed scalar Float64 parameter"
        )
    if not (p.low > 0 and p.start == unit.step_size):
        raise HomeoError(
            f"{where}: step_parameter {p.name!r}: expected a range above 0 and start = step_size {unit.step_size!r}"
        )
