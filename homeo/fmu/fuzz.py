"""Robustness of a unit's C code: randomized FMI call sequences under sanitizers and valgrind.

For one FMU this module
- rebuilds the unit's shipped sources with `-fsanitize=address,undefined` and drives them with the
  call-sequence harness (`fuzz_fmi2.c` / `fuzz_fmi3.c`): random orders of FMI calls, random value
  references and values (NaN, ±Inf, ±1e300, denormals), damaged serialized states, two instances;
- runs the same harness on the unit's *shipped* binary under valgrind memcheck;
- runs N instantiate/step/free cycles of the shipped binary and reports the resident-memory growth.

Any sanitizer report, valgrind error, leak or crash makes the check fail. Long form:

    python -m homeo.fmu.fuzz fmus/dist/fmi2/*.fmu fmus/dist/fmi3/*.fmu --seeds 50 --ops 20000 --cycles 10000
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from homeo.errors import HomeoError
from homeo.fmu.archive import safe_extract

HERE = Path(__file__).parent
SANITIZE = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=undefined"]
SAN_ENV = {
    "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=66",
    "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1:exitcode=67",
    "LSAN_OPTIONS": "exitcode=68",
}


@dataclass
class FuzzResult:
    """One harness run: the command's summary counters (key=value) and whether it ended clean."""

    fmu: str
    mode: str
    clean: bool
    counters: dict
    report: str  # the first lines of any sanitizer/valgrind report


def _fmi_headers():
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _sources(unpacked, version):
    """The unit's C sources as listed by its FMU (FMI 2 <SourceFiles>, FMI 3 buildDescription.xml)."""
    names = []
    if version == "2.0":
        root = ET.parse(unpacked / "modelDescription.xml").getroot()
        names = [f.get("name") for f in root.findall("CoSimulation/SourceFiles/File")]
    else:
        bd = unpacked / "sources" / "buildDescription.xml"
        if bd.exists():
            names = [f.get("name") for f in ET.parse(bd).getroot().iter("SourceFile")]
    if not names:
        names = sorted(p.name for p in (unpacked / "sources").glob("*.c"))
    if not names:
        raise HomeoError(f"{unpacked}: the FMU ships no C sources; the sanitizer build needs them")
    return [unpacked / "sources" / n for n in names]


def _run(cmd, env=None, timeout=600):
    full_env = {**os.environ, **(env or {})}
    return subprocess.run(cmd, capture_output=True, text=True, env=full_env, timeout=timeout)


def _compile(cmd):
    r = _run(cmd)
    if r.returncode != 0:
        raise RuntimeError(f"compile failed: {' '.join(map(str, cmd))}\n{r.stderr}")


class Harness:
    """A unit unpacked in a work folder, with its sanitizer build and the harness executables."""

    def __init__(self, fmu, work):
        self.fmu = Path(fmu)
        self.work = Path(work)
        self.unpacked = self.work / "unit"
        self.info = safe_extract(self.fmu, self.unpacked, require_ports=False)
        v = self.info.fmi_version
        self.tag = "fmi2" if v == "2.0" else "fmi3"
        self.resources = (
            (self.unpacked / "resources").as_uri() if v == "2.0" else str(self.unpacked / "resources") + "/"
        )
        self.shipped = self.unpacked / self.info.binary
        self.refs = self._refs()

    def _refs(self, inputs_only=False):
        """Value references of the Real/Float64 variables (FMI 3: 'vr:count' for arrays)."""
        root = ET.parse(self.unpacked / "modelDescription.xml").getroot()

        def wanted(v):
            return not inputs_only or v.get("causality") == "input"

        if self.tag == "fmi2":
            return [
                sv.get("valueReference")
                for sv in root.iter("ScalarVariable")
                if sv.find("Real") is not None and wanted(sv)
            ]
        starts = {v.get("valueReference"): v.get("start") for v in root.find("ModelVariables")}
        out = []
        for v in root.find("ModelVariables").findall("Float64"):
            if not wanted(v):
                continue
            count = 1
            for d in v.findall("Dimension"):
                count *= int(d.get("start") or starts.get(d.get("valueReference")) or 1)
            out.append(f"{v.get('valueReference')}:{count}")
        return out

    def build(self, sanitize):
        """Compile the harness (and, with `sanitize`, the unit from its sources); return (exe, lib)."""
        flags = ["-std=c99", "-D_POSIX_C_SOURCE=200809L", "-g", "-O1", f"-I{_fmi_headers()}"]
        flags += SANITIZE if sanitize else []
        suffix = "asan" if sanitize else "plain"
        exe = self.work / f"harness_{self.tag}_{suffix}"
        _compile(["gcc", *flags, str(HERE / f"fuzz_{self.tag}.c"), "-ldl", "-lm", "-o", str(exe)])
        lib = self.shipped
        if sanitize:
            lib = self.work / f"{self.info.model_identifier}_asan.so"
            srcs = [str(s) for s in _sources(self.unpacked, self.info.fmi_version)]
            _compile(
                [
                    "gcc",
                    *flags,
                    "-shared",
                    "-fPIC",
                    f"-I{self.unpacked / 'sources'}",
                    *srcs,
                    "-lm",
                    "-o",
                    str(lib),
                ]
            )
        return exe, lib

    def _args(self, lib, mode, *numbers):
        refs = self._refs(inputs_only=True) if mode == "cycles" else self.refs
        return [str(lib), self.info.guid, self.resources, mode, *map(str, numbers), *refs]

    def run(self, exe, lib, mode, *numbers, valgrind=False):
        cmd = [str(exe), *self._args(lib, mode, *numbers)]
        env = SAN_ENV
        if valgrind:
            cmd = [
                "valgrind",
                "--error-exitcode=69",
                "--leak-check=full",
                "--errors-for-leak-kinds=definite,indirect",
                "--show-leak-kinds=definite,indirect",
                "-q",
                *cmd,
            ]
            env = {}
        r = _run(cmd, env=env)
        counters = {}
        for tok in r.stdout.split():
            k, _, v = tok.partition("=")
            if v.lstrip("-").isdigit():
                counters[k] = int(v)
        noisy = [ln for ln in r.stderr.splitlines() if ln.strip()]
        clean = r.returncode == 0 and not noisy and bool(counters)
        label = f"{mode}{' valgrind' if valgrind else ''} {' '.join(map(str, numbers))}"
        return FuzzResult(str(self.fmu), label, clean, counters, "\n".join(noisy[:40]))


CRT_OBJECTS = {"completed.0", "__dso_handle", "__TMC_END__"}  # the C runtime's own, in every .so


def writable_globals(fmu, work):
    """Objects of the unit's C code in writable sections (.data, .bss): mutable global state.

    The shipped binary is stripped, so the unit is rebuilt from its sources (unstripped) and its
    symbol table read with objdump (at -O0, so no unused static is optimised away); read-only
    tables (.rodata, .data.rel.ro) are fine.
    """
    h = Harness(fmu, work)
    lib = h.work / f"{h.info.model_identifier}_symbols.so"
    srcs = [str(p) for p in _sources(h.unpacked, h.info.fmi_version)]
    _compile(
        [
            "gcc",
            "-std=c99",
            "-O0",
            "-shared",
            "-fPIC",
            f"-I{_fmi_headers()}",
            f"-I{h.unpacked / 'sources'}",
            *srcs,
            "-lm",
            "-o",
            str(lib),
        ]
    )
    table = _run(["objdump", "-t", str(lib)]).stdout
    found = []
    for line in table.splitlines():
        parts = line.split()
        if len(parts) >= 6 and parts[-3] in (".data", ".bss") and parts[-1] not in CRT_OBJECTS:
            found.append(f"{parts[-1]} ({parts[-3]}, {int(parts[-2], 16)} bytes)")
    return found


def check_unit(
    fmu, seeds=range(3), ops=2000, cycles=10_000, valgrind_ops=500, valgrind_cycles=200, work=None
):
    """Fuzz one FMU: a sanitizer run per seed, valgrind runs (a call sequence of `valgrind_ops`
    calls, `valgrind_cycles` instantiate/free cycles), and `cycles` plain cycles with RSS sampled.
    Returns [FuzzResult]."""
    tmp = tempfile.mkdtemp(prefix="homeo-fuzz-") if work is None else work
    try:
        h = Harness(fmu, tmp)
        results = []
        exe, lib = h.build(sanitize=True)
        for seed in seeds:
            results.append(h.run(exe, lib, "fuzz", seed, ops))
        plain_exe, shipped = h.build(sanitize=False)
        if valgrind_ops and shutil.which("valgrind"):
            results.append(h.run(plain_exe, shipped, "fuzz", 12345, valgrind_ops, valgrind=True))
            if valgrind_cycles:
                results.append(h.run(plain_exe, shipped, "cycles", valgrind_cycles, valgrind=True))
        if cycles:
            results.append(h.run(plain_exe, shipped, "cycles", cycles))
        return results
    finally:
        if work is None:
            shutil.rmtree(tmp, ignore_errors=True)


def format_result(r):
    c = r.counters
    extra = ""
    if "rss_kb_end" in c and "valgrind" not in r.mode:  # under valgrind RSS holds its freed-block queue
        extra = f" rss {c['rss_kb_at_10pct']} kB at 10% → {c['rss_kb_end']} kB at end (growth {c['rss_kb_end'] - c['rss_kb_at_10pct']} kB)"
    status = "clean" if r.clean else "FAILED"
    calls = sum(c.get(k, 0) for k in ("ok", "warning", "discard", "error", "fatal", "other"))
    return f"{Path(r.fmu).name:28s} {r.mode:24s} {status:6s} calls {calls:7d} (ok {c.get('ok', 0)}, error {c.get('error', 0)}){extra}"


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m homeo.fmu.fuzz", description=__doc__.split("\n")[0])
    p.add_argument("fmus", nargs="+")
    p.add_argument("--seeds", type=int, default=10, help="number of random call sequences per unit")
    p.add_argument("--ops", type=int, default=5000, help="FMI calls per sequence")
    p.add_argument("--cycles", type=int, default=10_000, help="instantiate/free cycles")
    p.add_argument("--valgrind-ops", type=int, default=2000, help="calls in the valgrind sequence (0: skip)")
    a = p.parse_args(argv)
    failed = 0
    for fmu in a.fmus:
        for r in check_unit(fmu, range(a.seeds), a.ops, a.cycles, a.valgrind_ops):
            print(format_result(r), flush=True)
            if not r.clean:
                failed += 1
                print(r.report)
    print(f"{failed} failing run(s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
