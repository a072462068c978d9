/* ActorCritic unit: homeo.actor_critic.ActorCritic in C, operation for operation (see that module's
 * docstring for the equations). Arrays are row-major: W_A[i * K + k] is motor i, basis function k;
 * centre k has grid index (k / grid^(n-1-j)) % grid on sensor axis j (numpy 'ij' order). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "unit.h"

#define N UNIT_N
#define M UNIT_M
#define K UNIT_K
#define GRID UNIT_GRID

/* SplitMix64 and its Box-Muller Gaussian, as homeo.rng.SplitMix64. */
static double uniform01(uint64_t *state) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * 0x1.0p-53;
}

static double normal(uint64_t *state) {
    double u1 = uniform01(state);
    double u2 = uniform01(state);
    return sqrt(-2.0 * log(1.0 - u1)) * cos(2.0 * 3.141592653589793 * u2);
}

/* Coordinate j of centre k: numpy.linspace(x_low, x_high, grid) along every axis. */
static double centre(const Variables *v, int k, int j) {
    int stride = 1, i, idx;
    for (i = j + 1; i < N; i++) stride *= GRID;
    idx = (k / stride) % GRID;
    if (idx == GRID - 1) return v->x_high;
    return (double)idx * ((v->x_high - v->x_low) / (double)(GRID - 1)) + v->x_low;
}

/* b(x) of the NGnet (Eq. 2): a_k = exp(q_k - max q), q_k = -0.5 sum_j ((x_j - c_kj)/rho)^2. */
static void basis(const Variables *v, const double *x, double *b) {
    double rho = v->width * ((v->x_high - v->x_low) / (double)(GRID - 1));
    double qmax = -INFINITY, total = 0.0;
    int k, j;
    for (k = 0; k < K; k++) {
        double s = 0.0;
        for (j = 0; j < N; j++) {
            double d = (x[j] - centre(v, k, j)) / rho;
            s += d * d;
        }
        b[k] = -0.5 * s;
        if (b[k] > qmax) qmax = b[k];
    }
    for (k = 0; k < K; k++) {
        b[k] = exp(b[k] - qmax);
        total += b[k];
    }
    for (k = 0; k < K; k++) b[k] /= total;
}

static double dot(const double *a, const double *b, int n) {
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

static double sum(const double *a, int n) {
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++) s += a[i];
    return s;
}

static double output_function(double u, int kind) {
    return kind == 0 ? tanh(u) : (2.0 / 3.141592653589793) * atan(0.5 * 3.141592653589793 * u);
}

static double output_inverse(double u, int kind) {
    return kind == 0 ? atanh(u) : (2.0 / 3.141592653589793) * tan(0.5 * 3.141592653589793 * u);
}

/* W_A = random actor_init * N(0, 1), w_V = e = n = 0; x_{-1} unknown (no learning at step 0). */
void model_initialize(Variables *v, ModelState *s) {
    int i;
    s->rng = (uint64_t)(int64_t)v->seed;
    for (i = 0; i < M * K; i++) v->W_A[i] = v->actor_init * normal(&s->rng);
    memset(v->w_V, 0, sizeof v->w_V);
    memset(v->e, 0, sizeof v->e);
    memset(v->visits, 0, sizeof v->visits);
    memset(v->advantage, 0, sizeof v->advantage);
    memset(v->n, 0, sizeof v->n);
    memset(v->y, 0, sizeof v->y);
    v->V = v->delta = v->fit_error = v->flipped = 0.0;
    v->sigma = v->sigma0;
    s->switched_at = -1;
    s->last_phase = v->phase;
}

/* The propagation (homeo.actor_critic.propagate): where V(c_k) < ref (propagate_mode 0-2), or where
 * the advantage a_k < 0 (propagate_mode 3), column k of W_A becomes its opposite: negated
 * (propagate_opposite 0), or reflected about c_k (1, homeo.actor_critic.reflect):
 * W_A[i][k] = s^-1(clip((2 c_ki - u_ki)/u_max, +-(1 - 1e-6))), u_ki = u_max s(W_A[i][k]); N == M then
 * (check). */
static void switch_to_rl(Variables *v, ModelState *s, ModelScratch *w, uint64_t k) {
    double Vc[K], c[N], ref = 0.0, nu;
    int i, j, l, flipped = 0;
    for (l = 0; l < K; l++) {
        for (j = 0; j < N; j++) c[j] = centre(v, l, j);
        basis(v, c, w->bc);
        Vc[l] = dot(w->bc, v->w_V, K);
    }
    if (v->propagate_mode == 2 && (nu = sum(v->visits, K)) > 0.0) {
        ref = dot(v->visits, Vc, K) / nu;
    } else if (v->propagate_mode >= 1) {
        for (l = 0; l < K; l++) ref += Vc[l];
        ref /= (double)K;
    }
    for (l = 0; l < K; l++)
        if (v->propagate_mode == 3 ? v->advantage[l] < 0.0 : Vc[l] < ref) {
            flipped++;
            for (j = 0; j < N; j++) c[j] = centre(v, l, j);
            for (i = 0; i < M; i++) {
                double u, z;
                if (v->propagate_opposite == 0) {
                    v->W_A[i * K + l] = -v->W_A[i * K + l];
                    continue;
                }
                u = v->u_max * output_function(v->W_A[i * K + l], v->output);
                z = fmin(fmax((2.0 * c[i % N] - u) / v->u_max, -1.0 + 1e-6), 1.0 - 1e-6);
                v->W_A[i * K + l] = output_inverse(z, v->output);
            }
        }
    for (i = 0; i < M * K; i++) v->W_A[i] = v->switch_gain * v->W_A[i];
    v->flipped = (double)flipped;
    s->switched_at = (int32_t)k;
    memset(s->noise_prev, 0, sizeof s->noise_prev);
    s->last_phase = 1;
}

static int check(const Variables *v, char *why, size_t why_len) {
    if (!(v->x_high > v->x_low)) {
        snprintf(why, why_len, "x_high = %g must be greater than x_low = %g", v->x_high, v->x_low);
        return 1;
    }
    if (v->kappa > 0.0 && !(v->dt <= v->kappa && v->kappa <= v->tau)) {
        snprintf(why, why_len, "kappa = %g: expected 0 or dt <= kappa <= tau (%g ... %g)", v->kappa, v->dt, v->tau);
        return 1;
    }
    if (v->schedule && !(v->V1 > v->V0)) {
        snprintf(why, why_len, "V1 = %g must be greater than V0 = %g", v->V1, v->V0);
        return 1;
    }
    if (v->propagate_opposite == 1 && !(N == M && v->u_max > 0.0)) {
        snprintf(why, why_len,
                 "propagate_opposite = 1 (reflect about the state) needs as many motors as sensors and u_max > 0, "
                 "got %d sensors, %d motors, u_max = %g",
                 N, M, v->u_max);
        return 1;
    }
    return 0;
}

int model_step(Variables *v, ModelState *s, ModelScratch *w, uint64_t k, char *why, size_t why_len) {
    const double dt = v->dt;
    double Vt, a, sq, g;
    int i, l;
    if (check(v, why, why_len)) return 1;
    if (v->phase == 1 && s->last_phase == 0) switch_to_rl(v, s, w, k);
    basis(v, v->x, w->b);
    Vt = dot(w->b, v->w_V, K);
    if (k >= 1) {
        /* Eq. 4 and Eq. 5 */
        v->delta = v->r + ((1.0 - dt / v->tau) * Vt - s->V_prev) / dt;
        if (v->kappa > 0.0) {
            for (l = 0; l < K; l++) v->e[l] = (1.0 - dt / v->kappa) * v->e[l] + dt * s->b_prev[l];
            for (l = 0; l < K; l++) v->w_V[l] = v->w_V[l] + v->eta_V * dt * v->delta * v->e[l];
        } else {
            for (l = 0; l < K; l++) v->w_V[l] = v->w_V[l] + v->eta_V * dt * v->delta * s->b_prev[l];
        }
        if (v->phase == 1) /* Eq. 3 */
            for (i = 0; i < M; i++)
                for (l = 0; l < K; l++)
                    v->W_A[i * K + l] = v->W_A[i * K + l] + v->eta_A * dt * v->delta * (s->noise_prev[i] * s->b_prev[l]);
    }
    /* probe noise: exact OU step */
    a = exp(-dt / v->tau_n);
    sq = sqrt(1.0 - a * a);
    for (i = 0; i < M; i++) {
        double xi = normal(&s->rng);
        v->n[i] = a * v->n[i] + sq * xi;
    }
    v->sigma = v->schedule ? v->sigma0 * fmin(1.0, fmax(0.0, (v->V1 - Vt) / (v->V1 - v->V0))) : v->sigma0;
    /* the probe's share g after a switch (ActorCritic.probe_gain) */
    g = (v->switch_ramp <= 0.0 || s->switched_at < 0) ? 1.0 : fmin(1.0, (double)((int64_t)k - s->switched_at) * dt / v->switch_ramp);
    if (v->phase == 0) {
        for (l = 0; l < K; l++) v->visits[l] += w->b[l]; /* nu_k (propagate_mode 2) */
        if (k >= 1) { /* fit A(x_{t-1}) to the driver's command y_{t-1} */
            double E = 0.0, err[M];
            for (i = 0; i < M; i++) {
                double z = v->y_teacher[i];
                if (v->fit_target == 0) {
                    double u = fmin(fmax(z / v->u_max, -1.0 + 1e-6), 1.0 - 1e-6);
                    z = output_inverse(u, v->output);
                }
                err[i] = z - dot(&v->W_A[i * K], s->b_prev, K);
            }
            for (i = 0; i < M; i++)
                for (l = 0; l < K; l++) v->W_A[i * K + l] = v->W_A[i * K + l] + v->eps_H * (err[i] * s->b_prev[l]);
            E = 0.5 * dot(err, err, M) / (double)M;
            v->fit_error = (k < 2) ? E : v->fit_error + (dt / v->fit_tau) * (E - v->fit_error);
            s->below_time = (v->fit_error < v->switch_threshold) ? s->below_time + dt : 0.0;
            /* the advantage per centre, a_k += (dt/tau_a) b_k(x_{t-1}) (delta_t - a_k) (propagate_mode 3) */
            for (l = 0; l < K; l++)
                v->advantage[l] =
                    v->advantage[l] + (dt / v->advantage_tau) * s->b_prev[l] * (v->delta - v->advantage[l]);
        }
        for (i = 0; i < M; i++) v->y[i] = v->u_max * output_function(dot(&v->W_A[i * K], w->b, K), v->output);
    } else {
        for (i = 0; i < M; i++)
            v->y[i] = v->u_max * output_function(dot(&v->W_A[i * K], w->b, K) + g * v->sigma * v->n[i], v->output);
    }
    memcpy(s->b_prev, w->b, sizeof s->b_prev);
    for (i = 0; i < M; i++) s->noise_prev[i] = g * v->n[i]; /* the probe applied */
    s->V_prev = Vt;
    v->V = Vt;
    if (v->phase == 0 && v->auto_switch && s->below_time >= v->switch_hold) {
        v->phase = 1;
        switch_to_rl(v, s, w, k + 1);
    }
    s->last_phase = v->phase;
    return 0;
}
