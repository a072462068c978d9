"""The compiled control step (sim/cstep.c): the master's work around one FMU controller in one call.

`Master` uses it when its only unit is an FMU controller wired directly (the hexapod loop of
`homeo run` and `homeo bench cosim`); every other configuration keeps the Python step. The rows
are the same bit for bit either way (tests/test_master_cstep.py). The library is compiled with gcc
on first use into fmus/build/cstep/, named by a hash of its source and flags; without a compiler
(or with HOMEO_CSTEP=0 in the environment) the Python step runs instead.
"""

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("cstep.c")
BUILD = Path(__file__).resolve().parents[1] / "fmus" / "build" / "cstep"
CFLAGS = (
    "-std=c99",
    "-O2",
    "-ffp-contract=off",
    "-Wall",
    "-Wextra",
    "-shared",
    "-fPIC",
    "-fvisibility=hidden",
)
ENV = "HOMEO_CSTEP"

_lock = threading.Lock()
_lib = {}


class Loop(ctypes.Structure):
    """The C struct `Loop` of sim/cstep.c."""

    _fields_ = [
        ("fmi3", ctypes.c_int64),
        ("component", ctypes.c_void_p),
        ("set", ctypes.c_void_p),
        ("step", ctypes.c_void_p),
        ("get", ctypes.c_void_p),
        ("in_refs", ctypes.c_void_p),
        ("n_in_refs", ctypes.c_int64),
        ("in_values", ctypes.c_void_p),
        ("n_in_values", ctypes.c_int64),
        ("has_r", ctypes.c_int64),
        ("out_refs", ctypes.c_void_p),
        ("n_out_refs", ctypes.c_int64),
        ("out_values", ctypes.c_void_p),
        ("m", ctypes.c_int64),
        ("n", ctypes.c_int64),
        ("xqy", ctypes.c_void_p),
        ("noise", ctypes.c_void_p),
        ("status", ctypes.c_int64),
        ("event", ctypes.c_bool),
        ("terminate", ctypes.c_bool),
        ("early", ctypes.c_bool),
        ("last", ctypes.c_double),
    ]


def library():
    """The loaded library (ctypes.CDLL), compiled first if needed; None when it cannot be."""
    if os.environ.get(ENV, "1") == "0":
        return None
    with _lock:
        if "lib" in _lib:
            return _lib["lib"]
        _lib["lib"] = lib = _load()
        return lib


def _load():
    text = SOURCE.read_bytes()
    key = hashlib.sha256(text + " ".join(CFLAGS).encode()).hexdigest()[:16]
    path = BUILD / f"cstep-{key}.so"
    if not path.exists():
        cc = shutil.which("gcc") or shutil.which("cc")
        if cc is None:
            return None
        BUILD.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=BUILD, suffix=".so")
        os.close(fd)
        try:
            subprocess.run([cc, *CFLAGS, str(SOURCE), "-o", tmp], check=True, capture_output=True)
            os.replace(tmp, path)  # atomic: concurrent workers load a whole file
        except (OSError, subprocess.CalledProcessError):
            return None
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    lib = ctypes.CDLL(str(path))
    f = lib.homeo_control_step
    f.restype = ctypes.c_int
    f.argtypes = (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_int64)
    return lib


def _address(p):
    """The address held by a ctypes pointer, function or c_void_p."""
    return ctypes.cast(p, ctypes.c_void_p).value


class ControlStep:
    """The compiled step for FmuUnit `unit` (sim.units) with `n` sensors and the noise block
    `noise` (rows of n, refilled in place by the master; None without noise).

    `xqy` holds x, q and the clipped commands after a call; the caller writes q = θ / limit into
    `q` first. `call(t, h, r, noise_row)` returns sim/cstep.c's code (0: done)."""

    def __init__(self, lib, unit, noise):
        self.unit = unit
        n, m = unit.x.size, unit.y.size
        self.xqy = np.zeros(2 * n + m)
        self.x, self.q, self.y = self.xqy[:n], self.xqy[n : 2 * n], self.xqy[2 * n :]
        group = unit._inputs
        L = self.loop = Loop()
        L.fmi3 = int(unit.fmi3)
        L.component = _address(unit._c) if not isinstance(unit._c, int) else unit._c
        L.set, L.get, L.step = (_address(f) for f in (unit._set_f, unit._get_f, unit._step_f))
        L.in_refs, L.n_in_refs = group.refs.ctypes.data, len(group.refs)
        L.in_values, L.n_in_values = group.values.ctypes.data, group.size
        L.has_r = int(unit.r is not None)
        L.out_refs, L.n_out_refs = unit.y.refs.ctypes.data, len(unit.y.refs)
        L.out_values, L.m, L.n = unit.y.values.ctypes.data, m, n
        L.xqy = self.xqy.ctypes.data
        L.noise = noise.ctypes.data if noise is not None else None
        self._keep = (group, unit.y, noise)  # the buffers the struct points into
        self.call = functools.partial(lib.homeo_control_step, ctypes.addressof(L))

    @property
    def status(self):
        return int(self.loop.status)


def control_step(unit, noise):
    """A ControlStep for `unit` when the library is available and `unit` is an FMU controller with
    x inputs, y outputs and no y inputs; else None."""
    if not (hasattr(unit, "_inputs") and getattr(unit, "y", None) is not None and unit.y_in is None):
        return None
    if unit.role != "controller" or unit.fmu is None:
        return None
    lib = library()
    return ControlStep(lib, unit, noise) if lib is not None else None
