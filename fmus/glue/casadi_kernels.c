/* Faster versions of CasADi's C templates, for the code homeo.fmu.generate writes.
 *
 * homeo.fmu.generate.casadi_sources replaces each function below in every CasADi-generated file
 * that contains it, after checking that CasADi wrote exactly the template named by the sha256 on
 * the function's marker line (the first 16 hex digits of the sha256 of its text, from its first
 * line to its closing brace); a different template is refused at build time, so that a new CasADi
 * cannot silently pair its call sites with a replacement written for another version.
 *
 * Every replacement does the same floating-point operations in the same order on every element as
 * the template it replaces: the results are identical bit for bit (tests/test_fmu_kernels.py). What
 * changes is how the compiler can schedule them: sums accumulate in local variables instead of
 * through memory (which the compiler must reload because the output might alias an input), and the
 * sparse index loops of the LDL factorization become direct indexing when the matrix is dense.
 * fmin / fmax are written as comparisons, with glibc's results (the first argument when the two
 * compare equal, the other one when one is NaN), so that the compiler inlines them instead of calling libm.
 */

/* == casadi_mtimes_dense c5e7b40d483fceb2 ==
 * z += x y (tr: z += x' y), x nrow_x × ncol_x, column-major. Each z element accumulates its
 * products in k order, as the template; up to 16 rows the column of z is kept in a local array. */
void casadi_mtimes_dense(const casadi_real* x, casadi_int nrow_x, casadi_int ncol_x,
    const casadi_real* y, casadi_int ncol_y, casadi_real* z, casadi_int tr) {
  casadi_int i, j, k;
  if (tr) {
    for (i=0; i<ncol_y; ++i) {
      for (j=0; j<ncol_x; ++j) {
        casadi_real s = z[j + i*ncol_x];
        for (k=0; k<nrow_x; ++k) s += x[k + j*nrow_x] * y[k + i*nrow_x];
        z[j + i*ncol_x] = s;
      }
    }
  } else if (nrow_x <= 16) {
    casadi_real acc[16];
    for (i=0; i<ncol_y; ++i) {
      for (j=0; j<nrow_x; ++j) acc[j] = z[j + i*nrow_x];
      for (k=0; k<ncol_x; ++k) {
        const casadi_real* xk = x + k*nrow_x;
        casadi_real yk = y[k + i*ncol_x];
        for (j=0; j<nrow_x; ++j) acc[j] += xk[j] * yk;
      }
      for (j=0; j<nrow_x; ++j) z[j + i*nrow_x] = acc[j];
    }
  } else {
    for (i=0; i<ncol_y; ++i) {
      for (j=0; j<nrow_x; ++j) {
        casadi_real s = z[j + i*nrow_x];
        for (k=0; k<ncol_x; ++k) s += x[j + k*nrow_x] * y[k + i*ncol_x];
        z[j + i*nrow_x] = s;
      }
    }
  }
}

/* == casadi_fmax 343fbf7eb7bcb5bd == */
casadi_real casadi_fmax(casadi_real x, casadi_real y) {
  return (x >= y || y != y) ? x : y;
}

/* == casadi_fmin da3e272f2bdce437 == */
casadi_real casadi_fmin(casadi_real x, casadi_real y) {
  return (x <= y || y != y) ? x : y;
}

/* == casadi_ldl 9cb2a06418896e5c ==
 * A = L D L' with the row permutation p. Dense A (n² nonzeros) with a dense strictly upper
 * triangular L' (n(n−1)/2 nonzeros: column c holds rows 0..c−1 from offset c(c−1)/2): the
 * template's loops with direct indexing. Any other pattern: the template's loops. */
void casadi_ldl(const casadi_int* sp_a, const casadi_real* a,
                const casadi_int* sp_lt, casadi_real* lt, casadi_real* d, const casadi_int* p, casadi_real* w) {
  const casadi_int *lt_colind, *lt_row, *a_colind, *a_row;
  casadi_int n, r, c, c1, k, k2;
  n=sp_lt[1];
  lt_colind=sp_lt+2; lt_row=sp_lt+2+n+1;
  a_colind=sp_a+2; a_row=sp_a+2+n+1;
  if (a_colind[n] == n*n && lt_colind[n] == n*(n-1)/2) {
    for (c=0; c<n; ++c) {
      const casadi_real* ac = a + p[c]*n;
      casadi_real* lc = lt + c*(c-1)/2;
      for (r=0; r<c; ++r) lc[r] = ac[p[r]];
      d[c] = ac[p[c]];
    }
    for (c=0; c<n; ++c) {
      casadi_real* lc = lt + c*(c-1)/2;
      casadi_real dc = d[c];
      for (r=0; r<c; ++r) {
        const casadi_real* lr = lt + r*(r-1)/2;
        casadi_real s = lc[r];
        for (k2=0; k2<r; ++k2) s -= lr[k2] * w[k2];
        w[r] = s;
        s /= d[r];
        lc[r] = s;
        dc -= w[r]*s;
      }
      d[c] = dc;
    }
    for (r=0; r<n; ++r) w[r] = 0;
    return;
  }
  for (r=0; r<n; ++r) w[r] = 0;
  for (c=0; c<n; ++c) {
    c1 = p[c];
    for (k=a_colind[c1]; k<a_colind[c1+1]; ++k) w[a_row[k]] = a[k];
    for (k=lt_colind[c]; k<lt_colind[c+1]; ++k) lt[k] = w[p[lt_row[k]]];
    d[c] = w[p[c]];
    for (k=a_colind[c1]; k<a_colind[c1+1]; ++k) w[a_row[k]] = 0;
  }
  for (c=0; c<n; ++c) {
    for (k=lt_colind[c]; k<lt_colind[c+1]; ++k) {
      r = lt_row[k];
      for (k2=lt_colind[r]; k2<lt_colind[r+1]; ++k2) {
        lt[k] -= lt[k2] * w[lt_row[k2]];
      }
      w[r] = lt[k];
      lt[k] /= d[r];
      d[c] -= w[r]*lt[k];
    }
    for (k=lt_colind[c]; k<lt_colind[c+1]; ++k) w[lt_row[k]] = 0;
  }
}
