/* ident_lsq (Ceres shim): known minima, bounds and the active-bound trap (docs/solvers.md), robust
 * loss, covariance against sigma^2 (J^T J)^-1 by hand, rank deficiency,
 * the glog guard from two threads, and silence on stdout / stderr. */
#include "testutil.h"

#include "dynacc/util/status.h"
#include "dynacc/ident/lsq.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static double mono_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* ---- exponential decay y = a exp(-b t), exact data ---- */

#define EXP_M 20
typedef struct {
  double t[EXP_M], y[EXP_M];
} exp_data;

static void exp_make(exp_data *d, double a, double b) {
  for (int i = 0; i < EXP_M; i++) {
    d->t[i] = 0.2 * i;
    d->y[i] = a * exp(-b * d->t[i]);
  }
}

static int exp_res(void *u, const double *x, double *r) {
  const exp_data *d = u;
  for (int i = 0; i < EXP_M; i++) r[i] = x[0] * exp(-x[1] * d->t[i]) - d->y[i];
  return 0;
}

static int exp_jac(void *u, const double *x, double *J) {
  const exp_data *d = u;
  for (int i = 0; i < EXP_M; i++) {
    const double e = exp(-x[1] * d->t[i]);
    J[2 * i] = e;
    J[2 * i + 1] = -x[0] * d->t[i] * e;
  }
  return 0;
}

static void fit_exp(int method, ident_jacobian_fn jac, const char *what) {
  exp_data d;
  exp_make(&d, 2.5, 1.3);
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(2, EXP_M, exp_res, jac, &d, &p, &err), DYN_OK);
  ident_lsq_opts o;
  ident_lsq_opts_init(&o);
  o.method = method;
  double x[2] = {1.0, 0.5};
  ident_lsq_summary s;
  const double t0 = mono_s();
  int rc = ident_lsq_solve(p, &o, x, &s, &err);
  const double elapsed = mono_s() - t0;
  if (rc != DYN_OK) fail_msg("%s: %s", what, err.msg);
  assert_int_equal(s.termination, IDENT_LSQ_CONVERGENCE);
  assert_close(x[0], 2.5, 1e-8, 0, what);
  assert_close(x[1], 1.3, 1e-8, 0, what);
  assert_true(s.final_cost < 1e-18 && s.initial_cost > 1.0);
  assert_true(s.iterations > 0 && s.residual_evaluations > 0 && s.jacobian_evaluations > 0);
  /* the solve's own clock lies inside the caller's (both monotonic) */
  assert_true(s.wall_time_s > 0 && s.wall_time_s <= elapsed);
  assert_int_equal(s.n_at_bound, 0);
  if (!jac) assert_int_equal(s.residual_calls, s.residual_evaluations + 4 * s.jacobian_evaluations);
  else assert_int_equal(s.residual_calls, s.residual_evaluations);
  ident_lsq_free(&p);
  assert_null(p);
}

/* The wall time is in seconds and covers every residual call: each call of
 * this residual sleeps 2 ms. */
static int slow_res(void *u, const double *x, double *r) {
  struct timespec d = {0, 2000000};
  nanosleep(&d, NULL);
  return exp_res(u, x, r);
}

static void test_wall_time(void **state) {
  (void)state;
  exp_data d;
  exp_make(&d, 2.5, 1.3);
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(2, EXP_M, slow_res, exp_jac, &d, &p, &err), DYN_OK);
  ident_lsq_opts o;
  ident_lsq_opts_init(&o);
  double x[2] = {1.0, 0.5};
  ident_lsq_summary s;
  const double t0 = mono_s();
  assert_int_equal(ident_lsq_solve(p, &o, x, &s, &err), DYN_OK);
  const double elapsed = mono_s() - t0;
  assert_true(s.residual_calls > 0);
  assert_true(s.wall_time_s >= 0.002 * s.residual_calls);
  assert_true(s.wall_time_s <= elapsed);
  ident_lsq_free(&p);
}

static void test_exp_fit(void **state) {
  (void)state;
  fit_exp(IDENT_LSQ_LM, exp_jac, "exp fit, LM, analytic Jacobian");
  fit_exp(IDENT_LSQ_LM, NULL, "exp fit, LM, finite differences");
  fit_exp(IDENT_LSQ_DOGLEG, exp_jac, "exp fit, dogleg, analytic Jacobian");
  fit_exp(IDENT_LSQ_DOGLEG, NULL, "exp fit, dogleg, finite differences");
}

/* ---- Rosenbrock as residuals: (10 (x2 - x1^2), 1 - x1), minimum (1, 1) ---- */

static int rosen_res(void *u, const double *x, double *r) {
  (void)u;
  r[0] = 10 * (x[1] - x[0] * x[0]);
  r[1] = 1 - x[0];
  return 0;
}

static void test_rosenbrock(void **state) {
  (void)state;
  for (int method = IDENT_LSQ_LM; method <= IDENT_LSQ_DOGLEG; method++) {
    ident_lsq *p = NULL;
    dyn_err err;
    assert_int_equal(ident_lsq_create(2, 2, rosen_res, NULL, NULL, &p, &err), DYN_OK);
    ident_lsq_opts o;
    ident_lsq_opts_init(&o);
    o.method = method;
    double x[2] = {-1.2, 1.0};
    ident_lsq_summary s;
    assert_int_equal(ident_lsq_solve(p, &o, x, &s, &err), DYN_OK);
    assert_close(x[0], 1.0, 1e-8, 0, method ? "Rosenbrock x1, dogleg" : "Rosenbrock x1, LM");
    assert_close(x[1], 1.0, 1e-8, 0, method ? "Rosenbrock x2, dogleg" : "Rosenbrock x2, LM");
    ident_lsq_free(&p);
  }
}

/* ---- bounds: r = A (x - c), unconstrained minimum c outside the box ---- */

/* r = (x1 - 2, 2 (x2 - x1) - 1, x3 - 0.5): unconstrained (2, 2.5, 0.5).
 * Box x1 <= 1, x2 >= 0: x1 = 1 active, then min over x2 of (2(x2-1)-1)^2 gives
 * x2 = 1.5 (inside), x3 = 0.5. KKT: dF/dx1 = (x1-2) - 2*(2(x2-x1)-1) = -1 < 0 at
 * the upper bound: F would fall by raising x1, which the bound forbids. */
static int box_res(void *u, const double *x, double *r) {
  (void)u;
  r[0] = x[0] - 2;
  r[1] = 2 * (x[1] - x[0]) - 1;
  r[2] = x[2] - 0.5;
  return 0;
}

static void test_bounds_kkt(void **state) {
  (void)state;
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(3, 3, box_res, NULL, NULL, &p, &err), DYN_OK);
  const double lo[3] = {-INFINITY, 0, -INFINITY}, hi[3] = {1, INFINITY, INFINITY};
  assert_int_equal(ident_lsq_set_bounds(p, lo, hi, &err), DYN_OK);
  double x[3] = {0, 0, 0};
  ident_lsq_summary s;
  assert_int_equal(ident_lsq_solve(p, NULL, x, &s, &err), DYN_OK);
  assert_close(x[0], 1.0, 1e-12, 0, "bounded x1 on its upper bound");
  assert_close(x[1], 1.5, 1e-8, 0, "bounded x2, analytic constrained minimum");
  assert_close(x[2], 0.5, 1e-8, 0, "bounded x3, free");
  assert_close(s.final_cost, 0.5, 1e-12, 0, "cost at the constrained minimum, 1/2 (1)^2");
  int st[3];
  assert_int_equal(ident_lsq_get_bound_state(p, st, &err), DYN_OK);
  assert_int_equal(st[0], 1);
  assert_int_equal(st[1], 0);
  assert_int_equal(st[2], 0);
  assert_int_equal(s.n_at_bound, 1);
  assert_int_equal(s.n_kkt_wrong, 0);
  /* a start outside the box is refused, naming the parameter */
  double xo[3] = {2, 0, 0};
  assert_int_equal(ident_lsq_solve(p, NULL, xo, &s, &err), DYN_ERANGE);
  assert_non_null(strstr(err.msg, "x[0]"));
  /* bad bounds */
  const double lbad[3] = {0, 0, 0}, hbad[3] = {1, 0, 1};
  assert_int_equal(ident_lsq_set_bounds(p, lbad, hbad, &err), DYN_EINVAL);
  ident_lsq_free(&p);
}

/* ---- the active-bound trap (docs/solvers.md): r = (x1 - 1, x2 - x1), x1 <= 0, start (-0.5, 2).
 * Constrained minimum (0, 0), F = 1/2. Ceres' projected LM stalls at
 * x2 ~ 0.21 reporting convergence; the re-solve with x1 held reaches it
 * (with bound_resolve the first solve stops as soon as x1 has sat on its
 * bound after two successful steps). */
static int trap_res(void *u, const double *x, double *r) {
  (void)u;
  r[0] = x[0] - 1;
  r[1] = x[1] - x[0];
  return 0;
}

static void test_bound_trap(void **state) {
  (void)state;
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(2, 2, trap_res, NULL, NULL, &p, &err), DYN_OK);
  const double hi[2] = {0, INFINITY};
  assert_int_equal(ident_lsq_set_bounds(p, NULL, hi, &err), DYN_OK);
  ident_lsq_opts o;
  ident_lsq_opts_init(&o);
  o.bound_resolve = 0;
  double x[2] = {-0.5, 2};
  ident_lsq_summary s;
  assert_int_equal(ident_lsq_solve(p, &o, x, &s, &err), DYN_OK); /* Ceres says: converged */
  assert_int_equal(s.termination, IDENT_LSQ_CONVERGENCE);
  /* the trap itself: "converged" at a point clearly worse than the minimum */
  assert_true(s.final_cost > 0.5 + 1e-3);
  const double trapped = s.final_cost;

  o.bound_resolve = 1;
  double y[2] = {-0.5, 2};
  assert_int_equal(ident_lsq_solve(p, &o, y, &s, &err), DYN_OK);
  assert_int_equal(s.second_solve_run, 1);
  assert_int_equal(s.second_solve_kept, 1);
  /* the first solve hands over once the same bound is active twice: it ends
   * no lower than the trap, and the re-solve finishes the job */
  assert_true(s.first_solve_cost >= trapped - 1e-9);
  assert_close(y[0], 0.0, 1e-12, 0, "trap: x1 on its bound");
  assert_close(y[1], 0.0, 1e-8, 0, "trap: x2 after the re-solve");
  assert_close(s.final_cost, 0.5, 1e-12, 0, "trap: cost after the re-solve");
  assert_int_equal(s.n_at_bound, 1);
  assert_int_equal(s.n_kkt_wrong, 0);
  ident_lsq_free(&p);
}

/* ---- held parameters ---- */

static void test_held(void **state) {
  (void)state;
  exp_data d;
  exp_make(&d, 2.5, 1.3);
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(2, EXP_M, exp_res, exp_jac, &d, &p, &err), DYN_OK);
  const int held[2] = {0, 1};
  assert_int_equal(ident_lsq_set_constant(p, held, &err), DYN_OK);
  double x[2] = {1.0, 1.3};
  ident_lsq_summary s;
  assert_int_equal(ident_lsq_solve(p, NULL, x, &s, &err), DYN_OK);
  assert_true(x[1] == 1.3);
  assert_close(x[0], 2.5, 1e-10, 0, "a with b held at its true value (linear in a)");
  assert_int_equal(s.n_free, 1);
  const int all[2] = {1, 1};
  assert_int_equal(ident_lsq_set_constant(p, all, &err), DYN_OK);
  double z[2] = {1.0, 1.0};
  assert_int_equal(ident_lsq_solve(p, NULL, z, &s, &err), DYN_OK);
  assert_true(z[0] == 1.0 && z[1] == 1.0);
  assert_int_equal(s.n_free, 0);
  assert_true(s.final_cost > 0);
  ident_lsq_free(&p);
}

/* ---- robust loss: a line with one gross outlier ---- */

#define LINE_M 21
typedef struct {
  double t[LINE_M], y[LINE_M];
} line_data;

static int line_res(void *u, const double *x, double *r) {
  const line_data *d = u;
  for (int i = 0; i < LINE_M; i++) r[i] = x[0] + x[1] * d->t[i] - d->y[i];
  return 0;
}

static double line_fit_error(const line_data *d, int loss) {
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(2, LINE_M, line_res, NULL, (void *)d, &p, &err), DYN_OK);
  ident_lsq_opts o;
  ident_lsq_opts_init(&o);
  o.loss = loss;
  o.loss_scale = 0.1;
  double x[2] = {0, 0};
  assert_int_equal(ident_lsq_solve(p, &o, x, NULL, &err), DYN_OK);
  ident_lsq_free(&p);
  return hypot(x[0] - 1.0, x[1] - 0.5);
}

static void test_robust_loss(void **state) {
  (void)state;
  line_data d;
  for (int i = 0; i < LINE_M; i++) {
    d.t[i] = 0.1 * i;
    d.y[i] = 1.0 + 0.5 * d.t[i] + 1e-3 * ((i % 3) - 1.0);
  }
  d.y[15] += 5.0; /* the outlier */
  const double e_ls = line_fit_error(&d, IDENT_LOSS_NONE);
  const double e_huber = line_fit_error(&d, IDENT_LOSS_HUBER);
  const double e_cauchy = line_fit_error(&d, IDENT_LOSS_CAUCHY);
  assert_true(e_ls > 0.1);
  if (!(e_huber < 0.1 * e_ls)) fail_msg("Huber error %g is not below a tenth of least squares' %g", e_huber, e_ls);
  if (!(e_cauchy < 0.01 * e_ls)) fail_msg("Cauchy error %g is not below 1%% of least squares' %g", e_cauchy, e_ls);
}

/* ---- covariance of linear least squares: sigma^2 (A^T A)^-1 by hand ---- */

#define LIN_M 6
static const double lin_A[LIN_M][3] = {{1, 0, 2}, {1, 1, 0}, {1, 2, 1}, {1, 3, -1}, {1, 4, 0.5}, {1, 5, 3}};
static const double lin_y[LIN_M] = {1.1, 0.9, 2.3, 1.7, 3.2, 4.0};

static int lin_res(void *u, const double *x, double *r) {
  (void)u;
  for (int i = 0; i < LIN_M; i++) r[i] = lin_A[i][0] * x[0] + lin_A[i][1] * x[1] + lin_A[i][2] * x[2] - lin_y[i];
  return 0;
}

/* Inverse of a 3x3 symmetric matrix by cofactors. */
static void inv3(const double a[3][3], double out[3][3]) {
  const double c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1], c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2],
               c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
  const double det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
  out[0][0] = c00 / det;
  out[0][1] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) / det;
  out[0][2] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) / det;
  out[1][0] = c01 / det;
  out[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det;
  out[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det;
  out[2][0] = c02 / det;
  out[2][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det;
  out[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det;
}

static void test_covariance_linear(void **state) {
  (void)state;
  double ata[3][3] = {{0}}, aty[3] = {0}, inv[3][3];
  for (int i = 0; i < LIN_M; i++)
    for (int a = 0; a < 3; a++) {
      aty[a] += lin_A[i][a] * lin_y[i];
      for (int b = 0; b < 3; b++) ata[a][b] += lin_A[i][a] * lin_A[i][b];
    }
  inv3(ata, inv);
  double xhat[3], r[LIN_M], rss = 0;
  for (int a = 0; a < 3; a++) xhat[a] = inv[a][0] * aty[0] + inv[a][1] * aty[1] + inv[a][2] * aty[2];
  lin_res(NULL, xhat, r);
  for (int i = 0; i < LIN_M; i++) rss += r[i] * r[i];
  const double s2 = rss / (LIN_M - 3);

  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(3, LIN_M, lin_res, NULL, NULL, &p, &err), DYN_OK);
  double x[3] = {0, 0, 0};
  /* nonzero residuals: the relative cost change only bounds x to ~sqrt(ftol),
   * so let the gradient tolerance decide */
  ident_lsq_opts o;
  ident_lsq_opts_init(&o);
  o.function_tolerance = 1e-18;
  assert_int_equal(ident_lsq_solve(p, &o, x, NULL, &err), DYN_OK);
  for (int a = 0; a < 3; a++) assert_close(x[a], xhat[a], 1e-9, 1e-9, "linear LSQ vs normal equations");
  double cov[9];
  int flags[3];
  ident_lsq_cov_info info;
  assert_int_equal(ident_lsq_covariance(p, x, NULL, cov, flags, &info, &err), DYN_OK);
  assert_int_equal(info.rank, 3);
  assert_int_equal(info.n_undetermined, 0);
  assert_close(info.sigma2, s2, 0, 1e-8, "estimated sigma^2 = RSS / (m - n)");
  for (int a = 0; a < 3; a++) {
    assert_int_equal(flags[a], IDENT_PARAM_DETERMINED);
    for (int b = 0; b < 3; b++) assert_close(cov[a * 3 + b], s2 * inv[a][b], 1e-12, 1e-6, "cov = s^2 (A^T A)^-1");
  }
  /* given sigma^2 */
  ident_lsq_cov_opts co;
  ident_lsq_cov_opts_init(&co);
  co.sigma2 = 0.25;
  assert_int_equal(ident_lsq_covariance(p, x, &co, cov, flags, &info, &err), DYN_OK);
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) assert_close(cov[a * 3 + b], 0.25 * inv[a][b], 1e-12, 1e-6, "cov = 0.25 (A^T A)^-1");
  /* held x3: covariance of (x1, x2) from the 2x2 block, x3 row zero */
  const int held[3] = {0, 0, 1};
  assert_int_equal(ident_lsq_set_constant(p, held, &err), DYN_OK);
  assert_int_equal(ident_lsq_covariance(p, x, &co, cov, flags, &info, &err), DYN_OK);
  const double det2 = ata[0][0] * ata[1][1] - ata[0][1] * ata[1][0];
  assert_close(cov[0], 0.25 * ata[1][1] / det2, 1e-12, 1e-6, "cov11 with x3 held");
  assert_close(cov[1], -0.25 * ata[0][1] / det2, 1e-12, 1e-6, "cov12 with x3 held");
  assert_true(cov[8] == 0 && cov[2] == 0);
  assert_int_equal(flags[2], IDENT_PARAM_HELD);
  ident_lsq_free(&p);
}

/* ---- rank deficiency: x1 and x2 enter only as their sum ---- */

static int sum_res(void *u, const double *x, double *r) {
  (void)u;
  for (int i = 0; i < 8; i++) {
    const double t = 0.25 * i;
    r[i] = (x[0] + x[1]) * t + x[2] - (1.5 * t + 0.3 + 1e-3 * ((i % 2) ? 1 : -1));
  }
  return 0;
}

static void test_rank_deficient(void **state) {
  (void)state;
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(3, 8, sum_res, NULL, NULL, &p, &err), DYN_OK);
  double x[3] = {0.2, 0.1, 0};
  ident_lsq_summary s;
  assert_int_equal(ident_lsq_solve(p, NULL, x, &s, &err), DYN_OK);
  assert_close(x[0] + x[1], 1.5, 1e-2, 0, "the sum x1 + x2 is determined");
  double cov[9];
  int flags[3];
  ident_lsq_cov_info info;
  assert_int_equal(ident_lsq_covariance(p, x, NULL, cov, flags, &info, &err), DYN_OK);
  assert_int_equal(info.rank, 2);
  assert_int_equal(info.n_undetermined, 2);
  assert_int_equal(flags[0], IDENT_PARAM_UNDETERMINED);
  assert_int_equal(flags[1], IDENT_PARAM_UNDETERMINED);
  assert_int_equal(flags[2], IDENT_PARAM_DETERMINED);
  for (int k = 0; k < 9; k++) assert_true(isfinite(cov[k]));
  assert_true(cov[8] > 0);
  ident_lsq_free(&p);
}

/* ---- finite differences: against the analytic Jacobian, also at a bound ---- */

static void test_fd_jacobian(void **state) {
  (void)state;
  exp_data d;
  exp_make(&d, 2.5, 1.3);
  const double x[2] = {2.0, 1.0};
  double Ja[2 * EXP_M], Jc[2 * EXP_M], Jb[2 * EXP_M], work[2 + 3 * EXP_M];
  exp_jac(&d, x, Ja);
  dyn_err err;
  assert_int_equal(ident_fd_jacobian(exp_res, &d, 2, EXP_M, x, NULL, NULL, 1e-6, 0, 2, Jc, work, &err), DYN_OK);
  const double lo[2] = {2.0, 1.0}, hi[2] = {3.0, 1.0 + 1e-7};
  /* columns one at a time (as parallel callers would), x at the lower bound
   * of column 0 (forward) and within a step of the upper bound of column 1 */
  assert_int_equal(ident_fd_jacobian(exp_res, &d, 2, EXP_M, x, lo, hi, 1e-6, 0, 1, Jb, work, &err), DYN_OK);
  assert_int_equal(ident_fd_jacobian(exp_res, &d, 2, EXP_M, x, lo, hi, 1e-6, 1, 2, Jb, work, &err), DYN_OK);
  for (int k = 0; k < 2 * EXP_M; k++) {
    assert_close(Jc[k], Ja[k], 1e-8, 1e-7, "central difference Jacobian");
    assert_close(Jb[k], Ja[k], 1e-6, 1e-6, "one-sided difference Jacobian at the bounds");
  }
  assert_int_equal(ident_fd_jacobian(exp_res, &d, 2, EXP_M, x, NULL, NULL, 1e-6, 1, 3, Jb, work, &err), DYN_EINVAL);
}

/* ---- the iteration limit: DYN_ENOCONV, Ceres' NO_CONVERGENCE, best point ---- */

static void test_iteration_limit(void **state) {
  (void)state;
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(2, 2, rosen_res, NULL, NULL, &p, &err), DYN_OK);
  ident_lsq_opts o;
  ident_lsq_opts_init(&o);
  o.max_iterations = 2;
  o.bound_resolve = 0;
  double x[2] = {-1.2, 1};
  ident_lsq_summary s;
  assert_int_equal(ident_lsq_solve(p, &o, x, &s, &err), DYN_ENOCONV);
  assert_int_equal(s.termination, IDENT_LSQ_MAX_ITERATIONS);
  assert_string_equal(s.solver_status, "NO_CONVERGENCE");
  assert_non_null(strstr(err.msg, "NO_CONVERGENCE"));
  assert_non_null(strstr(err.msg, ident_lsq_hint(IDENT_LSQ_MAX_ITERATIONS)));
  /* the best point found: below the start's cost 1/2 (4.4^2 + 2.2^2) = 12.1 */
  assert_true(s.final_cost < 12.1 && s.final_cost <= s.initial_cost);
  assert_int_equal(dyn_status_exit_code(DYN_ENOCONV), 8);
  ident_lsq_free(&p);
}

/* ---- a failing callback: clear status, x untouched ---- */

static int fail_res(void *u, const double *x, double *r) {
  (void)u, (void)x, (void)r;
  return -1;
}

static void test_callback_failure(void **state) {
  (void)state;
  ident_lsq *p = NULL;
  dyn_err err;
  assert_int_equal(ident_lsq_create(2, 3, fail_res, NULL, NULL, &p, &err), DYN_OK);
  double x[2] = {0.5, -0.5};
  ident_lsq_summary s;
  assert_int_equal(ident_lsq_solve(p, NULL, x, &s, &err), DYN_ESOLVER);
  assert_int_equal(s.termination, IDENT_LSQ_FAILURE);
  assert_true(x[0] == 0.5 && x[1] == -0.5);
  /* Ceres' own status name and the hint in the message */
  assert_true(strstr(s.solver_status, "FAILURE") != NULL); /* FAILURE or USER_FAILURE */
  assert_non_null(strstr(err.msg, s.solver_status));
  assert_non_null(strstr(err.msg, ident_lsq_hint(IDENT_LSQ_FAILURE)));
  assert_int_equal(ident_lsq_covariance(p, x, NULL, NULL, NULL, NULL, &err), DYN_ESOLVER);
  ident_lsq_free(&p);
  assert_int_equal(ident_lsq_create(0, 3, fail_res, NULL, NULL, &p, &err), DYN_EINVAL);
  assert_null(p);
  ident_lsq_free(&p);
  ident_lsq_free(NULL);
}

/* ---- glog guard: many handles in two threads ---- */

static void *churn(void *arg) {
  long ok = 1;
  (void)arg;
  for (int k = 0; k < 100 && ok; k++) {
    ident_lsq *p = NULL;
    if (ident_lsq_create(2, 2, rosen_res, NULL, NULL, &p, NULL) != DYN_OK) ok = 0;
    double x[2] = {-1.2, 1.0};
    if (ok && ident_lsq_solve(p, NULL, x, NULL, NULL) != DYN_OK) ok = 0;
    if (ok && (fabs(x[0] - 1) > 1e-8 || fabs(x[1] - 1) > 1e-8)) ok = 0;
    ident_lsq_free(&p);
  }
  return (void *)ok;
}

static void test_threads_guard(void **state) {
  (void)state;
  pthread_t t1, t2;
  assert_int_equal(pthread_create(&t1, NULL, churn, NULL), 0);
  assert_int_equal(pthread_create(&t2, NULL, churn, NULL), 0);
  void *r1, *r2;
  pthread_join(t1, &r1);
  pthread_join(t2, &r2);
  assert_true((long)r1 == 1 && (long)r2 == 1);
}

/* ---- nothing on stdout or stderr ---- */

static void test_silent(void **state) {
  (void)state;
  char path[512];
  snprintf(path, sizeof path, "%s/out.txt", tu_tmpdir());
  fflush(stdout);
  fflush(stderr);
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  const int save1 = dup(1), save2 = dup(2);
  dup2(fileno(f), 1);
  dup2(fileno(f), 2);
  /* converging, bounded, failing and rank-deficient runs */
  ident_lsq *p = NULL;
  ident_lsq_create(2, 2, trap_res, NULL, NULL, &p, NULL);
  const double hi[2] = {0, INFINITY};
  ident_lsq_set_bounds(p, NULL, hi, NULL);
  double x[2] = {-0.5, 2};
  ident_lsq_solve(p, NULL, x, NULL, NULL);
  ident_lsq_free(&p);
  ident_lsq_create(2, 3, fail_res, NULL, NULL, &p, NULL);
  double y[2] = {1, 1};
  ident_lsq_solve(p, NULL, y, NULL, NULL);
  ident_lsq_free(&p);
  ident_lsq_create(3, 8, sum_res, NULL, NULL, &p, NULL);
  double z[3] = {0, 0, 0}, cov[9];
  ident_lsq_solve(p, NULL, z, NULL, NULL);
  ident_lsq_covariance(p, z, NULL, cov, NULL, NULL, NULL);
  ident_lsq_free(&p);
  fflush(stdout);
  fflush(stderr);
  dup2(save1, 1);
  dup2(save2, 2);
  close(save1);
  close(save2);
  fclose(f);
  struct stat st;
  assert_int_equal(stat(path, &st), 0);
  if (st.st_size != 0) fail_msg("ident_lsq printed %lld bytes to stdout/stderr (see %s)", (long long)st.st_size, path);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      /* first, so that the one-time glog set-up is inside the capture */
      cmocka_unit_test(test_silent),
      cmocka_unit_test(test_exp_fit),          cmocka_unit_test(test_wall_time),
      cmocka_unit_test(test_rosenbrock),       cmocka_unit_test(test_iteration_limit),
      cmocka_unit_test(test_bounds_kkt),       cmocka_unit_test(test_bound_trap),
      cmocka_unit_test(test_held),             cmocka_unit_test(test_robust_loss),
      cmocka_unit_test(test_covariance_linear), cmocka_unit_test(test_rank_deficient),
      cmocka_unit_test(test_fd_jacobian),      cmocka_unit_test(test_callback_failure),
      cmocka_unit_test(test_threads_guard),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
