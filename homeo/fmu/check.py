"""`homeo fmu check`: is this unit fit to hand to an importer? One verdict line per unit.

Checks, in order (the first failure stops that unit): the archive and its modelDescription.xml
(`homeo.fmu.archive.inspect_fmu`: safe entries, a binary for this platform, the port variables),
`fmpy validate`, `fmutool -check` (fmu-manipulation-toolbox), a determinism rollout (two instances,
the same inputs, bit-identical outputs), and an FMU state round trip (save, run on, restore, rerun:
bit-identical; the same through serialized bytes) when the unit declares it can.
"""

import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError

ROLLOUT_STEPS = 200


@dataclass
class Verdict:
    """The outcome for one unit: `ok`, the checks passed, and the reason it failed."""

    path: Path
    ok: bool
    passed: list = field(default_factory=list)
    problem: str = ""
    label: str = ""

    def line(self):
        """One line: ok/FAILED, the file, the unit and the checks (or the reason)."""
        head = f"{'ok    ' if self.ok else 'FAILED'} {self.path}"
        if self.label:
            head += f" ({self.label})"
        body = ", ".join(self.passed)
        return f"{head}: {body}" if self.ok else f"{head}: {self.problem}" + (f" [passed: {body}]" if body else "")


def test_inputs(n, steps):
    """The fixed input sequence of the rollouts: x_k[i] = 0.5 sin(2πk / (50 + 7i) + i)."""
    k = np.arange(steps)[:, None]
    i = np.arange(n)[None, :]
    return 0.5 * np.sin(2 * np.pi * k / (50 + 7 * i) + i)


def _fmutool(path):
    exe = Path(sys.executable).with_name("fmutool")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "fmu_manipulation_toolbox.cli.fmutool"]
    r = subprocess.run(cmd + ["-input", str(path), "-check"], capture_output=True, text=True, timeout=120)
    text = r.stdout + r.stderr
    if r.returncode != 0 or "ERROR" in text or "No semantic error" not in text or "compliant" not in text:
        lines = [ln.strip() for ln in text.splitlines() if "ERROR" in ln or "WARNING" in ln]
        return lines[0] if lines else f"fmutool exited with {r.returncode}"
    return None


def _rollout(folder, md, xs):
    from homeo.fmu.run import Session

    s = Session(None, unzipdir=folder, model_description=md)
    try:
        return np.array([s.step(x) for x in xs])
    finally:
        s.close()


def _state_round_trip(folder, md, xs, serialize):
    from homeo.fmu.run import Session

    half = len(xs) // 2
    s = Session(None, unzipdir=folder, model_description=md)
    try:
        for x in xs[:half]:
            s.step(x)
        state = s.fmu.getFMUState() if s.version == 3 else s.fmu.getFMUstate()
        k = s.k
        first = np.array([s.step(x) for x in xs[half:]])
        if serialize:
            if s.version == 3:
                raw = s.fmu.serializeFMUState(state)
                s.fmu.freeFMUState(state)
                state = s.fmu.deserializeFMUState(raw)
            else:
                raw = s.fmu.serializeFMUstate(state)
                s.fmu.freeFMUstate(state)
                state = s.fmu.deSerializeFMUstate(raw)
        s.fmu.setFMUState(state) if s.version == 3 else s.fmu.setFMUstate(state)
        s.k = k
        second = np.array([s.step(x) for x in xs[half:]])
        s.fmu.freeFMUState(state) if s.version == 3 else s.fmu.freeFMUstate(state)
        return np.array_equal(first, second)
    finally:
        s.close()


def check_fmu(path, steps=ROLLOUT_STEPS):
    """Run every check on the unit at `path`; returns a `Verdict` (never raises for a bad unit)."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    from homeo.fmu.archive import safe_extract

    path = Path(path)
    v = Verdict(path, ok=False)
    try:
        with tempfile.TemporaryDirectory(prefix="homeo-check-") as tmp:
            info = safe_extract(path, tmp)
            v.label = f"FMI {info.fmi_version} {info.model_identifier}"
            v.passed.append("archive")
            problems = validate_fmu(str(path))
            if problems:
                v.problem = f"fmpy validate: {problems[0]}"
                return v
            v.passed.append("fmpy validate")
            why = _fmutool(path)
            if why:
                v.problem = f"fmutool -check: {why}"
                return v
            v.passed.append("fmutool -check")
            md = read_model_description(tmp)
            xs = test_inputs(info.n_inputs, steps)
            a, b = _rollout(tmp, md, xs), _rollout(tmp, md, xs)
            if not (np.array_equal(a, b) and np.all(np.isfinite(a))):
                v.problem = f"determinism: two instances with the same inputs differ or give non-finite outputs"
                return v
            v.passed.append(f"determinism ({steps} steps)")
            # Capabilities as FMPy reads them (it knows both spellings, FMUstate / FMUState).
            can_state = bool(md.coSimulation.canGetAndSetFMUstate)
            can_serialize = bool(md.coSimulation.canSerializeFMUstate)
            if can_state:
                if not _state_round_trip(tmp, md, xs, serialize=False):
                    v.problem = "state round trip: the rerun after setFMUState differs"
                    return v
                if can_serialize and not _state_round_trip(tmp, md, xs, serialize=True):
                    v.problem = "state round trip: the rerun after deserializing the state differs"
                    return v
                v.passed.append("state round trip" + (" (serialized too)" if can_serialize else ""))
    except HomeoError as e:
        v.problem = str(e)
        return v
    except Exception as e:  # an importer's exception about this unit is the verdict, not a crash
        v.problem = f"{type(e).__name__}: {e}"
        return v
    v.ok = True
    return v


def check_all(paths, steps=ROLLOUT_STEPS):
    """Check every path; returns the list of `Verdict`s."""
    if not paths:
        raise HomeoError("fmu check: expected at least one .fmu file")
    return [check_fmu(p, steps) for p in paths]
