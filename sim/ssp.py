"""An environment as an SSP file (System Structure and Parameterization 1.0) that other masters run.

`export_ssp(config, out)` writes `out` (a zip): `SystemStructure.ssd` and the FMUs under
`resources/` — the world as component `world` (the hexapod world FMU, sim.hexapod_fmu, or a
`[world]` plant FMU), every unit as a component of its name, one connection per signal (world
sensor i → unit x[i], controller y[j] → world motor j, world r → unit r when both have it,
controller y → an observer's y inputs) — and `resources/homeo/environment.toml`, the resolved
environment it came from (what `homeo ssp run --tool homeo` runs).

Where other masters find what homeo sets:
- the parameters: per component, in the component's own `ParameterBindings` (libcosim applies
  those, not system-level ones; FMPy's `simulate_ssp` applies none by itself, so `simulate_in_fmpy`
  passes them as its parameter set) — the environment's values, the units' seeds, and for the
  hexapod its robot.*, physics.* keys, sensor noise, root seed and reward;
- the step size and stop time: `DefaultExperiment` (startTime, stopTime = duration) with the Open
  Simulation Platform's fixed-step annotation `baseStepSize` (libcosim reads it; FMPy reads neither,
  so `simulate_in_fmpy` passes them);
- the sensor noise: the hexapod world FMU draws it itself from the root seed; a plant FMU, whose
  noise homeo's master adds, goes into the SSP wrapped in `NoisyWorld` (sim.noisy_world), which adds
  the same noise from the same seed: the SSP carries it either way;
- the coupling: SSP says nothing of when values are exchanged. Both FMPy's `simulate_ssp` and
  libcosim's fixed-step algorithm step every component with the values of the last communication
  point (Jacobi): homeo's master does the same with `world.coupling = "jacobi"`.

`simulate_in_fmpy(path)` runs the file in FMPy's `simulate_ssp`; `sim.ssp_run` runs it in libcosim
or homeo and compares.
"""

import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

from homeo.errors import HomeoError

NS = (
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
    'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"'
)
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
ENVIRONMENT = "resources/homeo/environment.toml"


@dataclass
class Component:
    """One element of the system: its name, its FMU file, FMPy's modelDescription, the parameter
    values homeo sets (name → value) and its role ('world', 'controller', 'observer')."""

    name: str
    path: Path
    md: object
    parameters: dict = field(default_factory=dict)
    role: str = "world"

    @property
    def source(self):
        return f"resources/{self.name}.fmu"


def _type_element(md_type):
    return {"Integer": "ssc:Integer", "Boolean": "ssc:Boolean"}.get(md_type, "ssc:Real")


def _parameter(name, value, md_type):
    if md_type == "Boolean":
        return f'<ssv:Parameter name={quoteattr(name)}><ssv:Boolean value="{str(bool(value)).lower()}"/></ssv:Parameter>'
    if md_type in ("Integer", "Enumeration"):
        return f'<ssv:Parameter name={quoteattr(name)}><ssv:Integer value="{int(value)}"/></ssv:Parameter>'
    return f'<ssv:Parameter name={quoteattr(name)}><ssv:Real value="{float(value)!r}"/></ssv:Parameter>'


def _component(c):
    """The ssd:Component of `c`: its connectors (every input and output) and its parameter set."""
    types = {v.name: v.type for v in c.md.modelVariables}
    lines = [
        f"      <ssd:Component name={quoteattr(c.name)} source={quoteattr(c.source)} "
        'type="application/x-fmu-sharedlibrary">',
        "        <ssd:Connectors>",
    ]
    for v in c.md.modelVariables:
        if v.causality in ("input", "output"):
            lines.append(
                f'          <ssd:Connector name={quoteattr(v.name)} kind="{v.causality}">'
                f"<{_type_element(v.type)}/></ssd:Connector>"
            )
    lines.append("        </ssd:Connectors>")
    if c.parameters:
        lines += [
            "        <ssd:ParameterBindings>",
            "          <ssd:ParameterBinding>",
            "            <ssd:ParameterValues>",
            f'              <ssv:ParameterSet version="1.0" name={quoteattr(c.name)}>',
            "                <ssv:Parameters>",
            *[f"                  {_parameter(k, v, types[k])}" for k, v in c.parameters.items()],
            "                </ssv:Parameters>",
            "              </ssv:ParameterSet>",
            "            </ssd:ParameterValues>",
            "          </ssd:ParameterBinding>",
            "        </ssd:ParameterBindings>",
        ]
    lines.append("      </ssd:Component>")
    return lines


def system_description(config, components, links, notes=()):
    """The SystemStructure.ssd text of `components` (world first) and `links` (start element,
    connector, end element, connector)."""
    name, h = config["name"], config["control_interval"]
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<ssd:SystemStructureDescription {NS} version="1.0" name={quoteattr(name)}>',
        f"  <ssd:System name={quoteattr(name)}>",
        "    <ssd:Elements>",
    ]
    for c in components:
        lines += _component(c)
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for a, ap, b, bp in links:
        lines.append(
            f'      <ssd:Connection startElement="{a}" startConnector={quoteattr(ap)} '
            f'endElement="{b}" endConnector={quoteattr(bp)}/>'
        )
    lines += [
        "    </ssd:Connections>",
        "  </ssd:System>",
        f'  <ssd:DefaultExperiment startTime="0" stopTime="{float(config["duration"])!r}">',
        "    <ssd:Annotations>",
        '      <ssc:Annotation type="com.opensimulationplatform">',
        f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{float(h)!r}"/></osp:Algorithm>',
        "      </ssc:Annotation>",
        "    </ssd:Annotations>",
        "  </ssd:DefaultExperiment>",
        "  <ssd:Annotations>",
        '    <ssc:Annotation type="org.homeo.environment">',
        '      <homeo:Environment xmlns:homeo="https://homeo.invalid/ssp" '
        f'stepSize="{float(h)!r}" coupling="jacobi" notes={quoteattr("; ".join(notes))}/>',
        "    </ssc:Annotation>",
        "  </ssd:Annotations>",
        "</ssd:SystemStructureDescription>",
    ]
    return "\n".join(lines) + "\n"


def _port_names(md, base, causality):
    """FMI 2.0 element names of port `base` (x → x[1], x[2], …) of `causality`, in order."""
    return [
        v.name
        for v in md.modelVariables
        if v.causality == causality and (v.name == base or v.name.startswith(base + "["))
    ]


def connections(world, sensors, motors, reward, units):
    """(start element, connector, end element, connector) for every signal of the closed loop:
    `sensors`, `motors` and `reward` (or None) are the world's connector names."""
    out = []
    for unit in units:
        xs = _port_names(unit.md, "x", "input")
        if len(xs) != len(sensors):
            raise HomeoError(
                f"units.{unit.name}: {len(xs)} inputs x, the world has {len(sensors)} sensors; "
                "an SSP connects them one to one"
            )
        out += [(world.name, s, unit.name, x) for s, x in zip(sensors, xs, strict=True)]
        if reward is not None and _port_names(unit.md, "r", "input"):
            out.append((world.name, reward, unit.name, "r"))
        if unit.role == "controller":
            ys = _port_names(unit.md, "y", "output")
            out += [(unit.name, y, world.name, m) for y, m in zip(ys, motors, strict=True)]
    controller = next((u for u in units if u.role == "controller"), None)
    for unit in units:
        if unit.role == "observer" and controller is not None:
            ins = _port_names(unit.md, "y", "input")
            outs = _port_names(controller.md, "y", "output")
            out += [(controller.name, a, unit.name, b) for a, b in zip(outs, ins, strict=False)]
    return out


def _hexapod_world(config, where):
    """The hexapod world FMU as the component `world` (built if missing), with the parameters of
    the environment's robot, physics, noise, root seed and task reward."""
    from fmpy import read_model_description

    from sim.hexapod_fmu import build_hexapod, is_hexapod_fmu, world_parameters

    path = Path(config["world"]["fmu"]) if "world" in config else build_hexapod().path
    if not is_hexapod_fmu(path):
        return None
    return Component("world", path, read_model_description(path), world_parameters(config, where))


def _noisy(world, config, folder):
    """The plant component `world` wrapped with homeo's sensor noise (sim.noisy_world), its
    parameters the plant's with sensor_noise = world.sensor_noise and seed = the root seed."""
    from fmpy import read_model_description

    from sim.noisy_world import noisy_world

    path = folder / "world.fmu"
    path.write_bytes(noisy_world(world.path))
    values = {**world.parameters, "sensor_noise": config["world"]["sensor_noise"], "seed": config["seed"]}
    return Component("world", path, read_model_description(str(path)), values)


def export_ssp(config, out, where="environment.toml"):
    """Write the SSP file `out` of a resolved environment (the hexapod, or `[world] fmu`); returns
    notes (lines saying what the file does not carry)."""
    from sim.config import to_toml
    from sim.run import component_seeds, load_units

    notes, units, plant = [], [], None
    tmp = tempfile.TemporaryDirectory(prefix="homeo-ssp-export-")
    try:
        world = _hexapod_world(config, where)
        if world is not None:
            sensors, motors, reward = (
                [f"x[{i}]" for i in range(1, 13)],
                [f"y[{i}]" for i in range(1, 13)],
                "r",
            )
        else:
            from sim.world import PlantWorld

            plant = PlantWorld(config["world"]["fmu"], config["world"]["parameters"], where=where)
            world = Component("world", plant.path, plant.md, dict(plant.parameters))
            sensors, motors = plant.sensor_names, plant.motor_names
            reward = plant.reward_var.name if plant.reward_var is not None else None
            if plant.fmi3:
                raise HomeoError(f"{where}: SSP export takes FMI 2.0 FMUs; {plant.path} is FMI 3.0")
            if config["world"]["sensor_noise"] > 0:
                world = _noisy(world, config, Path(tmp.name))
        _, seeds = component_seeds(config)
        units = load_units(config, seeds, where)
        components = [world]
        for unit, wiring in units:
            if unit.fmi3:
                raise HomeoError(f"{where}: SSP export takes FMI 2.0 FMUs; {unit.path} is FMI 3.0")
            if wiring != "direct":
                raise HomeoError(
                    f"{where}: units.{unit.name}.wiring: {wiring!r}; an SSP connects the world's ports to "
                    "the unit's one to one ('direct')"
                )
            components.append(Component(unit.name, unit.path, unit.md, dict(unit.parameters), unit.role))
        links = connections(world, sensors, motors, reward, components[1:])
        coupling = config["world"]["coupling"] if "world" in config else "gauss-seidel"
        if coupling != "jacobi":
            notes.append(
                f"homeo runs this environment with coupling {coupling}; SSP masters (FMPy, libcosim) "
                'exchange values as world.coupling = "jacobi" does (the world gets each command one step later)'
            )
        text = system_description(config, components, links, notes)
        entries = {"SystemStructure.ssd": text.encode(), ENVIRONMENT: to_toml(config).encode()}
        for c in components:
            entries[c.source] = Path(c.path).read_bytes()
    finally:
        for unit, _ in units:
            unit.close()
        if plant is not None:
            plant.close()
        tmp.cleanup()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w") as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, entries[name])
    return notes


def read_system(path):
    """(parameters, stop time, step size) of an SSP file: parameters as 'component.name' → value
    from every component's parameter bindings, the DefaultExperiment's stopTime and the fixed-step
    annotation's baseStepSize (None where absent)."""
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("SystemStructure.ssd"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as e:
        why = "no SystemStructure.ssd" if isinstance(e, KeyError) else f"{type(e).__name__}: {e}"
        raise HomeoError(f"{path}: not an SSP file homeo can read ({why})") from None
    values = {}
    for comp in root.iter(f"{SSD}Component"):
        for p in comp.iter(f"{SSV}Parameter"):
            (v,) = list(p)
            kind, text = v.tag[len(SSV) :], v.get("value")
            value = (text == "true") if kind == "Boolean" else int(text) if kind == "Integer" else float(text)
            values[f"{comp.get('name')}.{p.get('name')}"] = value
    ex = root.find(f"{SSD}DefaultExperiment")
    stop = float(ex.get("stopTime")) if ex is not None and ex.get("stopTime") else None
    algo = root.find(".//{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm")
    step = float(algo.get("baseStepSize")) if algo is not None else None
    return values, stop, step


@dataclass
class _Parameter:
    name: str
    value: object


@dataclass
class _ParameterSet:
    parameters: list


def simulate_in_fmpy(path, stop_time=None, step_size=None):
    """FMPy's `simulate_ssp` of the file, with its components' parameter bindings as the parameter
    set and (unless given) its DefaultExperiment's stop time and fixed-step size."""
    from fmpy.ssp.simulation import simulate_ssp

    values, stop, step = read_system(path)
    stop_time = stop if stop_time is None else stop_time
    step_size = step if step_size is None else step_size
    parameter_set = _ParameterSet([_Parameter(k, v) for k, v in values.items()])
    return simulate_ssp(str(path), stop_time=stop_time, step_size=step_size, parameter_set=parameter_set)
