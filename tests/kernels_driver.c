/* Drives `homeokinetic_step` (CasADi-generated, compiled beside this file) through a chained
 * sequence of steps and prints every output as the hex of its bits, for tests/test_fmu_kernels.py:
 * the same program built with CasADi's templates and with fmus/glue/casadi_kernels.c must print the
 * same. Phases: ordinary steps; steps with every clip bound and lambda zero (signed-zero ties in
 * fmin/fmax); steps with NaN and infinite sensor values.
 * usage: kernels_driver N M STEPS */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "homeokinetic_step.h"

static uint64_t lcg = 12345;
static double uniform(void) { /* in [-1, 1) */
    lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
    return 2.0 * (double)(lcg >> 11) * 0x1.0p-53 - 1.0;
}

static void print(const double *a, int n) {
    int i;
    for (i = 0; i < n; i++) {
        uint64_t u;
        memcpy(&u, &a[i], 8);
        printf("%016llx%c", (unsigned long long)u, i + 1 < n ? ' ' : '\n');
    }
}

int main(int argc, char **argv) {
    int n, m, steps, k, i;
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    double *C, *c, *D, *d, *x_prev, *y_prev, *x, *y, p[9], *w;
    const double **arg;
    double **res;
    casadi_int *iw;
    if (argc != 4) return 2;
    n = atoi(argv[1]); m = atoi(argv[2]); steps = atoi(argv[3]);
    homeokinetic_step_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    arg = calloc(sz_arg, sizeof *arg); res = calloc(sz_res, sizeof *res);
    iw = calloc(sz_iw + 1, sizeof *iw); w = calloc(sz_w + 1, sizeof *w);
    C = calloc(m * n, 8); c = calloc(m, 8); D = calloc(n * m, 8); d = calloc(n, 8);
    x_prev = calloc(n, 8); y_prev = calloc(m, 8); x = calloc(n, 8); y = calloc(m, 8);
    for (i = 0; i < m * n; i++) C[i] = (i % (m + 1) == 0 ? 1.0 : 0.0) + 0.1 * uniform();
    for (i = 0; i < n * m; i++) D[i] = (i % (n + 1) == 0 ? 1.0 : 0.0);
    /* eps_C, eps_A, lam, eta_clip, z_clip, dC_clip, dc_clip, dD_clip, gate */
    p[0] = 0.1; p[1] = 0.1; p[2] = 1e-3; p[3] = 0.5; p[4] = 3.0; p[5] = 0.01; p[6] = 0.1; p[7] = 0.1; p[8] = 1.0;
    for (k = 0; k < steps + 40; k++) {
        if (k == steps) for (i = 0; i < 8; i++) if (i != 0 && i != 1) p[i] = (i % 2) ? -0.0 : 0.0;
        for (i = 0; i < n; i++) x[i] = 0.9 * (i < m ? y[i] : 0.0) + 0.3 * uniform();
        if (k >= steps + 20) { x[k % n] = (k % 3 == 0) ? NAN : (k % 3 == 1 ? INFINITY : -INFINITY); }
        arg[0] = C; arg[1] = c; arg[2] = D; arg[3] = d; arg[4] = x_prev; arg[5] = y_prev; arg[6] = x;
        for (i = 0; i < 9; i++) arg[7 + i] = &p[i];
        res[0] = C; res[1] = c; res[2] = D; res[3] = d; res[4] = y; /* in place, as the state moves on */
        {
            double Cn[4096], cn[64], Dn[4096], dn[64];
            res[0] = Cn; res[1] = cn; res[2] = Dn; res[3] = dn;
            if (homeokinetic_step(arg, res, iw, w, 0)) return 1;
            memcpy(C, Cn, 8 * m * n); memcpy(c, cn, 8 * m); memcpy(D, Dn, 8 * n * m); memcpy(d, dn, 8 * n);
        }
        print(y, m);
        if (k % 50 == 0 || k >= steps) { print(C, m * n); print(c, m); print(D, n * m); print(d, n); }
        for (i = 0; i < n; i++) x_prev[i] = isfinite(x[i]) ? x[i] : 0.0;
        for (i = 0; i < m; i++) { y_prev[i] = isfinite(y[i]) ? y[i] : 0.0; if (!isfinite(y[i])) y[i] = 0.0; }
        for (i = 0; i < m * n; i++) if (!isfinite(C[i])) C[i] = 0.5;
        for (i = 0; i < n * m; i++) if (!isfinite(D[i])) D[i] = (i % (n + 1) == 0 ? 1.0 : 0.0);
        for (i = 0; i < m; i++) if (!isfinite(c[i])) c[i] = 0.0;
        for (i = 0; i < n; i++) if (!isfinite(d[i])) d[i] = 0.0;
    }
    return 0;
}
