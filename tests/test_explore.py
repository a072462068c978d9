"""sim.explore: the sliders rerun the loop and replace the figure and the line in place (display
handles, so that the first run's figure is an ordinary output without a browser); the two lessons'
loops are deterministic."""

import IPython.display
import ipywidgets
import numpy as np
from IPython.core import display_functions
from matplotlib.figure import Figure

from homeo.linear_controller import designed_matrix
from sim import explore


def test_a_slider_reruns_and_redraws_in_place(monkeypatch):
    shown = []

    def display(*objs, display_id=None, update=False, **kw):
        shown.append((objs[0], display_id, update))

    monkeypatch.setattr(display_functions, "display", display)  # what DisplayHandle calls
    monkeypatch.setattr(IPython.display, "display", display)
    calls = []

    def run(a):
        calls.append(a)
        return 2 * a

    def draw(result):
        fig = Figure(figsize=(2, 1))
        fig.subplots().plot([0, result])
        return fig

    slider = ipywidgets.FloatSlider(value=1.0, min=0.0, max=5.0)
    first = explore.explorer(run, draw, lambda r: f"result {r:g}", {"a": slider})
    assert first == 2.0 and calls == [1.0]  # the first run, at the slider's value, while the cell runs
    (box, _, _), (image, figure_id, u1), (line, line_id, u2) = shown
    assert isinstance(box, ipywidgets.HBox) and slider in box.children
    assert image.data.startswith(b"\x89PNG") and line.data == "result 2"
    assert figure_id and line_id and figure_id != line_id and not (u1 or u2)
    slider.value = 3.0
    assert calls == [1.0, 3.0]
    (image2, figure_id2, u3), (line2, line_id2, u4) = shown[3:]
    assert (figure_id2, line_id2) == (figure_id, line_id) and u3 and u4  # replaced, not appended
    assert image2.data != image.data and line2.data == "result 6"


def test_the_lessons_loops_repeat_and_answer_their_sliders():
    a, b = (
        explore.homeokinetic_loop(0.1, 0.05, seconds=4.0),
        explore.homeokinetic_loop(0.1, 0.05, seconds=4.0),
    )
    assert np.array_equal(a.x, b.x) and np.array_equal(a.C, b.C)
    frozen = explore.homeokinetic_loop(0.0, 0.05, seconds=4.0)
    assert np.array_equal(frozen.C[-1], np.eye(2)) and not np.array_equal(a.C[-1], np.eye(2))
    P = designed_matrix(theta=0.8, c=0.5)
    walk, stand = explore.designed_loop(P, 2.0, seconds=3.0), explore.designed_loop(P, 0.8, seconds=3.0)
    assert np.array_equal(walk.rows, explore.designed_loop(P, 2.0, seconds=3.0).rows)
    assert walk.joint_std > 10 * stand.joint_std
    assert "speed" in explore.describe_designed(walk) and "ε_C" in explore.describe_homeokinetic(a)
