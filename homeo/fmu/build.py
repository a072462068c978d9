"""Build units into .fmu files: generate, compile with gcc, pack reproducibly.

`build_all()` writes every unit of `homeo.units` to `fmus/dist/fmi2/<Name>.fmu` and
`fmus/dist/fmi3/<Name>.fmu`, each with its sources (so that `fmpy compile` rebuilds it), a
linux64 / x86_64-linux binary, and a win64 / x86_64-windows binary when mingw-w64 is installed.

Reproducible: the GUID / instantiationToken is a uuid5 of the whole content; zip entries are
sorted, dated 1980-01-01 and carry fixed permissions; the binary is stripped. Incremental: a unit
is rebuilt only when the hash of its content, compiler flags and compiler version changed.
"""

import hashlib
import io
import os
import shutil
import subprocess
import tempfile
import threading
import uuid
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from homeo.errors import HomeoError
from homeo.fmu import generate

ROOT = Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"
GLUE = FMUS / "glue"
DIST = FMUS / "dist"
BUILD = FMUS / "build"
TOKEN_NAMESPACE = uuid.UUID("6f1c2d3e-8a4b-5c6d-9e0f-a1b2c3d4e5f6")
CFLAGS = (
    "-std=c99",
    "-O3",
    "-ffp-contract=off",
    "-Wall",
    "-Wextra",
    "-Wno-unused-parameter",
    "-shared",
    "-fPIC",
    "-fvisibility=hidden",
    "-s",
)
WINDOWS_CC = "x86_64-w64-mingw32-gcc"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
# binaries/ folder names per FMI version: (linux, windows)
PLATFORMS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}


def fmi_headers():
    """The FMI 2.0 / 3.0 headers shipped with FMPy."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


@dataclass
class Built:
    """One unit file: its path, whether it was (re)built now, and its token."""

    path: Path
    rebuilt: bool
    token: str


def unit_contents(unit, fmi_version):
    """Every text file of the unit except binaries: {path inside the .fmu: text}, with the token."""
    glue = ["unit.h", "instance.h", "instance.c", "model_util.h", f"fmi{fmi_version}.c"]
    model_dir = FMUS / unit.model
    if not model_dir.is_dir():
        raise HomeoError(f"unit {unit.name}: model folder {model_dir} not found")
    sources = {name: (GLUE / name).read_text() for name in glue}
    for path in sorted(model_dir.iterdir()):
        if path.suffix in (".c", ".h"):
            sources[path.name] = path.read_text()
    generated, sizes = generate.casadi_sources(unit)
    sources.update(generated)
    sources["config.h"] = generate.config_header(unit, sizes)
    sources["variables.c"] = generate.variables_source(unit)
    c_files = sorted(n for n in sources if n.endswith(".c"))
    files = {f"sources/{n}": text for n, text in sources.items()}
    files["modelDescription.xml"] = generate.model_description(unit, fmi_version, c_files)
    if fmi_version == 3:
        files["sources/buildDescription.xml"] = generate.build_description(unit, c_files)
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    token = "{" + str(uuid.uuid5(TOKEN_NAMESPACE, digest.hexdigest())) + "}"
    files = {n: t.replace(generate.TOKEN_PLACEHOLDER, token) for n, t in files.items()}
    return files, token


def _compiler_version(cc):
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None


def _compile(cc, sources_dir, output, extra=()):
    if not shutil.which(cc):
        raise HomeoError(
            f"building {output.stem}: the C compiler {cc} was not found (on Debian: apt install gcc)"
        )
    c_files = sorted(p.name for p in sources_dir.glob("*.c"))
    cmd = [cc, *CFLAGS, f"-I{fmi_headers()}", "-I.", *c_files, "-lm", "-o", str(output), *extra]
    r = subprocess.run(cmd, cwd=sources_dir, capture_output=True, text=True)
    if r.returncode != 0:
        raise HomeoError(f"compiling {output.name} failed:\n{r.stderr.strip()}")
    return r.stderr


def _zip_bytes(entries):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            z.writestr(info, entries[name], compresslevel=9)
    return buf.getvalue()


def build_unit(unit, fmi_version, dist=DIST, build=BUILD, force=False):
    """Build one unit for FMI `fmi_version` into `dist/fmi<v>/<Name>.fmu`; returns a `Built`."""
    files, token = unit_contents(unit, fmi_version)
    out = Path(dist) / f"fmi{fmi_version}" / f"{unit.name}.fmu"
    compilers = {"linux": "gcc"}
    if shutil.which(WINDOWS_CC):
        compilers["windows"] = WINDOWS_CC
    key = hashlib.sha256()
    for name in sorted(files):
        key.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    for platform, cc in sorted(compilers.items()):
        key.update(f"{platform}:{cc}:{' '.join(CFLAGS)}:{_compiler_version(cc)}".encode())
    stamp = Path(build) / f"fmi{fmi_version}" / f"{unit.name}.stamp"
    if not force and out.exists() and stamp.exists() and stamp.read_text() == key.hexdigest():
        return Built(out, False, token)

    linux_dir, windows_dir = PLATFORMS[fmi_version]
    entries = {n: t.encode() for n, t in files.items()}
    with tempfile.TemporaryDirectory(prefix=f"homeo-{unit.name}-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, text in files.items():
            if name.startswith("sources/"):
                (src / name[len("sources/") :]).write_text(text)
        so = Path(tmp) / f"{unit.name}.so"
        _compile("gcc", src, so)
        entries[f"binaries/{linux_dir}/{unit.name}.so"] = so.read_bytes()
        if "windows" in compilers:
            dll = Path(tmp) / f"{unit.name}.dll"
            _compile(WINDOWS_CC, src, dll, extra=("-static-libgcc",))
            entries[f"binaries/{windows_dir}/{unit.name}.dll"] = dll.read_bytes()
    data = _zip_bytes(entries)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp_out = out.with_name(
        f".{out.name}.{os.getpid()}.{threading.get_ident()}.tmp"
    )  # builds may run in parallel
    tmp_out.write_bytes(data)
    os.replace(tmp_out, out)
    stamp.parent.mkdir(parents=True, exist_ok=True)
    tmp_stamp = stamp.with_name(f".{stamp.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp_stamp.write_text(key.hexdigest())
    os.replace(tmp_stamp, stamp)
    return Built(out, True, token)


def build_all(units=None, dist=DIST, build=BUILD, force=False, versions=(2, 3), jobs=2):
    """Build every unit (default: `homeo.units.all_units()`) for FMI 2.0 and 3.0; list of `Built`."""
    if units is None:
        from homeo.units import all_units

        units = all_units()
    tasks = [(u, v) for u in units for v in versions]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(lambda t: build_unit(t[0], t[1], dist, build, force), tasks))


# ---------------------------------------------------------------------------------------------
# A unit declared outside homeo (`homeo fmu build --unit FILE.py`)
# ---------------------------------------------------------------------------------------------


def load_declaration(path):
    """The `Unit` declared by the Python file `path`: its `declare()` called without arguments, with
    the unit's model folder taken relative to the file's folder (fmus/README.md, "Adding a unit").
    Every mistake is one `HomeoError` line naming the file."""
    import dataclasses
    import importlib.util
    import sys

    from homeo.fmu.variables import Unit

    path = Path(path)
    where = f"--unit {path}"
    if not path.is_file():
        raise HomeoError(f"{where}: file not found")
    if path.suffix != ".py":
        raise HomeoError(f"{where}: expected a Python file (.py) with a declare() function")
    name = f"_homeo_declaration_{hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:12]}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except SyntaxError as e:
        raise HomeoError(f"{where}: syntax error at line {e.lineno}: {e.msg}") from None
    except HomeoError as e:
        raise HomeoError(f"{where}: {e}") from None
    except Exception as e:  # the user's own module failed: say what and where, in one line
        raise HomeoError(f"{where}: importing it raised {type(e).__name__}: {e}") from None
    finally:
        sys.modules.pop(name, None)
    declare = getattr(module, "declare", None)
    if not callable(declare):
        raise HomeoError(f"{where}: defines no declare() function; expected declare() returning a Unit")
    try:
        unit = declare()
    except HomeoError as e:
        raise HomeoError(f"{where}: {e}") from None
    except Exception as e:
        raise HomeoError(f"{where}: declare() raised {type(e).__name__}: {e}") from None
    if not isinstance(unit, Unit):
        raise HomeoError(
            f"{where}: declare() returned {type(unit).__name__}; expected a homeo.fmu.variables.Unit"
        )
    model_dir = (path.parent / unit.model).resolve()
    if not model_dir.is_dir():
        raise HomeoError(
            f"{where}: unit {unit.name}: model folder {model_dir} not found "
            f"(Unit.model {unit.model!r} is taken relative to {path.parent})"
        )
    missing = [f for f in ("model.c", "model.h") if not (model_dir / f).is_file()]
    if missing:
        raise HomeoError(f"{where}: unit {unit.name}: {' and '.join(missing)} not found in {model_dir}")
    return dataclasses.replace(unit, model=str(model_dir))


def build_declaration(path, out=None, force=False, versions=(2, 3)):
    """Build the unit declared by `path` (see `load_declaration`) into `out`/fmi2 and `out`/fmi3
    (default: a `dist` folder beside the declaration; the incremental stamps go to `out`/.build);
    returns the `Built` of each FMU."""
    unit = load_declaration(path)
    out = Path(path).parent / "dist" if out is None else Path(out)
    return [build_unit(unit, v, dist=out, build=out / ".build", force=force) for v in versions]
