"""User-facing errors and argument checks.

A `HomeoError` is a user mistake (bad file, key, value or shape): the command line prints its
message as one line and exits with status 2, without a traceback.
"""

import math

import numpy as np


class HomeoError(ValueError):
    """A mistake in what the user gave us; the message names the culprit and what was expected."""


def check_array(name, value, shape, finite=True):
    """Return `value` as a float64 array of exactly `shape`, or raise a `ValueError` naming `name`.

    `shape` is a tuple of ints. Non-finite entries are refused when `finite` is true.
    """
    a = np.asarray(value, dtype=float)
    if a.shape != tuple(shape):
        raise HomeoError(f"{name}: expected shape {tuple(shape)}, got {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise HomeoError(
            f"{name}: expected finite values, got {a[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
        )
    return a


def check_scalar(name, value, low=-math.inf, high=math.inf):
    """Return `value` as a float in [low, high], or raise a `ValueError` naming `name`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise HomeoError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v) or not (low <= v <= high):
        raise HomeoError(f"{name}: expected a finite value in [{low}, {high}], got {value!r}")
    return v
