"""`homeo fmu check`: is this unit fit to hand to an importer? One verdict line per unit.

Checks, in order (the first failure stops that unit): the archive and its modelDescription.xml
(`homeo.fmu.archive.inspect_fmu`: safe entries, a binary for this platform), `fmpy validate`,
`fmutool -check` (fmu-manipulation-toolbox), a determinism rollout (two instances, every Float64
input driven by the same sequence, bit-identical Float64 outputs), and an FMU state round trip (save,
run on, restore, rerun: bit-identical; the same through serialized bytes) when the unit declares
it can. Any co-simulation unit can be checked, not only those following the port convention.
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
        return (
            f"{head}: {body}"
            if self.ok
            else f"{head}: {self.problem}" + (f" [passed: {body}]" if body else "")
        )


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


class _Driver:
    """Drives every Float64 (FMI 2.0: Real) input of a unit and reads every such output."""

    def __init__(self, folder, md):
        from homeo.fmu.run import Session

        self.s = Session(None, unzipdir=folder, model_description=md)
        floats = ("Real", "Float64")

        def size(v):
            return int(np.prod([int(d.start) for d in v.dimensions])) if getattr(v, "dimensions", None) else 1

        ins = [v for v in md.modelVariables if v.causality == "input" and v.type in floats]
        outs = [v for v in md.modelVariables if v.causality == "output" and v.type in floats]
        self.in_refs, self.n_in = [v.valueReference for v in ins], sum(size(v) for v in ins)
        self.out_refs, self.n_out = [v.valueReference for v in outs], sum(size(v) for v in outs)

    def step(self, u):
        f, s = self.s.fmu, self.s
        if self.in_refs:
            (f.setReal(self.in_refs, list(u)) if s.version == 2 else f.setFloat64(self.in_refs, list(u)))
        f.doStep(currentCommunicationPoint=s.t0 + s.k * s.h, communicationStepSize=s.h)
        s.k += 1
        if not self.out_refs:
            return np.zeros(0)
        return np.array(
            f.getReal(self.out_refs) if s.version == 2 else f.getFloat64(self.out_refs, self.n_out)
        )

    def get_state(self):
        f = self.s.fmu
        return f.getFMUstate() if self.s.version == 2 else f.getFMUState()

    def set_state(self, state):
        f = self.s.fmu
        f.setFMUstate(state) if self.s.version == 2 else f.setFMUState(state)

    def free_state(self, state):
        f = self.s.fmu
        f.freeFMUstate(state) if self.s.version == 2 else f.freeFMUState(state)

    def reserialize(self, state):
        """The state through bytes: serialize, free, deserialize."""
        f = self.s.fmu
        if self.s.version == 2:
            raw = f.serializeFMUstate(state)
            f.freeFMUstate(state)
            return f.deSerializeFMUstate(raw)
        raw = f.serializeFMUState(state)
        f.freeFMUState(state)
        return f.deserializeFMUState(raw)


def _rollout(folder, md, steps):
    d = _Driver(folder, md)
    try:
        us = test_inputs(d.n_in, steps)
        return np.array([d.step(u) for u in us])
    finally:
        d.s.close()


def _state_round_trip(folder, md, steps, serialize):
    d = _Driver(folder, md)
    try:
        us = test_inputs(d.n_in, steps)
        half = steps // 2
        for u in us[:half]:
            d.step(u)
        state = d.get_state()
        k = d.s.k
        first = np.array([d.step(u) for u in us[half:]])
        if serialize:
            state = d.reserialize(state)
        d.set_state(state)
        d.s.k = k
        second = np.array([d.step(u) for u in us[half:]])
        d.free_state(state)
        return np.array_equal(first, second)
    finally:
        d.s.close()


def check_fmu(path, steps=ROLLOUT_STEPS):
    """Run every check on the unit at `path`; returns a `Verdict` (never raises for a bad unit)."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    from homeo.fmu.archive import safe_extract

    path = Path(path)
    v = Verdict(path, ok=False)
    try:
        with tempfile.TemporaryDirectory(prefix="homeo-check-") as tmp:
            info = safe_extract(path, tmp, require_ports=False)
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
            a, b = _rollout(tmp, md, steps), _rollout(tmp, md, steps)
            if not (np.array_equal(a, b) and np.all(np.isfinite(a))):
                v.problem = (
                    "determinism: two instances with the same inputs differ or give non-finite outputs"
                )
                return v
            v.passed.append(f"determinism ({steps} steps)")
            # Capabilities as FMPy reads them (it knows both spellings, FMUstate / FMUState).
            can_state = bool(md.coSimulation.canGetAndSetFMUstate)
            can_serialize = bool(md.coSimulation.canSerializeFMUstate)
            if can_state:
                if not _state_round_trip(tmp, md, steps, serialize=False):
                    v.problem = "state round trip: the rerun after setFMUState differs"
                    return v
                if can_serialize and not _state_round_trip(tmp, md, steps, serialize=True):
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
