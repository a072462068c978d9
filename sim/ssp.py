"""An environment with a plant world as an SSP file (System Structure and Parameterization 1.0).

`export_ssp(config, out)` writes `out` (a zip): `SystemStructure.ssd` and the FMUs under
`resources/` — the plant as component `world`, every unit as a component of its name, one
connection per signal (world sensor i → unit x[i], controller y[j] → world motor j, world r → unit
r when both have it, controller y → an observer's y inputs) and the parameter values homeo sets
(the environment's, the units' seeds) as one parameter set bound to the system, named
`<component>.<parameter>`. It validates against the SSD schema FMPy ships.

What SSP cannot carry, and how it is handled:
- sensor noise (SSP has no noise element): the SSP system is noise-free; `export_ssp` says so in its
  notes and in an annotation of the SSD; compare with homeo's master at `world.sensor_noise = 0`;
- the master algorithm: SSP describes connections, not when they are exchanged. FMPy's
  `simulate_ssp` steps every component with the values exchanged at the last communication point
  (Jacobi) and starts every connection at 0: homeo's master does the same with
  `world.coupling = "jacobi"` and a plant whose outputs start at 0;
- the hexapod is not an FMU: only environments with `[world] fmu` can be exported;
- the reward of a plant world is a plant output, so it is carried as a connection.

`simulate_in_fmpy(path, stop_time, step_size)` runs the file in FMPy's `simulate_ssp`, passing the
SSD's own parameter set (FMPy reads parameter bindings but applies only the set it is given).
"""

import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from homeo.errors import HomeoError

NS = (
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
)
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def _type_element(md_type):
    return {
        "Real": "ssc:Real",
        "Float64": "ssc:Real",
        "Integer": "ssc:Integer",
        "Int32": "ssc:Integer",
        "Boolean": "ssc:Boolean",
    }.get(md_type, "ssc:Real")


def _scalar_ports(md):
    """(name, causality, type) of every input and output, FMI 2.0 names (one per element)."""
    return [(v.name, v.causality, v.type) for v in md.modelVariables if v.causality in ("input", "output")]


def _component(name, source, md, parameters_note=""):
    lines = [
        f'      <ssd:Component name="{name}" source="{source}" type="application/x-fmu-sharedlibrary">',
        "        <ssd:Connectors>",
    ]
    for port, causality, type_ in _scalar_ports(md):
        lines.append(
            f'          <ssd:Connector name={quoteattr(port)} kind="{causality}">'
            f"<{_type_element(type_)}/></ssd:Connector>"
        )
    lines += ["        </ssd:Connectors>", "      </ssd:Component>"]
    return lines


def _parameter(name, value, md_type):
    kind = "Integer" if md_type in ("Integer", "Int32") else "Real"
    text = str(int(value)) if kind == "Integer" else repr(float(value))
    return f'            <ssv:Parameter name={quoteattr(name)}><ssv:{kind} value="{text}"/></ssv:Parameter>'


def system_description(config, world, units):
    """The SystemStructure.ssd text of a loaded world (sim.world.PlantWorld) and units (FmuUnit)."""
    name = config["name"]
    types = {"world": {v.name: v.type for v in world.md.modelVariables}}
    values = [("world", k, v) for k, v in world.parameters.items()]
    for unit, _ in units:
        types[unit.name] = {v.name: v.type for v in unit.md.modelVariables}
        values += [(unit.name, k, v) for k, v in unit.parameters.items()]
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<ssd:SystemStructureDescription {NS} version="1.0" name={quoteattr(name)}>',
        f"  <ssd:System name={quoteattr(name)}>",
        "    <ssd:ParameterBindings>",
        "      <ssd:ParameterBinding>",
        "        <ssd:ParameterValues>",
        '          <ssv:ParameterSet version="1.0" name="homeo">',
        "            <ssv:Parameters>",
        *[_parameter(f"{c}.{k}", v, types[c][k]) for c, k, v in values],
        "            </ssv:Parameters>",
        "          </ssv:ParameterSet>",
        "        </ssd:ParameterValues>",
        "      </ssd:ParameterBinding>",
        "    </ssd:ParameterBindings>",
        "    <ssd:Elements>",
    ]
    lines += _component("world", f"resources/{Path(world.path).name}", world.md)
    for unit, _ in units:
        lines += _component(unit.name, f"resources/{unit.name}.fmu", unit.md)
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for a, ap, b, bp in connections(world, units):
        lines.append(
            f'      <ssd:Connection startElement="{a}" startConnector={quoteattr(ap)} '
            f'endElement="{b}" endConnector={quoteattr(bp)}/>'
        )
    lines += [
        "    </ssd:Connections>",
        "  </ssd:System>",
        f'  <ssd:DefaultExperiment startTime="0" stopTime="{config["duration"]!r}"/>',
        "  <ssd:Annotations>",
        '    <ssc:Annotation type="org.homeo.environment">',
        '      <homeo:Environment xmlns:homeo="https://homeo.invalid/ssp" '
        f'stepSize="{config["control_interval"]!r}" droppedSensorNoise="{config["world"]["sensor_noise"]!r}" '
        'coupling="jacobi"/>',
        "    </ssc:Annotation>",
        "  </ssd:Annotations>",
    ]
    lines.append("</ssd:SystemStructureDescription>")
    return "\n".join(lines) + "\n"


def _port_names(md, base, causality):
    """FMI 2.0 element names of port `base` (x → x[1], x[2], …) of `causality`, in order."""
    return [
        v.name
        for v in md.modelVariables
        if v.causality == causality and (v.name == base or v.name.startswith(base + "["))
    ]


def connections(world, units):
    """(start element, connector, end element, connector) for every signal of the closed loop."""
    out = []
    for unit, _ in units:
        xs = _port_names(unit.md, "x", "input")
        for s, x in zip(world.sensor_names, xs, strict=True):
            out.append(("world", s, unit.name, x))
        if world.reward_var is not None and _port_names(unit.md, "r", "input"):
            out.append(("world", world.reward_var.name, unit.name, "r"))
        if unit.role == "controller":
            ys = _port_names(unit.md, "y", "output")
            out += [(unit.name, y, "world", m) for y, m in zip(ys, world.motor_names, strict=True)]
    controller = next((u for u, _ in units if u.role == "controller"), None)
    for unit, _ in units:
        if unit.role == "observer" and controller is not None:
            ins = _port_names(unit.md, "y", "input")
            outs = _port_names(controller.md, "y", "output")
            out += [(controller.name, a, unit.name, b) for a, b in zip(outs, ins, strict=False)]
    return out


def export_ssp(config, out, where="environment.toml"):
    """Write the SSP file `out` of a resolved environment with `[world] fmu`; returns notes (lines
    saying what the file does not carry)."""
    from sim.run import component_seeds, load_units
    from sim.world import PlantWorld

    if "world" not in config:
        raise HomeoError(
            f"{where}: the world is the PyBullet hexapod, which is not an FMU; an SSP export needs "
            '[world] fmu = "…" (a plant FMU)'
        )
    units = []
    world = PlantWorld(config["world"]["fmu"], config["world"]["parameters"], where=where)
    try:
        _, seeds = component_seeds(config)
        units = load_units(config, seeds, where)
        for unit, wiring in units:
            if unit.fmi3 or world.fmi3:
                raise HomeoError(
                    f"{where}: SSP export takes FMI 2.0 FMUs (FMPy's SSP runner); "
                    f"{unit.path if unit.fmi3 else world.path} is FMI 3.0"
                )
            if wiring != "direct":
                raise HomeoError(f"{where}: units.{unit.name}.wiring: a plant world takes 'direct'")
        text = system_description(config, world, units)
        entries = {
            "SystemStructure.ssd": text.encode(),
            f"resources/{Path(world.path).name}": Path(world.path).read_bytes(),
        }
        for unit, _ in units:
            entries[f"resources/{unit.name}.fmu"] = Path(unit.path).read_bytes()
    finally:
        for unit, _ in units:
            unit.close()
        world.close()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w") as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, entries[name])
    notes = []
    if config["world"]["sensor_noise"] > 0:
        notes.append(
            f"sensor noise {config['world']['sensor_noise']:g} left out: SSP has no noise element, "
            "the SSP system is noise-free"
        )
    if config["world"]["coupling"] != "jacobi":
        notes.append(
            "world.coupling is gauss-seidel: FMPy's SSP runner exchanges values as "
            'world.coupling = "jacobi" does (the plant gets each command one step later)'
        )
    return notes


def simulate_in_fmpy(path, stop_time, step_size):
    """FMPy's `simulate_ssp` of the file, with the parameter set its SSD binds to the system."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(path))
    bindings = ssd.system.parameterBindings
    parameter_set = bindings[0].parameterValues[0] if bindings else None
    return simulate_ssp(str(path), stop_time=stop_time, step_size=step_size, parameter_set=parameter_set)
