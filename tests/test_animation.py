"""Replaying a run's recorded states through the headless renderer shows what a live camera showed."""

import io

import numpy as np
import pytest
from PIL import Image

from homeo.errors import HomeoError
from homeo.linear_controller import LinearController, designed_matrix
from sim import animation
from sim.hexapod import Hexapod
from sim.master import COLUMNS, Master
from sim.runner import drive
from sim.units import NumpyUnit
from sim.world import HexapodWorld


def walk(steps, live_at):
    """The designed tripod matrix walking; a live frame rendered after step `live_at`."""
    ctrl = LinearController(12, 12, P=2.0 * designed_matrix() / 1.5, gamma=0.0)
    live = {}
    with Hexapod() as bot:
        master = Master(
            HexapodWorld(bot),
            [(NumpyUnit(ctrl), "direct")],
            0.02,
            noise_std=0.05,
            noise_rng=np.random.default_rng(0),
        )

        def on_step(i):
            if i == live_at:
                live["frame"] = bot.render(160, 120)

        rows = drive(master, steps, on_step=on_step)
    return rows, live["frame"]


def test_replayed_frame_equals_the_live_frame():
    rows, live = walk(400, live_at=349)
    assert rows[350, COLUMNS.index("px")] - rows[0, COLUMNS.index("px")] > 0.2  # it walked
    # row k holds the state read at the start of step k, i.e. after step k − 1
    frames, index = animation.frames_from_rows(rows[350:351], count=1, width=160)
    differing = np.mean(np.any(frames[0].astype(int) != live.astype(int), axis=2))
    assert differing < 0.002, differing
    other, _ = animation.frames_from_rows(rows[340:341], count=1, width=160)
    assert np.mean(np.any(other[0] != live, axis=2)) > 0.02  # a different moment looks different


def test_gif_has_the_frames_and_their_pace():
    rows, _ = walk(400, live_at=0)
    frames, index = animation.frames_from_rows(rows[300:330], count=5, width=64)
    assert list(index) == [0, 7, 14, 22, 29] and frames[0].shape == (48, 64, 3)
    gif = Image.open(io.BytesIO(animation.gif_bytes(frames, 0.1)))
    assert gif.n_frames == 5 and gif.info["duration"] == 100


def test_bad_input_is_named():
    with pytest.raises(HomeoError, match="expected rows of 45 columns"):
        animation.frames_from_rows(np.zeros((3, 4)))
    with pytest.raises(HomeoError, match="no rows"):
        animation.frames_from_rows(np.zeros((0, len(COLUMNS))))
    with pytest.raises(HomeoError, match="no frames"):
        animation.gif_bytes([], 0.1)


def test_the_readme_picture_is_made_by_its_command_and_stays_small(tmp_path):
    path = animation.walking_gif(tmp_path / "w.gif", seconds=6.0, show=1.0, frames=4, width=64)
    gif = Image.open(path)
    assert gif.n_frames == 4 and gif.size == (64, 48)
    committed = animation.__file__.replace("sim/animation.py", "docs/images/hexapod_walking.gif")
    assert Image.open(committed).n_frames == 30
    import os

    assert os.path.getsize(committed) < 300_000


def test_the_walking_rows_walk():
    rows = animation.walking_rows(seconds=8.0)
    px = rows[:, COLUMNS.index("px")]
    assert px[-1] - px[len(px) // 2] > 1.0  # > 0.25 m/s over the last 4 s (measured ~1.2 m/s)
