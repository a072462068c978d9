"""A Modelica plant as an FMI co-simulation unit (the world a controller acts in).

The plant's variables keep their Modelica names, units, descriptions and start values: states
declared `output` are the unit's outputs (the sensors x of the port convention, in Modelica order),
the other states its locals, `input`s its inputs (the motors y), `parameter Real`s its tunable
parameters. One more parameter, `internal_steps`, sets how many RK4 steps of size h/internal_steps
the unit takes per communication step of size h (the step size is doStep's h, whatever it is).

The model file `fmus/modelica_plant/model.c` is the same for every plant: it calls the CasADi
functions `plant_rk4` and `plant_start` (homeo.modelica), which the builder code-generates.
"""

from pathlib import Path

from homeo.fmu.variables import Unit, Variable

PLANTS = Path(__file__).resolve().parents[2] / "fmus" / "plants"
DEFAULT_INTERNAL_STEPS = 10


def _variable(v):
    """The unit variable of a plant variable."""
    shape = v.shape
    starts = set(v.start)
    if v.kind == "parameter":
        causality, variability = "parameter", "tunable"
    elif v.kind == "input":
        causality, variability = "input", "continuous"
    else:
        causality, variability = ("output" if v.output else "local"), "continuous"
    description = v.description or f"Modelica {v.kind} {v.name}"
    start = None
    if v.kind != "state" or not v.start_depends_on_parameters:
        if len(starts) != 1:  # the declaration takes one start value per variable
            start = None if v.kind == "state" else float(v.start[0])
            description += f" (starts at {', '.join(f'{s:g}' for s in v.start)})"
        else:
            start = float(v.start[0])
    if v.kind == "state" and v.start_depends_on_parameters:
        description += " (start value from the parameters)"
    low = v.low if v.low is not None else float("-inf")
    high = v.high if v.high is not None else float("inf")
    if start is not None and v.kind != "state" and not (low <= start <= high):
        start = min(max(start, low), high)
    return Variable(
        v.name,
        causality,
        variability,
        description,
        shape=shape,
        start=start,
        equation="Modelica source" if v.kind != "state" else "der(" + v.name + ") = f(t, x, u, p), RK4",
        low=low if v.kind != "state" else float("-inf"),
        high=high if v.kind != "state" else float("inf"),
        unit=v.unit,
        state=v.kind == "state",
    )


def declare(plant, internal_steps=DEFAULT_INTERNAL_STEPS, step_size=0.02):
    """The unit of a `homeo.modelica.Plant`; `step_size` is the default experiment's step."""
    from homeo.modelica import rk4_function, start_function

    variables = [_variable(v) for v in plant.variables]
    steps = Variable(
        "internal_steps",
        "parameter",
        "tunable",
        "RK4 steps per communication step (each of size h / internal_steps)",
        start=int(internal_steps),
        type="Int32",
        low=1,
        high=100000,
        equation="x⁺ = RK4(x, h / internal_steps), internal_steps times",
    )
    # The parameters first among the parameters; internal_steps after them, before the local states.
    last_param = max((i for i, v in enumerate(variables) if v.causality == "parameter"), default=None)
    if last_param is None:
        last_param = max(i for i, v in enumerate(variables) if v.causality in ("output", "input"))
    variables.insert(last_param + 1, steps)
    n_states = sum(len(v.indices) for v in plant.of_kind("state"))
    description = plant.description or f"Modelica model {plant.name}"
    return Unit(
        name=plant.name,
        model="modelica_plant",
        description=f"{description} (Modelica plant, RK4)",
        variables=tuple(variables),
        sizes={"states": n_states, "step_with_time": 1},
        functions=(lambda: rk4_function(plant), lambda: start_function(plant)),
        step_size=step_size,
        step_rule="any",  # the plant integrates over whatever h doStep is given
    )


def declare_file(path, model=None, internal_steps=DEFAULT_INTERNAL_STEPS, step_size=0.02, overrides=None):
    """The unit of the Modelica model in `path` (see homeo.modelica.load_plant)."""
    from homeo.modelica import load_plant

    return declare(load_plant(path, model=model, overrides=overrides), internal_steps, step_size)


def shipped():
    """The plants of fmus/plants/, each as a unit."""
    return [declare_file(p) for p in sorted(PLANTS.glob("*.mo"))]


def build_modelica(
    path,
    model=None,
    internal_steps=DEFAULT_INTERNAL_STEPS,
    step_size=0.02,
    overrides=None,
    dist=None,
    build=None,
    force=False,
    versions=(2, 3),
):
    """`homeo fmu build --modelica path`: the FMI 2.0 and 3.0 FMUs of a Modelica plant.

    Everything is checked (the Modelica source, what rumoca can export, the unit declaration)
    before anything is written; returns the `homeo.fmu.build.Built` of each FMU. With `dist` (the
    command's `--out`) every file goes below it: the FMUs in dist/fmi2, dist/fmi3, the incremental
    build stamps in dist/.build unless `build` says otherwise; without, fmus/dist and fmus/build.
    """
    from homeo.fmu import build as builder

    unit = declare_file(
        path, model=model, internal_steps=internal_steps, step_size=step_size, overrides=overrides
    )
    if dist is None:
        dist, build = builder.DIST, builder.BUILD if build is None else build
    elif build is None:
        build = Path(dist) / ".build"
    return [builder.build_unit(unit, v, dist, build, force) for v in versions]


def build_shipped(dist=None, build=None, force=False):
    """Build the plants of fmus/plants/ (what `homeo fmu build` does besides the controllers)."""
    from homeo.fmu import build as builder

    dist = builder.DIST if dist is None else dist
    build = builder.BUILD if build is None else build
    return builder.build_all(shipped(), dist=dist, build=build, force=force)
