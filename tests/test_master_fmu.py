"""The master with real FMUs: determinism of the run folder, the homeokinetic unit drives the
hexapod out of rest, replays against the numpy rule, FMI 3.0 = FMI 2.0, the open-loop tripod
pattern walks forward and (swing reversed) backward, observers, and parameter errors."""

from pathlib import Path

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.homeokinetic import Homeokinetic
from sim.config import load_config
from sim.hexapod import Hexapod
from sim.run import component_seeds, run_environment

ROOT = Path(__file__).resolve().parent.parent
ENV = ROOT / "environment.toml"
DIST = ROOT / "fmus" / "dist"
QUIET = ["output.plots=false", "output.gif=false"]


def config(*sets, controller=None, duration=10.0, seed=0):
    return load_config(ENV, overrides=[*QUIET, *sets], controller=controller, duration=duration, seed=seed)


def run(cfg, folder=None):
    return run_environment(cfg, folder=folder, progress=False)


@pytest.fixture(scope="module")
def homeokinetic_60s():
    """The default environment as shipped: 60 s of homeokinesis from rest (FMI 2.0)."""
    return run(config(duration=60.0))


def test_same_config_and_seed_give_bit_identical_timeseries(tmp_path):
    cfg = config(duration=6.0)
    a, _ = run(cfg, tmp_path / "a"), run(cfg, tmp_path / "b")
    ta, tb = (tmp_path / d / "timeseries.csv" for d in ("a", "b"))
    assert ta.read_bytes() == tb.read_bytes()
    assert len(ta.read_text().splitlines()) == 1 + a.summary["steps"] == 1 + 300
    # the CSV holds exactly the computed values (17 significant digits round-trip)
    assert np.array_equal(np.loadtxt(ta, delimiter=",", skiprows=1), a.rows)
    c = run(config(duration=6.0, seed=1), tmp_path / "c")
    assert not np.array_equal(a.rows, c.rows)  # another seed, other noise


def test_run_folder_contents(tmp_path):
    import json
    import tomllib

    cfg = load_config(ENV, overrides=["output.gif_frames=5", "output.gif_width=96"], duration=2.0)
    run(cfg, tmp_path)
    names = {p.name for p in tmp_path.iterdir()}
    assert {
        "config.toml",
        "meta.json",
        "timeseries.csv",
        "summary.json",
        "reward.png",
        "legs.png",
        "C_controller.png",
        "hexapod.gif",
        "learned.npz",
    } <= names
    assert tomllib.loads((tmp_path / "config.toml").read_text()) == cfg
    meta = json.loads((tmp_path / "meta.json").read_text())
    import hashlib

    fmu = Path(cfg["units"]["controller"]["fmu"])
    assert meta["units"]["controller"]["sha256"] == hashlib.sha256(fmu.read_bytes()).hexdigest()
    assert meta["seeds"]["units.controller.seed"] == component_seeds(cfg)[1]["controller"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in (
        "mean_speed",
        "distance",
        "steps",
        "sim_time",
        "wall_time",
        "real_time_factor",
        "pc1_share",
        "tripod_index",
        "dominant_frequency",
    ):
        assert key in summary
    assert summary["steps"] == 100 and summary["sim_time"] == pytest.approx(2.0)
    assert summary["distance"] == pytest.approx(summary["mean_speed"] * 2.0)
    from PIL import Image

    with Image.open(tmp_path / "hexapod.gif") as gif:
        assert gif.n_frames == 5 and gif.size == (96, 72)


def test_homeokinetic_unit_leaves_rest_and_keeps_moving(homeokinetic_60s):
    res = homeokinetic_60s
    s = res.summary
    rest = Hexapod()
    try:
        q0 = []
        for _ in range(200):
            rest.step()
            q0.append(rest.sensors())
        rest_std = float(np.mean(np.std(q0, axis=0)))
    finally:
        rest.close()
    assert s["finite"] and s["complete"] and not s["upside_down_at_end"]
    assert s["min_up"] > 0.0  # never on its back
    assert s["joint_std_last_20s"] > 0.3 and s["joint_std_last_20s"] > 1000 * max(rest_std, 1e-6)
    q = res.block("q")
    # still moving at the end: every joint changes sign or moves a lot in the last 20 s
    last = q[-1000:]
    assert np.all(last.max(axis=0) - last.min(axis=0) > 0.5)
    C = res.learned["controller"]["C"]
    assert C.shape == (12, 12) and np.all(np.isfinite(C))


def test_fmu_in_the_loop_equals_the_numpy_rule_on_the_recorded_sensors(homeokinetic_60s):
    """Feeding the recorded x to `homeo.homeokinetic.Homeokinetic` reproduces the recorded motor
    commands and the unit's final C: the master gave the unit exactly those x, in that order."""
    res = homeokinetic_60s
    params = dict(res.config["units"]["controller"]["parameters"])
    ctrl = Homeokinetic(12, 12, seed=component_seeds(res.config)[1]["controller"], **params)
    y = np.array([ctrl.step(x) for x in res.block("x")])
    assert np.max(np.abs(np.clip(y, -1, 1) - res.block("y"))) < 1e-12
    assert np.max(np.abs(ctrl.C - res.learned["controller"]["C"])) < 1e-12


def test_fmi3_build_gives_the_same_run_as_fmi2():
    a = run(config(duration=10.0))
    b = run(config(f'units.controller.fmu="{DIST / "fmi3" / "Homeokinetic.fmu"}"', duration=10.0))
    assert b.summary["finite"] and a.summary["joint_std_last_20s"] > 0.1
    # the same C model code inside both FMI versions' glue: bit-identical runs
    assert np.array_equal(a.rows, b.rows)
    assert np.array_equal(a.learned["controller"]["C"], b.learned["controller"]["C"])


def tripod(direction, duration=20.0):
    return run(
        config(
            "units.controller.parameters.frequency=1.0",
            "units.controller.parameters.amplitude_lift=0.7",
            "units.controller.parameters.amplitude_swing=0.7",
            f"units.controller.parameters.direction={direction}",
            controller=str(DIST / "fmi2" / "TripodPattern.fmu"),
            duration=duration,
        )
    )


def test_open_loop_tripod_pattern_walks_forward_and_reversed_backward():
    fwd, back = tripod(+1), tripod(-1)
    assert fwd.summary["mean_speed"] > 0.1, fwd.summary
    assert back.summary["mean_speed"] < -0.1, back.summary
    for res in (fwd, back):
        assert res.summary["min_up"] > 0.5  # upright all along
        assert res.summary["tripod_index"] > 1.9  # the pattern is a clean tripod in the joints
        assert res.summary["dominant_frequency"] == pytest.approx(1.0, abs=0.05)
    # conventions: the pattern's first tripod (leg 0) lifts while it swings forward
    y = fwd.block("y")
    dswing = np.diff(y[:, 1])
    assert np.mean(y[1:, 0][dswing > 0]) > 0.3


def test_observer_unit_sees_what_the_controller_sees():
    """A second homeokinetic unit as observer: the controller's run is unchanged, and the observer's
    outputs are the numpy rule's on the recorded x (its y inputs do not exist: only x)."""
    fmu = DIST / "fmi2" / "Homeokinetic.fmu"
    alone = run(config(duration=4.0))
    both_cfg = config(f'units.watch.fmu="{fmu}"', 'units.watch.role="observer"', duration=4.0)
    from sim.config import physics_params, robot_params
    from sim.master import Master
    from sim.run import load_units
    from sim.runner import drive
    from sim.world import HexapodWorld

    noise_ss, seeds = component_seeds(both_cfg)
    units = load_units(both_cfg, seeds, "test")
    hexapod = Hexapod(robot_params(both_cfg), physics_params(both_cfg))
    try:
        m = Master(
            HexapodWorld(hexapod), units, both_cfg["control_interval"], 0.05, np.random.default_rng(noise_ss)
        )
        rows = np.zeros_like(alone.rows)
        ys = []
        drive(m, rows.shape[0], rows, on_step=lambda i: ys.append(units[1][0].outputs.copy()))
    finally:
        hexapod.close()
        for u, _ in units:
            u.close()
    assert np.array_equal(rows, alone.rows)
    ref = Homeokinetic(12, 12, seed=seeds["watch"])
    expected = np.array([ref.step(x) for x in rows[:, 1:13]])
    assert np.max(np.abs(np.array(ys) - expected)) < 1e-12


def test_virtual_leg_with_the_2x2_unit_runs():
    res = run(
        config(
            'units.controller.wiring="virtual_leg"',
            controller=str(DIST / "fmi2" / "Homeokinetic2.fmu"),
            duration=10.0,
        )
    )
    y = res.block("y")
    assert res.summary["finite"]
    # every leg gets ± the same (lift, swing) pair: tripod A equal, tripod B opposite
    assert np.array_equal(y[:, 0], y[:, 6]) and np.array_equal(y[:, 0], -y[:, 2])


@pytest.mark.parametrize(
    "setting, expected",
    [
        (
            "units.controller.parameters.eps_Z=1",
            "units.controller.parameters.eps_Z: Homeokinetic.fmu has no such tunable parameter",
        ),
        (
            "units.controller.parameters.eps_C=-1",
            "units.controller.parameters.eps_C: expected a value in [0, 10]",
        ),
        (
            "units.controller.parameters.learning=0.5",
            "units.controller.parameters.learning: expected an integer",
        ),
    ],
)
def test_bad_unit_parameters_name_the_key(setting, expected):
    with pytest.raises(HomeoError) as e:
        run(config(setting, duration=1.0))
    assert expected in str(e.value) and "\n" not in str(e.value)


def test_a_refused_parameter_names_the_file_it_was_read_from(tmp_path):
    mine = tmp_path / "my_environment.toml"
    mine.write_text(ENV.read_text().replace('fmu = "fmus/', f'fmu = "{ROOT}/fmus/'))
    with pytest.raises(HomeoError) as e:
        run(load_config(mine, overrides=[*QUIET, "units.controller.parameters.eps_Z=1"], duration=1.0))
    assert str(e.value).startswith(f"{mine}: units.controller.parameters.eps_Z:"), str(e.value)


def test_missing_fmu_names_the_key():
    with pytest.raises(HomeoError, match="units.controller.fmu: file not found"):
        config('units.controller.fmu="fmus/dist/fmi2/Nope.fmu"')


@pytest.mark.slow
def test_twenty_minutes_at_the_default_rate_do_not_degenerate():
    """ε_C = 0.1 at 50 Hz (ε_C × rate = 5 s⁻¹) for 20 simulated minutes: C keeps a positive diagonal
    near its self-regulated value and the joints keep exploring (the degenerate state seen at
    ε_C × rate = 10 s⁻¹ has C_ii ≈ −4.5 and small chatter)."""
    res = run(config(duration=1200.0))
    s = res.summary
    C = res.learned["controller"]["C"]
    assert s["complete"] and s["finite"] and not s["upside_down_at_end"] and s["min_up"] > 0.0
    assert np.all(np.diag(C) > 0.5) and np.mean(np.diag(C)) < 3.0
    assert s["joint_std_last_20s"] > 0.3
    q = res.block("q")
    for start in range(0, 60000, 6000):  # every 2-minute window keeps moving
        assert np.mean(np.std(q[start : start + 6000], axis=0)) > 0.3


@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
def test_controller_plus_correlation_observer_reading_x_y_r(fmi):
    """Homeokinetic controller + CorrelationLearner observer (inputs x, y, r; FMI 3.0: arrays) in one
    loop: the observer's learned W equals the numpy rule fed, from the rows, with (x_k, y_{k−1}, r_k)."""
    from homeo.correlation import CorrelationLearner

    cfg = config(
        f'units.learner.fmu="{DIST / fmi / "CorrelationLearner.fmu"}"',
        'units.learner.role="observer"',
        duration=6.0,
    )
    alone = run(config(duration=6.0))
    from sim.config import physics_params, robot_params
    from sim.master import Master
    from sim.run import load_units
    from sim.runner import drive
    from sim.world import HexapodWorld

    noise_ss, seeds = component_seeds(cfg)
    units = load_units(cfg, seeds, "test")
    hexapod = Hexapod(robot_params(cfg), physics_params(cfg))
    try:
        m = Master(
            HexapodWorld(hexapod), units, cfg["control_interval"], 0.05, np.random.default_rng(noise_ss)
        )
        rows = drive(m, alone.rows.shape[0])
        W = units[1][0].read_local("W")
    finally:
        hexapod.close()
        for u, _ in units:
            u.close()
    assert np.array_equal(rows, alone.rows)  # observing changes nothing
    ref = CorrelationLearner(12, 12)
    y_prev = np.vstack([np.zeros(12), rows[:-1, 25:37]])
    for x, y, r in zip(rows[:, 1:13], y_prev, rows[:, 37]):
        ref.step(x, y, r)
    assert np.max(np.abs(ref.W)) > 0.01
    assert np.max(np.abs(W - ref.W)) < 1e-12
