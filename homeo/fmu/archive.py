"""Checking an FMU file before any importer sees it, and unpacking it safely.

An FMU is a zip holding `modelDescription.xml`, native binaries and optionally sources. Importers
treat broken files badly (some crash the whole process, one writes `..` entries outside its
folder), so homeo reads the archive itself first:

- `inspect_fmu(path)` opens the zip without extracting anything, refuses unsafe or broken entries,
  parses `modelDescription.xml`, and returns an `FmuInfo` (FMI version, model identifier, number of
  inputs and outputs, value references of the port variables `x`, `y` and the optional `r`);
- `safe_extract(path, dest)` does the same checks on the same open file, then writes every entry
  itself under its normalised name, each one verified to land inside `dest`, and verifies that the
  extracted modelDescription.xml is byte for byte the one it checked.

Entry names are compared as the file system will see them: backslashes are separators, empty and
`.` components are dropped (`./modelDescription.xml` and `a//b` are `modelDescription.xml` and
`a/b`), so two names for one file, or a file that is also a folder, are refused. Numbers read from
modelDescription.xml are ASCII digits only, value references fit in 32 bits, and array dimensions
are checked against `MAX_ARRAY_ELEMENTS` before anything is sized from them.

Every refusal is a `HomeoError` whose one-line message names the file and what was expected.
"""

import contextlib
import hashlib
import os
import re
import stat
import xml.etree.ElementTree as ET
import xml.parsers.expat
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from homeo.errors import HomeoError

# Limits against zip bombs: an honest controller FMU is a few MB at most.
MAX_ENTRIES = 10_000
MAX_TOTAL_BYTES = 1 << 30  # 1 GiB uncompressed
MAX_DESCRIPTION_BYTES = 16 << 20  # 16 MiB
# Names as the file system takes them: a component at most NAME_MAX bytes, a whole name well within PATH_MAX.
MAX_COMPONENT_BYTES = 255
MAX_NAME_BYTES = 1024
# The elements of all FMI 3.0 array variables together: 2**25 values are 256 MiB as Float64.
MAX_ARRAY_ELEMENTS = 1 << 25
MAX_VALUE_REFERENCE = (1 << 32) - 1  # fmi2ValueReference / fmi3ValueReference are unsigned 32-bit

# Where the binary for this machine lives, per FMI version (FMI 2: platform, FMI 3: platform tuple).
_PLATFORM_DIR = {"2.0": "linux64", "3.0": "x86_64-linux"}
_SHARED_SUFFIX = ".so"


@dataclass(frozen=True)
class FmuInfo:
    """What homeo needs to know about a checked FMU.

    `x_refs`/`y_refs` are the value references of x[1..n] / y[1..m] in order (an FMI 3 array has
    a single value reference, so the tuple has length 1 and `n_inputs` gives the element count);
    `r_ref` is the reference of the reward input or None.
    """

    path: Path
    fmi_version: str  # "2.0" or "3.0"
    model_identifier: str
    guid: str  # FMI 2 guid, FMI 3 instantiationToken
    n_inputs: int
    n_outputs: int
    x_refs: tuple
    y_refs: tuple
    r_ref: int | None
    binary: str  # archive path of the shared library for this platform
    has_sources: bool
    can_get_set_state: bool
    can_serialize_state: bool
    sha256: str
    variables: dict = field(default_factory=dict, repr=False)  # name -> (value reference, causality)
    port_role: str | None = None  # the role the FMU claims in its port-convention annotation
    port_problems: tuple = ()  # why its variables do not follow the port convention (empty: they do)
    description_sha256: str = ""  # of the modelDescription.xml that was checked


def _fail(path, message):
    raise HomeoError(f"{path}: {message}")


def _is_symlink(info):
    """A zip entry made by a Unix zip from a symbolic link carries S_IFLNK in its external attributes."""
    return stat.S_ISLNK(info.external_attr >> 16)


def normalised_name(name):
    """The path the file system makes of the entry name `name`: backslashes are separators, empty
    and `.` components are dropped ('./a//b\\c' -> 'a/b/c'; '.' -> '')."""
    return "/".join(part for part in re.split(r"[\\/]", name) if part not in ("", "."))


def _entry_problem(name):
    """Why the entry `name` could escape an extraction folder or cannot be a file there, or None."""
    if "\x00" in name:
        return "contains a NUL byte"
    if name.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", name):
        return "is an absolute path"
    parts = re.split(r"[\\/]", name)
    if ".." in parts:
        return "contains '..'"
    if not normalised_name(name):
        return "names no file (only '.' or separators)"
    long = next((p for p in parts if len(p.encode("utf-8", "surrogateescape")) > MAX_COMPONENT_BYTES), None)
    if long is not None:
        size = len(long.encode("utf-8", "surrogateescape"))
        return f"has a {size}-byte name component (at most {MAX_COMPONENT_BYTES} bytes)"
    if len(name.encode("utf-8", "surrogateescape")) > MAX_NAME_BYTES:
        return f"is longer than {MAX_NAME_BYTES} bytes"
    return None


def _short(name):
    """`name` quoted for a message, cut to 80 characters (a hostile name may be kilobytes long)."""
    return repr(name) if len(name) <= 80 else repr(name[:60] + "…") + f" ({len(name)} characters)"


@contextlib.contextmanager
def _opened(path):
    """(zip, sha256 of the file) of `path`, both from one open file handle: the archive that is hashed
    is the archive that is checked and extracted, even if the path is replaced meanwhile. Refuses a
    missing file, a non-zip and a truncated archive."""
    path = Path(path)
    if not path.is_file():
        _fail(path, "no such FMU file (expected a .fmu zip archive)")
    try:
        f = open(path, "rb")
    except OSError as e:
        _fail(path, f"cannot read the FMU file: {e.strerror or e}")
    with f:
        try:
            digest = hashlib.sha256()
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
            f.seek(0)
            head = f.read(4)
            f.seek(0)
            zf = zipfile.ZipFile(f)
        except zipfile.BadZipFile as e:
            size = os.fstat(f.fileno()).st_size
            if head.startswith(b"PK"):
                _fail(
                    path, f"truncated or damaged zip archive ({size} bytes; {e}); expected a complete FMU zip"
                )
            _fail(path, f"not a zip archive (starts with {head!r}); an FMU must be a zip file")
        except NotImplementedError as e:  # e.g. a zip feature version Python does not read
            _fail(path, f"unsupported zip archive ({e}); expected a plain zip FMU")
        except OSError as e:
            _fail(path, f"cannot read the FMU file: {e.strerror or e}")
        with zf:
            yield zf, digest.hexdigest()


def _check_entries(path, zf):
    """Refuse entries that would escape the extraction folder, links, two entries for one file (after
    normalising their names), a file that is also a folder, and archives too large to be an FMU.
    Returns {normalised name: ZipInfo}."""
    infos = zf.infolist()
    if len(infos) > MAX_ENTRIES:
        _fail(path, f"zip has {len(infos)} entries; expected at most {MAX_ENTRIES} for an FMU")
    total = 0
    entries, folders = {}, {}
    for info in infos:
        problem = _entry_problem(info.filename)
        if problem:
            _fail(
                path,
                f"zip entry {_short(info.filename)} {problem}; refused (entries must stay inside the FMU folder)",
            )
        if info.flag_bits & 0x1:
            _fail(path, f"zip entry {info.filename!r} is encrypted; expected an unencrypted FMU")
        if _is_symlink(info):
            _fail(
                path,
                f"zip entry {info.filename!r} is a symbolic link; refused (an FMU holds plain files only)",
            )
        key = normalised_name(info.filename)
        if key in entries:
            first = entries[key].filename
            same = "appears twice" if first == info.filename else f"is the same path as {first!r} ({key!r})"
            _fail(path, f"zip entry {info.filename!r} {same}; expected unique entry names")
        entries[key] = info
        parts = key.split("/")
        for k in range(1, len(parts)):
            folders.setdefault("/".join(parts[:k]), info.filename)
        total += info.file_size
    for key, info in entries.items():
        if not _is_folder(info) and key in folders:
            _fail(
                path,
                f"zip entry {info.filename!r} is a file, and entry {folders[key]!r} puts files inside it; "
                "expected a file or a folder, not both",
            )
    if total > MAX_TOTAL_BYTES:
        _fail(path, f"zip unpacks to {total} bytes; expected at most {MAX_TOTAL_BYTES} for an FMU")
    return entries


def _is_folder(info):
    """A folder entry: its name ends with a separator (zipfile knows only '/')."""
    return info.filename.endswith(("/", "\\"))


def _read_member(path, zf, info, limit):
    name = normalised_name(info.filename)
    if info.file_size > limit:
        _fail(path, f"{name} is {info.file_size} bytes; expected at most {limit}")
    try:
        return zf.read(info)
    except (zipfile.BadZipFile, EOFError, OSError, NotImplementedError, RuntimeError, zlib.error) as e:
        _fail(path, f"cannot read {name} from the zip ({e}); the archive is damaged or truncated")


class _Declared(Exception):
    """Raised by the expat scan when the document declares a DOCTYPE or an entity."""


def _refuse_declarations(path, raw):
    """Refuse a DOCTYPE or an entity anywhere in `raw`, whatever its encoding (expat reads the XML
    declaration as the loader will), and XML expat cannot read, in one line."""
    if b"<!DOCTYPE" in raw or b"<!ENTITY" in raw:
        _fail(path, "modelDescription.xml declares a DOCTYPE/ENTITY; refused (expected plain FMI XML)")

    def declared(*args):
        raise _Declared()

    parser = xml.parsers.expat.ParserCreate()
    parser.StartDoctypeDeclHandler = declared
    parser.EntityDeclHandler = declared
    try:
        parser.Parse(raw, True)
    except _Declared:
        _fail(path, "modelDescription.xml declares a DOCTYPE/ENTITY; refused (expected plain FMI XML)")
    except xml.parsers.expat.ExpatError as e:
        reason = xml.parsers.expat.ErrorString(e.code)
        _fail(
            path,
            f"modelDescription.xml is not well-formed XML at line {e.lineno}, column {e.offset}: {reason}",
        )
    except (LookupError, ValueError) as e:  # e.g. an unknown encoding in the XML declaration
        _fail(path, f"modelDescription.xml cannot be decoded ({e}); expected UTF-8 XML")


def _parse_description(path, raw):
    """Parse modelDescription.xml; refuse DTDs and entities (no FMU needs them; they enable entity bombs)."""
    _refuse_declarations(path, raw)
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as e:
        line, col = e.position
        reason = str(e).split(":")[0]
        _fail(path, f"modelDescription.xml is not well-formed XML at line {line}, column {col}: {reason}")
    except (LookupError, ValueError) as e:  # e.g. an unknown encoding in the XML declaration
        _fail(path, f"modelDescription.xml cannot be decoded ({e}); expected UTF-8 XML")
    if root.tag != "fmiModelDescription":
        _fail(path, f"modelDescription.xml root element is <{root.tag}>; expected <fmiModelDescription>")
    return root


def unsigned(text, limit):
    """The integer of `text` if it is ASCII digits only (no sign, space or other Unicode digit) and at
    most `limit`, else None. (`str.isdigit` accepts '²' and `int` accepts ' 7', '+7', '٧'.)"""
    if text is None or not re.fullmatch(r"[0-9]{1,20}", text):
        return None
    value = int(text)
    return value if value <= limit else None


def _variables_fmi2(path, root):
    """name -> (valueReference, causality, type, None) for FMI 2 ScalarVariables."""
    out = {}
    mv = root.find("ModelVariables")
    if mv is None:
        _fail(path, "modelDescription.xml has no <ModelVariables>; expected the FMI 2.0 variable list")
    for sv in mv.findall("ScalarVariable"):
        name = sv.get("name")
        kind = next(
            (c.tag for c in sv if c.tag in ("Real", "Integer", "Boolean", "String", "Enumeration")), None
        )
        out[name] = (_value_reference(path, sv), sv.get("causality", "local"), kind, None)
    return out


def _value_reference(path, v):
    """The valueReference of the variable element `v`: ASCII digits, at most 2**32 - 1."""
    name, text = v.get("name"), v.get("valueReference")
    vr = unsigned(text, MAX_VALUE_REFERENCE)
    if name is None or vr is None:
        _fail(
            path,
            f"modelDescription.xml: <{v.tag}> {name!r} has valueReference {_short(str(text))}; "
            f"expected a name and an unsigned integer (ASCII digits, at most {MAX_VALUE_REFERENCE})",
        )
    return vr


def _variables_fmi3(path, root):
    """name -> (valueReference, causality, type, dims) for FMI 3 variables; dims is a list or None.

    A dimension is a start (ASCII digits) or the valueReference of a structural parameter with such
    a start; the elements of all arrays together are at most `MAX_ARRAY_ELEMENTS`."""
    out = {}
    mv = root.find("ModelVariables")
    if mv is None:
        _fail(path, "modelDescription.xml has no <ModelVariables>; expected the FMI 3.0 variable list")
    by_vr = {_value_reference(path, v): v for v in mv}
    elements = 0
    for v in mv:
        dims = None
        dim_elems = v.findall("Dimension")
        if dim_elems:
            dims = [_dimension(path, v, d, by_vr) for d in dim_elems]
            count = 1
            for size in dims:
                count *= size
            elements += count
            if elements > MAX_ARRAY_ELEMENTS:
                _fail(
                    path,
                    f"modelDescription.xml: the dimensions of {v.get('name')!r} ({' x '.join(map(str, dims))}) "
                    f"bring the arrays to {elements} elements; expected at most {MAX_ARRAY_ELEMENTS} "
                    f"({MAX_ARRAY_ELEMENTS * 8 >> 20} MiB of Float64) in all",
                )
        out[v.get("name")] = (_value_reference(path, v), v.get("causality", "local"), v.tag, dims)
    return out


def _dimension(path, v, d, by_vr):
    """The size of one <Dimension> `d` of variable `v`: its start, or its structural parameter's."""
    where = f"modelDescription.xml: <Dimension> of {v.get('name')!r}"
    if d.get("start") is not None:
        size = unsigned(d.get("start"), MAX_ARRAY_ELEMENTS)
        if size is None:
            _fail(
                path,
                f"{where} has start {_short(d.get('start'))}; expected ASCII digits, at most {MAX_ARRAY_ELEMENTS}",
            )
        return size
    ref = unsigned(d.get("valueReference"), MAX_VALUE_REFERENCE)
    if ref is None:
        _fail(path, f"{where} has neither an integer start nor a valueReference")
    sp = by_vr.get(ref)
    size = unsigned(sp.get("start"), MAX_ARRAY_ELEMENTS) if sp is not None else None
    if size is None:
        start = sp.get("start") if sp is not None else None
        _fail(
            path,
            f"{where} refers to valueReference {ref}, "
            + (
                "which no variable has"
                if sp is None
                else f"a structural parameter with start {_short(str(start))}; expected ASCII digits, "
                f"at most {MAX_ARRAY_ELEMENTS}"
            ),
        )
    return size


def _ports(path, version, variables):
    """Find x, y and the optional r per the port convention; return (n, m, x_refs, y_refs, r_ref, missing)."""
    real = ("Real",) if version == "2.0" else ("Float64",)
    missing = []

    def array(sym, causality):
        if version == "3.0" and sym in variables:
            vr, c, kind, dims = variables[sym]
            if c == causality and kind in real and dims is not None and len(dims) == 1 and dims[0] > 0:
                return dims[0], (vr,)
            missing.append(f"{causality} Float64 array {sym!r} (1-D)")
            return 0, ()
        refs = []
        k = 1
        while f"{sym}[{k}]" in variables:
            vr, c, kind, _ = variables[f"{sym}[{k}]"]
            if c != causality or kind not in real:
                missing.append(f"{sym}[{k}] as a {real[0]} {causality} (it is a {kind} {c})")
                return 0, ()
            refs.append(vr)
            k += 1
        if not refs:
            size = "n" if sym == "x" else "m"
            what = f"{sym}[1]..{sym}[{size}]" if version == "2.0" else f"array {sym!r} (or {sym}[1]..)"
            missing.append(f"{causality}s {what}")
        return len(refs), tuple(refs)

    n, x_refs = array("x", "input")
    m, y_refs = array("y", "output")
    r_ref = None
    if "r" in variables and variables["r"][1] == "input":  # r of another causality is no port
        vr, c, kind, dims = variables["r"]
        if kind not in real or dims:
            missing.append(f"r as a scalar {real[0]} input (it is a {kind} input)")
        else:
            r_ref = vr
    return n, m, x_refs, y_refs, r_ref, missing


def _claimed_role(root, version):
    """The role ('controller', 'observer') an FMU claims with the port-convention annotation, or None.

    FMI 2.0: <VendorAnnotations><Tool name="homeo"><PortConvention role=…/>; FMI 3.0:
    <Annotations><Annotation type="homeo"><PortConvention role=…/> (docs/fmu_reference.md)."""
    if version == "2.0":
        tools = root.findall("VendorAnnotations/Tool[@name='homeo']")
    else:
        tools = root.findall("Annotations/Annotation[@type='homeo']")
    for tool in tools:
        claim = tool.find("PortConvention")
        if claim is not None:
            return claim.get("role", "controller")
    return None


def _describe_ports(variables):
    """The unit's inputs and outputs, in one short line, for an error message."""
    ins = [n for n, v in variables.items() if v[1] == "input"]
    outs = [n for n, v in variables.items() if v[1] == "output"]

    def short(names):
        if not names:
            return "none"
        return ", ".join(names[:8]) + (f", … ({len(names)} in all)" if len(names) > 8 else "")

    return f"it has inputs: {short(ins)}; outputs: {short(outs)}"


def inspect_fmu(path, require_ports=True):
    """Check the FMU at `path` without extracting it and return its `FmuInfo`.

    Refused (HomeoError): missing file, not a zip, truncated zip, entries escaping the folder
    (absolute, `..`, symbolic links), two entries for one path or a file that is also a folder,
    over-long names, no or malformed modelDescription.xml (a DOCTYPE or entity, value references
    or dimensions that are not plain numbers, arrays beyond `MAX_ARRAY_ELEMENTS`), FMI version
    other than 2.0/3.0, no CoSimulation interface, no binary for this platform, and — when
    `require_ports` — missing port variables x, y (and a mistyped r).
    """
    path = Path(path)
    with _opened(path) as (zf, digest):
        return _inspect_open(path, zf, digest, require_ports)[0]


def _inspect_open(path, zf, digest, require_ports):
    """`inspect_fmu` on the open zip `zf` of the file whose sha256 is `digest`; returns
    (FmuInfo, the checked modelDescription.xml bytes, {normalised name: ZipInfo})."""
    entries = _check_entries(path, zf)
    names = set(entries)
    if "modelDescription.xml" not in names or _is_folder(entries["modelDescription.xml"]):
        _fail(path, "no modelDescription.xml at the top of the zip; expected an FMU (FMI 2.0 or 3.0)")
    raw = _read_member(path, zf, entries["modelDescription.xml"], MAX_DESCRIPTION_BYTES)
    # Reading every member checks each CRC: a damaged or truncated archive is caught here.
    bad = _first_bad_member(zf)
    if bad:
        _fail(path, f"zip entry {bad!r} is damaged (CRC or length mismatch); expected an intact FMU")
    root = _parse_description(path, raw)

    version = root.get("fmiVersion")
    if version not in ("2.0", "3.0"):
        _fail(path, f"fmiVersion is {version!r}; expected '2.0' or '3.0'")
    cs = root.find("CoSimulation")
    if cs is None:
        iface = "Model Exchange only" if root.find("ModelExchange") is not None else "no interface element"
        _fail(
            path,
            f"{iface}: no <CoSimulation> element; homeo runs co-simulation units (FMI {version} CoSimulation)",
        )
    ident = cs.get("modelIdentifier")
    if not ident or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident):
        _fail(path, f"CoSimulation modelIdentifier is {ident!r}; expected a C identifier")
    guid = root.get("guid" if version == "2.0" else "instantiationToken") or ""

    plat = _PLATFORM_DIR[version]
    binary = f"binaries/{plat}/{ident}{_SHARED_SUFFIX}"
    has_sources = any(n.startswith("sources/") and n.endswith((".c", ".cpp")) for n in names)
    if binary not in names or _is_folder(entries[binary]):
        present = sorted(
            {
                n.split("/")[1]
                for n in names
                if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]
            }
        )
        where = f"binaries for: {', '.join(present)}" if present else "no binaries"
        hint = (
            f"; it ships sources: build one with `fmpy compile {path}`"
            if has_sources
            else "; it ships no sources to build one from"
        )
        _fail(path, f"no binary for this platform (expected {binary}; the FMU has {where}){hint}")

    variables = (_variables_fmi2 if version == "2.0" else _variables_fmi3)(path, root)
    n, m, x_refs, y_refs, r_ref, missing = _ports(path, version, variables)
    if require_ports and missing:
        _fail(path, f"missing port variables: {'; '.join(missing)} — {_describe_ports(variables)}")

    info = FmuInfo(
        path=path,
        fmi_version=version,
        model_identifier=ident,
        guid=guid,
        n_inputs=n,
        n_outputs=m,
        x_refs=x_refs,
        y_refs=y_refs,
        r_ref=r_ref,
        binary=binary,
        has_sources=has_sources,
        # FMI 2.0 spells the attributes ...FMUstate, FMI 3.0 ...FMUState
        can_get_set_state=(cs.get("canGetAndSetFMUstate") or cs.get("canGetAndSetFMUState")) == "true",
        can_serialize_state=(cs.get("canSerializeFMUstate") or cs.get("canSerializeFMUState")) == "true",
        sha256=digest,
        description_sha256=hashlib.sha256(raw).hexdigest(),
        variables={k: (v[0], v[1]) for k, v in variables.items()},
        port_role=_claimed_role(root, version),
        port_problems=tuple(missing),
    )
    return info, raw, entries


def _first_bad_member(zf):
    """Name of the first member whose data cannot be read back intact, or None."""
    for info in zf.infolist():
        if info.is_dir():
            continue
        try:
            with zf.open(info) as f:
                while f.read(1 << 20):
                    pass
        except (
            zipfile.BadZipFile,
            EOFError,
            OSError,
            NotImplementedError,
            RuntimeError,
            zipfile.LargeZipFile,
            zlib.error,
        ):
            return info.filename
    return None


def safe_extract(path, dest, require_ports=True):
    """Check the FMU at `path` (as `inspect_fmu`), then unpack it into the folder `dest`.

    The checks and the extraction read one open file. Every entry is written by this function under
    its normalised name, after verifying that its resolved target lies inside `dest`; nothing is
    ever written outside. Afterwards the extracted modelDescription.xml must be byte for byte the one
    checked (its sha256 is compared), else the extraction is refused. Returns the `FmuInfo`.
    """
    path = Path(path)
    dest = Path(dest)
    with _opened(path) as (zf, digest):
        info, raw, entries = _inspect_open(path, zf, digest, require_ports)
        dest.mkdir(parents=True, exist_ok=True)
        root = dest.resolve()
        for key, entry in entries.items():
            _extract_entry(path, zf, entry, root / PurePosixPath(key), root, dest)
    _verify_description(path, dest / "modelDescription.xml", info.description_sha256)
    return info


def _extract_entry(path, zf, entry, target, root, dest):
    """Write one entry at `target` (a folder entry: make the folder), refusing a target outside `root`."""
    target = target.resolve()
    if target != root and root not in target.parents:
        _fail(path, f"zip entry {entry.filename!r} would be written outside {dest}; refused")
    if _is_folder(entry):
        target.mkdir(parents=True, exist_ok=True)
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        with zf.open(entry) as src, open(target, "wb") as out:
            while block := src.read(1 << 20):
                out.write(block)
    except (zipfile.BadZipFile, EOFError, NotImplementedError, RuntimeError, zlib.error) as e:
        # the file changed since it was checked
        _fail(
            path,
            f"zip entry {entry.filename!r} could not be unpacked ({e}); the file changed while in use?",
        )
    if target.name.endswith(_SHARED_SUFFIX):
        os.chmod(target, 0o755)


def _verify_description(path, extracted, expected):
    """Refuse unless the file `extracted` has the sha256 `expected` (the checked modelDescription.xml)."""
    try:
        got = hashlib.sha256(extracted.read_bytes()).hexdigest()
    except OSError as e:
        _fail(path, f"the extracted modelDescription.xml cannot be read back ({e.strerror or e}); refused")
    if got != expected:
        _fail(
            path,
            f"the extracted modelDescription.xml (sha256 {got[:12]}…) is not the one checked "
            f"(sha256 {expected[:12]}…); refused",
        )


def main(argv=None):
    """`python -m homeo.fmu.archive X.fmu …`: the archive checks alone — nothing is extracted or loaded."""
    import sys

    status = 0
    for path in sys.argv[1:] if argv is None else argv:
        try:
            i = inspect_fmu(path, require_ports=False)
        except HomeoError as e:
            print(e, file=sys.stderr)
            status = 2
            continue
        print(
            f"{path}: FMI {i.fmi_version} co-simulation unit {i.model_identifier}, {i.n_inputs} inputs x, "
            f"{i.n_outputs} outputs y{', reward r' if i.r_ref is not None else ''}; binary {i.binary}; "
            f"sha256 {i.sha256}"
        )
    return status


if __name__ == "__main__":
    raise SystemExit(main())
