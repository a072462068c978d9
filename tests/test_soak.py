"""Short soak of the full loop (default environment: the homeokinetic unit on the hexapod): memory
stays flat and every value stays finite. The long form (30 simulated minutes) is
`python -m sim.soak --duration 1800`, figures in docs/reliability.md."""

from pathlib import Path

from sim.config import load_config
from sim.soak import soak

ROOT = Path(__file__).parent.parent


def test_short_soak_memory_flat_and_finite():
    config = load_config(ROOT / "environment.toml")
    r = soak(config, duration=150.0, sample=15.0, where="environment.toml")
    assert r.steps == round(150.0 / config["control_interval"]) and len(r.rss) == 10
    assert r.finite
    # Growth after the first block (6750 steps): a leak of 100 bytes per step would be 0.64 MiB,
    # a leaked 12×12 matrix per step 7.4 MiB.
    assert abs(r.growth_mb()) < 0.5, r.table()
