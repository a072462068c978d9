"""`homeo fmu check`: is this co-simulation FMU fit to hand to an importer? One verdict line per file.

Any co-simulation FMU (FMI 2.0 or 3.0) can be checked, homeo's units and anyone else's. The checks,
in order (the first failure stops that file):

1. archive: the zip and its modelDescription.xml (`homeo.fmu.archive`: safe entries, a binary for
   this platform, a CoSimulation interface);
2. fmpy validate (the schema and FMPy's rules);
3. fmutool -check (fmu-manipulation-toolbox);
4. lifecycle: instantiate, initialise, `steps` doSteps of the default experiment's step size with
   the default inputs (nothing set), terminate, free; every Float64 output finite;
5. determinism: two instances, every Float64 input driven by the same sequence (clipped to its
   min/max), bit-identical Float64 outputs;
6. state round trip (only when the FMU declares canGetAndSetFMUState; through serialized bytes too
   when it declares canSerializeFMUState): save, run on, restore, rerun: bit-identical;
7. ports: the port convention (x inputs, y outputs, optional reward r) — only when the FMU claims it
   (the homeo annotation, docs/fmu_reference.md) or the caller asks (`--ports`).

The verdict line names the checks that passed and those that did not apply, and why.
An FMU that asks to stop (FMI 3.0: doStep's terminateSimulation; FMI 2.0: fmi2Discard with the
status fmi2Terminated) ends a rollout early; the line says at which step.
"""

import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError
from homeo.fmu.instance import Instance

ROLLOUT_STEPS = 200
DEFAULT_STEP = 0.01  # when the FMU's DefaultExperiment gives no step size
_FLOATS = ("Real", "Float64")


@dataclass
class Verdict:
    """The outcome for one file: `ok`, the checks passed, those not applied, and why it failed."""

    path: Path
    ok: bool
    passed: list = field(default_factory=list)
    problem: str = ""
    label: str = ""
    not_applied: list = field(default_factory=list)

    def line(self):
        """One line: ok/FAILED, the file, the unit, the checks passed (or the reason), those not applied."""
        head = f"{'ok    ' if self.ok else 'FAILED'} {self.path}"
        if self.label:
            head += f" ({self.label})"
        body = ", ".join(self.passed)
        skipped = f"; not applied: {', '.join(self.not_applied)}" if self.not_applied else ""
        if self.ok:
            return f"{head}: {body}{skipped}"
        return f"{head}: {self.problem}" + (f" [passed: {body}]" if body else "")


def test_inputs(n, steps):
    """The fixed input sequence of the rollouts: x_k[i] = 0.5 sin(2πk / (50 + 7i) + i)."""
    k = np.arange(steps)[:, None]
    i = np.arange(n)[None, :]
    return 0.5 * np.sin(2 * np.pi * k / (50 + 7 * i) + i)


def _fmutool(path):
    """None if fmutool -check finds nothing, else its first error or warning line."""
    exe = Path(sys.executable).with_name("fmutool")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "fmu_manipulation_toolbox.cli.fmutool"]
    r = subprocess.run(cmd + ["-input", str(path), "-check"], capture_output=True, text=True, timeout=120)
    text = r.stdout + r.stderr
    if r.returncode != 0 or "ERROR" in text or "No semantic error" not in text or "compliant" not in text:
        lines = [ln.strip() for ln in text.splitlines() if "ERROR" in ln or "WARNING" in ln]
        return lines[0] if lines else f"fmutool exited with {r.returncode}"
    return None


def _size(v):
    """Number of scalar values of a variable (FMPy resolves arrays sized by structural parameters)."""
    return int(np.prod(v.shape)) if getattr(v, "shape", None) else 1


class StepFailed(Exception):
    """A call into the FMU failed: the message names the call, the step and the FMU's reason."""


class _Instance(Instance):
    """One initialised instance of any co-simulation FMU (`homeo.fmu.instance.Instance`).

    Reads every Float64 (FMI 2.0: Real) output; `step(u)` sets every Float64 input (u: their values
    in declaration order, or None for the defaults) and takes one doStep of h. A refused call is a
    StepFailed naming it and the FMU's last message."""

    def __init__(self, folder, md):
        ex = md.defaultExperiment
        self.t0 = float(ex.startTime) if ex is not None and ex.startTime is not None else 0.0
        self.h = float(ex.stepSize) if ex is not None and ex.stepSize else DEFAULT_STEP
        self.k, self.terminated_at = 0, None
        ins = [v for v in md.modelVariables if v.causality == "input" and v.type in _FLOATS]
        outs = [v for v in md.modelVariables if v.causality == "output" and v.type in _FLOATS]
        self.in_refs, self.n_in = [v.valueReference for v in ins], sum(_size(v) for v in ins)
        self.out_refs, self.n_out = [v.valueReference for v in outs], sum(_size(v) for v in outs)
        self.low = np.concatenate([[_bound(v.min, -np.inf)] * _size(v) for v in ins]) if ins else np.zeros(0)
        self.high = np.concatenate([[_bound(v.max, np.inf)] * _size(v) for v in ins]) if ins else np.zeros(0)
        self.messages = []
        log = lambda status, category, text: self.messages.append(text)  # noqa: E731
        try:
            super().__init__(folder, md, "check", log)
        except HomeoError:
            reason = self.messages[-1] if self.messages else self.refusal
            raise StepFailed(f"instantiate failed: {reason}") from None
        try:
            self.initialize(self.t0)
        except BaseException:
            self.close()
            raise

    def gate(self, function, status):
        """The status gate, with the checker's verdicts: a failure becomes StepFailed naming the call
        (and the step of a doStep) and the FMU's last message; FMI 2.0's fmi2Discard with the
        status fmi2Terminated is the FMU asking to stop."""
        from fmpy.fmi1 import FMICallException

        if function == "fmi2DoStep" and status == 2 and self.asks_to_stop():
            self.terminated_at = self.k + 1
            return
        try:
            super().gate(function, status)
        except FMICallException as e:
            reason = self.messages[-1] if self.messages else str(e)
            where = (
                f" at step {self.k} (t = {self.t0 + self.k * self.h:.17g})"
                if function.endswith("DoStep")
                else ""
            )
            raise StepFailed(f"{function}{where} failed: {reason}") from None

    def step(self, u=None):
        """Set the Float64 inputs to u (unless None), take doStep(t_k, h), return the Float64 outputs."""
        if u is not None and self.in_refs:
            self.set_real(self.in_refs, np.clip(u, self.low, self.high))
        if self.do_step(self.t0 + self.k * self.h, self.h):  # FMI 3.0's terminateSimulation
            self.terminated_at = self.k + 1
        self.k += 1
        return self.outputs()

    def outputs(self):
        """Every Float64 output, as one array."""
        if not self.out_refs:
            return np.zeros(0)
        return np.array(self.get_real(self.out_refs, self.n_out))

    def reserialize(self, state):
        """The state through bytes: serialize, free, deserialize."""
        raw = self.serialize_state(state)
        self.free_state(state)
        return self.deserialize_state(raw)


def _bound(value, default):
    return float(value) if value is not None else default


def _rollout(folder, md, steps, driven):
    """Outputs of one instance over `steps` doSteps (fewer if the FMU asks to terminate), and the
    step at which it asked (or None). Inputs: the test sequence when `driven`, else the defaults."""
    d = _Instance(folder, md)
    try:
        us = test_inputs(d.n_in, steps) if driven else [None] * steps
        rows = []
        for u in us:
            rows.append(d.step(u))
            if d.terminated_at is not None:
                break
        d.close(strict=True)
        return np.array(rows), d.terminated_at, d.h
    finally:
        d.close()


def _state_round_trip(folder, md, steps, serialize):
    """Whether save, run on, restore (through bytes when `serialize`), rerun gives the same outputs."""
    d = _Instance(folder, md)
    try:
        us = test_inputs(d.n_in, steps)
        half = steps // 2
        for u in us[:half]:
            d.step(u)
        state = d.get_state()
        k = d.k
        first = np.array([d.step(u) for u in us[half:]])
        if serialize:
            state = d.reserialize(state)
        d.set_state(state)
        d.k = k
        second = np.array([d.step(u) for u in us[half:]])
        d.free_state(state)
        return np.array_equal(first, second)
    finally:
        d.close()


def _port_problem(info, asked):
    """Why the FMU does not follow the port convention it claims (or is asked for), or None."""
    role = info.port_role or "controller"
    problems = [p for p in info.port_problems if role == "controller" or "output" not in p]
    if problems:
        why = "claims the port convention" if info.port_role else "checked with --ports"
        return f"ports ({why}, role {role}): missing {'; '.join(problems)}"
    return None


def _check_ports(v, info, ports):
    """Add the port check to the verdict `v` when it applies; returns False if it failed."""
    if not (info.port_role or ports):
        v.not_applied.append("ports (the FMU does not claim the port convention; --ports checks them)")
        return True
    why = _port_problem(info, ports)
    if why:
        v.problem = why
        return False
    reward = ", reward r" if info.r_ref is not None else ""
    role = info.port_role or "controller"
    v.passed.append(f"ports ({role}, {info.n_inputs} → {info.n_outputs}{reward})")
    return True


def _check_runs(v, tmp, md, steps):
    """Lifecycle, determinism and state round trip into the verdict `v`; returns False if one failed."""
    a, stop, h = _rollout(tmp, md, steps, driven=False)
    if not np.all(np.isfinite(a)):
        v.problem = "lifecycle: a Float64 output is not finite with the default inputs"
        return False
    done = f"{len(a)} steps of h = {h:g}" + (f", stop requested at step {stop}" if stop else "")
    v.passed.append(f"lifecycle ({done})")
    (a, _, _), (b, _, _) = _rollout(tmp, md, steps, driven=True), _rollout(tmp, md, steps, driven=True)
    if not (np.array_equal(a, b) and np.all(np.isfinite(a))):
        v.problem = "determinism: two instances with the same inputs differ or give non-finite outputs"
        return False
    v.passed.append("determinism")
    # Capabilities as FMPy reads them (it knows both spellings, FMUstate / FMUState).
    if not md.coSimulation.canGetAndSetFMUstate:
        v.not_applied.append("state round trip (canGetAndSetFMUState is false)")
        return True
    if stop is not None:
        v.not_applied.append("state round trip (the FMU terminates the rollout)")
        return True
    serialize = bool(md.coSimulation.canSerializeFMUstate)
    if not _state_round_trip(tmp, md, steps, serialize=False):
        v.problem = "state round trip: the rerun after setFMUState differs"
        return False
    if serialize and not _state_round_trip(tmp, md, steps, serialize=True):
        v.problem = "state round trip: the rerun after deserializing the state differs"
        return False
    v.passed.append("state round trip" + (" (serialized too)" if serialize else ""))
    return True


def check_fmu(path, steps=ROLLOUT_STEPS, ports=False):
    """Run every check on the FMU at `path`; returns a `Verdict` (never raises for a bad FMU).

    `ports`: check the port convention even when the FMU does not claim it."""
    from fmpy.validation import validate_fmu

    from homeo.fmu.access import read_description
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
            md = read_description(tmp, path)
            if not _check_runs(v, tmp, md, steps) or not _check_ports(v, info, ports):
                return v
    except StepFailed as e:
        v.problem = str(e)
        return v
    except HomeoError as e:
        v.problem = str(e)
        return v
    except Exception as e:  # an importer's exception about this FMU is the verdict, not a crash
        v.problem = f"{type(e).__name__}: {e}".splitlines()[0]
        return v
    v.ok = True
    return v


def check_all(paths, steps=ROLLOUT_STEPS, ports=False):
    """Check every path; returns the list of `Verdict`s."""
    if not paths:
        raise HomeoError("fmu check: expected at least one .fmu file")
    return [check_fmu(p, steps, ports=ports) for p in paths]
