"""The robot as an animation: recorded states replayed through PyBullet's headless renderer.

A run records, per control step, the trunk pose (x, y, z, roll, pitch, yaw) and the normalised hip
angles q (the columns of `sim.master.COLUMNS`). `frames_from_rows` puts a hexapod into those states
one after another — trunk pose and the 12 hip angles θ = q·limit, without stepping the physics —
and renders each with `Hexapod.render`. Rendering is thus a function of the result alone: a notebook
can animate a run without re-running it, and the run itself is not slowed or changed by a camera.
`gif_bytes` packs the frames as an animated GIF; `show` displays them in a notebook.
"""

import io

import numpy as np

from homeo.errors import HomeoError
from sim.hexapod import N_JOINTS, Hexapod, PhysicsParams, RobotParams
from sim.master import COLUMNS

_Q = [COLUMNS.index(f"q{i}") for i in range(1, N_JOINTS + 1)]
_POSE = [COLUMNS.index(c) for c in ("px", "py", "pz", "roll", "pitch", "yaw")]


def frame_rows(steps, count):
    """Indices of `count` evenly spaced rows out of `steps` (all of them if there are fewer)."""
    if steps < 1:
        raise HomeoError("animation: the run has no rows to show")
    count = max(1, min(int(count), steps))
    return np.unique(np.round(np.linspace(0, steps - 1, count)).astype(int))


def frames_from_rows(rows, robot=RobotParams(), count=60, width=320):
    """Render `count` evenly spaced rows of a run (an array with the columns of COLUMNS).

    Returns (frames, indices): a list of H × W × 3 uint8 images (H = 3/4 W) and the rows shown.
    """
    rows = np.asarray(rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != len(COLUMNS):
        raise HomeoError(
            f"animation: expected rows of {len(COLUMNS)} columns (sim.master.COLUMNS), got shape {rows.shape}"
        )
    index = frame_rows(len(rows), count)
    limits = np.array([robot.lift_limit, robot.swing_limit] * (N_JOINTS // 2))
    frames = []
    with Hexapod(robot, PhysicsParams(settle_time=0.0)) as bot:
        c = bot.client
        for k in index:
            x, y, z, roll, pitch, yaw = rows[k, _POSE]
            c.resetBasePositionAndOrientation(
                bot.body, [x, y, z], c.getQuaternionFromEuler([roll, pitch, yaw])
            )
            for joint, angle in zip(bot.joints, rows[k, _Q] * limits):
                c.resetJointState(bot.body, joint, float(angle))
            frames.append(bot.render(width, width * 3 // 4))
    return frames, index


def gif_bytes(frames, frame_seconds):
    """The frames as an animated GIF (bytes), looping, each shown `frame_seconds` (at least 20 ms)."""
    from PIL import Image

    if not frames:
        raise HomeoError("animation: no frames to write")
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    buf = io.BytesIO()
    images[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=max(20, int(round(1000 * frame_seconds))),
        loop=0,
    )
    return buf.getvalue()


def show(frames, frame_seconds):
    """An IPython image of the animated GIF, for the last line of a notebook cell."""
    from IPython.display import Image

    return Image(data=gif_bytes(frames, frame_seconds), format="gif")


def walking_rows(seconds=8.0, seed=0, gain=2.0, h=0.02, backend="fmu"):
    """Rows of the designed closed-loop tripod gait y = tanh(g·P/ρ(P)·x) (notebook 02), from rest:
    the LinearController unit (`backend` 'fmu', or 'numpy' for the numpy rule)."""
    from homeo.linear_controller import designed_matrix, normalise
    from sim.backends import make_unit
    from sim.runner import drive, hexapod_loop

    P = normalise(designed_matrix(), gain)
    unit = make_unit("linear_controller", N_JOINTS, N_JOINTS, {"P": P, "gamma": 0.0}, backend)
    try:
        with hexapod_loop([(unit, "direct")], h, noise_std=0.05, seed=seed) as master:
            return drive(master, int(round(seconds / h)))
    finally:
        unit.close()


def walking_gif(path, seconds=8.0, show=3.0, frames=30, width=280, seed=0):
    """Write the README's picture: the last `show` seconds of `walking_rows(seconds)` as a GIF.

    `python -m sim.animation docs/images/hexapod_walking.gif` regenerates the committed file."""
    from pathlib import Path

    h = 0.02
    rows = walking_rows(seconds, seed, h=h)
    rows = rows[-int(round(show / h)) :]
    images, index = frames_from_rows(rows, count=frames, width=width)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(gif_bytes(images, (index[1] - index[0]) * h if len(index) > 1 else h))
    return path


if __name__ == "__main__":
    import sys

    print(walking_gif(sys.argv[1] if len(sys.argv) > 1 else "hexapod_walking.gif"))
