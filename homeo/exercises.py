"""Checks for the notebooks' exercises: a learner's function against the reference on random inputs.

Each `check_*` calls the learner's function on a handful of random, well-conditioned draws, compares
the result with the library's reference and returns a `Check`: passed or not, and a message that
says what is wrong in the terms of the equations — a wrong shape, a transposition, a flipped sign,
a factor ½ or 2, a missing or mis-weighted term. A check never raises for a wrong answer (a notebook
keeps running); `Check.raise_if_failed()` turns a failure into an `AssertionError` for the tests.

An exercise that has not been attempted yet (the function returns None or raises
NotImplementedError) is reported as such, not as an error.
"""

import copy
from dataclasses import dataclass

import numpy as np

from homeo import homeokinetic as hk
from homeo.gradcheck import random_draw

RTOL = 1e-8

# (n, m) shapes the checks draw from: one square, two rectangular (m ≤ n keeps R = CD invertible),
# so that a transposed matrix is caught by its shape or by its values.
SHAPES = ((5, 3), (3, 3), (4, 2))


@dataclass
class Check:
    """The outcome of a check: `passed` and a message (one finding per line)."""

    passed: bool
    message: str
    attempted: bool = True
    expected: object = None  # the reference on the draw the message quotes (None if passed)
    got: object = None  # the learner's value on that draw

    def __bool__(self):
        return self.passed

    def __str__(self):
        mark = "passed" if self.passed else ("not attempted" if not self.attempted else "FAILED")
        return f"{mark}: {self.message}"

    __repr__ = __str__

    def raise_if_failed(self):
        """Raise `AssertionError(message)` unless the check passed."""
        if not self.passed:
            raise AssertionError(str(self))
        return self


# ---------------------------------------------------------------------------------------------
# Comparing one array with its reference
# ---------------------------------------------------------------------------------------------


def _close(a, b, scale):
    return np.max(np.abs(a - b)) <= RTOL * scale


def _as_array(name, value, shape, dims=""):
    """The learner's output as a float array of `shape`, or a message saying why it is not.

    `dims` names the axes, e.g. "rows: m = 3 motors, columns: n = 5 sensors"; it goes into the
    message beside the expected shape."""
    shape = tuple(shape)
    meant = f"{shape} ({dims})" if dims else f"{shape}"
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None, f"{name}: expected an array of shape {meant}, got {type(value).__name__}"
    if a.shape == shape:
        return a, None
    if shape == () and a.size == 1:
        return a.reshape(()), None
    if shape == ():
        return None, f"{name}: expected a scalar, got an array of shape {a.shape}"
    if a.shape == shape[::-1] and len(shape) == 2:
        return None, f"{name}: shape {a.shape}, but {meant} was expected — is it transposed?"
    if a.size == int(np.prod(shape)):
        return (
            None,
            f"{name}: shape {a.shape}, but {meant} was expected: the same {a.size} entries in the wrong "
            "shape (ravel or reshape it)",
        )
    return None, f"{name}: shape {a.shape} ({a.size} entries), but {meant} was expected"


def _fmt(v):
    return f"{float(v):.6g}"


def _numbers(name, got, ref, draw=None, of=None):
    """One line (two more for a small array) that shows the learner's value against the reference:
    the largest deviation, where it is, and both values there."""
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    on = f" on draw {draw} of {of}" if draw is not None and of else (f" on draw {draw}" if draw else "")
    if ref.ndim == 0 or ref.size == 1:
        g, r = float(got.reshape(-1)[0]), float(ref.reshape(-1)[0])
        return f"{name}{on}: expected {_fmt(r)}, yours {_fmt(g)} (deviation {abs(g - r):.4g})"
    dev = np.abs(got - ref)
    bad = ~np.isfinite(dev)
    i = np.unravel_index(int(np.argmax(np.where(bad, np.inf, dev))), dev.shape)
    where = ", ".join(str(int(k)) for k in i)
    line = (
        f"{name}{on}: the largest deviation |yours − expected| is {dev[i]:.4g}, at [{where}]: "
        f"expected {_fmt(ref[i])}, yours {_fmt(got[i])}"
    )
    if ref.size <= 12:
        with np.printoptions(precision=4, suppress=True, linewidth=120):
            line += f"\n  expected {np.array2string(ref, prefix='  expected ')}"
            line += f"\n  yours    {np.array2string(got, prefix='  yours    ')}"
    return line


def _fit_factor(got, ref):
    """The scalar α minimising ‖got − α·ref‖ over all draws, and whether got = α·ref holds."""
    g, r = np.concatenate([np.ravel(v) for v in got]), np.concatenate([np.ravel(v) for v in ref])
    alpha = float(g @ r / (r @ r))
    return alpha, np.max(np.abs(g - alpha * r)) <= 1e-6 * np.max(np.abs(r))


_FACTOR_WORDS = {
    -1.0: "the sign is flipped (that is ascent, not descent)",
    2.0: "twice the reference (the update is −½ ∂E/∂θ: the ½ is part of it)",
    -2.0: "this is the gradient ∂E/∂θ itself; the update is −½ of it",
    0.5: "half the reference (a factor ½ too many)",
    -0.5: "half the reference with the sign flipped",
}


def _factor_message(name, alpha, update=True):
    """Name a constant factor between the learner's result and the reference."""
    if update:
        for value, words in _FACTOR_WORDS.items():
            if abs(alpha - value) < 1e-6:
                return f"{name}: {words}"
    if abs(alpha + 1) < 1e-6:
        return f"{name}: the sign is flipped"
    return f"{name}: off by a constant factor {alpha:.6g}"


def _fit_terms(got, terms):
    """Least-squares weights w with got ≈ Σ w_k term_k over all draws; (w, exact?)."""
    g = np.concatenate([np.ravel(v) for v in got])
    A = np.stack([np.concatenate([np.ravel(v) for v in t]) for t in terms], axis=1)
    w, *_ = np.linalg.lstsq(A, g, rcond=None)
    return w, np.max(np.abs(A @ w - g)) <= 1e-6 * max(np.max(np.abs(g)), 1e-300)


def _call(fn, args):
    """Call the learner's function on copies of `args`; returns (result, message or None)."""
    try:
        out = fn(
            *[np.array(a, copy=True) if isinstance(a, (np.ndarray, list)) else copy.deepcopy(a) for a in args]
        )
    except NotImplementedError:
        return None, "not attempted"
    except Exception as e:  # the learner's code: report any failure as a finding
        return None, f"your function raised {type(e).__name__}: {e}"
    if out is None or out is Ellipsis:
        return None, "not attempted"
    return out, None


def _scalar(name, out, what):
    """The learner's result as one finite float, or a message saying why it is not (`what` says
    what the number is)."""
    try:
        a = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        return None, f"{name}: expected a number ({what}), got {type(out).__name__}"
    if a.size != 1:
        return None, f"{name}: expected a scalar, got an array of shape {a.shape} ({what})"
    value = float(a.reshape(()))
    if not np.isfinite(value):
        return None, f"{name}: your function returned {value} ({what})"
    return value, None


def _not_attempted(msg):
    return (
        Check(False, "your function returned nothing yet — fill in the missing lines", attempted=False)
        if msg == "not attempted"
        else Check(False, msg)
    )


# ---------------------------------------------------------------------------------------------
# The homeokinetic update (Eq. 11/12)
# ---------------------------------------------------------------------------------------------


def _draws(count, seed):
    rng = np.random.default_rng(seed)
    return [random_draw(*SHAPES[k % len(SHAPES)], rng) for k in range(count)]


def _eq11_terms(C, c, D, x, eta):
    """The two terms of Eq. 11: direct χ(Dν)ᵀ and indirect −2(χ∘g∘ζ)xᵀ (and −2χ∘g∘ζ for c)."""
    g = np.tanh(C @ x + c)
    zeta = eta / (1.0 - g * g)
    R = C @ D
    nu = np.linalg.solve(R, zeta)
    chi = np.linalg.solve(R.T, nu)
    rho = chi * g * zeta
    return np.outer(chi, D @ nu), -2.0 * np.outer(rho, x), -2.0 * rho


def _eq11_slip(D, x, R, g, zeta, R_chi=None):
    """Eq. 11's two terms (dC, dc) from the given R, g and ζ — the pieces a slip gets wrong; χ is
    solved with R_chi (default Rᵀ, as Eq. 11 has it)."""
    nu = np.linalg.solve(R, zeta)
    chi = np.linalg.solve(R.T if R_chi is None else R_chi, nu)
    rho = chi * g * zeta
    return np.outer(chi, D @ nu) - 2 * np.outer(rho, x), -2 * rho


def _eq11_variants(C, c, D, x, eta):
    """Known slips, each as (description, dC, dc)."""
    g = np.tanh(C @ x + c)
    gp = 1.0 - g * g
    R = C @ D
    g0 = np.tanh(C @ x)
    slips = [
        ("χ must be R⁻ᵀν (transpose of R), not R⁻¹ν", _eq11_slip(D, x, R, g, eta / gp, R_chi=R)),
        ("ζ is η divided by g′ element-wise (η ⊘ g′), not multiplied", _eq11_slip(D, x, R, g, eta * gp)),
        ("ζ = η ⊘ g′ is missing: ν must be R⁻¹ζ, not R⁻¹η", _eq11_slip(D, x, R, g, eta)),
        (
            "g′ is 1 − g² for g = tanh (the derivative of tanh z is 1 − tanh² z), not 1 − g",
            _eq11_slip(D, x, R, g, eta / (1.0 - g)),
        ),
        ("z = Cx + c: the bias c is missing inside tanh", _eq11_slip(D, x, R, g0, eta / (1.0 - g0 * g0))),
    ]
    # R = DC instead of CD is caught by shape when m < n; for m = n this catches it by value
    if C.shape[0] == C.shape[1]:
        slips.append(("R is C D (motors → sensors → motors), not D C", _eq11_slip(D, x, D @ C, g, eta / gp)))
    return [(text, dC, dc) for text, (dC, dc) in slips]


def check_closed_form_update(fn, trials=6, seed=0):
    """Check `fn(C, c, D, x, eta) -> (dC, dc)` against the seed's Eq. 11/12 (`closed_form_update`).

    The reference is dC = χ(Dν)ᵀ − 2(χ∘g∘ζ)xᵀ, dc = −2χ∘g∘ζ with z = Cx + c, g = tanh z,
    ζ = η ⊘ (1 − g²), R = CD, ν = R⁻¹ζ, χ = R⁻ᵀν — i.e. −½ ∂E/∂C, −½ ∂E/∂c of E = νᵀν.
    """
    draws = _draws(trials, seed)
    got_C, got_c, refs, terms, variants = [], [], [], [], []
    for C, c, D, x, eta in draws:
        out, msg = _call(fn, (C, c, D, x, eta))
        if msg:
            return _not_attempted(msg)
        if not isinstance(out, (tuple, list)) or len(out) != 2:
            return Check(
                False,
                f"expected a pair (dC, dc), got {type(out).__name__}"
                + (f" of length {len(out)}" if isinstance(out, (tuple, list)) else ""),
            )
        m, n = C.shape
        dC, msg = _as_array("dC", out[0], (m, n), f"rows: m = {m} motors, columns: n = {n} sensors")
        if msg:
            return Check(False, msg)
        dc, msg = _as_array("dc", out[1], (m,), f"m = {m} motors")
        if msg:
            return Check(False, msg)
        bad = int(np.sum(~np.isfinite(dC)) + np.sum(~np.isfinite(dc)))
        if bad:
            return Check(
                False,
                f"{bad} of {dC.size + dc.size} entries of (dC, dc) are NaN or Inf on a well-conditioned "
                f"draw (draw {len(got_C) + 1}, m = {m}, n = {n})",
            )
        got_C.append(dC)
        got_c.append(dc)
        refs.append(hk.closed_form_update(C, c, D, x, eta))
        terms.append(_eq11_terms(C, c, D, x, eta))
        variants.append(_eq11_variants(C, c, D, x, eta))

    ref_C, ref_c = [r[0] for r in refs], [r[1] for r in refs]
    ok_C = all(_close(g, r, np.max(np.abs(r))) for g, r in zip(got_C, ref_C))
    ok_c = all(_close(g, r, np.max(np.abs(r))) for g, r in zip(got_c, ref_c))
    if ok_C and ok_c:
        return Check(
            True,
            f"dC and dc agree with Eq. 11/12 to {RTOL:g} on {trials} random draws "
            f"of shapes {sorted(set(SHAPES))}",
        )

    findings = []
    which = 0 if not ok_C else 1
    got_w, ref_w = (got_C, ref_C) if which == 0 else (got_c, ref_c)
    k_w = int(np.argmax([np.max(np.abs(g - r)) for g, r in zip(got_w, ref_w)]))
    numbers = _numbers(("dC", "dc")[which], got_w[k_w], ref_w[k_w], k_w + 1, trials)
    failed = dict(expected=ref_w[k_w], got=got_w[k_w])
    for k in range(len(variants[0])):
        words = variants[0][k][0]
        if all(
            _close(gC, v[k][1], np.max(np.abs(v[k][1]))) and _close(gc, v[k][2], np.max(np.abs(v[k][2])))
            for gC, gc, v in zip(got_C, got_c, variants)
        ):
            return Check(False, words + "\n" + numbers, **failed)
    if not ok_C:
        transposed = all(
            g.shape == r.T.shape and _close(g, r.T, np.max(np.abs(r))) for g, r in zip(got_C, ref_C)
        )
        alpha, exact = _fit_factor(got_C, ref_C)
        w, by_terms = _fit_terms(got_C, ([t[0] for t in terms], [t[1] for t in terms]))
        if transposed:
            findings.append("dC: the transpose of the reference (outer products are column × row: χ (Dν)ᵀ)")
        elif exact:
            findings.append(_factor_message("dC", alpha))
        elif by_terms:
            findings.append(_terms_message(w))
        else:
            findings.append("dC: does not match χ(Dν)ᵀ − 2(χ∘g∘ζ)xᵀ, nor a weighted sum of its two terms")
    if not ok_c:
        alpha, exact = _fit_factor(got_c, ref_c)
        findings.append(
            _factor_message("dc", alpha)
            if exact
            else "dc: does not match −2 χ∘g∘ζ (the c-part of the indirect term)"
        )
    return Check(False, "\n".join(findings + [numbers]), **failed)


def _terms_message(w):
    """Explain dC = w₀·direct + w₁·indirect with (w₀, w₁) ≠ (1, 1)."""
    a, b = (float(v) for v in w)
    parts = []
    if abs(b) < 1e-6:
        parts.append("the indirect term −2(χ∘g∘ζ)xᵀ is missing (ζ depends on C through g′(Cx + c))")
    elif abs(b + 1) < 1e-6:
        parts.append("the indirect term −2(χ∘g∘ζ)xᵀ has the wrong sign")
    elif abs(b - 0.5) < 1e-6:
        parts.append("the indirect term lacks its factor 2 (∂(1/g′)/∂z = 2g/g′ for tanh)")
    elif abs(b - 1) > 1e-6:
        parts.append(f"the indirect term −2(χ∘g∘ζ)xᵀ is weighted {b:.6g} instead of 1")
    if abs(a) < 1e-6:
        parts.append("the direct term χ(Dν)ᵀ is missing")
    elif abs(a + 1) < 1e-6:
        parts.append("the direct term χ(Dν)ᵀ has the wrong sign")
    elif abs(a - 1) > 1e-6:
        parts.append(f"the direct term χ(Dν)ᵀ is weighted {a:.6g} instead of 1")
    return "dC: " + "; ".join(parts)


# ---------------------------------------------------------------------------------------------
# The time-loop error (Eq. 10)
# ---------------------------------------------------------------------------------------------


def check_time_loop_error(fn, trials=6, seed=1):
    """Check `fn(C, c, D, x, eta) -> E` against E = νᵀν, ν = (CD)⁻¹(η ⊘ g′(Cx + c)) (Eq. 10)."""
    got, ref, no_gp, times_gp, one_minus_g, no_c = [], [], [], [], [], []
    for C, c, D, x, eta in _draws(trials, seed):
        out, msg = _call(fn, (C, c, D, x, eta))
        if msg:
            return _not_attempted(msg)
        value, msg = _scalar("E", out, "E is one number")
        if msg:
            return Check(False, msg)
        got.append(value)
        ref.append(hk.time_loop_error(C, c, D, x, eta))
        g = np.tanh(C @ x + c)
        R = C @ D
        no_gp.append(float(np.sum(np.linalg.solve(R, eta) ** 2)))
        one_minus_g.append(float(np.sum(np.linalg.solve(R, eta / (1 - g)) ** 2)))
        g0 = np.tanh(C @ x)
        no_c.append(float(np.sum(np.linalg.solve(R, eta / (1 - g0 * g0)) ** 2)))
        times_gp.append(float(np.sum(np.linalg.solve(R, eta * (1 - g * g)) ** 2)))
    got, ref = np.array(got), np.array(ref)
    if np.allclose(got, ref, rtol=RTOL, atol=0):
        return Check(True, f"E agrees with νᵀν (Eq. 10) to {RTOL:g} on {trials} random draws")
    k = int(np.argmax(np.abs(got - ref) / np.abs(ref)))
    numbers, failed = _numbers("E", got[k], ref[k], k + 1, trials), dict(expected=ref[k], got=got[k])
    if np.allclose(got, no_gp, rtol=1e-10, atol=0):
        return Check(False, "E: g′ is missing — ν = R⁻¹ζ with ζ = η ⊘ g′, not R⁻¹η\n" + numbers, **failed)
    if np.allclose(got, times_gp, rtol=1e-10, atol=0):
        return Check(False, "E: ζ is η divided by g′ element-wise, not multiplied\n" + numbers, **failed)
    if np.allclose(got, one_minus_g, rtol=1e-10, atol=0):
        return Check(False, "E: g′ is 1 − g² for g = tanh, not 1 − g\n" + numbers, **failed)
    if np.allclose(got, no_c, rtol=1e-10, atol=0):
        return Check(False, "E: z = Cx + c: the bias c is missing inside tanh\n" + numbers, **failed)
    if np.allclose(got, np.sqrt(ref), rtol=1e-10, atol=0):
        return Check(False, "E: this is ‖ν‖; the error is its square νᵀν\n" + numbers, **failed)
    alpha, exact = _fit_factor([got], [ref])
    if exact:
        return Check(False, _factor_message("E", alpha, update=False) + "\n" + numbers, **failed)
    return Check(False, "E: does not match νᵀν, ν = (CD)⁻¹(η ⊘ g′(Cx + c))\n" + numbers, **failed)


# ---------------------------------------------------------------------------------------------
# The TD error of the continuous-time actor-critic (Eq. 4)
# ---------------------------------------------------------------------------------------------


def check_td_error(fn, trials=200, seed=2):
    """Check `fn(r, V, V_prev, dt, tau) -> δ` against δ = r − V/τ + V̇ by backward Euler,
    δ = r + [(1 − Δt/τ) V − V_prev]/Δt (`homeo.actor_critic.td_error`), on random scalars."""
    from homeo.actor_critic import td_error

    rng = np.random.default_rng(seed)
    got, ref, variants, draws = [], [], {}, []
    slips = {
        "the sign of V̇ is flipped: V̇ = (V − V_prev)/Δt, not (V_prev − V)/Δt": lambda r, V, Vp, dt, tau: (
            r - V / tau - (V - Vp) / dt
        ),
        "V̇ and the discount are both turned around (this is r + V_prev/τ + (V_prev − V)/Δt): δ = r − V/τ + (V − V_prev)/Δt": lambda r, V, Vp, dt, tau: (
            r + ((1 + dt / tau) * Vp - V) / dt
        ),
        "the discount term −V/τ is missing (δ = r + V̇ would not discount the future)": lambda r, V, Vp, dt, tau: (
            r + (V - Vp) / dt
        ),
        "the discount term has the wrong sign: δ = r − V/τ + V̇": lambda r, V, Vp, dt, tau: (
            r + ((1 + dt / tau) * V - Vp) / dt
        ),
        "this is the discrete TD error r + γV − V_prev without the 1/Δt: divide the value terms by Δt": lambda r, V, Vp, dt, tau: (
            r + (1 - dt / tau) * V - Vp
        ),
        "this is the discrete TD error r·Δt + γV − V_prev (γ = 1 − Δt/τ): δ is that divided by Δt": lambda r, V, Vp, dt, tau: (
            r * dt + (1 - dt / tau) * V - Vp
        ),
        "the discount uses V_prev; by backward Euler it is −V/τ at the new state": lambda r, V, Vp, dt, tau: (
            r - Vp / tau + (V - Vp) / dt
        ),
    }
    for _ in range(trials):
        args = (
            rng.normal(),
            rng.normal(),
            rng.normal(),
            float(rng.choice([0.01, 0.02, 0.05])),
            float(rng.choice([0.5, 1.0, 2.0])),
        )
        draws.append(args)
        out, msg = _call(fn, args)
        if msg:
            return _not_attempted(msg)
        value, msg = _scalar("δ", out, "δ is one number per step")
        if msg:
            return Check(False, msg)
        got.append(value)
        ref.append(td_error(*args))
        for words, slip in slips.items():
            variants.setdefault(words, []).append(slip(*args))
    got, ref = np.array(got), np.array(ref)
    if np.allclose(got, ref, rtol=1e-10, atol=1e-12):
        return Check(True, f"δ agrees with r − V/τ + V̇ (backward Euler, Eq. 4) on {trials} random draws")
    k = int(np.argmax(np.abs(got - ref)))
    r, V, Vp, dt, tau = draws[k]
    numbers = (
        f"δ on draw {k + 1} of {trials} (r = {r:.4g}, V = {V:.4g}, V_prev = {Vp:.4g}, Δt = {dt:g}, "
        f"τ = {tau:g}): expected {_fmt(ref[k])}, yours {_fmt(got[k])} (deviation {abs(got[k] - ref[k]):.4g})"
    )
    failed = dict(expected=ref[k], got=got[k])
    for words, values in variants.items():
        if np.allclose(got, values, rtol=1e-10, atol=1e-12):
            return Check(False, "δ: " + words + "\n" + numbers, **failed)
    alpha, exact = _fit_factor([got], [ref])
    if exact:
        return Check(False, _factor_message("δ", alpha, update=False) + "\n" + numbers, **failed)
    return Check(False, "δ: does not match the TD error of Eq. 4 in discrete time\n" + numbers, **failed)


# ---------------------------------------------------------------------------------------------
# The reward-weighted correlation (Eq. 14)
# ---------------------------------------------------------------------------------------------


def check_reward_weighted_correlation(fn, trials=4, seed=3):
    """Check `fn(x, y, r) -> W` against Eq. 14 over a whole record with plain means:
    W_ij = ⟨r⁺ x̃_i ỹ_j⟩ / √(⟨x̃_i²⟩⟨ỹ_j²⟩), x̃ = x − ⟨x⟩, ỹ = y − ⟨y⟩, r⁺ = max(r, 0);
    x (N × n), y (N × m), r (N,); W is n × m (rows sensors, columns motors)."""
    from homeo.correlation import correlation

    rng = np.random.default_rng(seed)
    shapes = ((5, 3), (4, 4), (6, 2))
    findings = []
    got_all, ref_all, alt = [], [], {}
    for k in range(trials):
        n, m = shapes[k % len(shapes)]
        N = 200
        x = rng.normal(size=(N, n)) + 0.3
        y = 0.5 * x[:, :m] @ rng.normal(size=(m, m)) + rng.normal(size=(N, m)) - 0.2
        r = rng.normal(size=N) + 0.2
        out, msg = _call(fn, (x, y, r))
        if msg:
            return _not_attempted(msg)
        W, msg = _as_array("W", out, (n, m), f"rows: n = {n} sensors, columns: m = {m} motors")
        if msg:
            return Check(False, msg)
        rho = np.maximum(r, 0.0)
        ref = correlation(x, y, tau_W=N, rho=rho)
        got_all.append(W)
        ref_all.append(ref)
        xt, yt = x - x.mean(0), y - y.mean(0)
        den = np.sqrt(np.outer((xt**2).mean(0), (yt**2).mean(0)))
        candidates = {
            "use r⁺ = max(r, 0) as the weight, not the signed reward r": (r[:, None] * xt).T @ yt / N / den,
            "the reward weight is missing: this is Eq. 13, the plain correlation": xt.T @ yt / N / den,
            "subtract the means first: x̃ = x − ⟨x⟩, ỹ = y − ⟨y⟩": (rho[:, None] * x).T
            @ y
            / N
            / np.sqrt(np.outer((x**2).mean(0), (y**2).mean(0))),
            "only the numerator is weighted; the denominator is the unweighted √(⟨x̃²⟩⟨ỹ²⟩)": (
                rho[:, None] * xt
            ).T
            @ yt
            / N
            / den
            * (1.0 / max(rho.mean(), 1e-300)),
        }
        for words, value in candidates.items():
            alt.setdefault(words, []).append(value)
    if all(_close(g, r_, np.max(np.abs(r_))) for g, r_ in zip(got_all, ref_all)):
        return Check(True, f"W agrees with Eq. 14 on {trials} random records")
    k = int(np.argmax([np.max(np.abs(g - r_)) for g, r_ in zip(got_all, ref_all)]))
    numbers = _numbers("W", got_all[k], ref_all[k], k + 1, trials)
    failed = dict(expected=ref_all[k], got=got_all[k])
    for words, values in alt.items():
        if all(_close(g, v, np.max(np.abs(v))) for g, v in zip(got_all, values)):
            return Check(False, "W: " + words + "\n" + numbers, **failed)
    if all(g.shape == r_.T.shape and _close(g, r_.T, np.max(np.abs(r_))) for g, r_ in zip(got_all, ref_all)):
        return Check(False, "W: the transpose of the reference (rows are sensors)\n" + numbers, **failed)
    alpha, exact = _fit_factor(got_all, ref_all)
    if exact:
        findings.append(
            _factor_message("W", alpha, update=False)
            + (" (mixing N and N − 1 in the averages?)" if abs(alpha - 1) < 0.02 else "")
        )
    else:
        findings.append("W: does not match Eq. 14 over the record")
    return Check(False, "\n".join(findings + [numbers]), **failed)


# ---------------------------------------------------------------------------------------------
# A function against a reference on a few draws: the checks of the other lessons
# ---------------------------------------------------------------------------------------------

_NAMED_FACTORS = {
    -1.0: "the sign is flipped",
    2.0: "twice the expected value",
    0.5: "half the expected value",
    2 * np.pi: "2π times the expected value (an angular frequency ω where f = ω/2π is asked?)",
    1 / (2 * np.pi): "1/(2π) times the expected value",
}


def _scale_message(name, alpha):
    for value, words in _NAMED_FACTORS.items():
        if abs(alpha - value) < 1e-6 * max(1.0, abs(value)):
            return f"{name}: {words}: yours = {alpha:.6g} × expected"
    return f"{name}: off by a constant factor: yours = {alpha:.6g} × expected"


def check_values(fn, draws, reference, name, dims=None, slips=(), passed="", what="the reference", rtol=RTOL):
    """Check `fn(*args)` against `reference(*args)` for every `args` in `draws`.

    `dims(*args)` names the axes of the expected shape (for the shape messages); `slips` is a list
    of (words, slip function): a learner's result that equals a slip on every draw is named by it.
    A failure always shows numbers: the shapes, or the largest deviation on the worst draw, where it
    is, and the expected and the learner's value there.
    """
    gots, refs, alts = [], [], {}
    for k, args in enumerate(draws):
        out, msg = _call(fn, args)
        if msg:
            return _not_attempted(msg)
        ref = np.asarray(reference(*args), dtype=float)
        a, msg = _as_array(name, out, ref.shape, dims(*args) if dims else "")
        if msg:
            return Check(
                False,
                msg + (f" (draw {k + 1} of {len(draws)})" if len(draws) > 1 else ""),
                expected=ref,
                got=out,
            )
        bad = int(np.sum(~np.isfinite(a)))
        if bad:
            return Check(
                False,
                f"{name}: {bad} of {a.size} entries are NaN or Inf on draw {k + 1}",
                expected=ref,
                got=a,
            )
        gots.append(a)
        refs.append(ref)
        for words, slip in slips:
            alts.setdefault(words, []).append(np.asarray(slip(*args), dtype=float))

    def close(g, r):
        return g.shape == r.shape and np.max(np.abs(g - r), initial=0.0) <= rtol * max(
            np.max(np.abs(r), initial=0.0), 1e-12
        )

    if all(close(g, r) for g, r in zip(gots, refs)):
        return Check(
            True, passed or f"{name} agrees with {what} on {len(draws)} draw{'s' * (len(draws) > 1)}"
        )
    k = int(np.argmax([np.max(np.abs(g - r), initial=0.0) for g, r in zip(gots, refs)]))
    numbers = _numbers(name, gots[k], refs[k], k + 1, len(draws))
    failed = dict(expected=refs[k], got=gots[k])
    for words, values in alts.items():
        if all(close(g, v) for g, v in zip(gots, values)):
            return Check(False, f"{name}: {words}\n{numbers}", **failed)
    if all(g.ndim == 2 and g.shape == r.T.shape and close(g, r.T) for g, r in zip(gots, refs)):
        return Check(False, f"{name}: this is the transpose of the expected matrix\n{numbers}", **failed)
    alpha, exact = _fit_factor(gots, refs)
    if exact and abs(alpha - 1) > 1e-9:
        return Check(False, f"{_scale_message(name, alpha)}\n{numbers}", **failed)
    return Check(False, f"{name}: does not match {what}\n{numbers}", **failed)


# 01 · the tripod pattern -------------------------------------------------------------------------


def check_tripod_pattern(fn, t, expected, frequency):
    """Check `fn(t, frequency) -> y` (len(t) × 12) against the outputs `expected` the unit gave at
    the output times t (the notebook's FMU run)."""
    expected = np.asarray(expected, dtype=float)
    return check_values(
        fn,
        [(np.asarray(t, dtype=float), float(frequency))],
        lambda t, f: expected,
        "y",
        dims=lambda t, f: f"rows: {len(t)} output times, columns: 12 motors lift0, swing0, …",
        slips=[
            (
                "the times are one step early: the outputs after doStep(t_k, h) belong to t_k + h",
                lambda t, f: _tripod(t - (t[1] - t[0]), f),
            ),
            (
                "lift and swing are swapped (the order is lift0, swing0, lift1, …)",
                lambda t, f: _tripod(t, f)[:, np.arange(12) ^ 1],
            ),
            (
                "every leg has the same sign: the two tripods {0, 3, 4} and {1, 2, 5} move in anti-phase",
                lambda t, f: np.tile(_tripod(t, f)[:, :2], 6),
            ),
            (
                "swing leads lift: the swing is sin(2πft) and the lift cos(2πft), so lift leads by a quarter period",
                lambda t, f: _tripod(t, f, direction=-1),
            ),
            (
                "2π is missing: the phase is 2πft (f in Hz)",
                lambda t, f: _tripod(t, f / (2 * np.pi)),
            ),
        ],
        what="the unit's outputs",
    )


def _tripod(t, f, amplitude_lift=1.0, amplitude_swing=1.0, direction=1):
    sign = np.array([1.0, -1.0, -1.0, 1.0, 1.0, -1.0])
    phi = 2 * np.pi * f * np.asarray(t, dtype=float)[:, None]
    y = np.empty((len(t), 12))
    y[:, 0::2] = amplitude_lift * sign * np.cos(phi)
    y[:, 1::2] = direction * amplitude_swing * sign * np.sin(phi)
    return y


# 05 · the test input sequence --------------------------------------------------------------------


def check_test_inputs(fn):
    """Check `fn(n, steps) -> xs` (steps × n) against `homeo.fmu.check.test_inputs`."""
    from homeo.fmu.check import test_inputs

    return check_values(
        fn,
        [(12, 300), (3, 40)],
        test_inputs,
        "xs",
        dims=lambda n, steps: f"rows: {steps} steps, columns: n = {n} inputs",
        slips=[
            (
                "the period of input i is 50 + 7i steps, not 50 + 7i seconds or radians",
                lambda n, steps: (
                    0.5 * np.sin(np.arange(steps)[:, None] / (50 + 7 * np.arange(n)) + np.arange(n))
                ),
            ),
            (
                "the inputs are numbered from 0 in the formula (x_k[0] has period 50)",
                lambda n, steps: (
                    0.5
                    * np.sin(
                        2 * np.pi * np.arange(steps)[:, None] / (57 + 7 * np.arange(n)) + np.arange(n) + 1
                    )
                ),
            ),
            (
                "the phase + i is missing: input i starts at sin(i), not at 0",
                lambda n, steps: (
                    0.5 * np.sin(2 * np.pi * np.arange(steps)[:, None] / (50 + 7 * np.arange(n)))
                ),
            ),
            (
                "the steps are counted from 1; the first row is step k = 0",
                lambda n, steps: (
                    0.5
                    * np.sin(
                        2 * np.pi * np.arange(1, steps + 1)[:, None] / (50 + 7 * np.arange(n)) + np.arange(n)
                    )
                ),
            ),
        ],
        what="x_k[i] of the rollouts",
    )


# 07 · the propagation of a pre-trained actor -----------------------------------------------------


def check_propagate(fn, trials=4, seed=5):
    """Check `fn(W_A, V) -> W_A'` against the seed's propagation (mode 0 of
    `homeo.actor_critic.propagate`): W_A is m × K (one column per basis centre), V the value at the
    K centres."""
    rng = np.random.default_rng(seed)
    draws = []
    for k in range(trials):
        m, K = (2, 49) if k % 2 == 0 else (3, 9)
        V = rng.normal(size=K) + 0.2
        draws.append((rng.normal(size=(m, K)), V))

    def reference(W_A, V):
        return W_A * np.where(V < 0, -1.0, 1.0)

    return check_values(
        fn,
        draws,
        reference,
        "W_A'",
        dims=lambda W_A, V: f"rows: m = {W_A.shape[0]} motors, columns: K = {W_A.shape[1]} centres",
        slips=[
            (
                "the actor is negated where V > 0; it is kept where the value is positive",
                lambda W_A, V: W_A * np.where(V > 0, -1.0, 1.0),
            ),
            (
                "scaled by V; the propagation only keeps or negates (a sign, not a weight)",
                lambda W_A, V: W_A * V,
            ),
            (
                "negated where V is below its mean: that is mode 1; the seed's rule compares V with 0",
                lambda W_A, V: W_A * np.where(V < V.mean(), -1.0, 1.0),
            ),
            (
                "set to zero where V < 0: the propagation negates the command there (the opposite move), "
                "it does not switch it off",
                lambda W_A, V: W_A * (V >= 0),
            ),
        ],
        what="the seed's propagation",
    )


# 09 · a difference over seeds --------------------------------------------------------------------


def check_difference(fn, trials=4, seed=6):
    """Check `fn(a, b) -> (difference, standard error)`: the difference of the means of two groups
    of per-seed results and its standard error √(s_a²/n_a + s_b²/n_b) (sample variances)."""
    rng = np.random.default_rng(seed)
    draws = [
        (rng.normal(0.8, 0.3, size=n_a), rng.normal(0.5, 0.4, size=n_b))
        for n_a, n_b in ((10, 10), (3, 5), (6, 6), (4, 8))[:trials]
    ]

    def reference(a, b):
        se = np.sqrt(np.var(a, ddof=1) / len(a) + np.var(b, ddof=1) / len(b))
        return np.array([np.mean(a) - np.mean(b), se])

    return check_values(
        fn,
        draws,
        reference,
        "(difference, standard error)",
        dims=lambda a, b: "two numbers",
        slips=[
            (
                "the standard error uses the population variance (ddof = 0); per-seed results are a sample",
                lambda a, b: [np.mean(a) - np.mean(b), np.sqrt(np.var(a) / len(a) + np.var(b) / len(b))],
            ),
            (
                "this is the spread of the results, not the standard error of their means (divide by n)",
                lambda a, b: [np.mean(a) - np.mean(b), np.sqrt(np.var(a, ddof=1) + np.var(b, ddof=1))],
            ),
            (
                "the difference is the wrong way round: the first group minus the second",
                lambda a, b: [np.mean(b) - np.mean(a), reference(a, b)[1]],
            ),
        ],
        what="(mean(a) − mean(b), √(s_a²/n_a + s_b²/n_b))",
    )


# 10 · the normal modes of the two pendulums ------------------------------------------------------


def check_normal_modes(fn, trials=4, seed=7):
    """Check `fn(g, l, m, k) -> (f_in, f_anti)`, the frequencies in Hz of the in-phase and the
    anti-phase mode of the two spring-coupled pendulums, linearised about rest."""
    rng = np.random.default_rng(seed)
    draws = [(9.81, 0.25, 0.1, 0.2)] + [
        (9.81, float(rng.uniform(0.1, 1.0)), float(rng.uniform(0.05, 1.0)), float(rng.uniform(0.01, 1.0)))
        for _ in range(trials - 1)
    ]

    def reference(g, length, m, k):
        return np.sqrt([g / length, g / length + 2 * k / (m * length * length)]) / (2 * np.pi)

    return check_values(
        fn,
        draws,
        reference,
        "(f_in, f_anti)",
        dims=lambda *a: "two frequencies in Hz",
        slips=[
            (
                "the anti-phase mode stretches the spring from both ends: its stiffness is 2k, not k",
                lambda g, length, m, k: (
                    np.sqrt([g / length, g / length + k / (m * length * length)]) / (2 * np.pi)
                ),
            ),
            (
                "the modes are in the wrong order: the in-phase mode does not stretch the spring, so it is the slower",
                lambda g, length, m, k: reference(g, length, m, k)[::-1],
            ),
            (
                "the spring's term is 2k/(m l²) — its torque over the inertia m l² — not 2k/m",
                lambda g, length, m, k: np.sqrt([g / length, g / length + 2 * k / m]) / (2 * np.pi),
            ),
        ],
        what="the linearised normal modes",
        rtol=1e-6,
    )


# 11 · your own unit: the tripod gait controller --------------------------------------------------


def tripod_gait(x, gain, theta, c):
    """The reference of notebook 11's unit: y = tanh(g/(1 + c) · P x), P = (I₆ + cT) ⊗ R(θ) — the
    designed matrix of `homeo.linear_controller`, normalised by ρ(P) = 1 + c."""
    from homeo.linear_controller import designed_matrix, normalise

    return np.tanh(normalise(designed_matrix(theta, c), gain) @ np.asarray(x, dtype=float))


def _gait_variant(x, gain, theta, c, coupling=None, scale=None, squash=np.tanh):
    """tripod_gait with one part replaced (for the named slips): the leg coupling, the scale, tanh."""
    from homeo.linear_controller import rotation, tripod_coupling

    T = tripod_coupling() if coupling is None else coupling
    P = np.kron(np.eye(6) + c * T, rotation(theta))
    return squash((gain / (1.0 + c) if scale is None else scale) * P @ np.asarray(x, dtype=float))


def _gait_draws(trials, seed):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-1, 1, 12), 2.0, 0.8, 0.5)] + [
        (
            rng.uniform(-1, 1, 12),
            float(rng.uniform(0.5, 3)),
            float(rng.uniform(0.2, 1.5)),
            float(rng.uniform(0.2, 2)),
        )
        for _ in range(trials - 1)
    ]


def _gait_slips():
    """The usual slips of the tripod gait's step, each as (words, the gait with that slip)."""
    from homeo.correlation import TRIPOD_SIGN

    s = TRIPOD_SIGN
    return [
        (
            "each leg turns the other way: that is R(θ)ᵀ = R(−θ), and this robot would walk backward "
            "(R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]] maps (lift, swing) to (lift cos θ − swing sin θ, …))",
            lambda x, g, th, c: tripod_gait(x, g, -th, c),
        ),
        (
            "the legs are not coupled: the c·T term is missing (each leg's u_a = x_a + c Σ_b T_ab x_b)",
            lambda x, g, th, c: _gait_variant(x, g, th, c, coupling=np.zeros((6, 6))),
        ),
        (
            "c is dropped altogether: this is the gait with c = 0, uncoupled legs "
            "(each leg's u_a = x_a + c Σ_b T_ab x_b, scaled by g/(1 + c))",
            lambda x, g, th, c: tripod_gait(x, g, th, 0.0),
        ),
        (
            "the gain is not divided by ρ(P) = 1 + c (the loop gain would be g(1 + c), not g)",
            lambda x, g, th, c: _gait_variant(x, g, th, c, scale=g),
        ),
        (
            "tanh is missing: the commands must stay in [−1, 1]",
            lambda x, g, th, c: _gait_variant(x, g, th, c, squash=lambda z: z),
        ),
        (
            "every pair of legs is coupled with +c/5: the tripod signs are missing "
            "(T_ab = s_a s_b / 5: +1/5 within a tripod, −1/5 across)",
            lambda x, g, th, c: _gait_variant(x, g, th, c, coupling=(np.ones((6, 6)) - np.eye(6)) / 5),
        ),
        (
            "each leg is coupled to itself too: T = s sᵀ/5 where (s sᵀ − I)/5 is meant (T_aa = 0)",
            lambda x, g, th, c: _gait_variant(x, g, th, c, coupling=np.outer(s, s) / 5),
        ),
        (
            "each leg's two commands are swapped: y[2a] is leg a's lift, y[2a + 1] its swing",
            lambda x, g, th, c: tripod_gait(x, g, th, c).reshape(6, 2)[:, ::-1].ravel(),
        ),
    ]


def check_tripod_gait(fn, trials=4, seed=11):
    """Check `fn(x, gain, theta, c) -> y` (12 motor commands) against `tripod_gait`, naming the
    slips of `_gait_slips`: R(θ)ᵀ for R(θ), the coupling c dropped, no division by ρ(P) = 1 + c,
    no tanh, the tripod signs or the diagonal of T missing, lift and swing swapped."""
    return check_values(
        fn,
        _gait_draws(trials, seed),
        tripod_gait,
        "y",
        dims=lambda *a: "12 motor commands, [lift0, swing0, …, lift5, swing5]",
        slips=_gait_slips(),
        what="tanh(g/(1 + c) · P x)",
        rtol=1e-9,
    )


NOT_WRITTEN = "model_step is not written yet"  # the reason the skeleton of lesson 11's step gives


def _first_lines(text, count=3):
    """The compiler's first error lines (gcc prints the file, line and what is wrong on each)."""
    lines = [line.strip() for line in text.splitlines() if "error" in line]
    return "; ".join((lines or text.splitlines())[:count])


def check_tripod_step(declaration, trials=4, seed=11):
    """Check lesson 11's C step: build the unit that the file `declaration` declares (FMI 2.0, into
    a temporary folder, with homeo's builder), step a fresh instance once per draw of
    `check_tripod_gait` with that draw's gain, θ and c, and compare its commands with
    `tripod_gait`, naming the same slips. A build that fails is one finding (the compiler's first
    error lines); the skeleton's step, which refuses with NOT_WRITTEN, is "not attempted"."""
    import tempfile
    from pathlib import Path

    from homeo.errors import HomeoError
    from homeo.fmu.build import build_unit, load_declaration
    from homeo.fmu.session import Session

    with tempfile.TemporaryDirectory(prefix="homeo-step-") as tmp:
        try:
            unit = load_declaration(declaration)
            built = build_unit(unit, 2, dist=Path(tmp), build=Path(tmp) / "build", force=True)
        except HomeoError as e:
            text = str(e)
            if "failed:" in text:
                head, errors = text.split("failed:", 1)
                return Check(False, f"the C code does not compile ({head.strip()}): {_first_lines(errors)}")
            return Check(False, text)

        def step(x, gain, theta, c):
            session = Session(
                built.path, params={"gain": gain, "theta": theta, "c": c}, h=0.02, logging_on=True
            )
            try:
                return session.step(x)
            except Exception as e:  # FMPy's or homeo's: the unit's own reason is in its log
                reasons = " ".join(text for _, _, text in session.messages)
                if NOT_WRITTEN in reasons:
                    return None  # the skeleton: not attempted
                raise HomeoError(f"the unit refused the step: {reasons or e}") from None
            finally:
                try:
                    session.close()
                except Exception:
                    pass  # an instance that refused a step may refuse to terminate: it is freed

        return check_values(
            step,
            _gait_draws(trials, seed),
            tripod_gait,
            "y",
            dims=lambda *a: "12 motor commands, [lift0, swing0, …, lift5, swing5]",
            slips=_gait_slips(),
            passed=f"the C step of {unit.name} agrees with tanh(g/(1 + c) · P x) on {trials} draws",
            what="tanh(g/(1 + c) · P x)",
            rtol=1e-9,
        )


# 12 · Modelica plants: the period of the damped pendulum -----------------------------------------


def damped_period(g, length, m, d):
    """The period of small oscillations of lesson 12's pendulum, φ̈ = (−m g l φ − d φ̇)/(m l²):
    T = 2π/ω_d, ω_d = √(ω₀² − γ²/4), ω₀² = g/l, γ = d/(m l²)."""
    omega0_sq, gamma = g / length, d / (m * length**2)
    return 2 * np.pi / np.sqrt(omega0_sq - gamma**2 / 4)


def check_damped_period(fn, trials=4, seed=12):
    """Check `fn(g, length, m, d) -> T` (seconds) against `damped_period` on underdamped draws,
    naming the usual slips: ω for T, Hz for s, the damping left out or with the wrong sign, γ = d/m."""
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(trials):
        g, length, m = 9.81, float(rng.uniform(0.1, 1.0)), float(rng.uniform(0.05, 1.0))
        gamma = float(rng.uniform(0.3, 1.2)) * np.sqrt(g / length)  # γ/2 < ω₀: it oscillates
        draws.append((g, length, m, gamma * m * length**2))

    def parts(g, length, m, d):
        return g / length, d / (m * length**2)

    return check_values(
        fn,
        draws,
        damped_period,
        "T",
        slips=[
            ("this is ω_d (rad/s), not the period: T = 2π/ω_d", lambda *a: 2 * np.pi / damped_period(*a)),
            (
                "2π is missing: ω_d is in rad/s, the period is 2π/ω_d",
                lambda *a: damped_period(*a) / (2 * np.pi),
            ),
            ("this is the frequency in Hz, 1/T; the period is its inverse", lambda *a: 1 / damped_period(*a)),
            (
                "the damping is left out: that is the undamped period 2π√(l/g); damping slows the swing, "
                "ω_d = √(ω₀² − γ²/4)",
                lambda g, length, m, d: 2 * np.pi * np.sqrt(length / g),
            ),
            (
                "γ²/4 has the wrong sign: damping lowers the frequency, ω_d = √(ω₀² − γ²/4)",
                lambda *a: 2 * np.pi / np.sqrt(parts(*a)[0] + parts(*a)[1] ** 2 / 4),
            ),
            (
                "γ is d/(m l²) — the torque d·φ̇ divided by the inertia m l² — not d/m",
                lambda g, length, m, d: (
                    2 * np.pi / np.sqrt(g / length - (d / m) ** 2 / 4 + 0j).real
                    if g / length > (d / m) ** 2 / 4
                    else np.nan
                ),
            ),
        ],
        what="2π/√(g/l − γ²/4), γ = d/(m l²)",
        rtol=1e-9,
    )


# 14 · guided self-organisation: the blended command -----------------------------------------------


def blended_command(C, c, H, x, gamma):
    """The reference of notebook 14: y = tanh((1 − γ)(C x + c) + γ H x) (`homeo.guided`)."""
    return np.tanh((1.0 - gamma) * (C @ x + c) + gamma * (H @ x))


def check_blended_command(fn, trials=4, seed=14):
    """Check `fn(C, c, H, x, gamma) -> y` against `blended_command`, naming the slips: the two
    commands blended after tanh, γ on the wrong matrix, the bias c dropped."""
    rng = np.random.default_rng(seed)
    draws = [
        (
            rng.normal(size=(12, 12)),
            rng.normal(size=12) * 0.3,
            rng.normal(size=(12, 12)),
            rng.uniform(-1, 1, 12),
            g,
        )
        for g in (0.5, 0.2, 0.8, 0.35)[:trials]
    ]
    return check_values(
        fn,
        draws,
        blended_command,
        "y",
        dims=lambda *a: "12 motor commands",
        slips=[
            (
                "the commands are blended after tanh: blend the pre-activations, then squash once",
                lambda C, c, H, x, g: (1 - g) * np.tanh(C @ x + c) + g * np.tanh(H @ x),
            ),
            (
                "γ weighs the homeokinetic controller: (1 − γ) belongs to C x + c, γ to H x",
                lambda C, c, H, x, g: blended_command(C, c, H, x, 1.0 - g),
            ),
            (
                "the bias c of the homeokinetic controller is missing",
                lambda C, c, H, x, g: blended_command(C, np.zeros_like(c), H, x, g),
            ),
        ],
        what="tanh((1 − γ)(C x + c) + γ H x)",
        rtol=1e-9,
    )
