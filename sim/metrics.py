"""How coordinated the hexapod's joint motion is: three numbers computed from the joint angles.

q is a (T × 12) array of normalised joint angles in sensor order [lift0, swing0, …, lift5, swing5].

- `pc1_share(q)`: share of the total variance in the first principal component, λ₁ / Σλ of the
  covariance of q (1/12 ≈ 0.083 for 12 independent joints of equal variance, 1 for one shared mode).
- `tripod_index(q)`: mean correlation of the swing angles of two legs in the same tripod minus the
  mean across tripods ({0, 3, 4} vs {1, 2, 5}); +2 for a clean tripod gait, ≈ 0 for independent legs.
- `dominant_frequency(q, dt)`: the frequency of the highest peak of the joint-averaged power
  spectrum of the mean-removed angles (DC excluded).
- `leg_cycle_sense(q)`: per leg, how consistently its (lift, swing) circles one way: the signed
  area swept over the sum of its magnitudes, in [−1, 1]; + is the designed matrix's sense (lift
  leading swing: forward).
"""

import itertools

import numpy as np

from sim.hexapod import N_LEGS, TRIPODS, lift_index, swing_index


def pc1_share(q):
    """λ₁ / Σλ of the covariance of the columns of q (0 when nothing moves)."""
    q = np.asarray(q, dtype=float)
    lam = np.linalg.eigvalsh(np.cov(q, rowvar=False))
    total = lam.sum()
    return float(lam[-1] / total) if total > 0 else 0.0


def _pairs():
    same, across = [], []
    for a, b in itertools.combinations(range(N_LEGS), 2):
        (same if (a in TRIPODS[0]) == (b in TRIPODS[0]) else across).append((a, b))
    return same, across


def tripod_index(q):
    """mean corr(swing_a, swing_b) over same-tripod pairs − the mean over cross-tripod pairs.

    Legs that do not move (zero variance) count as correlation 0.
    """
    q = np.asarray(q, dtype=float)
    swing = q[:, [swing_index(leg) for leg in range(N_LEGS)]]
    swing = swing - swing.mean(axis=0)
    norm = np.sqrt((swing**2).sum(axis=0))
    corr = np.zeros((N_LEGS, N_LEGS))
    ok = norm > 0
    corr[np.ix_(ok, ok)] = (swing[:, ok].T @ swing[:, ok]) / np.outer(norm[ok], norm[ok])
    same, across = _pairs()
    return float(np.mean([corr[a, b] for a, b in same]) - np.mean([corr[a, b] for a, b in across]))


def dominant_frequency(q, dt):
    """Frequency (Hz) of the largest peak of the joint-averaged power spectrum, excluding DC."""
    q = np.asarray(q, dtype=float)
    q = q - q.mean(axis=0)
    power = (np.abs(np.fft.rfft(q, axis=0)) ** 2).mean(axis=1)
    freqs = np.fft.rfftfreq(q.shape[0], d=dt)
    if len(power) < 2 or not np.any(power[1:] > 0):
        return 0.0
    return float(freqs[1 + int(np.argmax(power[1:]))])


def leg_cycle_sense(q):
    """Per leg l: Σ a_k / Σ |a_k| with a_k = lift_k·Δswing_k − swing_k·Δlift_k (the signed area
    its mean-removed (lift, swing) sweeps in step k). +1: the leg circles every step with lift
    leading swing (the designed matrix's forward sense), −1 the other way, ≈ 0 no consistent
    cycle (back-and-forth on a line, or latching). A leg that does not move gives 0."""
    q = np.asarray(q, dtype=float)
    out = []
    for leg in range(N_LEGS):
        lift = q[:, lift_index(leg)] - q[:, lift_index(leg)].mean()
        swing = q[:, swing_index(leg)] - q[:, swing_index(leg)].mean()
        a = lift[:-1] * np.diff(swing) - swing[:-1] * np.diff(lift)
        total = np.abs(a).sum()
        out.append(float(a.sum() / total) if total > 0 else 0.0)
    return out


def leg_phases(q):
    """Per leg, the phase angle of its mean-removed (lift, swing) point, atan2(lift, swing): an
    array of shape (6, T)."""
    q = np.asarray(q, dtype=float)
    out = []
    for leg in range(N_LEGS):
        lift = q[:, lift_index(leg)] - q[:, lift_index(leg)].mean()
        swing = q[:, swing_index(leg)] - q[:, swing_index(leg)].mean()
        out.append(np.arctan2(lift, swing))
    return np.array(out)


def phase_locking(q):
    """The legs' pairwise phase locking: for each pair (a, b), |mean exp(i(φ_a − φ_b))| of the
    `leg_phases` (1: a fixed phase relation, whatever it is; ≈ 0: none) and the mean phase
    difference arg mean exp(i(φ_a − φ_b)) (rad). Returns (PLV, Δφ), two 6 × 6 arrays."""
    ph = leg_phases(q)
    z = np.exp(1j * (ph[:, None, :] - ph[None, :, :])).mean(axis=-1)
    return np.abs(z), np.angle(z)


def mean_phase_locking(q):
    """The `phase_locking` of the legs of q averaged over the 15 pairs of legs."""
    return float(phase_locking(q)[0][np.triu_indices(N_LEGS, 1)].mean())


def legs_coordination(q):
    """PC1 share, mean |leg cycle sense| and the mean pairwise phase locking of the legs of q, in a
    dict (keys pc1_share, mean_abs_leg_sense, mean_phase_locking)."""
    return {
        "pc1_share": pc1_share(q),
        "mean_abs_leg_sense": float(np.mean(np.abs(leg_cycle_sense(q)))),
        "mean_phase_locking": mean_phase_locking(q),
    }


def coordination(q, dt):
    """All three numbers in a dict (keys pc1_share, tripod_index, dominant_frequency)."""
    return {
        "pc1_share": pc1_share(q),
        "tripod_index": tripod_index(q),
        "dominant_frequency": dominant_frequency(q, dt),
    }
