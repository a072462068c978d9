"""Build the deliberately faulty FMI 2.0 test unit (`faulty.c`) into an FMU in a given folder.

y = gain·x, N inputs and outputs plus the reward input r (the port convention), with parameters
that make it misbehave at a chosen step: `nan_step`/`nan_index`/`use_inf` (an output turns NaN or
Inf), `error_step` (fmi2DoStep returns fmi2Error from that step on), `growth` (the local `w` is
multiplied by it every step: learning that diverges), `crash_step`/`crash_kind` (at that step: 1 a
segfault, 2 abort(), 3 exit(0), 4 a doStep that never returns).
"""

import subprocess
import zipfile
from pathlib import Path

import fmpy

HERE = Path(__file__).parent
GUID = "{faulty-unit}"
PARAMETERS = [
    ("gain", 1.0),
    ("nan_step", -1),
    ("nan_index", 1),
    ("use_inf", 0),
    ("error_step", -1),
    ("growth", 1.0),
    ("crash_step", -1),
    ("crash_kind", 0),
]


def model_description(n):
    rows = []
    for i in range(n):
        rows.append(
            f'<ScalarVariable name="x[{i + 1}]" valueReference="{i}" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>'
        )
    for j in range(n):
        rows.append(
            f'<ScalarVariable name="y[{j + 1}]" valueReference="{n + j}" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>'
        )
    rows.append(
        f'<ScalarVariable name="r" valueReference="{2 * n}" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>'
    )
    for k, (name, start) in enumerate(PARAMETERS):
        rows.append(
            f'<ScalarVariable name="{name}" valueReference="{2 * n + 1 + k}" causality="parameter" variability="tunable"><Real start="{start}"/></ScalarVariable>'
        )
    rows.append(
        f'<ScalarVariable name="w" valueReference="{2 * n + 1 + len(PARAMETERS)}" causality="local" variability="continuous" initial="exact"><Real start="1"/></ScalarVariable>'
    )
    outputs = "".join(f'<Unknown index="{n + j + 1}" dependencies=""/>' for j in range(n))
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="2.0" modelName="Faulty" guid="{GUID}" variableNamingConvention="structured" numberOfEventIndicators="0">'
        '<CoSimulation modelIdentifier="Faulty" canGetAndSetFMUstate="true" canSerializeFMUstate="true">'
        '<SourceFiles><File name="faulty.c"/></SourceFiles></CoSimulation>'
        f"<ModelVariables>{''.join(rows)}</ModelVariables>"
        f"<ModelStructure><Outputs>{outputs}</Outputs><InitialUnknowns>{outputs}</InitialUnknowns></ModelStructure>"
        "</fmiModelDescription>\n"
    )


def build_faulty_fmu(folder, n=12, bug=None, name="Faulty.fmu"):
    """Compile faulty.c and pack it as `folder/name`; `bug` is None, "overrun" or "leak"."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lib = folder / "Faulty.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    cmd = [
        "gcc",
        "-std=c99",
        "-O2",
        "-Wall",
        "-Wextra",
        "-shared",
        "-fPIC",
        f"-I{headers}",
        f"-DN={n}",
        *([f"-DBUG_{bug.upper()}"] if bug else []),
        str(HERE / "faulty.c"),
        "-lm",
        "-o",
        str(lib),
    ]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    source = (HERE / "faulty.c").read_text()
    if bug:
        source = f"#define BUG_{bug.upper()} 1\n" + source
    source = f"#define N {n}\n" + source
    fmu = folder / name
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", model_description(n))
        z.write(lib, "binaries/linux64/Faulty.so")
        z.writestr("sources/faulty.c", source)
    lib.unlink()
    return fmu
