"""Coordination metrics against signals whose answers are known in closed form, and against an
independent computation (SVD of the centred data, numpy's corrcoef)."""

import numpy as np
import pytest

from sim.hexapod import TRIPODS, lift_index, swing_index
from sim.metrics import dominant_frequency, pc1_share, tripod_index

DT = 0.02


def tripod_gait(freq=1.3, seconds=40.0, sign_b=-1.0):
    t = np.arange(int(seconds / DT)) * DT
    q = np.zeros((len(t), 12))
    for leg in range(6):
        s = 1.0 if leg in TRIPODS[0] else sign_b
        q[:, swing_index(leg)] = s * np.sin(2 * np.pi * freq * t)
        q[:, lift_index(leg)] = s * np.cos(2 * np.pi * freq * t)
    return q


def test_clean_tripod_gives_plus_two_and_same_phase_gives_zero():
    assert tripod_index(tripod_gait()) == pytest.approx(2.0, abs=1e-9)
    assert tripod_index(tripod_gait(sign_b=1.0)) == pytest.approx(0.0, abs=1e-9)


def test_tripod_index_equals_corrcoef_computation():
    q = np.random.default_rng(1).standard_normal((3000, 12)) @ np.random.default_rng(2).standard_normal(
        (12, 12)
    )
    R = np.corrcoef(q[:, 1::2], rowvar=False)
    same = [R[a, b] for a in range(6) for b in range(a + 1, 6) if (a in TRIPODS[0]) == (b in TRIPODS[0])]
    across = [R[a, b] for a in range(6) for b in range(a + 1, 6) if (a in TRIPODS[0]) != (b in TRIPODS[0])]
    assert len(same) == 6 and len(across) == 9
    assert tripod_index(q) == pytest.approx(np.mean(same) - np.mean(across), abs=1e-12)


def test_pc1_share_against_svd_and_limits():
    rng = np.random.default_rng(0)
    q = rng.standard_normal((5000, 12)) * np.linspace(0.5, 2.0, 12)
    s = np.linalg.svd(q - q.mean(axis=0), compute_uv=False)
    assert pc1_share(q) == pytest.approx(s[0] ** 2 / np.sum(s**2), rel=1e-10)
    iid = rng.standard_normal((20000, 12))
    assert 1 / 12 < pc1_share(iid) < 0.1  # independent equal joints: ≈ 1/12
    one_mode = np.outer(np.sin(np.arange(1000) * 0.1), rng.standard_normal(12))
    assert pc1_share(one_mode) == pytest.approx(1.0, abs=1e-12)
    assert pc1_share(np.zeros((100, 12))) == 0.0


@pytest.mark.parametrize("freq", [0.5, 1.25, 3.0])
def test_dominant_frequency_of_a_sine_in_noise(freq):
    q = tripod_gait(freq=freq, seconds=40.0) + 0.3 * np.random.default_rng(3).standard_normal((2000, 12))
    assert dominant_frequency(q, DT) == pytest.approx(freq, abs=1 / 40.0)


def test_leg_cycle_sense_sign_and_bounds():
    from sim.metrics import leg_cycle_sense

    t = np.arange(2000) * 0.02
    w = 2 * np.pi * 1.0
    q = np.zeros((len(t), 12))
    for leg in range(6):
        phase = 0.5 if leg < 3 else -0.5  # legs 0–2: lift leads swing (forward); 3–5: lags
        q[:, 2 * leg] = np.sin(w * t + phase)
        q[:, 2 * leg + 1] = np.sin(w * t)
    s = leg_cycle_sense(q)
    assert s[:3] == pytest.approx([1.0] * 3, abs=1e-9) and s[3:] == pytest.approx([-1.0] * 3, abs=1e-9)
    line = np.column_stack([np.sin(w * t)] * 12)  # lift = swing: back and forth on a line
    assert leg_cycle_sense(line) == pytest.approx([0.0] * 6, abs=1e-9)
    assert leg_cycle_sense(np.zeros((50, 12))) == [0.0] * 6
    noisy = np.random.default_rng(0).normal(size=(5000, 12))
    assert max(abs(v) for v in leg_cycle_sense(noisy)) < 0.1


def test_phase_locking_of_a_tripod_and_of_independent_legs():
    """A clean tripod: every pair locked (PLV 1), same-tripod pairs at Δφ = 0, cross-tripod at ±π;
    legs at six different frequencies: no pair locked."""
    from sim.metrics import phase_locking

    plv, dphi = phase_locking(tripod_gait())
    np.testing.assert_allclose(plv, 1.0, atol=1e-9)
    for a in range(6):
        for b in range(6):
            same = (a in TRIPODS[0]) == (b in TRIPODS[0])
            assert abs(np.exp(1j * dphi[a, b]) - (1.0 if same else -1.0)) < 1e-6
    t = np.arange(20000) * DT
    q = np.zeros((len(t), 12))
    for leg in range(6):
        f = 0.5 + 0.137 * leg
        q[:, swing_index(leg)] = np.sin(2 * np.pi * f * t)
        q[:, lift_index(leg)] = np.cos(2 * np.pi * f * t)
    plv, _ = phase_locking(q)
    assert plv[np.triu_indices(6, 1)].max() < 0.02
