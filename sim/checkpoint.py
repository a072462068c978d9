"""Interrupt and resume a run: SIGINT/SIGTERM stop the loop at a step boundary, the time series
is flushed and a checkpoint is written; `homeo run --resume DIR` continues the run in DIR.

The checkpoint (`<run folder>/checkpoint/`) holds, after the last completed step K:

    state.json           K, t_K, the last motor command y_{K−1}, the trunk x at step K−1 (for the
                         reward), the sensor-noise generator's state and the noise it drew
                         ahead, and per unit its FMU file's sha256 and its serialized-state file
    units/<name>.state   the unit's serialized FMU state (fmi2SerializeFMUstate / fmi3SerializeFMUState)
    physics.bullet       the PyBullet world (saveBullet), or, for a plant FMU world (sim.plant),
    world.state          the plant's serialized FMU state (exact, as the units')

Resuming restores the units from their serialized states (exact: the state is the unit's whole
memory) and the noise generator (exact). For the physics there are two ways:
- "replay" (the default): a fresh hexapod, settled as at the start, is driven with the commands
  y_0 … y_{K−1} from timeseries.csv (stored with 17 significant digits, so exactly). Bullet is
  deterministic for identical commands, so the world is bit-identical to the live one and the
  resumed run continues exactly as if never interrupted. Cost: the physics alone for K steps.
- "snapshot": `restoreState` from physics.bullet — instant, but Bullet does not reproduce a live
  continuation exactly (its contact/warm-start caches are not part of the snapshot), so the
  trajectory drifts away from the uninterrupted one after step K.
"""

import hashlib
import json
import os
import shutil
import signal
import threading
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError
from sim.isolation import interrupted_by
from sim.master import COLUMNS

CHECKPOINT = "checkpoint"


class RunInterrupted(HomeoError):
    """The run was stopped by a signal; a checkpoint was written. `exit_status` is 128 + signal."""

    def __init__(self, signum, step, t, folder):
        self.signum, self.step, self.folder = signum, step, folder
        self.exit_status = 128 + signum
        name = signal.Signals(signum).name
        where = (
            f"time series flushed and checkpoint written; continue with `homeo run --resume {folder}`"
            if folder is not None
            else "no run folder, nothing to resume"
        )
        super().__init__(f"interrupted by {name} after step {step} (t = {t:.6g} s); {where}")


class StopSignals:
    """While active, SIGINT and SIGTERM only set `signum`; the loop polls `requested()` each step.

    A second signal of either kind raises KeyboardInterrupt at once (for a loop that hangs).
    Outside the main thread signals cannot be caught; the context then does nothing.
    """

    def __init__(self):
        self.signum = None
        self._old = {}

    def requested(self):
        return self.signum is not None

    def _handle(self, signum, frame):
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def __enter__(self):
        interrupted_by(self)  # an isolated unit that hangs stops waiting on a signal
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc):
        interrupted_by(None)
        for s, old in self._old.items():
            signal.signal(s, old)
        self._old.clear()
        return False


def _sha256(data):
    return hashlib.sha256(data).hexdigest()


def settings_of(config):
    """The part of a resolved config a checkpoint must match: everything but `output` (where and
    how the results are drawn does not change what the loop computes)."""
    return {k: v for k, v in config.items() if k != "output"}


def _state_sha256(state):
    """sha256 of state.json's content without its own hash (sorted keys, repr floats)."""
    body = {k: v for k, v in state.items() if k != "state_sha256"}
    return _sha256(json.dumps(body, sort_keys=True).encode())


def write_checkpoint(folder, master, units, config):
    """Write `<folder>/checkpoint/` for the state after master.k completed steps; return its path.

    state.json records, beside the loop's state, the sha256 of every file the checkpoint holds, of
    the time series' header and first k rows, and the settings of the resolved `config`
    (`settings_of`), and its own hash: `verify` refuses a checkpoint that does not match them. The
    new checkpoint is written beside the old one and replaces it only when whole."""
    from sim.results import rows_sha256

    folder = Path(folder)
    cp, tmp, old = folder / CHECKPOINT, folder / (CHECKPOINT + ".tmp"), folder / (CHECKPOINT + ".old")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "units").mkdir(parents=True)
    unit_entries = {}
    for unit, _ in units:
        if getattr(unit, "fmu", None) is None:
            raise HomeoError(f"units.{unit.name}: only FMU units can be checkpointed")
        if not (unit.info.can_serialize_state and unit.info.can_get_set_state):
            raise HomeoError(
                f"{unit.path}: unit {unit.name!r} cannot serialize its FMU state "
                f"(canSerializeFMUstate); the run cannot be checkpointed"
            )
        data = unit.instance.saved_state()
        name = f"units/{unit.name}.state"
        (tmp / name).write_bytes(data)
        unit_entries[unit.name] = {"state": name, "sha256": unit.info.sha256, "state_sha256": _sha256(data)}
    physics = master.world.save(tmp)
    state = {
        "t": master.t0 + master.k * master.h,
        "units": unit_entries,
        "physics": physics,
        "physics_sha256": _sha256((tmp / physics).read_bytes()),
        "rows_sha256": rows_sha256(folder / "timeseries.csv", master.k),
        "settings": settings_of(config),
        **master.get_state(),
    }
    state["state_sha256"] = _state_sha256(state)
    (tmp / "state.json").write_text(json.dumps(state, indent=2) + "\n", encoding="utf-8")
    for f in [*tmp.rglob("*"), tmp / "units", tmp]:  # durable before it replaces the old one
        fd = os.open(f, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    shutil.rmtree(old, ignore_errors=True)
    if cp.exists():
        cp.rename(old)  # kept until the new checkpoint is in place
    tmp.rename(cp)
    shutil.rmtree(old, ignore_errors=True)
    return cp


def remove_checkpoint(folder):
    """Remove a used-up checkpoint (and any leftover of one being written)."""
    for name in (CHECKPOINT, CHECKPOINT + ".tmp", CHECKPOINT + ".old"):
        shutil.rmtree(Path(folder) / name, ignore_errors=True)


def _differs(a, b, prefix=""):
    """The first dotted key at which the settings `a` and `b` differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{prefix}{k}"
            d = _differs(a[k], b[k], f"{prefix}{k}.")
            if d is not None:
                return d
        return None
    return None if a == b else prefix.rstrip(".")


def verify(folder, state, config):
    """Refuse, in one line naming what differs, a checkpoint that does not belong to this folder
    or was damaged: state.json's own hash, the settings of `config` (the folder's config.toml),
    the time series' first k rows, every unit state and the physics file."""
    from sim.results import rows_sha256

    folder = Path(folder)
    cp = folder / CHECKPOINT
    where = f"{cp / 'state.json'}"
    if not isinstance(state, dict) or "state_sha256" not in state:
        raise HomeoError(
            f"{where}: no integrity record (damaged, or written by a homeo without one); the run cannot "
            "be resumed from it"
        )
    if state["state_sha256"] != _state_sha256(state):
        raise HomeoError(
            f"{where}: damaged (its content does not match its sha256); the run cannot be resumed"
        )
    key = _differs(state["settings"], json.loads(json.dumps(settings_of(config))))
    if key is not None:
        raise HomeoError(
            f"{folder / 'config.toml'}: {key} differs from the settings the checkpoint was written with "
            f"({where}); only output.* may change between an interruption and its resume"
        )
    k = int(state["k"])
    csv = folder / "timeseries.csv"
    if rows_sha256(csv, k) != state["rows_sha256"]:
        raise HomeoError(
            f"{csv}: its header and first {k} rows differ from those the checkpoint was written after; "
            "the run cannot be resumed from this folder"
        )
    files = [(e["state"], e["state_sha256"]) for e in state["units"].values()]
    for name, sha in [*files, (state["physics"], state["physics_sha256"])]:
        path = cp / name
        if not path.is_file() or _sha256(path.read_bytes()) != sha:
            raise HomeoError(
                f"{path}: missing or damaged (sha256 differs from state.json); the run cannot be resumed"
            )


def read_rows(folder, k, columns=COLUMNS):
    """The first `k` rows of `<folder>/timeseries.csv` (exact: written with 17 significant digits)."""
    path = Path(folder) / "timeseries.csv"
    rows = (
        np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, max_rows=k) if k else np.zeros((0, len(columns)))
    )
    if rows.shape != (k, len(columns)):
        raise HomeoError(
            f"{path}: expected at least {k} rows of {len(columns)} columns for the checkpoint, "
            f"got {rows.shape[0]}"
        )
    return rows


def load_checkpoint(folder):
    """state.json of `<folder>/checkpoint/`, or a HomeoError saying what is missing. A checkpoint
    left as checkpoint.old by a write that did not finish is put back first."""
    folder = Path(folder)
    if not (folder / CHECKPOINT).exists() and (folder / (CHECKPOINT + ".old")).is_dir():
        (folder / (CHECKPOINT + ".old")).rename(folder / CHECKPOINT)
    path = folder / CHECKPOINT / "state.json"
    if not path.is_file():
        raise HomeoError(
            f"{Path(folder)}: no checkpoint ({CHECKPOINT}/state.json) to resume from; "
            f"expected the folder of an interrupted `homeo run`"
        )
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise HomeoError(f"{path}: damaged ({e}); the run cannot be resumed") from None


def restore(folder, state, master, units, config, physics="replay", on_replay=None):
    """Bring a fresh `master` (its hexapod settled, its units initialised) to the checkpointed step,
    once the checkpoint was verified against the folder and `config` (`verify`).

    Returns the K rows already computed (read back from timeseries.csv). With "replay",
    `on_replay(i)` is called after the physics of step i has been replayed (e.g. to render the
    frames of the steps before the interruption again: the world is the same).
    """
    folder = Path(folder)
    verify(folder, state, config)
    k = int(state["k"])
    rows = read_rows(folder, k, master.columns)
    for unit, _ in units:
        entry = state["units"].get(unit.name)
        if entry is None:
            raise HomeoError(f"{folder / CHECKPOINT}: no state for unit {unit.name!r}")
        if entry["sha256"] != unit.info.sha256:
            raise HomeoError(
                f"{unit.path}: not the FMU the run started with (sha256 differs); "
                f"expected the file recorded in {folder / 'meta.json'}"
            )
        unit.instance.restore_saved_state((folder / CHECKPOINT / entry["state"]).read_bytes())
    motors = rows[:, [i for i, c in enumerate(master.columns) if c[0] == "y" and c[1:].isdigit()]]
    master.world.restore(folder / CHECKPOINT, state["physics"], motors, physics, on_replay)
    master.set_state(state)
    return rows
