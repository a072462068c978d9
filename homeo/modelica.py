"""Modelica plants read by rumoca and turned into CasADi: the explicit ODE ẋ = f(t, x, u, p) and the
fixed-step integrator that a plant unit runs once per communication step.

`load_plant(path)` (or `load_plant(source=text)`) compiles one Modelica model with rumoca
(`Session.loads`, from source text, so that no other `.mo` file of the folder is read) and returns a
`Plant`: its variables with their Modelica names, units, descriptions, start values and ranges, and
rumoca's CasADi right-hand side `rhs(t, x, u, p) → ẋ`.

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
import re
from dataclasses import dataclass, field
from pathlib import Path

from homeo.errors import HomeoError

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


@dataclass
class Plant:
    """A compiled Modelica plant: name, description, variables, rumoca's CasADi export."""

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


def _syntax_error(source, where):
    """The first syntax error of `source` as 'file:line:column: message', or None."""
    import rumoca

    for d in rumoca.validate_source(source, filename=where):
        if d.level != "error":
            continue
        text = d.message
        at = re.search(r"\[([^\]\n]+):(\d+):(\d+)\]", text)
        what = re.search(r"×\s*(.+)", text)
        hint = re.search(r"help:\s*(.+)", text)
        place = f"{at[1]}:{at[2]}:{at[3]}" if at else f"{where}:{d.line}:{d.column}"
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


def _compile(source, where, model, overrides):
    """rumoca Model and its CasADi export, or a one-line HomeoError."""
    import rumoca

    error = _syntax_error(source, where)
    if error:
        raise HomeoError(error)
    try:
        m = rumoca.Session().loads(source, model=model, filename=where)
        if overrides:
            unknown = sorted(set(overrides) - set(m.parameters.names))
            if unknown:
                raise HomeoError(
                    f"{where}: model {model} has no parameter {unknown[0]!r}; "
                    f"expected one of {', '.join(m.parameters.names) or '(none)'}"
                )
            m = rumoca.Session().loads(
                _with_modifiers(source, model, overrides), model=_WRAPPER + model, filename=where
            )
    except HomeoError:
        raise
    except Exception as e:  # rumoca.CompileError and friends, and its Rust panics
        raise HomeoError(_compile_error(e, where)) from None
    try:
        export = m.to_casadi()
    except Exception as e:
        raise HomeoError(_unsupported(e, where, model)) from None
    return m, export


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


def load_plant(path=None, source=None, model=None, overrides=None):
    """Compile the Modelica model `model` of the file `path` (or of `source` text) into a `Plant`.

    `model` defaults to the file's stem, or to the only model of the source. `overrides`
    ({parameter: value}) recompiles with other parameter values (e.g. an array size N).
    """
    import casadi as ca

    if source is None:
        path = Path(path)
        where = str(path)
        try:
            source = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise HomeoError(f"{where}: Modelica file not found") from None
        except (OSError, UnicodeDecodeError) as e:
            raise HomeoError(f"{where}: cannot read the Modelica file ({e})") from None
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
    m, export = _compile(source, where, model, overrides or {})
    flat = m.to_dict("flat")["variables"]

    def info(name):
        return flat.get(name, {})

    structural = _integer_parameters(m, export)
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
    description = (m.to_dict("flat").get("model_description") or "").strip()
    fixed = {n: p_sym[n] for n in structural}
    return Plant(model, description, where, _declaration_order(variables), export, fixed, p_sym)


def _integer_parameters(m, export):
    """Names of the Integer parameters (structural: array sizes, loop bounds), fixed at build."""
    types = m.to_dict("flat").get("variable_type_names", {})
    return {n for n in export.parameter_names if types.get(n) in ("Integer", "Boolean")}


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
