"""The compiled control step (sim/cstep.c): the master's work around one FMU controller in one call.

`Master` uses it when its only unit is an FMU controller wired directly (the hexapod loop of
`homeo run` and `homeo bench cosim`); every other configuration keeps the Python step. The rows
are the same bit for bit either way (tests/test_master_cstep.py). sim/cstep.c is compiled with gcc
on first use into fmus/build/cstep/, named by a hash of its source and flags: as a Python extension
module (homeo_cstep: the call, q = θ / limit and the row's writes in one built-in call) when
Python's and numpy's headers are there, else as a plain library called through ctypes. Without a
compiler (or with HOMEO_CSTEP=0 in the environment) the Python step runs instead;
HOMEO_CSTEP=ctypes skips the extension.
"""

import ctypes
import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import subprocess
import sysconfig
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
        ("h", ctypes.c_double),
        ("limits", ctypes.c_void_p),
        ("row_len", ctypes.c_int64),
    ]


# homeo_control_step(Loop *, double t, double h, double r, int64_t noise_row)
_ARGTYPES = (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_int64)


def library():
    """The loaded library (ctypes.CDLL), compiled first if needed; None when it cannot be."""
    if os.environ.get(ENV, "1") == "0":
        return None
    with _lock:
        if "lib" not in _lib:
            path = _compiled("cstep", ".so", ())
            _lib["lib"] = lib = ctypes.CDLL(str(path)) if path is not None else None
            if lib is not None:
                f = lib.homeo_control_step
                f.restype = ctypes.c_int
                f.argtypes = _ARGTYPES
        return _lib["lib"]


def extension():
    """The extension module homeo_cstep (sim/cstep.c built against Python's and numpy's headers),
    compiled first if needed; None when it cannot be (no headers, HOMEO_CSTEP=0 or =ctypes)."""
    if os.environ.get(ENV, "1") in ("0", "ctypes"):
        return None
    with _lock:
        if "ext" not in _lib:
            _lib["ext"] = _load_extension()
        return _lib["ext"]


def _load_extension():
    include = sysconfig.get_paths()["include"]
    if not os.path.exists(os.path.join(include, "Python.h")):
        return None
    flags = ("-DHOMEO_CSTEP_PYTHON", f"-I{include}", f"-I{np.get_include()}")
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    path = _compiled("homeo_cstep", suffix, flags, key_extra=np.__version__)
    if path is None:
        return None
    try:
        loader = importlib.machinery.ExtensionFileLoader("homeo_cstep", str(path))
        spec = importlib.util.spec_from_file_location("homeo_cstep", str(path), loader=loader)
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except ImportError:
        return None
    return module


def _compiled(stem, suffix, flags, key_extra=""):
    """The path of sim/cstep.c compiled with CFLAGS and `flags`, built first if needed; None
    without a compiler or when compiling fails."""
    text = SOURCE.read_bytes()
    key = hashlib.sha256(text + " ".join(CFLAGS + flags).encode() + key_extra.encode()).hexdigest()[:16]
    path = BUILD / f"{stem}-{key}{suffix}"
    if path.exists():
        return path
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None
    BUILD.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=BUILD, suffix=suffix)
    os.close(fd)
    try:
        subprocess.run([cc, *CFLAGS, *flags, str(SOURCE), "-o", tmp], check=True, capture_output=True)
        os.replace(tmp, path)  # atomic: concurrent workers load a whole file
    except (OSError, subprocess.CalledProcessError):
        return None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _address(p):
    """The address held by a ctypes pointer, function or c_void_p."""
    return ctypes.cast(p, ctypes.c_void_p).value


class ControlStep:
    """The compiled step for FmuUnit `unit` (sim.units) at control interval `h`, with the joint
    limits `limits` (q = θ / limit) and the noise block `noise` (rows of n, refilled in place by
    the master; None without noise), through the extension module `ext` or else the ctypes
    library `lib`.

    `call(row, angles, pose, up, t, r, noise_row, write_row)` computes q, x, the unit's step and the
    clipped commands into `xqy` (x, q, y), writes t, x, q, y, r, pose, up into `row` when
    `write_row`, and returns sim/cstep.c's code: 0 done, -1 done but the row is left to the caller
    (it is not a float64 array the compiled code writes, or the ctypes library runs), > 0 the unit
    failed."""

    def __init__(self, unit, h, limits, noise, ext=None, lib=None):
        self.unit = unit
        n, m = unit.x.size, unit.y.size
        self.xqy = np.zeros(2 * n + m)
        self.x, self.q, self.y = self.xqy[:n], self.xqy[n : 2 * n], self.xqy[2 * n :]
        self.limits = np.ascontiguousarray(limits, dtype=float)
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
        L.h, L.limits, L.row_len = h, self.limits.ctypes.data, 2 * n + m + 9
        self._keep = (group, unit.y, noise)  # the buffers the struct points into
        self.kind = "extension module" if ext is not None else "ctypes"
        if ext is not None:
            self.call = functools.partial(ext.step, ctypes.addressof(L))
        else:
            self._lib_call = functools.partial(lib.homeo_control_step, ctypes.addressof(L))

    def call(self, row, angles, pose, up, t, r, noise_row, write_row):
        """The ctypes library's call (the extension's `step` replaces this method)."""
        np.divide(angles, self.limits, out=self.q)
        code = self._lib_call(t, self.loop.h, r, noise_row)
        return -1 if code == 0 and write_row else code

    @property
    def status(self):
        return int(self.loop.status)


def control_step(unit, limits, noise, h):
    """A ControlStep for `unit` (control interval `h`) when the extension or the library is
    available and `unit` is an FMU controller with x inputs, y outputs and no y inputs; else None."""
    if not (hasattr(unit, "_inputs") and getattr(unit, "y", None) is not None and unit.y_in is None):
        return None
    if unit.role != "controller" or unit.fmu is None:
        return None
    ext = extension()
    lib = library() if ext is None else None
    if ext is None and lib is None:
        return None
    return ControlStep(unit, h, limits, noise, ext=ext, lib=lib)
