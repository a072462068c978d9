/* CorrelationLearner unit: homeo.correlation.CorrelationLearner.step in C, with the numpy rule's
 * operations in the same order (so both give the same numbers).
 *
 * At step k (k steps done before): store x_k, y_k, r_k in the rings; when k + 1 >= lag + w learn
 * from the pair (x_{k-lag-w+1}, y_{k-w+1}) weighted by rho(rbar), rbar the mean of r_{k-w+1..k}
 * (w = reward_window; with w = 1 the pair (x_{k-lag}, y_k) and r_k):
 *   alpha = max(1/samples, 1/tau_W);  <a> += alpha (a - <a>) for x, y, x^2, y^2, rho, rho x, rho y, rho x y^T
 *   W = (<rho x y^T> - <rho x><y>^T - <x><rho y>^T + <rho><x><y>^T) / sqrt(var x var y^T)   (Eqs. 13-14)
 *   W_bar += eps_W (W - W_bar)                                                              (Eq. 15)
 *   W_best = W_bar where the sliding mean of rbar is highest (after tau_W pairs) */
#include <math.h>
#include <string.h>

#include "unit.h"

#define N UNIT_N
#define M UNIT_M

void model_initialize(Variables *v, ModelState *s) {
    memset(s, 0, sizeof *s);
    memset(v->W, 0, sizeof v->W);
    memset(v->W_bar, 0, sizeof v->W_bar);
    memset(v->W_best, 0, sizeof v->W_best);
    s->r_best = -HUGE_VAL;
    v->rho = 0.0;
}

static double weight(const Variables *v, ModelState *s, double r, double alpha) {
    double rho, rate;
    if (!v->reward_weighted) return 1.0;
    rho = v->rectify ? (r > 0.0 ? r : 0.0) : r;
    if (v->centre_reward) {
        rate = v->centre_reward == 1 ? alpha : 1.0 / (double)s->samples;
        s->r_mean = s->r_mean + rate * (rho - s->r_mean);
        rho = rho - s->r_mean;
    }
    return rho;
}

/* W_best = W_bar at the highest sliding mean reward (counted once tau_W pairs have been seen). */
static void remember_best(Variables *v, ModelState *s, double r_bar, double alpha) {
    s->r_avg = s->r_avg + alpha * (r_bar - s->r_avg);
    if ((double)s->samples >= v->tau_W && s->r_avg > s->r_best) {
        s->r_best = s->r_avg;
        memcpy(v->W_best, v->W_bar, sizeof v->W_best);
    }
}

static void correlation(Variables *v, const ModelState *s) {
    int i, j;
    for (i = 0; i < N; i++) {
        double var_x = s->mxx[i] - s->mx[i] * s->mx[i];
        if (var_x < 0.0) var_x = 0.0;
        for (j = 0; j < M; j++) {
            double var_y = s->myy[j] - s->my[j] * s->my[j];
            double cov, den;
            if (var_y < 0.0) var_y = 0.0;
            cov = s->mrxy[i * M + j] - s->mrx[i] * s->my[j] - s->mx[i] * s->mry[j] + s->mr * (s->mx[i] * s->my[j]);
            den = sqrt(var_x * var_y);
            v->W[i * M + j] = den > 1e-12 ? cov / den : 0.0;
        }
    }
}

int model_step(Variables *v, ModelState *s, ModelScratch *w, uint64_t k, char *why, size_t why_len) {
    const int win = v->reward_window;
    const int ring = v->lag + win;
    const double *x_old, *y_old;
    double alpha, rho, r_bar;
    int i, j;
    (void)w; (void)why; (void)why_len;
    memcpy(&s->x_ring[(k % (uint64_t)ring) * N], v->x, sizeof(double) * N);
    if (win > 1) {
        const uint64_t slot = k % (uint64_t)win;
        s->r_sum = s->r_sum + v->r - s->r_ring[slot];
        s->r_ring[slot] = v->r;
        memcpy(&s->y_ring[slot * M], v->y, sizeof(double) * M);
    }
    if (!v->learning || k + 1 < (uint64_t)ring) return 0;
    x_old = &s->x_ring[((k + 1) % (uint64_t)ring) * N];  /* x_{k - lag - win + 1} */
    if (win > 1) {
        y_old = &s->y_ring[((k + 1) % (uint64_t)win) * M];  /* y_{k - win + 1} */
        r_bar = s->r_sum / (double)win;
    } else {
        y_old = v->y;
        r_bar = v->r;
    }
    s->samples += 1;
    alpha = 1.0 / (double)s->samples;
    if (alpha < 1.0 / v->tau_W) alpha = 1.0 / v->tau_W;
    rho = weight(v, s, r_bar, alpha);
    v->rho = rho;
    for (i = 0; i < N; i++) {
        s->mx[i] = s->mx[i] + alpha * (x_old[i] - s->mx[i]);
        s->mxx[i] = s->mxx[i] + alpha * (x_old[i] * x_old[i] - s->mxx[i]);
        s->mrx[i] = s->mrx[i] + alpha * (rho * x_old[i] - s->mrx[i]);
    }
    for (j = 0; j < M; j++) {
        s->my[j] = s->my[j] + alpha * (y_old[j] - s->my[j]);
        s->myy[j] = s->myy[j] + alpha * (y_old[j] * y_old[j] - s->myy[j]);
        s->mry[j] = s->mry[j] + alpha * (rho * y_old[j] - s->mry[j]);
    }
    s->mr = s->mr + alpha * (rho - s->mr);
    for (i = 0; i < N; i++)
        for (j = 0; j < M; j++)
            s->mrxy[i * M + j] = s->mrxy[i * M + j] + alpha * (rho * (x_old[i] * y_old[j]) - s->mrxy[i * M + j]);
    correlation(v, s);
    for (i = 0; i < N * M; i++) v->W_bar[i] = v->W_bar[i] + v->eps_W * (v->W[i] - v->W_bar[i]);
    remember_best(v, s, r_bar, alpha);
    return 0;
}
