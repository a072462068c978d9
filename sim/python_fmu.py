"""A pythonfmu slave packed as an FMI 2.0 co-simulation FMU, with homeo's modelDescription.xml.

`pack(name, description, table, resources, module)` gives the FMU's files: the slave's Python files
under `resources/`, the variable table as `resources/variables.json` (the slave registers its
variables from it, in the same order), pythonfmu's Python package and its prebuilt binary (the FMI
2.0 runtime), and `modelDescription.xml` written here from the same table — with
`<InitialUnknowns>` (pythonfmu's builder writes none, and FMPy's validation then fails), min/max
and a GUID that is a hash of the content (no date), so the same inputs give the same bytes.
"""

import hashlib
import json
import uuid
from pathlib import Path
from xml.sax.saxutils import quoteattr

from homeo.errors import HomeoError


def _start(v):
    if "start" not in v:
        return ""
    s = v["start"]
    text = ("true" if s else "false") if v["type"] == "Boolean" else repr(s)
    return f' start="{text}"'


def model_description(name, description, table, token, step):
    """modelDescription.xml of model `name` with the variable table `table` (list of dicts: name,
    type, causality, variability, description, start, min, max), GUID `token`, default step `step`."""
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{token}"',
        f"  description={quoteattr(description)}",
        '  generationTool="homeo (pythonfmu 0.7.0 runtime)" variableNamingConvention="structured"'
        ' numberOfEventIndicators="0">',
        f'  <CoSimulation modelIdentifier="{name}" needsExecutionTool="true"'
        ' canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true"'
        ' canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>',
        "  <LogCategories>",
        '    <Category name="logStatusError" description="Log messages with fmi2Error status."/>',
        '    <Category name="logAll" description="Log all messages."/>',
        "  </LogCategories>",
        f'  <DefaultExperiment startTime="0" stopTime="10" stepSize="{step!r}"/>',
        "  <ModelVariables>",
    ]
    for vr, v in enumerate(table):
        attrs = f'name={quoteattr(v["name"])} valueReference="{vr}" causality="{v["causality"]}"'
        attrs += f' variability="{v["variability"]}" description={quoteattr(v["description"])}'
        if v["causality"] == "parameter":
            attrs += ' initial="exact"'
        bounds = "".join(f' {b}="{v[b]!r}"' for b in ("min", "max") if b in v)
        lines.append(f"    <ScalarVariable {attrs}><{v['type']}{_start(v)}{bounds}/></ScalarVariable>")
    outputs = [i + 1 for i, v in enumerate(table) if v["causality"] == "output"]
    lines += ["  </ModelVariables>", "  <ModelStructure>", "    <Outputs>"]
    lines += [f'      <Unknown index="{i}" dependencies=""/>' for i in outputs]
    lines += ["    </Outputs>", "    <InitialUnknowns>"]
    lines += [f'      <Unknown index="{i}"/>' for i in outputs]
    lines += ["    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>"]
    return "\n".join(lines) + "\n"


def _pythonfmu():
    """The folder of the installed pythonfmu package (its Python files and prebuilt binaries)."""
    try:
        import pythonfmu
    except ImportError:
        raise HomeoError("building a Python FMU needs pythonfmu (pip install pythonfmu==0.7.0)") from None
    return Path(pythonfmu.__file__).parent


def pack(name, description, table, resources, module, step=0.02):
    """{path in the .fmu: bytes} and the GUID of the FMU `name`: `resources` ({file name: bytes})
    with the slave module `module` among them, the table `table`, the pythonfmu runtime."""
    from homeo.fmu.build import TOKEN_NAMESPACE

    package = _pythonfmu()
    files = {f"resources/{k}": v for k, v in resources.items()}
    files["resources/variables.json"] = (json.dumps(table, indent=1) + "\n").encode()
    files["resources/slavemodule.txt"] = module.encode()
    for f in sorted(package.glob("*.py")):
        files[f"resources/pythonfmu/{f.name}"] = f.read_bytes()
    binaries = package / "resources" / "binaries"
    files[f"binaries/linux64/{name}.so"] = (binaries / "linux64" / "libpythonfmu-export.so").read_bytes()
    files[f"binaries/win64/{name}.dll"] = (binaries / "win64" / "pythonfmu-export.dll").read_bytes()
    digest = hashlib.sha256()
    for key in sorted(files):
        digest.update(key.encode() + b"\0" + files[key] + b"\0")
    token = "{" + str(uuid.uuid5(TOKEN_NAMESPACE, digest.hexdigest())) + "}"
    files["modelDescription.xml"] = model_description(name, description, table, token, step).encode()
    return files, token
