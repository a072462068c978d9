/* CorrelationLearner unit: homeo.correlation.CorrelationLearner.step in C, with the numpy rule's
 * operations in the same order (so both give the same numbers).
 *
 * At step k (k steps done before): store x_k in the ring; when k >= lag learn from the pair
 * (x_{k-lag}, y_k) weighted by rho(r_k):
 *   alpha = max(1/samples, 1/tau_W);  <a> += alpha (a - <a>) for x, y, x^2, y^2, rho, rho x, rho y, rho x y^T
 *   W = (<rho x y^T> - <rho x><y>^T - <x><rho y>^T + <rho><x><y>^T) / sqrt(var x var y^T)   (Eqs. 13-14)
 *   W_bar += eps_W (W - W_bar)                                                              (Eq. 15) */
#include <math.h>
#include <string.h>

#include "unit.h"

#define N UNIT_N
#define M UNIT_M

void model_initialize(Variables *v, ModelState *s) {
    memset(s, 0, sizeof *s);
    memset(v->W, 0, sizeof v->W);
    memset(v->W_bar, 0, sizeof v->W_bar);
    v->rho = 0.0;
}

static double weight(const Variables *v, ModelState *s, double alpha) {
    double rho;
    if (!v->reward_weighted) return 1.0;
    rho = v->rectify ? (v->r > 0.0 ? v->r : 0.0) : v->r;
    if (v->centre_reward) {
        s->r_mean = s->r_mean + alpha * (rho - s->r_mean);
        rho = rho - s->r_mean;
    }
    return rho;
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
    const int ring = v->lag + 1;
    const double *x_old;
    double alpha, rho;
    int i, j;
    (void)w; (void)why; (void)why_len;
    memcpy(&s->x_ring[(k % (uint64_t)ring) * N], v->x, sizeof(double) * N);
    if (!v->learning || k < (uint64_t)v->lag) return 0;
    x_old = &s->x_ring[((k + 1) % (uint64_t)ring) * N];  /* x_{k - lag} */
    s->samples += 1;
    alpha = 1.0 / (double)s->samples;
    if (alpha < 1.0 / v->tau_W) alpha = 1.0 / v->tau_W;
    rho = weight(v, s, alpha);
    v->rho = rho;
    for (i = 0; i < N; i++) {
        s->mx[i] = s->mx[i] + alpha * (x_old[i] - s->mx[i]);
        s->mxx[i] = s->mxx[i] + alpha * (x_old[i] * x_old[i] - s->mxx[i]);
        s->mrx[i] = s->mrx[i] + alpha * (rho * x_old[i] - s->mrx[i]);
    }
    for (j = 0; j < M; j++) {
        s->my[j] = s->my[j] + alpha * (v->y[j] - s->my[j]);
        s->myy[j] = s->myy[j] + alpha * (v->y[j] * v->y[j] - s->myy[j]);
        s->mry[j] = s->mry[j] + alpha * (rho * v->y[j] - s->mry[j]);
    }
    s->mr = s->mr + alpha * (rho - s->mr);
    for (i = 0; i < N; i++)
        for (j = 0; j < M; j++)
            s->mrxy[i * M + j] = s->mrxy[i * M + j] + alpha * (rho * (x_old[i] * v->y[j]) - s->mrxy[i * M + j]);
    correlation(v, s);
    for (i = 0; i < N * M; i++) v->W_bar[i] = v->W_bar[i] + v->eps_W * (v->W[i] - v->W_bar[i]);
    return 0;
}
