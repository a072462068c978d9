"""The fast mode: shorter runs for the test suite and the documentation build.

`HOMEO_FAST=1` in the environment asks every long computation that consults this module (the
notebooks, the experiments) for a short version of itself: the same code path, fewer seconds of
simulated time, fewer seeds. Nothing else changes, so a notebook that passes in fast mode runs the
same cells a reader runs at full length.
"""

import os

from homeo.errors import HomeoError

ENV = "HOMEO_FAST"


def fast():
    """True when the environment variable HOMEO_FAST is set to 1 (read at every call).

    Unset, empty or "0" means full length; any other value is a mistake and is refused.
    """
    value = os.environ.get(ENV, "").strip()
    if value in ("", "0"):
        return False
    if value == "1":
        return True
    raise HomeoError(f"{ENV}: expected 0 or 1, got {value!r}")


def choose(full, short):
    """`short` in fast mode, `full` otherwise: `seconds = choose(1200.0, 20.0)`."""
    return short if fast() else full
