"""Solutions of the notebooks' exercises, written as a learner would write them (numpy only).

Each notebook's exercise cell is followed by a hidden cell (collapsed in JupyterLab, behind a toggle
on the site) that prints one of these with `show` and runs the lesson's check on it. They are kept
apart from the library's own implementations on purpose: a check that passes both the library and
these has two independent witnesses. tests/test_exercises.py runs every check on every solution.
"""

import inspect

import numpy as np


def show(fn):
    """Print the source of a solution (what the hidden cell shows)."""
    print(inspect.getsource(fn))


# 00 · a first closed loop
def close_loop(controller, plant, steps):
    ys = []
    for _ in range(steps):
        x = plant.sense()  # read the sensors (with their noise)
        y = controller.step(x)  # the controller learns from x, then answers with a command
        plant.advance(y)  # the joints move towards the command for one step
        ys.append(y)
    return np.array(ys)  # one row per step


# 01 · the tripod pattern, from the unit's table
def tripod_pattern(t, frequency):
    sign = np.array([+1, -1, -1, +1, +1, -1])  # tripod {0, 3, 4} is +1, {1, 2, 5} is −1
    phi = 2 * np.pi * frequency * t[:, None]  # the phase at each output time, one column per leg
    y = np.zeros((len(t), 12))
    y[:, 0::2] = sign * np.cos(phi)  # lift_i,  amplitude_lift = 1
    y[:, 1::2] = sign * np.sin(phi)  # swing_i, amplitude_swing = 1, direction = +1
    return y


# 02 · the virtual leg's wiring
def virtual_leg():
    M = np.zeros((12, 2))
    for leg in range(6):
        s = 1.0 if leg in (0, 3, 4) else -1.0  # the two tripods in anti-phase
        M[2 * leg, 0] = s  # lift of this leg ← the virtual lift
        M[2 * leg + 1, 1] = s  # swing of this leg ← the virtual swing
    return M


# 03 · the time-loop error (Eq. 10)
def time_loop_error(C, c, D, x, eta):
    g = np.tanh(C @ x + c)
    zeta = eta / (1 - g * g)  # η ⊘ g′
    nu = np.linalg.solve(C @ D, zeta)  # ν = R⁻¹ζ, R = CD
    return nu @ nu


# 03 · the update of C and c (Eq. 11/12)
def closed_form_update(C, c, D, x, eta):
    g = np.tanh(C @ x + c)
    zeta = eta / (1 - g * g)
    R = C @ D
    nu = np.linalg.solve(R, zeta)
    chi = np.linalg.solve(R.T, nu)  # χ = R⁻ᵀν
    rho = chi * g * zeta
    return np.outer(chi, D @ nu) - 2 * np.outer(rho, x), -2 * rho


# 04 · the share of the first principal component
def pc1_share(q):
    q = q - q.mean(axis=0)  # each joint about its mean
    cov = q.T @ q / (len(q) - 1)  # 12 × 12
    lam = np.linalg.eigvalsh(cov)  # ascending
    return lam[-1] / lam.sum()


# 05 · the fixed input sequence of the rollouts
def test_inputs(n, steps):
    k = np.arange(steps)[:, None]  # one row per step
    i = np.arange(n)[None, :]  # one column per input
    return 0.5 * np.sin(2 * np.pi * k / (50 + 7 * i) + i)


# 06 · the TD error (Eq. 4 by backward Euler)
def td_error(r, V, V_prev, dt, tau):
    V_dot = (V - V_prev) / dt
    return r - V / tau + V_dot


# 07 · the propagation of the pre-trained actor
def propagate(W_A, V):
    keep = np.where(V < 0, -1.0, 1.0)  # one sign per centre: negate where V < 0
    return W_A * keep  # broadcasts over the rows (the motors)


# 08 · the reward-weighted correlation (Eq. 14)
def reward_weighted_correlation(x, y, r):
    xt, yt = x - x.mean(axis=0), y - y.mean(axis=0)
    weight = np.maximum(r, 0.0)
    numerator = (weight[:, None] * xt).T @ yt / len(x)  # n × m
    return numerator / np.sqrt(np.outer((xt**2).mean(axis=0), (yt**2).mean(axis=0)))


# 09 · a difference over seeds and its standard error
def difference(a, b):
    se = np.sqrt(np.var(a, ddof=1) / len(a) + np.var(b, ddof=1) / len(b))
    return np.mean(a) - np.mean(b), se


# 10 · the normal modes of two spring-coupled pendulums
def normal_modes(g, length, m, k):
    omega_in = np.sqrt(g / length)  # both swing together: the spring is not stretched
    omega_anti = np.sqrt(g / length + 2 * k / (m * length**2))  # opposite: stretched from both ends
    return omega_in / (2 * np.pi), omega_anti / (2 * np.pi)


# 11 · your own unit: the tripod gait, leg by leg (no kron)
def tripod_gait(x, gain, theta, c):
    sign = np.array([+1, -1, -1, +1, +1, -1])  # tripod {0, 3, 4} is +1, {1, 2, 5} is −1
    legs = np.asarray(x).reshape(6, 2)  # row a: leg a's (lift, swing)
    coupled = legs.copy()
    for a in range(6):
        for b in range(6):
            if b != a:
                coupled[a] += c * sign[a] * sign[b] / 5 * legs[b]  # + within a tripod, − across
    lift, swing = coupled[:, 0], coupled[:, 1]
    turned = np.column_stack(  # R(θ) (lift, swing): lift leads swing for θ > 0
        [np.cos(theta) * lift - np.sin(theta) * swing, np.sin(theta) * lift + np.cos(theta) * swing]
    )
    return np.tanh(gain / (1 + c) * turned).ravel()  # ρ(P) = 1 + c: the loop gain is g


# 12 · Modelica plants: the period of the damped pendulum
def damped_period(g, length, m, d):
    omega0_sq = g / length  # the undamped pendulum, small angles: φ̈ = −(g/l) φ
    gamma = d / (m * length**2)  # the damping torque d·φ̇ over the inertia m l²
    omega_d = np.sqrt(omega0_sq - gamma**2 / 4)  # φ ∝ e^(−γt/2) cos(ω_d t)
    return 2 * np.pi / omega_d


# 11 · your own unit: the step in C (my_unit/model.c)
TRIPOD_STEP_C = r"""/* TripodGait: y_a = tanh(g/(1 + c) R(theta) u_a), u_a = x_a + c sum_{b != a} s_a s_b / 5 x_b. */
#include <math.h>
#include <string.h>

#include "unit.h"

static const double SIGN[6] = {+1.0, -1.0, -1.0, +1.0, +1.0, -1.0}; /* tripods {0, 3, 4}, {1, 2, 5} */

void model_initialize(Variables *v, ModelState *s) {
    (void)s;
    memset(v->y, 0, sizeof v->y);
}

int model_step(Variables *v, ModelState *s, ModelScratch *w, uint64_t k, char *why, size_t why_len) {
    const double co = cos(v->theta), si = sin(v->theta), scale = v->gain / (1.0 + v->c);
    int a, b;
    (void)s; (void)w; (void)k; (void)why; (void)why_len;
    for (a = 0; a < 6; a++) {
        double lift = v->x[2 * a], swing = v->x[2 * a + 1]; /* u_a, from leg a's own pair */
        for (b = 0; b < 6; b++) {
            if (b != a) { /* + within a tripod, - across */
                double t = v->c * SIGN[a] * SIGN[b] / 5.0;
                lift += t * v->x[2 * b];
                swing += t * v->x[2 * b + 1];
            }
        }
        v->y[2 * a] = tanh(scale * (co * lift - si * swing)); /* R(theta) u_a, then tanh */
        v->y[2 * a + 1] = tanh(scale * (si * lift + co * swing));
    }
    return 0;
}
"""


def write_tripod_step(path):
    """Write TRIPOD_STEP_C to `path` (lesson 11's model.c), keeping the file that was there as
    `<path>.yours`; returns the path of the kept file (None if there was none)."""
    from pathlib import Path

    path = Path(path)
    kept = None
    if path.exists():
        kept = path.with_name(path.name + ".yours")
        kept.write_text(path.read_text())
    path.write_text(TRIPOD_STEP_C)
    return kept


# 13 · the whole experiment leaves homeo: what the world gets under each coupling
def world_commands(ys, coupling):
    ys = np.asarray(ys, dtype=float)
    if coupling == "gauss-seidel":
        return ys.copy()  # the world steps right after the controller, with this step's command
    previous = np.zeros_like(ys)  # jacobi: the values of the last communication point
    previous[1:] = ys[:-1]  # step k gets y_{k−1}; before the first step the command is 0
    return previous


# 14 · guided self-organisation: the blended command
def blended_command(C, c, H, x, gamma):
    homeokinetic = C @ x + c  # the exploring controller's pre-activation
    learned = H @ x  # the matrix Eq. 14 read out of the previous round
    return np.tanh((1 - gamma) * homeokinetic + gamma * learned)
