"""The exercise checks: reference solutions pass, deliberately wrong ones are caught with a message
that names the mistake and shows numbers (the shapes, or the expected value against the learner's
where they differ most)."""

import re
from pathlib import Path

import numpy as np
import pytest

from homeo import exercises as ex
from homeo import homeokinetic as hk
from homeo import solutions as sol
from homeo.symbolic import homeokinetic as sym

ROOT = Path(__file__).resolve().parents[1]


def _parts(C, c, D, x, eta, zeta_rule=lambda eta, gp: eta / gp):
    g = np.tanh(C @ x + c)
    zeta = zeta_rule(eta, 1 - g * g)
    R = C @ D
    nu = np.linalg.solve(R, zeta)
    chi = np.linalg.solve(R.T, nu)
    return g, zeta, R, nu, chi


def written_out(C, c, D, x, eta):
    """A learner's correct solution, written independently of the library."""
    g, zeta, R, nu, chi = _parts(C, c, D, x, eta)
    rho = chi * g * zeta
    return np.outer(chi, D @ nu) - 2 * np.outer(rho, x), -2 * rho


def from_casadi(C, c, D, x, eta):
    """−½ CasADi's automatic gradient: an independent reference that must pass too."""
    m, n = C.shape
    dC, dc = sym.exact_update(n, m)(C, c, D, x, eta)
    return dC.full(), dc.full().ravel()


@pytest.mark.parametrize("solution", [hk.closed_form_update, written_out, from_casadi])
def test_reference_solutions_pass(solution):
    result = ex.check_closed_form_update(solution)
    assert result.passed, result.message
    result.raise_if_failed()


def _scaled(a, b):
    return lambda *args: tuple(k * v for k, v in zip((a, b), written_out(*args)))


def _terms(w_direct, w_indirect):
    def fn(C, c, D, x, eta):
        g, zeta, R, nu, chi = _parts(C, c, D, x, eta)
        rho = chi * g * zeta
        return w_direct * np.outer(chi, D @ nu) - 2 * w_indirect * np.outer(rho, x), -2 * rho

    return fn


def _chi_untransposed(C, c, D, x, eta):
    g, zeta, R, nu, _ = _parts(C, c, D, x, eta)
    chi = np.linalg.solve(R, nu)
    rho = chi * g * zeta
    return np.outer(chi, D @ nu) - 2 * np.outer(rho, x), -2 * rho


def _zeta_rule(rule):
    def fn(C, c, D, x, eta):
        g, zeta, R, nu, chi = _parts(C, c, D, x, eta, rule)
        rho = chi * g * zeta
        return np.outer(chi, D @ nu) - 2 * np.outer(rho, x), -2 * rho

    return fn


def _one_minus_g(C, c, D, x, eta):
    g = np.tanh(C @ x + c)
    zeta = eta / (1 - g)
    R = C @ D
    nu = np.linalg.solve(R, zeta)
    chi = np.linalg.solve(R.T, nu)
    rho = chi * g * zeta
    return np.outer(chi, D @ nu) - 2 * np.outer(rho, x), -2 * rho


WRONG = [
    (_scaled(-1, -1), "dC: the sign is flipped"),
    (_scaled(2, 2), "dC: twice the reference"),
    (_scaled(-2, -2), "dC: this is the gradient"),
    (_scaled(0.5, 0.5), "dC: half the reference"),
    (_scaled(1, 3), "dc: off by a constant factor 3"),
    (
        lambda *a: (written_out(*a)[0].T, written_out(*a)[1]),
        "dC: shape (5, 3), but (3, 5) (rows: m = 3 motors, columns: n = 5 sensors) was expected — is it transposed?",
    ),
    (
        lambda *a: (written_out(*a)[0], written_out(*a)[1][:, None]),
        "dc: shape (3, 1), but (3,) (m = 3 motors) was expected",
    ),
    (lambda *a: written_out(*a)[0], "expected a pair (dC, dc), got ndarray"),
    (_terms(1, 0), "the indirect term −2(χ∘g∘ζ)xᵀ is missing"),
    (_terms(1, -1), "the indirect term −2(χ∘g∘ζ)xᵀ has the wrong sign"),
    (_terms(1, 0.5), "the indirect term lacks its factor 2"),
    (_terms(0, 1), "the direct term χ(Dν)ᵀ is missing"),
    (_terms(-1, 1), "the direct term χ(Dν)ᵀ has the wrong sign"),
    (_chi_untransposed, "χ must be R⁻ᵀν"),
    (_zeta_rule(lambda eta, gp: eta * gp), "ζ is η divided by g′ element-wise"),
    (_zeta_rule(lambda eta, gp: eta), "ζ = η ⊘ g′ is missing"),
    (_one_minus_g, "g′ is 1 − g²"),
    (lambda *a: 1 / 0, "your function raised ZeroDivisionError"),
    (lambda *a: tuple(np.full_like(v, np.nan) for v in written_out(*a)), "NaN or Inf"),
]


@pytest.mark.parametrize("wrong,expected", WRONG)
def test_wrong_solutions_are_caught_with_the_right_message(wrong, expected):
    result = ex.check_closed_form_update(wrong)
    assert not result.passed
    assert expected in result.message, result.message
    with pytest.raises(AssertionError, match="FAILED"):
        result.raise_if_failed()


def test_a_dropped_bias_is_named():
    def no_bias(C, c, D, x, eta):
        return written_out(C, 0 * c, D, x, eta)

    result = ex.check_closed_form_update(no_bias)
    assert not result.passed and "the bias c is missing" in result.message, result.message


def test_square_transposition_is_caught_by_value():
    def transposed(C, c, D, x, eta):
        dC, dc = written_out(C, c, D, x, eta)
        return (dC.T if dC.shape[0] == dC.shape[1] else dC), dc

    result = ex.check_closed_form_update(transposed)
    assert not result.passed and "dC" in result.message


def test_not_attempted_is_reported_without_failing_the_notebook():
    def stub(C, c, D, x, eta): ...
    def raises(C, c, D, x, eta):
        raise NotImplementedError

    for fn in (stub, raises):
        result = ex.check_closed_form_update(fn)
        assert not result.passed and not result.attempted
        assert str(result).startswith("not attempted")


def test_inputs_are_copies():
    """A learner who modifies the arguments in place cannot corrupt the reference."""

    def mutating(C, c, D, x, eta):
        out = written_out(C, c, D, x, eta)
        C *= 0
        eta *= 0
        return out

    assert ex.check_closed_form_update(mutating).passed


def test_time_loop_error_check():
    def ref(C, c, D, x, eta):
        g, zeta, R, nu, chi = _parts(C, c, D, x, eta)
        return nu @ nu

    assert ex.check_time_loop_error(ref).passed
    assert ex.check_time_loop_error(hk.time_loop_error).passed
    cases = [
        (lambda C, c, D, x, eta: float(np.sum(np.linalg.solve(C @ D, eta) ** 2)), "g′ is missing"),
        (lambda *a: np.sqrt(ref(*a)), "this is ‖ν‖"),
        (lambda *a: -ref(*a), "the sign is flipped"),
        (lambda *a: 2 * ref(*a), "off by a constant factor 2"),
        (lambda *a: _parts(*a)[3], "expected a scalar"),
        (
            lambda C, c, D, x, eta: float(
                np.sum(np.linalg.solve(C @ D, eta / (1 - np.tanh(C @ x + c))) ** 2)
            ),
            "not 1 − g",
        ),
        (lambda C, c, D, x, eta: ref(C, 0 * c, D, x, eta), "the bias c is missing"),
    ]
    for fn, expected in cases:
        result = ex.check_time_loop_error(fn)
        assert not result.passed and expected in result.message, result.message


def test_td_error_check():
    from homeo.actor_critic import td_error

    def written_out(r, V, V_prev, dt, tau):
        return r - V / tau + (V - V_prev) / dt

    assert ex.check_td_error(td_error).passed
    assert ex.check_td_error(written_out).passed
    cases = [
        (lambda r, V, Vp, dt, tau: r + (V - Vp) / dt, "the discount term −V/τ is missing"),
        (lambda r, V, Vp, dt, tau: r + (1 - dt / tau) * V - Vp, "discrete TD error"),
        (lambda r, V, Vp, dt, tau: r - V / tau - (V - Vp) / dt, "the sign of V̇ is flipped"),
        (lambda r, V, Vp, dt, tau: r + ((1 + dt / tau) * Vp - V) / dt, "are both turned around"),
        (
            lambda r, V, Vp, dt, tau: r + ((1 + dt / tau) * V - Vp) / dt,
            "the discount term has the wrong sign",
        ),
        (lambda r, V, Vp, dt, tau: r - Vp / tau + (V - Vp) / dt, "the discount uses V_prev"),
        (
            lambda r, V, Vp, dt, tau: r * dt + (1 - dt / tau) * V - Vp,
            "the discrete TD error r·Δt + γV − V_prev",
        ),
        (lambda r, V, Vp, dt, tau: 2 * written_out(r, V, Vp, dt, tau), "off by a constant factor 2"),
        (lambda r, V, Vp, dt, tau: [written_out(r, V, Vp, dt, tau)] * 2, "expected a scalar"),
    ]
    for fn, expected in cases:
        result = ex.check_td_error(fn)
        assert not result.passed and expected in result.message, result.message


def _eq14(x, y, r):
    xt, yt = x - x.mean(0), y - y.mean(0)
    rho = np.maximum(r, 0.0)
    return (rho[:, None] * xt).T @ yt / len(x) / np.sqrt(np.outer((xt**2).mean(0), (yt**2).mean(0)))


def test_reward_weighted_correlation_check():
    from homeo.correlation import correlation

    assert ex.check_reward_weighted_correlation(_eq14).passed
    assert ex.check_reward_weighted_correlation(
        lambda x, y, r: correlation(x, y, len(x), np.maximum(r, 0))
    ).passed

    def _signed(x, y, r):
        xt, yt = x - x.mean(0), y - y.mean(0)
        return (r[:, None] * xt).T @ yt / len(x) / np.sqrt(np.outer((xt**2).mean(0), (yt**2).mean(0)))

    cases = [
        (_signed, "use r⁺ = max(r, 0)"),
        (lambda x, y, r: _eq14(x, y, np.ones(len(x))), "the reward weight is missing"),
        (lambda x, y, r: _eq14(x, y, r).T, "was expected — is it transposed?"),
        (
            lambda x, y, r: (
                (np.maximum(r, 0)[:, None] * x).T
                @ y
                / len(x)
                / np.sqrt(np.outer((x**2).mean(0), (y**2).mean(0)))
            ),
            "subtract the means first",
        ),
        (lambda x, y, r: _eq14(x, y, r) * len(x) / (len(x) - 1), "mixing N and N − 1"),
        (lambda x, y, r: _eq14(x, y, r) / np.maximum(r, 0).mean(), "only the numerator is weighted"),
        (lambda x, y, r: np.zeros((x.shape[1], y.shape[1])) + 0.1, "does not match"),
    ]
    for fn, expected in cases:
        result = ex.check_reward_weighted_correlation(fn)
        assert not result.passed and expected in result.message, result.message


# ---------------------------------------------------------------------------------------------
# Every lesson's check: its hidden solution passes; each kind of wrong answer gets numbers
# ---------------------------------------------------------------------------------------------

from homeo import solutions  # noqa: E402
from sim import world_exercises as wx  # noqa: E402

_T = np.arange(1, 101) * 0.01


def _tripod_check(fn):
    return ex.check_tripod_pattern(fn, _T, solutions.tripod_pattern(_T, 1.0), 1.0)


# lesson → (its check, the hidden solution, which kinds of wrong answer apply)
LESSONS = {
    "00 close_loop": (wx.check_close_loop, solutions.close_loop, "matrix"),
    "01 tripod_pattern": (_tripod_check, solutions.tripod_pattern, "matrix"),
    "02 virtual_leg": (wx.check_virtual_leg, solutions.virtual_leg, "matrix"),
    "03 time_loop_error": (ex.check_time_loop_error, solutions.time_loop_error, "scalar"),
    "03 closed_form_update": (ex.check_closed_form_update, solutions.closed_form_update, "pair"),
    "04 pc1_share": (wx.check_pc1_share, solutions.pc1_share, "scalar"),
    "05 test_inputs": (ex.check_test_inputs, solutions.test_inputs, "matrix"),
    "06 td_error": (ex.check_td_error, solutions.td_error, "scalar"),
    "07 propagate": (ex.check_propagate, solutions.propagate, "matrix"),
    "08 correlation": (ex.check_reward_weighted_correlation, solutions.reward_weighted_correlation, "matrix"),
    "09 difference": (ex.check_difference, solutions.difference, "vector"),
    "10 normal_modes": (ex.check_normal_modes, solutions.normal_modes, "vector"),
    "11 tripod_gait": (ex.check_tripod_gait, solutions.tripod_gait, "vector"),
    "13 world_commands": (wx.check_world_commands, solutions.world_commands, "matrix"),
    "14 blended_command": (ex.check_blended_command, solutions.blended_command, "vector"),
}


def _on_first(transform):
    """Apply `transform` to dC of a (dC, dc) pair, to the whole of any other result."""

    def wrap(out, kind):
        if kind == "pair":
            return (transform(np.asarray(out[0])), out[1])
        return transform(np.asarray(out, dtype=float))

    return wrap


def _arbitrary(a):
    return a + 0.0137 * (1 + np.arange(a.size).reshape(a.shape)) if a.ndim else a + 0.0137


WRONG_KINDS = {
    "wrong shape": _on_first(lambda a: np.append(a.ravel(), 0.0) if a.ndim else np.array([a, a])),
    "transposed": _on_first(lambda a: a.T),
    "wrong sign": _on_first(lambda a: -a),
    "wrong scale": _on_first(lambda a: 3.0 * a),
    "arbitrary values": _on_first(_arbitrary),
}
APPLIES = {
    "transposed": {"matrix", "pair"},
}


@pytest.mark.parametrize("lesson", LESSONS)
def test_each_lessons_solution_passes(lesson):
    check, solution, _ = LESSONS[lesson]
    result = check(solution)
    assert result.passed, result.message


def _cases():
    for lesson, (_, _, kind) in LESSONS.items():
        for wrong in WRONG_KINDS:
            if kind in APPLIES.get(wrong, {kind}):
                yield lesson, wrong


@pytest.mark.parametrize("lesson,wrong", list(_cases()))
def test_each_kind_of_wrong_answer_gets_numbers(lesson, wrong):
    check, solution, kind = LESSONS[lesson]
    transform = WRONG_KINDS[wrong]
    result = check(lambda *args: transform(solution(*args), kind))
    assert not result.passed and result.attempted, result.message
    msg = result.message
    if result.got is not None and np.shape(result.got) == np.shape(result.expected):
        got, expected = np.asarray(result.got, dtype=float), np.asarray(result.expected, dtype=float)
        deviation = np.max(np.abs(got - expected))
        assert f"{deviation:.4g}" in msg, msg  # the largest deviation
        i = np.unravel_index(np.argmax(np.abs(got - expected)), got.shape)
        assert f"expected {float(expected[i]):.6g}" in msg and f"yours {float(got[i]):.6g}" in msg, msg
    else:  # a shape mismatch: both shapes are named
        assert "shape" in msg and re.search(r"\(\d+(, \d+)*,?\)", msg), msg
        if wrong == "transposed":
            assert "is it transposed?" in msg and msg.rstrip().endswith(("transposed?", ")")), msg
    if wrong == "wrong sign" and kind != "scalar":
        assert "sign is flipped" in msg or "negated where V > 0" in msg, msg  # 07 names it


def test_the_transposed_shape_message_reads_as_one_sentence():
    result = ex.check_closed_form_update(
        lambda *a: (solutions.closed_form_update(*a)[0].T, solutions.closed_form_update(*a)[1])
    )
    assert result.message == (
        "dC: shape (5, 3), but (3, 5) (rows: m = 3 motors, columns: n = 5 sensors) was expected — "
        "is it transposed?"
    )


def _gait_slip(x, g, theta, c, T=None, scale=None, squash=np.tanh):
    """Notebook 11's gait written out with one part replaced, independently of homeo.exercises."""
    s = np.array([1, -1, -1, 1, 1, -1])
    T = (np.outer(s, s) - np.eye(6)) / 5 if T is None else T
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    return squash((g / (1 + c) if scale is None else scale) * np.kron(np.eye(6) + c * T, R) @ x)


_S = np.array([1, -1, -1, 1, 1, -1])
GAIT_SLIPS = {
    "R(θ)ᵀ = R(−θ)": lambda x, g, th, c: _gait_slip(x, g, -th, c),
    "the c·T term is missing": lambda x, g, th, c: _gait_slip(x, g, th, c, T=np.zeros((6, 6))),
    "c is dropped altogether": lambda x, g, th, c: _gait_slip(x, g, th, 0.0),
    "not divided by ρ(P) = 1 + c": lambda x, g, th, c: _gait_slip(x, g, th, c, scale=g),
    "tanh is missing": lambda x, g, th, c: _gait_slip(x, g, th, c, squash=lambda z: z),
    "the tripod signs are missing": lambda x, g, th, c: _gait_slip(x, g, th, c, T=(1 - np.eye(6)) / 5),
    "coupled to itself too": lambda x, g, th, c: _gait_slip(x, g, th, c, T=np.outer(_S, _S) / 5),
}


def test_the_gait_check_passes_the_written_out_gait_and_names_each_slip_with_numbers():
    assert ex.check_tripod_gait(lambda *a: _gait_slip(*a)).passed
    for words, slip in GAIT_SLIPS.items():
        result = ex.check_tripod_gait(slip)
        assert not result.passed and words in result.message.splitlines()[0], (words, result.message)
        assert "the largest deviation" in result.message and "expected" in result.message, result.message


@pytest.mark.parametrize(
    "answer, expected",
    [
        (lambda *a: "abc", "expected a number"),
        (lambda *a: {}, "expected a number"),
        (lambda *a: [[1, 2], [3]], "expected a number"),
        (lambda *a: float("nan"), "returned nan"),
        (lambda *a: [1.0, 2.0], "expected a scalar"),
    ],
)
@pytest.mark.parametrize("check", [ex.check_td_error, ex.check_time_loop_error], ids=["td", "E"])
def test_a_number_that_is_not_one_is_named_not_raised(check, answer, expected):
    result = check(answer)
    assert not result.passed and expected in result.message, result.message


# 11 · the step in C: every slip below is built, stepped and named (never a raw exception)
C_SLIPS = [
    (
        lambda s: s.replace("co * lift - si * swing", "co * lift + si * swing").replace(
            "si * lift + co * swing", "-si * lift + co * swing"
        ),
        "each leg turns the other way",
    ),
    (
        lambda s: s.replace("scale = v->gain / (1.0 + v->c)", "scale = v->gain"),
        "the gain is not divided by ρ(P)",
    ),
    (
        lambda s: s.replace("double t = v->c * SIGN[a] * SIGN[b] / 5.0", "double t = 0.0"),
        "the c·T term is missing",
    ),
    (lambda s: s.replace("SIGN[a] * SIGN[b]", "1.0"), "the tripod signs are missing"),
    (lambda s: s.replace("if (b != a)", "if (1)"), "each leg is coupled to itself too"),
    (
        lambda s: (
            s.replace("v->y[2 * a] = tanh", "v->y[2 * a + 9] = tanh")
            .replace("v->y[2 * a + 1] = tanh", "v->y[2 * a] = tanh")
            .replace("v->y[2 * a + 9] = tanh", "v->y[2 * a + 1] = tanh")
        ),
        "each leg's two commands are swapped",
    ),
    (lambda s: s.replace("return 0;\n}", "return 0\n}"), "the C code does not compile"),
    (lambda s: s.replace("v->theta", "v->angle"), "has no member named"),
    (
        lambda s: s.replace(
            "return 0;\n}", 'snprintf(why, why_len, "model_step is not written yet");\n    return 1;\n}'
        ).replace("#include <math.h>", "#include <math.h>\n#include <stdio.h>"),
        "not attempted",
    ),
]


@pytest.fixture(scope="module")
def my_unit(tmp_path_factory):
    """Lesson 11's unit folder: its declaration (from the committed notebook) and model.h."""
    import nbformat

    folder = tmp_path_factory.mktemp("lesson11") / "my_unit"
    folder.mkdir()
    nb = nbformat.read(ROOT / "notebooks" / "11_your_own_unit.ipynb", as_version=4)
    for cell in nb.cells:
        first, _, body = cell.source.partition("\n")
        if first.startswith("%%writefile my_unit/") and not first.endswith("model.c"):
            (folder / first.split("/")[-1]).write_text(body)
    return folder


def test_the_c_step_check_passes_the_solution(my_unit):
    (my_unit / "model.c").write_text(sol.TRIPOD_STEP_C)
    assert ex.check_tripod_step(my_unit / "declaration.py").passed


@pytest.mark.parametrize("slip, expected", C_SLIPS, ids=[e for _, e in C_SLIPS])
def test_each_slip_of_the_c_step_is_named(my_unit, slip, expected):
    wrong = slip(sol.TRIPOD_STEP_C)
    assert wrong != sol.TRIPOD_STEP_C, "the slip did not change the solution"
    (my_unit / "model.c").write_text(wrong)
    result = ex.check_tripod_step(my_unit / "declaration.py")
    assert not result.passed and expected in str(result), str(result)


# The learner's functions in the loop (lessons 03, 06, 08): named lines, never a raw exception


def test_the_learners_update_in_the_loop_is_named_when_it_fails():
    from homeo.homeokinetic import closed_form_update
    from sim import world_exercises as we

    cases = [
        (lambda *a: None, "returned nothing yet"),
        (lambda *a: 1 / 0, "raised ZeroDivisionError at call 1"),
        (lambda C, c, D, x, eta: (C, c[:, None]), "dc has shape"),
        (lambda C, c, D, x, eta: C, "expected the pair (dC, dc)"),
        (lambda C, c, D, x, eta: (C * np.nan, c), "NaN or Inf"),
    ]
    for update, expected in cases:
        run = we.homeokinesis_on_the_hexapod(update, 0.2)
        assert run.stopped and expected in run.stopped, run.describe()
    right = we.homeokinesis_on_the_hexapod(closed_form_update, 0.2)
    assert right.stopped is None and len(right.t) == 10


def test_the_learners_td_error_and_correlation_in_the_loop_are_named_when_they_fail():
    from sim import world_exercises as we
    from sim.experiments import correlation as cx

    for td, expected in ((lambda *a: None, "returned nothing yet"), (lambda *a: "x", "δ should be")):
        run = we.actor_critic_on_the_lag_plant(td, 1.0)
        assert run.stopped and expected in run.stopped, run.describe()
    cfg = cx.make_config(fast=True)
    for fn, expected in (
        (lambda x, y, r: None, "returned nothing yet"),
        (lambda x, y, r: np.zeros((12, 11)), "W has shape"),
        (lambda x, y, r: np.zeros((12, 12)), "all zeros"),
    ):
        run = we.correlation_gait(fn, cfg, 1.0)
        assert run.stopped and expected in run.stopped, run.describe()


# More of the usual slips, each named (the checks of lessons 04, 05, 07 and 10)
MORE_SLIPS = [
    (
        "check_test_inputs",
        lambda n, steps: 0.5 * np.sin(2 * np.pi * np.arange(steps)[:, None] / (50 + 7 * np.arange(n))),
        "the phase + i is missing",
    ),
    (
        "check_test_inputs",
        lambda n, steps: (
            0.5
            * np.sin(2 * np.pi * np.arange(1, steps + 1)[:, None] / (50 + 7 * np.arange(n)) + np.arange(n))
        ),
        "the steps are counted from 1",
    ),
    ("check_propagate", lambda W_A, V: W_A * (V >= 0), "set to zero where V < 0"),
    ("check_propagate", lambda W_A, V: -W_A * np.where(V < 0, -1.0, 1.0), "the actor is negated where V > 0"),
    (
        "check_normal_modes",
        lambda g, length, m, k: np.sqrt([g / length, g / length + 2 * k / m]) / (2 * np.pi),
        "not 2k/m",
    ),
    (
        "check_normal_modes",
        lambda g, length, m, k: np.sqrt([g / length, g / length + 2 * k / (m * length**2)]),
        "an angular frequency",
    ),
]


@pytest.mark.parametrize("check, answer, expected", MORE_SLIPS, ids=[f"{c}-{e}" for c, _, e in MORE_SLIPS])
def test_more_slips_are_named(check, answer, expected):
    result = getattr(ex, check)(answer)
    assert not result.passed and expected in result.message, result.message


def test_the_pc1_share_slips_are_named():
    from sim import world_exercises as we

    def share_of_std(q):
        lam = np.clip(np.linalg.eigvalsh(np.cov(q, rowvar=False)), 0, None)
        return np.sqrt(lam[-1]) / np.sqrt(lam).sum()

    result = we.check_pc1_share(share_of_std)
    assert not result.passed and "share of the standard deviation" in result.message, result.message
    result = we.check_pc1_share(
        lambda q: np.linalg.svd(q, compute_uv=False)[0] ** 2 / np.sum(np.linalg.svd(q, compute_uv=False) ** 2)
    )
    assert not result.passed and "subtract each joint's mean" in result.message, result.message


def test_the_tripod_pattern_slips_are_named():
    t = (np.arange(100) + 1) * 0.01
    ys = sol.tripod_pattern(t, 1.0)
    cases = [
        (
            lambda t, f: np.tile(np.column_stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)]), 6),
            "every leg has the same sign",
        ),
        (lambda t, f: sol.tripod_pattern(t, f) * np.tile([1, -1], 6), "swing leads lift"),
        (lambda t, f: sol.tripod_pattern(t / (2 * np.pi), f), "2π is missing"),
        (lambda t, f: sol.tripod_pattern(t - 0.01, f), "one step early"),
    ]
    assert ex.check_tripod_pattern(sol.tripod_pattern, t, ys, 1.0).passed
    for fn, expected in cases:
        result = ex.check_tripod_pattern(fn, t, ys, 1.0)
        assert not result.passed and expected in result.message, result.message
