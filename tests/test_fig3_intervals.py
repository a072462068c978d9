"""Fig. 3's intervals (sim.experiments.curves): the bootstrap against the normal theory it
approximates, the Wilson interval against scipy's, the area and the fixed threshold's times on
learning curves whose answers are known by hand."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from sim.experiments.curves import Fig3Config, Fig3Result, area, bootstrap, compared, intervals, wilson
from sim.experiments.low_dim import LowDimConfig


def test_the_bootstrap_interval_of_a_mean_is_the_normal_one_for_a_large_sample():
    x = np.random.default_rng(1).normal(2.0, 0.5, 400)
    mean, lo, hi = bootstrap(x)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert mean == pytest.approx(x.mean())
    assert lo == pytest.approx(x.mean() - half, abs=0.15 * half)
    assert hi == pytest.approx(x.mean() + half, abs=0.15 * half)
    y = np.random.default_rng(2).normal(1.0, 0.5, 400)
    d, lo, hi = bootstrap(x, other=y)  # the difference of two independent means
    half = 1.96 * math.sqrt(x.var(ddof=1) / x.size + y.var(ddof=1) / y.size)
    assert d == pytest.approx(x.mean() - y.mean()) and hi - lo == pytest.approx(2 * half, rel=0.15)
    assert bootstrap(x) == (mean, *bootstrap(x)[1:])  # a fixed generator: the same interval each time


@pytest.mark.parametrize("k, n", [(0, 30), (2, 10), (7, 30), (30, 30)])
def test_the_wilson_interval_is_scipys(k, n):
    ci = stats.binomtest(k, n).proportion_ci(method="wilson")
    count, lo, hi = wilson(k, n)
    assert (
        count == k
        and lo == pytest.approx(n * ci.low, abs=1e-9)
        and hi == pytest.approx(n * ci.high, abs=1e-9)
    )


def run(v5, switch=0.0, window=5.0, stuck=None):
    t = window * np.arange(1, len(v5) + 1)
    frozen = None if stuck is None else {"stuck": stuck}
    return SimpleNamespace(t=t, v5=np.asarray(v5, dtype=float), switch_time=switch, frozen=frozen)


def test_area_and_the_fixed_threshold_times_on_known_curves():
    # 100 s in 5-s windows; the threshold 0.5 m/s held over 10 s
    slow = [0.1] * 20  # never
    late = [0.1] * 16 + [0.6] * 4  # reaches it at t = 90 s (the span [80, 90])
    early = [0.1] * 2 + [0.6] * 18  # at t = 20 s: before a switch at 40 s, then again from 40 s → 50 s
    assert area(run(slow)) == pytest.approx(0.1 * 100) and area(run(early), 40.0) == pytest.approx(0.6 * 60)
    cfg = Fig3Config(
        seeds=2, task=LowDimConfig(duration=100.0, pretrain=40.0), smooth=10.0, threshold_speed=0.5
    )
    result = Fig3Result(
        cfg,
        {
            "R": [run(slow, stuck=True), run(late, stuck=False)],
            "H": [run(early, 40.0, stuck=False), run(slow, 40.0, stuck=False)],
        },
    )
    iv = intervals(result, {"R": [0.1, 0.6], "H": [0.6, 0.1]})
    th = iv["threshold"]
    assert th["horizon_after_switch"] == 60.0  # the RL time every run has: 100 s − the latest switch
    # from t = 0: R 100 (never), 90; H 20, 100 (never)
    assert th["time_from_start"]["R"]["value"] == 95.0 and th["time_from_start"]["H"]["value"] == 60.0
    # from the switch, capped at 60 s: R never → 60, 90 → 60 (past the horizon); H 50 − 40 = 10, never → 60
    assert th["time_from_switch"]["R"]["value"] == 60.0 and th["time_from_switch"]["H"]["value"] == 35.0
    assert th["reached"]["R"]["count"] == 0 and th["reached"]["H"]["count"] == 1
    assert iv["stuck"]["R"]["count"] == 1 and iv["stuck"]["H"]["count"] == 0
    assert iv["area"]["R"]["value"] == pytest.approx((10.0 + (0.1 * 80 + 0.6 * 20)) / 2)


def test_compared_reports_mann_whitney_and_cliffs_delta_as_scipy_counts_them():
    a, b = [1.0, 2.0, 3.0, 4.0], [2.5, 3.5, 4.5, 5.5]
    d = compared({"R": a, "H": b})
    u = stats.mannwhitneyu(b, a, alternative="two-sided")
    wins = sum((x > y) - (x < y) for x in b for y in a) / (len(a) * len(b))  # Cliff's δ by its definition
    assert d["mann_whitney_p"] == pytest.approx(u.pvalue) and d["cliffs_delta"] == pytest.approx(wins)
    assert d["H_minus_R"]["value"] == pytest.approx(np.mean(b) - np.mean(a))
