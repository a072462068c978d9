"""Modelica plants read by rumoca and turned into CasADi: the explicit ODE ẋ = f(t, x, u, p) and the
fixed-step integrator that a plant unit runs once per communication step.

`load_plant(path)` (or `load_plant(source=text)`) compiles one Modelica model with rumoca and
returns a `Plant`: its variables with their Modelica names, units, descriptions, start values and
ranges, and rumoca's CasADi right-hand side `rhs(t, x, u, p) → ẋ`.

rumoca is isolated from the user's folder and from homeo's process: it reads every `.mo` file in the
folder of the file it compiles (and in the folders of MODELICAPATH), and some inputs crash or hang it
(a segfault on 20 000 nested parentheses; minutes for an array size of 1000). So the named file's text
alone is copied into a private temporary folder and compiled there by a child process
(`python -m homeo.modelica`) without MODELICAPATH, with a time limit (`RUMOCA_TIMEOUT`); a crash or a
timeout is one line naming the file. Integer parameters set at build are limited to
`MAX_INTEGER_PARAMETER`.

A plant's variables become the unit's variables: every state is an output (declared `output` in
Modelica) or a local; every `input` an input; every `parameter Real` a tunable parameter. Integer
parameters (array sizes such as N) are structural: fixed at build (`overrides` changes them).

`rk4_function(plant)` is one classical Runge–Kutta step of size h,

    k₁ = f(t, x, u, p),  k₂ = f(t + h/2, x + h/2·k₁, u, p),  k₃ = f(t + h/2, x + h/2·k₂, u, p),
    k₄ = f(t + h, x + h·k₃, u, p),  x⁺ = x + h/6·(k₁ + 2k₂ + 2k₃ + k₄),

with u held over the step (the inputs of a co-simulation step are constant over it), as a CasADi
Function whose arguments are t, h and every Float64 variable of the unit in declaration order; the
unit takes `internal_steps` such steps per communication step. `start_function(plant)` gives the
states' start values from the parameters (a start may be a parameter expression).

Bad input is one line: a Modelica syntax error names file:line:column, a construct rumoca cannot
export as an explicit ODE is named (an algebraic variable, `when`, an initial equation, …).
"""

import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from homeo.errors import HomeoError

# A compile that takes longer is stopped and refused (the shipped plants compile in about a second).
RUMOCA_TIMEOUT = 120.0
# rumoca's compile time grows faster than N² with an array size N (N = 100: 2 s, N = 1000: 3 minutes,
# N = 4000: a segfault), so an Integer parameter set at build is at most this.
MAX_INTEGER_PARAMETER = 256
_ROOT = Path(__file__).resolve().parents[1]

# rumoca's names of what its casadi-ode target refuses → what the Modelica author wrote
UNSUPPORTED = {
    "residual_equations": "an algebraic variable or output (an equation that is not der(x) = …; "
    "outputs must be states)",
    "events": "an event (`when`, `sample()`, `pre()`, or a discrete variable)",
    "initialization": "an `initial equation` section",
    "dynamic_derivative_subscripts": "a `for` loop over a range other than 1:N around der() "
    "(write the loop over 1:N, or the equations one by one)",
    "TensorLoad": "an array-valued equation or an array index that is not a loop variable "
    "(write der(x[i]) = … in a `for i in 1:N` loop)",
    "FunctionConditional": "an `if` expression inside a `for` loop",
}
# Names the plant unit declares itself; a Modelica variable may not take them.
RESERVED = ("internal_steps", "time")


@dataclass(frozen=True)
class PlantVariable:
    """One Modelica variable of the plant: `kind` is 'state', 'input' or 'parameter'.

    `indices`: the positions of its elements in rumoca's x, u or p vectors (row-major for
    arrays); `start`: the numeric start value per element (the parameters' defaults applied);
    `start_expr`: the start of each element as a CasADi expression of the parameters (states only).
    """

    name: str
    kind: str
    shape: tuple
    indices: tuple
    output: bool
    unit: str
    description: str
    start: tuple
    low: float | None = None
    high: float | None = None
    start_expr: tuple = ()
    start_depends_on_parameters: bool = False


@dataclass(frozen=True)
class Export:
    """What homeo uses of rumoca's CasADi export (`rumoca.SolveExport`), brought back from the child
    process: the names and defaults of states, inputs and parameters, and `rhs(t, x, u, p) → ẋ`."""

    name: str
    rhs: object
    state_names: list
    input_names: list
    parameter_names: list
    default_states: list
    default_parameters: list

    @property
    def n_states(self):
        return len(self.state_names)

    @property
    def n_inputs(self):
        return len(self.input_names)

    @property
    def n_parameters(self):
        return len(self.parameter_names)


@dataclass
class Plant:
    """A compiled Modelica plant: name, description, variables, rumoca's CasADi export (an `Export`)."""

    name: str
    description: str
    where: str
    variables: list
    export: object = field(repr=False)
    structural: dict = field(default_factory=dict)
    parameter_symbols: dict = field(default_factory=dict, repr=False)

    def of_kind(self, kind):
        return [v for v in self.variables if v.kind == kind]

    @property
    def rhs(self):
        """rumoca's `rhs(t, x, u, p) → ẋ` (CasADi)."""
        return self.export.rhs


# ---------------------------------------------------------------------------------------------
# Errors as one line
# ---------------------------------------------------------------------------------------------


def _syntax_error(source, where, filename):
    """The first syntax error of `source` (given to rumoca as `filename`) as 'where:line:column:
    message', or None."""
    import rumoca

    for d in rumoca.validate_source(source, filename=filename):
        if d.level != "error":
            continue
        text = d.message
        at = re.search(r"\[([^\]\n]+):(\d+):(\d+)\]", text)
        what = re.search(r"×\s*(.+)", text)
        hint = re.search(r"help:\s*(.+)", text)
        place = f"{where}:{at[2]}:{at[3]}" if at else f"{where}:{d.line}:{d.column}"
        message = what[1].strip() if what else text.strip().splitlines()[0]
        if hint:
            message += f" ({hint[1].strip()})"
        return f"{place}: Modelica syntax error: {message}"
    return None


def _unsupported(error, where, model):
    """A one-line message for what rumoca's casadi-ode target refused."""
    text = str(error)
    for key, what in UNSUPPORTED.items():
        if key in text:
            return (
                f"{where}: model {model}: cannot be exported as an explicit ODE: {what} "
                f"[rumoca: unsupported-feature {key}]"
            )
    first = text.strip().splitlines()[0] if text.strip() else type(error).__name__
    return f"{where}: model {model}: cannot be exported as an explicit ODE: {first}"


def _compile_error(error, where):
    lines = [s.strip() for s in str(error).strip().splitlines() if s.strip()]
    detail = lines[0] if lines else type(error).__name__
    return f"{where}: Modelica: {detail}"


# ---------------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------------


def _model_names(source):
    return re.findall(r"^\s*(?:partial\s+)?model\s+([A-Za-z_]\w*)", source, flags=re.M)


def _compile(source, where, model, overrides, filename):
    """rumoca Model and its CasADi export, or a one-line HomeoError naming `where` (rumoca is given
    the private copy `filename`). Runs in the child process (`_child`)."""
    import rumoca

    error = _syntax_error(source, where, filename)
    if error:
        raise HomeoError(error)
    try:
        m = rumoca.Session().loads(source, model=model, filename=filename)
        _check_parameters(m, where, model, overrides)
        if overrides:
            m = rumoca.Session().loads(
                _with_modifiers(source, model, overrides), model=_WRAPPER + model, filename=filename
            )
    except HomeoError:
        raise
    except Exception as e:  # rumoca.CompileError and friends, and its Rust panics
        raise HomeoError(_compile_error(e, where).replace(filename, where)) from None
    try:
        export = m.to_casadi()
    except Exception as e:
        raise HomeoError(_unsupported(e, where, model).replace(filename, where)) from None
    return m, export


def _check_parameters(m, where, model, overrides):
    """Refuse parameters homeo cannot declare (String, Boolean, enumerations: a plant's parameters
    are Real, or Integer array sizes fixed at build) and `overrides` that name no parameter, set an
    Integer to a fraction or above `MAX_INTEGER_PARAMETER`, or are not finite."""
    types = m.to_dict("flat").get("variable_type_names", {})
    for name in m.parameters.names:
        kind = types.get(name)
        if kind not in ("Real", "Integer"):
            raise HomeoError(
                f"{where}: model {model}: parameter {name!r} is a {kind}; expected Real (a tunable "
                "parameter) or Integer (an array size, fixed at build)"
            )
    unknown = sorted(set(overrides) - set(m.parameters.names))
    if unknown:
        raise HomeoError(
            f"{where}: model {model} has no parameter {unknown[0]!r}; "
            f"expected one of {', '.join(m.parameters.names) or '(none)'}"
        )
    for name, value in overrides.items():
        value = float(value)
        if not math.isfinite(value):
            raise HomeoError(f"{where}: --set {name}={value}: expected a finite number")
        if types.get(name) == "Integer" and not value.is_integer():
            raise HomeoError(
                f"{where}: --set {name}={value!r}: {name} is an Integer parameter; expected a whole number"
            )
        if types.get(name) == "Integer" and abs(value) > MAX_INTEGER_PARAMETER:
            raise HomeoError(
                f"{where}: --set {name}={int(value)}: Integer parameters (array sizes) are at most "
                f"{MAX_INTEGER_PARAMETER} in magnitude (rumoca's compile time grows faster than N²: "
                "N = 1000 takes minutes)"
            )


_WRAPPER = "HomeoModified_"


def _with_modifiers(source, model, overrides):
    """The source plus a model that extends `model` with the parameter values `overrides`
    (rumoca recompiles a model loaded from source text only this way)."""
    values = ", ".join(
        f"{k} = {int(v) if float(v).is_integer() else repr(float(v))}" for k, v in overrides.items()
    )
    return f"{source}\n\nmodel {_WRAPPER}{model}\n  extends {model}({values});\nend {_WRAPPER}{model};\n"


def _group(names):
    """rumoca's scalar names ('q[1]', 'q[2]', 'x') → {base name: [(index tuple, position)]}."""
    groups = {}
    for pos, name in enumerate(names):
        m = re.fullmatch(r"([A-Za-z_][\w.]*)(?:\[([\d,\s]+)\])?", name)
        if m is None:
            raise HomeoError(f"unexpected variable name {name!r} from rumoca")
        index = tuple(int(i) for i in m[2].split(",")) if m[2] else ()
        groups.setdefault(m[1], []).append((index, pos))
    return groups


def _shape_and_order(name, members, where):
    """(shape, positions in row-major order) of an array's elements, checking they are complete."""
    if members == [((), members[0][1])]:
        return (), (members[0][1],)
    dims = tuple(max(ix[d] for ix, _ in members) for d in range(len(members[0][0])))
    if len(dims) > 2:
        raise HomeoError(f"{where}: {name}: arrays of more than 2 dimensions are not supported")
    by_index = dict(members)
    if len(by_index) != len(members) or len(members) != (dims[0] * (dims[1] if len(dims) > 1 else 1)):
        raise HomeoError(f"{where}: {name}: the elements rumoca exported do not form a full array")
    if len(dims) == 1:
        order = [by_index[(i,)] for i in range(1, dims[0] + 1)]
    else:
        order = [by_index[(i, j)] for i in range(1, dims[0] + 1) for j in range(1, dims[1] + 1)]
    return dims, tuple(order)


def _is_output(flat_var):
    causality = flat_var.get("causality")
    return isinstance(causality, dict) and "Output" in causality


def _bound(value):
    return None if value is None else float(value)


def _literal_range(flat_var, key):
    """A min/max given as a plain (possibly negated) number, else None."""
    expr = flat_var.get(key)
    try:
        return float(_constant(expr))
    except (TypeError, ValueError, KeyError):
        return None


def _constant(expr):
    """The number of a literal expression (Literal, or unary minus of one); raises otherwise."""
    if "Literal" in expr:
        (value,) = expr["Literal"]["value"].values()
        return float(value)
    if "Unary" in expr and expr["Unary"]["op"] in ("Minus", "Plus"):
        sign = -1.0 if expr["Unary"]["op"] == "Minus" else 1.0
        return sign * _constant(expr["Unary"]["rhs"])
    raise ValueError("not a literal")


_BINARY = {
    "Add": lambda a, b: a + b,
    "Sub": lambda a, b: a - b,
    "Mul": lambda a, b: a * b,
    "Div": lambda a, b: a / b,
    "Exp": lambda a, b: a**b,
}


def _expression(expr, params, where):
    """A start expression of rumoca's flat form as CasADi (literals, parameters, + − * / ^)."""
    if "Literal" in expr:
        (value,) = expr["Literal"]["value"].values()
        return float(value)
    if "VarRef" in expr:
        ref = expr["VarRef"]
        name = ref["name"]["name"]
        if ref.get("subscripts") or name not in params:
            raise HomeoError(f"{where}: a start value refers to {name!r}; expected parameters only")
        return params[name]
    if "Unary" in expr:
        rhs = _expression(expr["Unary"]["rhs"], params, where)
        return -rhs if expr["Unary"]["op"] == "Minus" else rhs
    if "Binary" in expr and expr["Binary"]["op"] in _BINARY:
        b = expr["Binary"]
        return _BINARY[b["op"]](_expression(b["lhs"], params, where), _expression(b["rhs"], params, where))
    raise HomeoError(
        f"{where}: a start value uses {next(iter(expr))}; expected numbers, parameters and + − * / ^"
    )


def _start_expressions(flat_var, count, params, defaults, where):
    """Per element: the start as a CasADi expression of the parameters (or the numeric default)."""
    expr = flat_var.get("start")
    if expr is None or "VarRef" not in json.dumps(expr):
        return tuple(defaults), False  # a number (rumoca evaluated it)
    if "Array" in expr:
        elements = expr["Array"]["elements"]
        if len(elements) != count:
            raise HomeoError(f"{where}: start: {len(elements)} values for {count} elements")
        return tuple(_expression(e, params, where) for e in elements), True
    value = _expression(expr, params, where)
    return (value,) * count, True


def load_plant(path=None, source=None, model=None, overrides=None, timeout=RUMOCA_TIMEOUT):
    """Compile the Modelica model `model` of the file `path` (or of `source` text) into a `Plant`.

    `model` defaults to the file's stem, or to the only model of the source. `overrides`
    ({parameter: value}) recompiles with other parameter values (e.g. an array size N). Only this
    text is compiled, by rumoca in a child process stopped after `timeout` seconds.
    """
    import casadi as ca

    if source is None:
        where = str(path)
        source = _read_source(Path(path))
    else:
        where = str(path) if path is not None else "<modelica source>"
    names = _model_names(source)
    if model is None:
        stem = Path(where).stem
        model = stem if stem in names else (names[0] if len(names) == 1 else None)
        if model is None:
            raise HomeoError(
                f"{where}: expected one model (or --model NAME); found {', '.join(names) or 'none'}"
            )
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,200}", model):
        raise HomeoError(f"{where}: model {model!r}: expected a Modelica class name")
    compiled = _compile_isolated(source, where, model, dict(overrides or {}), timeout)
    export = Export(rhs=ca.Function.deserialize(compiled["rhs"]), **compiled["export"])
    flat = compiled["variables"]
    types = compiled["variable_type_names"]

    def info(name):
        return flat.get(name, {})

    structural = _integer_parameters(types, export)
    p_sym = {n: ca.SX.sym(n) for n in export.parameter_names}
    for n in structural:
        p_sym[n] = float(export.default_parameters[export.parameter_names.index(n)])
    variables = []
    kinds = (
        ("state", export.state_names, export.default_states),
        ("input", export.input_names, [None] * export.n_inputs),
        ("parameter", export.parameter_names, export.default_parameters),
    )
    for kind, scalar_names, defaults in kinds:
        for base, members in _group(scalar_names).items():
            if base in RESERVED:
                raise HomeoError(f"{where}: {base}: a name the plant unit uses itself; rename the variable")
            if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", base):
                raise HomeoError(
                    f"{where}: {base}: expected a plain Modelica identifier at the top level "
                    "(a component's variable such as a.b cannot be an FMU port)"
                )
            shape, order = _shape_and_order(base, members, where)
            fv = info(base)
            if kind == "parameter" and base in structural:
                continue
            start = tuple(float(defaults[i]) if defaults[i] is not None else 0.0 for i in order)
            if kind == "input":
                start = tuple(_literal_range(fv, "start") or 0.0 for _ in order)
            expr, depends = (), False
            if kind == "state":
                expr, depends = _start_expressions(fv, len(order), p_sym, start, f"{where}: {base}")
            variables.append(
                PlantVariable(
                    name=base,
                    kind=kind,
                    shape=shape,
                    indices=order,
                    output=kind == "state" and _is_output(fv),
                    unit=fv.get("unit") or "",
                    description=fv.get("description") or "",
                    start=start,
                    low=_literal_range(fv, "min"),
                    high=_literal_range(fv, "max"),
                    start_expr=expr,
                    start_depends_on_parameters=depends,
                )
            )
    description = (compiled["model_description"] or "").strip()
    fixed = {n: p_sym[n] for n in structural}
    return Plant(model, description, where, _declaration_order(variables), export, fixed, p_sym)


def _integer_parameters(types, export):
    """Names of the Integer parameters (structural: array sizes, loop bounds), fixed at build;
    `types` maps names to rumoca's type names."""
    return {n for n in export.parameter_names if types.get(n) == "Integer"}


MAX_SOURCE_BYTES = 16 << 20


def _read_source(path):
    """The text of the Modelica file `path`, refusing a missing file, a folder, a FIFO or device,
    a file above `MAX_SOURCE_BYTES` and text that is not UTF-8, in one line."""
    where = str(path)
    if not path.exists():
        raise HomeoError(f"{where}: Modelica file not found")
    if not path.is_file():
        raise HomeoError(f"{where}: not a regular file; expected a Modelica (.mo) text file")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SOURCE_BYTES + 1)
    except OSError as e:
        raise HomeoError(f"{where}: cannot read the Modelica file ({e.strerror or e})") from None
    if len(data) > MAX_SOURCE_BYTES:
        raise HomeoError(f"{where}: larger than {MAX_SOURCE_BYTES} bytes; expected one Modelica model")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise HomeoError(
            f"{where}: cannot read the Modelica file (byte {e.start} is not UTF-8); expected UTF-8 text"
        ) from None


# ---------------------------------------------------------------------------------------------
# rumoca in a child process, in a private folder
# ---------------------------------------------------------------------------------------------


def _compile_isolated(source, where, model, overrides, timeout):
    """rumoca's compile of `source` as a dict (see `_child`), run by a child process in a private
    temporary folder that holds only this text as `<model>.mo`, without MODELICAPATH: rumoca reads
    no other file, and its crash, hang or panic is a one-line HomeoError naming `where`."""
    env = {k: v for k, v in os.environ.items() if k != "MODELICAPATH" and not k.startswith("RUMOCA")}
    env["PYTHONPATH"] = os.pathsep.join([str(_ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    with tempfile.TemporaryDirectory(prefix="homeo-modelica-") as tmp:
        folder = Path(tmp) / "model"  # this folder holds the model file and nothing else
        folder.mkdir()
        filename = folder / f"{model}.mo"
        filename.write_text(source, encoding="utf-8")
        request, result = Path(tmp) / "request.json", Path(tmp) / "result.json"
        request.write_text(
            json.dumps(
                {
                    "source": str(filename),
                    "where": where,
                    "model": model,
                    "overrides": overrides,
                    "result": str(result),
                }
            )
        )
        try:
            r = subprocess.run(
                [sys.executable, "-m", "homeo.modelica", str(request)],
                cwd=folder,
                env=env,
                capture_output=True,
                text=True,
                errors="replace",
                timeout=timeout,
            )
        except subprocess.TimeoutExpired:
            raise HomeoError(
                f"{where}: rumoca did not finish compiling model {model} within {timeout:g} s; stopped "
                f"(an array size above {MAX_INTEGER_PARAMETER} or a very large model?)"
            ) from None
        if r.returncode == 0 and result.exists():
            out = json.loads(result.read_text())
            if "error" in out:
                raise HomeoError(out["error"])
            return out
        raise HomeoError(_crash_message(where, model, r))


def _crash_message(where, model, r):
    """One line for a child that died: the signal, or the exit status and its last line of stderr."""
    if r.returncode < 0:
        try:
            name = signal.Signals(-r.returncode).name
        except ValueError:
            name = f"signal {-r.returncode}"
        return (
            f"{where}: rumoca crashed ({name}) compiling model {model}; refused (a deeply nested "
            "expression, such as thousands of nested parentheses, can overflow its stack)"
        )
    last = [ln.strip() for ln in r.stderr.splitlines() if ln.strip()]
    detail = f": {last[-1][:300]}" if last else ""
    return f"{where}: rumoca failed compiling model {model} (exit status {r.returncode}){detail}"


def _child(request_path):
    """`python -m homeo.modelica REQUEST.json`: compile the request's file (in the current folder)
    and write the result file: {"error": one line} or the export as JSON (the rhs serialized by
    CasADi; the flat model's variables, type names and description)."""
    request = json.loads(Path(request_path).read_text())
    where, filename = request["where"], request["source"]
    source = Path(filename).read_text(encoding="utf-8")
    try:
        m, export = _compile(source, where, request["model"], request["overrides"], filename)
        flat = m.to_dict("flat")
        out = {
            "rhs": export.rhs.serialize(),
            "export": {
                "name": export.name,
                "state_names": list(export.state_names),
                "input_names": list(export.input_names),
                "parameter_names": list(export.parameter_names),
                "default_states": list(export.default_states),
                "default_parameters": list(export.default_parameters),
            },
            "variables": flat["variables"],
            "variable_type_names": flat.get("variable_type_names", {}),
            "model_description": flat.get("model_description"),
        }
    except HomeoError as e:
        out = {"error": str(e).replace(filename, where)}
    Path(request["result"]).write_text(json.dumps(out))


def _declaration_order(variables):
    """The unit's order: output states (the sensors), inputs (the motors), parameters, other states."""

    def rank(v):
        return {"state": 0 if v.output else 3, "input": 1, "parameter": 2}[v.kind]

    return sorted(variables, key=rank)  # stable: Modelica order within each group


# ---------------------------------------------------------------------------------------------
# The integrator
# ---------------------------------------------------------------------------------------------


def _assemble(plant, values, kind, size):
    """rumoca's vector (x, u or p) from per-variable CasADi values {name: column}."""
    import casadi as ca

    out = [None] * size
    for v in plant.of_kind(kind):
        for k, i in enumerate(v.indices):
            out[i] = values[v.name][k]
    if kind == "parameter":
        names = plant.export.parameter_names
        for n, value in plant.structural.items():
            out[names.index(n)] = value
    return ca.vertcat(*out) if size else ca.SX(0, 1)


def _split(plant, vector, kind):
    """The inverse of `_assemble`: {name: column} of rumoca's vector."""
    import casadi as ca

    return {v.name: ca.vertcat(*[vector[i] for i in v.indices]) for v in plant.of_kind(kind)}


def rk4_function(plant, name="plant_rk4"):
    """One RK4 step of size h as a CasADi Function.

    Arguments: t, h, then every variable of the plant in declaration order (states, inputs,
    parameters, each a column of its element count); results: every state's value at t + h, in
    the same order. Inputs are held constant over the step.
    """
    import casadi as ca

    t, h = ca.SX.sym("t"), ca.SX.sym("h")
    sym = {v.name: ca.SX.sym(v.name, len(v.indices)) for v in plant.variables}
    ex = plant.export
    x = _assemble(plant, sym, "state", ex.n_states)
    u = _assemble(plant, sym, "input", ex.n_inputs)
    p = _assemble(plant, sym, "parameter", ex.n_parameters)

    def f(tt, xx):
        return plant.rhs(tt, xx, u, p)

    k1 = f(t, x)
    k2 = f(t + h / 2, x + h / 2 * k1)
    k3 = f(t + h / 2, x + h / 2 * k2)
    k4 = f(t + h, x + h * k3)
    x_next = _split(plant, x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), "state")
    states = [v.name for v in plant.variables if v.kind == "state"]
    return ca.Function(
        name,
        [t, h, *[sym[v.name] for v in plant.variables]],
        [x_next[n] for n in states],
        ["t", "h", *[v.name for v in plant.variables]],
        [f"{n}_next" for n in states],
    )


def start_function(plant, name="plant_start"):
    """The states' start values from the parameters, as a CasADi Function.

    Arguments: every parameter in declaration order; results: every state, in declaration order.
    """
    import casadi as ca

    params = plant.of_kind("parameter")
    sym = {v.name: ca.SX.sym(v.name, len(v.indices)) for v in params}
    scalar = {v.name: sym[v.name][0] for v in params if not v.shape}
    states = [v for v in plant.variables if v.kind == "state"]
    results = []
    for v in states:
        column = [_substitute(e, plant.parameter_symbols, scalar) for e in v.start_expr]
        results.append(ca.vertcat(*column))
    return ca.Function(
        name,
        [sym[v.name] for v in params],
        results,
        [v.name for v in params],
        [f"{v.name}_start" for v in states],
    )


def _substitute(expr, originals, replacements):
    """A start expression written in the load-time parameter symbols, in the function's symbols."""
    import casadi as ca

    if isinstance(expr, (int, float)):
        return ca.SX(float(expr))
    names = [n for n in replacements if isinstance(originals.get(n), ca.SX)]
    return ca.substitute(
        expr, ca.vertcat(*[originals[n] for n in names]), ca.vertcat(*[replacements[n] for n in names])
    )


def integrate(plant, steps, h, internal_steps, inputs=None, parameters=None, t0=0.0):
    """Numpy reference of the unit: `steps` communication steps of `internal_steps` RK4 steps.

    `inputs`: {name: array (steps × elements)} held over each step (default: start values);
    `parameters`: {name: value} (default: the Modelica defaults). Returns {state name: array
    (steps + 1) × elements}, row 0 the start.
    """
    import numpy as np

    step = rk4_function(plant)
    start = start_function(plant)
    params = {v.name: np.array(v.start, dtype=float) for v in plant.of_kind("parameter")}
    for k, value in (parameters or {}).items():
        params[k] = np.broadcast_to(np.asarray(value, dtype=float), params[k].shape).copy()
    states = [v for v in plant.variables if v.kind == "state"]
    x0 = start(*[params[v.name] for v in plant.of_kind("parameter")])
    x0 = [x0] if len(states) == 1 else x0
    x = {v.name: np.array(x0[i], dtype=float).ravel() for i, v in enumerate(states)}
    out = {v.name: [x[v.name].copy()] for v in states}
    sub = h / internal_steps
    for k in range(steps):
        u = {v.name: _row(inputs, v, k) for v in plant.of_kind("input")}
        for i in range(internal_steps):
            t = t0 + k * h + i * sub
            args = [{"state": x, "input": u, "parameter": params}[v.kind][v.name] for v in plant.variables]
            res = step(t, sub, *args)
            res = [res] if len(states) == 1 else res
            x = {v.name: np.array(res[j], dtype=float).ravel() for j, v in enumerate(states)}
        for v in states:
            out[v.name].append(x[v.name].copy())
    return {n: np.array(rows) for n, rows in out.items()}


def _row(inputs, v, k):
    """The values of input `v` over communication step k (its start values when not given)."""
    import numpy as np

    given = (inputs or {}).get(v.name)
    if given is None:
        return np.array(v.start, dtype=float)
    return np.asarray(given, dtype=float).reshape(-1, len(v.indices))[k]


if __name__ == "__main__":
    from homeo.modelica import _child as child  # the module by its name: its classes, not __main__'s

    child(sys.argv[1])
