"""Checks for the notebooks' exercises: a learner's function against the reference on random inputs.

Each `check_*` calls the learner's function on a handful of random, well-conditioned draws, compares
the result with the library's reference and returns a `Check`: passed or not, and a message that
says what is wrong in the terms of the equations — a wrong shape, a transposition, a flipped sign,
a factor ½ or 2, a missing or mis-weighted term. A check never raises for a wrong answer (a notebook
keeps running); `Check.raise_if_failed()` turns a failure into an `AssertionError` for the tests.

An exercise that has not been attempted yet (the function returns None or raises
NotImplementedError) is reported as such, not as an error.
"""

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


def _as_array(name, value, shape):
    """The learner's output as a float array of `shape`, or a message saying why it is not."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None, f"{name}: expected an array of shape {shape}, got {type(value).__name__}"
    if a.shape == shape:
        return a, None
    if a.shape == shape[::-1] and len(shape) == 2:
        return None, f"{name}: shape {a.shape}, expected {shape} — transposed?"
    if a.size == int(np.prod(shape)):
        return (
            None,
            f"{name}: shape {a.shape}, expected {shape} (same entries, wrong shape: ravel or reshape it)",
        )
    return None, f"{name}: shape {a.shape}, expected {shape}"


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
        out = fn(*[np.array(a, copy=True) for a in args])
    except NotImplementedError:
        return None, "not attempted"
    except Exception as e:  # the learner's code: report any failure as a finding
        return None, f"your function raised {type(e).__name__}: {e}"
    if out is None or out is Ellipsis:
        return None, "not attempted"
    return out, None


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


def _eq11_variants(C, c, D, x, eta):
    """Known slips, each as (description, dC, dc)."""
    g = np.tanh(C @ x + c)
    gp = 1.0 - g * g
    R = C @ D
    out = []
    # χ = R⁻¹ν instead of R⁻ᵀν
    zeta = eta / gp
    nu = np.linalg.solve(R, zeta)
    chi = np.linalg.solve(R, nu)
    rho = chi * g * zeta
    out.append(
        ("χ must be R⁻ᵀν (transpose of R), not R⁻¹ν", np.outer(chi, D @ nu) - 2 * np.outer(rho, x), -2 * rho)
    )
    # ζ = η ∘ g′ instead of η ⊘ g′
    zeta = eta * gp
    nu = np.linalg.solve(R, zeta)
    chi = np.linalg.solve(R.T, nu)
    rho = chi * g * zeta
    out.append(
        (
            "ζ is η divided by g′ element-wise (η ⊘ g′), not multiplied",
            np.outer(chi, D @ nu) - 2 * np.outer(rho, x),
            -2 * rho,
        )
    )
    # ζ = η (g′ forgotten)
    nu = np.linalg.solve(R, eta)
    chi = np.linalg.solve(R.T, nu)
    rho = chi * g * eta
    out.append(
        (
            "ζ = η ⊘ g′ is missing: ν must be R⁻¹ζ, not R⁻¹η",
            np.outer(chi, D @ nu) - 2 * np.outer(rho, x),
            -2 * rho,
        )
    )
    # R = DC instead of CD is caught by shape when m < n; for m = n this catches it by value
    if C.shape[0] == C.shape[1]:
        R2 = D @ C
        zeta = eta / gp
        nu = np.linalg.solve(R2, zeta)
        chi = np.linalg.solve(R2.T, nu)
        rho = chi * g * zeta
        out.append(
            (
                "R is C D (motors → sensors → motors), not D C",
                np.outer(chi, D @ nu) - 2 * np.outer(rho, x),
                -2 * rho,
            )
        )
    return out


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
        dC, msg = _as_array("dC", out[0], (m, n))
        if msg:
            return Check(False, msg + f" for n = {n} sensors, m = {m} motors")
        dc, msg = _as_array("dc", out[1], (m,))
        if msg:
            return Check(False, msg + f" for m = {m} motors")
        if not (np.all(np.isfinite(dC)) and np.all(np.isfinite(dc))):
            return Check(False, "your result contains NaN or Inf on a well-conditioned draw")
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
    for k in range(len(variants[0])):
        words = variants[0][k][0]
        if all(
            _close(gC, v[k][1], np.max(np.abs(v[k][1]))) and _close(gc, v[k][2], np.max(np.abs(v[k][2])))
            for gC, gc, v in zip(got_C, got_c, variants)
        ):
            return Check(False, words)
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
    return Check(False, "\n".join(findings))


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
    got, ref, no_gp, times_gp = [], [], [], []
    for C, c, D, x, eta in _draws(trials, seed):
        out, msg = _call(fn, (C, c, D, x, eta))
        if msg:
            return _not_attempted(msg)
        a = np.asarray(out, dtype=float)
        if a.size != 1:
            return Check(False, f"E: expected a scalar, got shape {a.shape} (E = νᵀν is a number: ν @ ν)")
        got.append(float(a.reshape(())))
        ref.append(hk.time_loop_error(C, c, D, x, eta))
        g = np.tanh(C @ x + c)
        R = C @ D
        no_gp.append(float(np.sum(np.linalg.solve(R, eta) ** 2)))
        times_gp.append(float(np.sum(np.linalg.solve(R, eta * (1 - g * g)) ** 2)))
    got, ref = np.array(got), np.array(ref)
    if np.allclose(got, ref, rtol=RTOL, atol=0):
        return Check(True, f"E agrees with νᵀν (Eq. 10) to {RTOL:g} on {trials} random draws")
    if np.allclose(got, no_gp, rtol=1e-10, atol=0):
        return Check(False, "E: g′ is missing — ν = R⁻¹ζ with ζ = η ⊘ g′, not R⁻¹η")
    if np.allclose(got, times_gp, rtol=1e-10, atol=0):
        return Check(False, "E: ζ is η divided by g′ element-wise, not multiplied")
    if np.allclose(got, np.sqrt(ref), rtol=1e-10, atol=0):
        return Check(False, "E: this is ‖ν‖; the error is its square νᵀν")
    alpha, exact = _fit_factor([got], [ref])
    if exact:
        return Check(False, _factor_message("E", alpha, update=False))
    return Check(False, "E: does not match νᵀν, ν = (CD)⁻¹(η ⊘ g′(Cx + c))")


# ---------------------------------------------------------------------------------------------
# The TD error of the continuous-time actor-critic (Eq. 4)
# ---------------------------------------------------------------------------------------------


def check_td_error(fn, trials=200, seed=2):
    """Check `fn(r, V, V_prev, dt, tau) -> δ` against δ = r − V/τ + V̇ by backward Euler,
    δ = r + [(1 − Δt/τ) V − V_prev]/Δt (`homeo.actor_critic.td_error`), on random scalars."""
    from homeo.actor_critic import td_error

    rng = np.random.default_rng(seed)
    got, ref, variants = [], [], {}
    slips = {
        "the time derivative V̇ is (V − V_prev)/Δt, not (V_prev − V)/Δt": lambda r, V, Vp, dt, tau: (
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
        "the discount uses V_prev; by backward Euler it is −V/τ at the new state": lambda r, V, Vp, dt, tau: (
            r - Vp / tau + (V - Vp) / dt
        ),
    }
    for _ in range(trials):
        args = (
            rng.normal(),
            rng.normal(),
            rng.normal(),
            rng.choice([0.01, 0.02, 0.05]),
            rng.choice([0.5, 1.0, 2.0]),
        )
        out, msg = _call(fn, args)
        if msg:
            return _not_attempted(msg)
        a = np.asarray(out, dtype=float)
        if a.size != 1:
            return Check(False, f"δ: expected a scalar, got shape {a.shape}")
        got.append(float(a.reshape(())))
        ref.append(td_error(*args))
        for words, slip in slips.items():
            variants.setdefault(words, []).append(slip(*args))
    got, ref = np.array(got), np.array(ref)
    if np.allclose(got, ref, rtol=1e-10, atol=1e-12):
        return Check(True, f"δ agrees with r − V/τ + V̇ (backward Euler, Eq. 4) on {trials} random draws")
    for words, values in variants.items():
        if np.allclose(got, values, rtol=1e-10, atol=1e-12):
            return Check(False, "δ: " + words)
    alpha, exact = _fit_factor([got], [ref])
    if exact:
        return Check(False, _factor_message("δ", alpha, update=False))
    return Check(False, "δ: does not match r + [(1 − Δt/τ) V − V_prev]/Δt")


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
        W, msg = _as_array("W", out, (n, m))
        if msg:
            return Check(False, msg + f" for n = {n} sensors, m = {m} motors (rows are sensors)")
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
    for words, values in alt.items():
        if all(_close(g, v, np.max(np.abs(v))) for g, v in zip(got_all, values)):
            return Check(False, "W: " + words)
    alpha, exact = _fit_factor(got_all, ref_all)
    if exact:
        findings.append(
            _factor_message("W", alpha, update=False)
            + (" (mixing N and N − 1 in the averages?)" if abs(alpha - 1) < 0.02 else "")
        )
    else:
        findings.append("W: does not match ⟨r⁺ x̃ ỹᵀ⟩ / √(⟨x̃²⟩⟨ỹ²⟩)")
    return Check(False, "\n".join(findings))
