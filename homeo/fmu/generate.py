"""Write everything that must agree about a unit from its declaration (`homeo.fmu.variables`):
modelDescription.xml (FMI 2.0 and 3.0), the C header `config.h` (identifier, token, sizes, the
`Variables` struct, value references), `variables.c` (the variable table and start values), the
FMI 3.0 `buildDescription.xml`, and the C code of the unit's CasADi functions.

The token (FMI 2.0 GUID, FMI 3.0 instantiationToken) is a placeholder here; the builder replaces it
by a hash of the whole content (`homeo.fmu.build`).
"""

import hashlib
import math
import re
import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import homeo
from homeo.errors import HomeoError
from homeo.fmu.variables import base_units

TOKEN_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"

_C_TYPE = {"Float64": "double", "Int32": "int32_t"}
_C_ENUM = {
    "Float64": "TYPE_FLOAT64",
    "Int32": "TYPE_INT32",
    "parameter": "CAUSALITY_PARAMETER",
    "input": "CAUSALITY_INPUT",
    "output": "CAUSALITY_OUTPUT",
    "local": "CAUSALITY_LOCAL",
    "fixed": "VARIABILITY_FIXED",
    "tunable": "VARIABILITY_TUNABLE",
    "discrete": "VARIABILITY_DISCRETE",
    "continuous": "VARIABILITY_CONTINUOUS",
}
TIME_DESCRIPTION = "the communication point: the start of the next step (FMI 3.0 only, read-only)"
LOG_CATEGORIES = (
    ("logEvents", "initialization and other events"),
    ("logStatusWarning", "calls that returned a warning"),
    ("logStatusError", "calls that were refused or failed, with the reason"),
)


def _number(value, type_):
    return str(int(value)) if type_ == "Int32" else repr(float(value))


def _c_number(value, type_):
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(float(value))


def _range_attributes(v):
    attrs = ""
    if math.isfinite(v.low):
        attrs += f' min="{_number(v.low, v.type)}"'
    if math.isfinite(v.high):
        attrs += f' max="{_number(v.high, v.type)}"'
    return attrs


def _initial(v):
    return "exact" if v.start is not None else "calculated"


def _header(unit, fmi_version, token):
    tool = f"homeo {homeo.__version__}"
    token_attr = "guid" if fmi_version == 2 else "instantiationToken"
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="{fmi_version}.0" modelName="{unit.name}" '
        f'{token_attr}="{token}"\n  description={quoteattr(unit.description)}\n'
        f'  generationTool="{tool}" variableNamingConvention="structured"'
        + (' numberOfEventIndicators="0"' if fmi_version == 2 else "")
        + ">\n"
    )


def _log_categories():
    lines = ["  <LogCategories>"]
    lines += [f'    <Category name="{n}" description={quoteattr(d)}/>' for n, d in LOG_CATEGORIES]
    return lines + ["  </LogCategories>"]


def _unit_definitions(unit):
    """<UnitDefinitions> for the physical units the variables use (SI base-unit exponents)."""
    used = sorted({v.unit for v in unit.variables if v.unit})
    if not used:
        return []
    lines = ["  <UnitDefinitions>"]
    for name in used:
        base = " ".join(f'{k}="{e}"' for k, e in base_units(name).items())
        lines += [f'    <Unit name="{name}">', f"      <BaseUnit {base}/>", "    </Unit>"]
    return lines + ["  </UnitDefinitions>"]


def _unit_attribute(v):
    return f' unit="{v.unit}"' if v.unit and v.type == "Float64" else ""


def port_role(unit):
    """'controller' (Float64 input x, output y), 'observer' (input x, no output y) or None: the
    port convention a unit claims in its model description (docs/fmu_reference.md)."""
    by_name = {v.name: v for v in unit.variables}
    x, y = by_name.get("x"), by_name.get("y")
    if x is None or x.causality != "input" or x.type != "Float64" or len(x.shape) != 1:
        return None
    if y is not None and y.causality == "output" and y.type == "Float64" and len(y.shape) == 1:
        return "controller"
    return "observer"


def _port_claim(unit):
    """The element that claims the port convention, or None."""
    role = port_role(unit)
    return None if role is None else f'<PortConvention version="1" role="{role}"/>'


def model_description(unit, fmi_version, source_files, token=TOKEN_PLACEHOLDER):
    """modelDescription.xml for FMI `fmi_version` (2 or 3), listing `source_files` (FMI 2.0)."""
    if fmi_version == 2:
        return _model_description_2(unit, source_files, token)
    if fmi_version == 3:
        return _model_description_3(unit, token)
    raise ValueError(f"fmi_version: expected 2 or 3, got {fmi_version!r}")


def _model_description_2(unit, source_files, token):
    out = [_header(unit, 2, token).rstrip("\n")]
    out.append(
        f'  <CoSimulation modelIdentifier="{unit.name}" '
        'canHandleVariableCommunicationStepSize="true" '
        'canGetAndSetFMUstate="true" canSerializeFMUstate="true" '
        'canNotUseMemoryManagementFunctions="true">'
    )
    out.append("    <SourceFiles>")
    out += [f'      <File name="{f}"/>' for f in source_files]
    out.append("    </SourceFiles>")
    out.append("  </CoSimulation>")
    out += _unit_definitions(unit)
    out += _log_categories()
    out.append(f'  <DefaultExperiment startTime="0" stepSize="{unit.step_size!r}"/>')
    claim = _port_claim(unit)
    if claim:
        out += [
            "  <VendorAnnotations>",
            '    <Tool name="homeo">',
            f"      {claim}",
            "    </Tool>",
            "  </VendorAnnotations>",
        ]
    # No `time` variable: it is optional in FMI 2.0, and the FMI Library (libcosim) refuses an
    # independent variable without a start value, which FMI 2.0 forbids it to have.
    out.append("  <ModelVariables>")
    index, outputs, initial = 0, [], []
    refs = unit.value_references(2)
    for v in unit.variables:
        tag = "Real" if v.type == "Float64" else "Integer"
        for k, name in enumerate(v.element_names()):
            index += 1
            if v.causality == "output":
                outputs.append(index)
                if v.start is None:  # an output with a start (a plant's state) is known initially
                    initial.append(index)
            attrs = (
                f'name="{name}" valueReference="{refs[v.name] + k}" causality="{v.causality}" '
                f'variability="{v.variability}"'
            )
            if v.causality in ("parameter", "output", "local"):
                attrs += f' initial="{_initial(v)}"'
            out.append(
                f"    <!-- {index} --><ScalarVariable {attrs}\n      description={quoteattr(v.description)}>"
            )
            type_attrs = _unit_attribute(v) + _range_attributes(v)
            if v.start is not None:
                type_attrs += f' start="{_number(v.start, v.type)}"'
            out.append(f"      <{tag}{type_attrs}/>")
            out.append("    </ScalarVariable>")
    out.append("  </ModelVariables>")
    out.append("  <ModelStructure>")
    for section, indices in (("Outputs", outputs), ("InitialUnknowns", initial)):
        if indices:  # the schema wants at least one Unknown in each list that is present
            out.append(f"    <{section}>")
            out += [f'      <Unknown index="{i}" dependencies=""/>' for i in indices]
            out.append(f"    </{section}>")
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def _model_description_3(unit, token):
    out = [_header(unit, 3, token).rstrip("\n")]
    out.append(
        f'  <CoSimulation modelIdentifier="{unit.name}" '
        'canHandleVariableCommunicationStepSize="true" '
        'canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" '
        'providesIntermediateUpdate="false" canReturnEarlyAfterIntermediateUpdate="false"/>'
    )
    out += _unit_definitions(unit)
    out += _log_categories()
    out.append(f'  <DefaultExperiment startTime="0" stepSize="{unit.step_size!r}"/>')
    out.append("  <ModelVariables>")
    out.append(
        f'    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"\n'
        f"      description={quoteattr(TIME_DESCRIPTION)}/>"
    )
    refs = unit.value_references(3)
    outputs = []
    for v in unit.variables:
        attrs = (
            f'name="{v.name}" valueReference="{refs[v.name]}" causality="{v.causality}" '
            f'variability="{v.variability}"'
        )
        if v.causality in ("parameter", "output", "local"):
            attrs += f' initial="{_initial(v)}"'
        attrs += _unit_attribute(v) + _range_attributes(v)
        if v.start is not None:
            attrs += ' start="' + " ".join([_number(v.start, v.type)] * v.count) + '"'
        if v.causality == "output":
            outputs.append(refs[v.name])
        line = f"    <{v.type} {attrs}\n      description={quoteattr(v.description)}"
        if v.shape:
            out.append(line + ">")
            out += [f'      <Dimension start="{s}"/>' for s in v.shape]
            out.append(f"    </{v.type}>")
        else:
            out.append(line + "/>")
    out.append("  </ModelVariables>")
    out.append("  <ModelStructure>")
    out += [f'    <Output valueReference="{r}" dependencies=""/>' for r in outputs]
    initial = [refs[v.name] for v in unit.variables if v.causality == "output" and v.start is None]
    out += [f'    <InitialUnknown valueReference="{r}" dependencies=""/>' for r in initial]
    out.append("  </ModelStructure>")
    claim = _port_claim(unit)
    if claim:
        out += [
            "  <Annotations>",
            '    <Annotation type="homeo">',
            f"      {claim}",
            "    </Annotation>",
            "  </Annotations>",
        ]
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def build_description(unit, source_files):
    """FMI 3.0 sources/buildDescription.xml: one C99 source file set."""
    files = "\n".join(f'      <SourceFile name="{f}"/>' for f in source_files)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
        f'  <BuildConfiguration modelIdentifier="{unit.name}">\n'
        '    <SourceFileSet language="C99">\n'
        f"{files}\n"
        "    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n"
    )


def config_header(unit, function_sizes, token=TOKEN_PLACEHOLDER):
    """config.h: identifier, token, sizes, the Variables struct and the value references.

    `function_sizes`: {function name: (sz_arg, sz_res, sz_iw, sz_w)} of the CasADi functions.
    """
    guard = f"HOMEO_CONFIG_{unit.name.upper()}_H"
    out = [
        f"/* Generated by homeo.fmu.generate from the declaration of unit {unit.name}: do not edit. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        "#include <stdint.h>",
        "",
        f"#define UNIT_IDENTIFIER {unit.name}",
        f'#define UNIT_IDENTIFIER_STRING "{unit.name}"',
        f'#define UNIT_TOKEN "{token}"',
        f"#define UNIT_N_VARIABLES {len(unit.variables)}",
        f"#define UNIT_STEP_RULE UNIT_STEP_{unit.step_rule.upper()}",
    ]
    if unit.step_parameter:
        out += [
            f"#define UNIT_STEP_PARAMETER {unit.step_parameter}",
            f'#define UNIT_STEP_PARAMETER_STRING "{unit.step_parameter}"',
        ]
    out += [f"#define UNIT_{k.upper()} {int(v)}" for k, v in sorted(unit.sizes.items())]
    for name, sizes in sorted(function_sizes.items()):
        for what, size in zip(("SZ_ARG", "SZ_RES", "SZ_IW", "SZ_W"), sizes):
            out.append(f"#define {name.upper()}_{what} {int(size)}")
    out += ["", "/* Every declared variable; arrays in row-major order. */", "typedef struct {"]
    for v in unit.variables:
        dims = f"[{v.count}]" if v.shape else ""
        out.append(f"    {_C_TYPE[v.type]} {v.name}{dims}; /* {v.causality}: {_c_comment(v.description)} */")
    out += ["} Variables;", ""]
    refs3, refs2 = unit.value_references(3), unit.value_references(2)
    out.append("/* FMI 3.0 value references (one per variable) */")
    out.append("enum { " + ", ".join(f"VR3_{v.name} = {refs3[v.name]}" for v in unit.variables) + " };")
    out.append("/* FMI 2.0 value references of the first element (one per element) */")
    out.append("enum { " + ", ".join(f"VR2_{v.name} = {refs2[v.name]}" for v in unit.variables) + " };")
    out += ["", f"#endif /* {guard} */", ""]
    return "\n".join(out)


def _c_comment(text):
    return text.replace("*/", "* /").replace("\n", " ")


def variables_source(unit):
    """variables.c: the variable table the glue uses for get/set, and the start values."""
    refs3, refs2 = unit.value_references(3), unit.value_references(2)
    out = [
        f"/* Generated by homeo.fmu.generate from the declaration of unit {unit.name}: do not edit. */",
        "#include <math.h>",
        "#include <stddef.h>",
        "",
        '#include "unit.h"',
        "",
        "const VariableInfo UNIT_VARIABLES[UNIT_N_VARIABLES] = {",
    ]
    for v in unit.variables:
        out.append(
            f'    {{"{v.name}", {refs3[v.name]}, {refs2[v.name]}, {v.count}, offsetof(Variables, {v.name}), '
            f"{_C_ENUM[v.type]}, {_C_ENUM[v.causality]}, {_C_ENUM[v.variability]}, "
            f"{_c_number(v.low, v.type)}, {_c_number(v.high, v.type)}}},"
        )
    out += ["};", "", "void unit_start_values(Variables *v) {", "    size_t i;"]
    for v in unit.variables:
        value = 0 if v.start is None else v.start
        literal = _number(value, v.type)
        if v.shape:
            out.append(f"    for (i = 0; i < {v.count}; i++) v->{v.name}[i] = {literal};")
        else:
            out.append(f"    v->{v.name} = {literal};")
    out += ["    (void)i;", "}", ""]
    return "\n".join(out)


def casadi_sources(unit):
    """C code of the unit's CasADi functions: ({file name: text}, {function name: work sizes})."""
    files, sizes = {}, {}
    for make in unit.functions:
        f = make()
        files.update(casadi_code(f))
        sizes[f.name()] = (f.sz_arg(), f.sz_res(), f.sz_iw(), f.sz_w())
    return files, sizes


def casadi_code(f, fast=True):
    """{file name: text} of CasADi function `f`'s generated C (`<name>.c`, `<name>.h`); with `fast`,
    its templates replaced by those of fmus/glue/casadi_kernels.c (`fast_kernels`)."""
    import casadi as ca

    files = {}
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{f.name()}.c", {"with_header": True})
        cg.add(f)
        cg.generate(tmp + "/")
        for path in sorted(Path(tmp).iterdir()):
            text = path.read_text()
            if fast and path.suffix == ".c":
                text = share_factorisations(fast_kernels(text, path.name))
            files[path.name] = text
    return files


KERNELS = Path(__file__).resolve().parents[2] / "fmus" / "glue" / "casadi_kernels.c"
_KERNEL_MARK = re.compile(r"^/\* == (\w+) ([0-9a-f]{16}) ==", re.M)


def _function_span(text, name):
    """(start, end) of the C function `name` defined at the start of a line in `text` (its first
    line to its closing brace at the start of a line), or None."""
    m = re.search(rf"^[A-Za-z_][\w ]*\b{name}\(", text, re.M)
    if m is None:
        return None
    end = text.find("\n}\n", m.start())
    return (m.start(), end + 2) if end >= 0 else None


def kernels():
    """{template name: (sha256 prefix of the CasADi template it replaces, replacement text)} from
    fmus/glue/casadi_kernels.c."""
    text = KERNELS.read_text()
    out = {}
    for m in _KERNEL_MARK.finditer(text):
        span = _function_span(text[m.end() :], m[1])
        if span is None:
            raise HomeoError(f"{KERNELS}: marker of {m[1]} is not followed by its definition")
        out[m[1]] = (m[2], text[m.end() + span[0] : m.end() + span[1]])
    return out


def fast_kernels(text, where="generated code"):
    """CasADi-generated C `text` with its templates replaced by those of fmus/glue/casadi_kernels.c
    (the same operations in the same order, bit for bit; faster). A template whose text is not the
    one a replacement was written for is refused: the replacement is checked against the new one."""
    for name, (digest, replacement) in kernels().items():
        span = _function_span(text, name)
        if span is None:
            continue
        template = text[span[0] : span[1]]
        found = hashlib.sha256(template.encode()).hexdigest()[:16]
        if found != digest:
            raise HomeoError(
                f"{where}: CasADi's template of {name} has sha256 {found}, {KERNELS.name} replaces the one "
                f"with {digest}: check the replacement against the new template, then update its marker"
            )
        text = text[: span[0]] + replacement + text[span[1] :]
    return text


# One LDL solve as CasADi generates it: the factorisation of `ss` into block-local lt, d and the solve.
_LDL_BLOCK = re.compile(
    r"  rr = (?P<rr>w\d+);\n"
    r"  ss = (?P<ss>w\d+);\n"
    r"  \{\n"
    r"    /\* FIXME\(@jaeandersson\): Memory allocation can be avoided \*/\n"
    r"    casadi_real lt\[(?P<nlt>\d+)\], d\[(?P<n>\d+)\], w\[(?P=n)\];\n"
    r"    casadi_ldl\((?P<sp>casadi_s\d+, ss, casadi_s\d+), lt, d, (?P<p>casadi_s\d+), w\);\n"
    r"    casadi_ldl_solve\(rr, (?P<nrhs>\d+), (?P<splt>casadi_s\d+), lt, d, (?P=p), w\);\n"
    r"  \}\n"
)


def share_factorisations(text):
    """CasADi-generated C `text` with a linear solve that factorises the same matrix as the solve
    before it reusing that factorisation (the regularised step solves with RRᵀ + λI forward and in
    the adjoint; CasADi factorises it for each solve node). The same factorisation of the same
    values, so the same bits; done only when, between the two solves, nothing names the matrix (it
    is neither written nor read: its values are those the first solve factorised) and no function
    ends."""
    out, pos, prev, shares = [], 0, None, 0
    for m in _LDL_BLOCK.finditer(text):
        between = text[prev.end() : m.start()] if prev is not None else None
        shared = (
            between is not None
            and m["ss"] == prev["ss"]
            and prev["rr"] != prev["ss"]
            and all(m[k] == prev[k] for k in ("nlt", "n", "sp", "p", "splt"))
            and re.search(rf"\b{prev['ss']}\b", between) is None
            and "\n}" not in between
        )
        if not shared:
            prev = m
            continue
        shares += 1
        lt, d = f"lt_shared{shares}", f"d_shared{shares}"
        out.append(text[pos : prev.start()])
        out.append(
            f"  rr = {prev['rr']};\n  ss = {prev['ss']};\n"
            f"  /* factorised once for this solve and the next (homeo.fmu.generate.share_factorisations) */\n"
            f"  casadi_real {lt}[{prev['nlt']}], {d}[{prev['n']}];\n"
            f"  {{\n    casadi_real w[{prev['n']}];\n"
            f"    casadi_ldl({prev['sp']}, {lt}, {d}, {prev['p']}, w);\n"
            f"    casadi_ldl_solve(rr, {prev['nrhs']}, {prev['splt']}, {lt}, {d}, {prev['p']}, w);\n  }}\n"
        )
        out.append(between)
        out.append(
            f"  rr = {m['rr']};\n  ss = {m['ss']};\n"
            f"  {{\n    casadi_real w[{m['n']}];\n"
            f"    casadi_ldl_solve(rr, {m['nrhs']}, {m['splt']}, {lt}, {d}, {m['p']}, w);\n  }}\n"
        )
        pos, prev = m.end(), None  # a third solve of the same matrix factorises again
    out.append(text[pos:])
    return "".join(out)
