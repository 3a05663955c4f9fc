/* Identification core (docs/identify.md): the unknowns <-> machine mapping,
 * the solver path on a linear surrogate against closed-form ridge solutions
 * (estimate, posterior covariance, identifiable flags, estimated sigma,
 * missing points, determinism over thread counts, Ceres and Ipopt), and the
 * forward model with the controller's tool path against sim_run. */
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"
#include "fixtures.h"

#include "dynacc/ident/identify.h"
#include "dynacc/ident/kv_level.h"
#include "dynacc/io/case.h"
#include "dynacc/sim/contour/contour.h"
#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/planning/pass.h"
#include "dynacc/sim/servo/servo.h"
#include "dynacc/sim/simulate.h"
#include "dynacc/sim/geometry/toolpath.h"

static sim_machine load_default(void) {
  sim_machine m;
  dyn_err err;
  assert_int_equal(io_case_load_embedded("default.yaml", &m, &err), 0);
  return m;
}

/* ---- mapping --------------------------------------------------------------- */

static void test_mapping_round_trip(void **state) {
  (void)state;
  sim_machine m = load_default();
  ident_set s;
  dyn_err err;
  assert_int_equal(ident_set_build(&m, NULL, 1, &s, &err), 0);
  assert_int_equal(s.nservo, 25);
  assert_true(s.n >= 25 + 10);
  double p[IDENT_MAX_UNKNOWNS], q[IDENT_MAX_UNKNOWNS];
  for (int j = 0; j < s.n; j++) /* deterministic points inside the bounds */
    p[j] = fmax(s.u[j].lo, fmin(s.u[j].hi, 0.3 * sin(1.7 * j + 0.4)));
  sim_machine out;
  assert_int_equal(ident_set_apply(&s, &m, p, &out, &err), 0);
  ident_set_read(&s, &out, q);
  for (int j = 0; j < s.n; j++) assert_close(q[j], p[j], 1e-12, 1e-12, "p read back from the applied machine");
  /* edge meaning: X.kv relative, vel_loop Kvp up and Ti down, X backlash in 0.01 mm */
  assert_close(out.axis[SIM_X].kv, m.axis[SIM_X].kv * (1 + p[0]), 0, 1e-14, "X kv = kv0 (1 + p)");
  assert_close(out.axis[SIM_X].kvp, m.axis[SIM_X].kvp * (1 + p[1]), 0, 1e-14, "X Kvp = Kvp0 (1 + p)");
  assert_close(out.axis[SIM_X].ti, m.axis[SIM_X].ti * (1 - p[1]), 0, 1e-14, "X Ti = Ti0 (1 - p)");
  assert_close(out.axis[SIM_X].backlash, m.axis[SIM_X].backlash + p[4] * 1e-5, 1e-18, 1e-12, "X backlash");
  assert_close(s.u[4].lo, -m.axis[SIM_X].backlash / 1e-5, 1e-12, 0, "X backlash lower bound = absolute 0");
  /* rotary backlash unit: sim_sens_apply's angle for 0.01 mm */
  sim_sens_opts so;
  sim_sens_opts_init(&so);
  so.backlash = 1e-5;
  sim_machine mb;
  assert_int_equal(sim_sens_apply(&m, &so, SIM_A, SIM_SENS_BACKLASH, &mb, &err), 0);
  assert_close(s.u[3 * 5 + 4].unit_edge * M_PI / 180, mb.axis[SIM_A].backlash - m.axis[SIM_A].backlash, 1e-15, 1e-12,
               "A backlash unit in rad");
  /* the selection */
  assert_int_equal(ident_set_build(&m, "A.backlash,X.kv", 0, &s, &err), 0);
  assert_int_equal(s.n, 2);
  assert_int_equal(s.u[0].axis, SIM_X);
  assert_int_equal(s.u[1].mode, SIM_SENS_BACKLASH);
  assert_int_equal(ident_set_build(&m, "X.kvv", 0, &s, &err), DYN_EINVAL);
  assert_string_equal(err.msg, "parameter list item 'X.kvv' is not AXIS.MODE (allowed axes X Y Z A B, modes kv, "
                               "vel_loop, accel, jerk, backlash)");
  assert_int_equal(ident_set_build(&m, "X.kv,X.kv", 0, &s, &err), DYN_EINVAL);
  assert_string_equal(err.msg, "parameter list item 'X.kv' is given twice");
  assert_int_equal(ident_set_build(&m, "Q.kv", 0, &s, &err), DYN_EINVAL);
  /* the same checks without a machine */
  assert_int_equal(ident_params_check("X.kv,,Y.kv", &err), DYN_EINVAL);
  assert_string_equal(err.msg, "parameter list: an empty item (allowed AXIS.MODE, e.g. X.kv)");
  assert_int_equal(ident_params_check("X.kv,Y.kv,", &err), DYN_OK);
  assert_int_equal(ident_params_check(NULL, &err), DYN_OK);
  assert_int_equal(ident_params_check("Q.kv", &err), DYN_EINVAL);
  assert_non_null(strstr(err.msg, "'Q.kv'"));
}

/* ---- the linear surrogate -------------------------------------------------- */

#define NP 4
typedef struct lin {
  const ident_set *s;
  int npts;
  double A[200][NP]; /* m per unit of p */
  double H[200];     /* m per unit relative change of B's Kv: an effect outside the unknowns (0: none) */
  double kvb0;       /* B's nominal Kv */
} lin;

/* dev = A p(machine): p read back through the table, so the whole mapping is exercised. */
static int lin_forward(void *ctx, const sim_machine *ctl, const sim_machine *act, double *dev, dyn_err *err) {
  (void)ctl;
  (void)err;
  const lin *L = ctx;
  double p[IDENT_MAX_UNKNOWNS];
  ident_set_read(L->s, act, p);
  double hb = L->kvb0 > 0 ? act->axis[SIM_B].kv / L->kvb0 - 1 : 0;
  for (int i = 0; i < L->npts; i++) {
    dev[i] = L->H[i] * hb;
    for (int j = 0; j < NP; j++) dev[i] += L->A[i][j] * p[j];
  }
  return 0;
}

/* Solves the n x n system M x = b by Gauss-Jordan (small, well conditioned). */
static void solve_small(int n, double M[NP][NP], double *b, double inv[NP][NP]) {
  double a[NP][2 * NP + 1];
  for (int i = 0; i < n; i++) {
    for (int j = 0; j < n; j++) a[i][j] = M[i][j], a[i][n + j] = i == j;
    a[i][2 * n] = b[i];
  }
  for (int c = 0; c < n; c++) {
    int piv = c;
    for (int i = c + 1; i < n; i++)
      if (fabs(a[i][c]) > fabs(a[piv][c])) piv = i;
    for (int j = 0; j <= 2 * n; j++) {
      double t = a[c][j];
      a[c][j] = a[piv][j];
      a[piv][j] = t;
    }
    for (int i = 0; i < n; i++) {
      if (i == c) continue;
      double f = a[i][c] / a[c][c];
      for (int j = 0; j <= 2 * n; j++) a[i][j] -= f * a[c][j];
    }
  }
  for (int i = 0; i < n; i++) {
    b[i] = a[i][2 * n] / a[i][i];
    for (int j = 0; j < n; j++) inv[i][j] = a[i][n + j] / a[i][i];
  }
}

/* Ridge: x = (A^T A / s^2 + S^-2 + c c^T)^-1 (A^T y / s^2 + S^-2 x0 + c center / w)
 * over the present rows, C = the inverse; c is the common-Kv prior row, c_j =
 * 1 / (k w) for the k >= 2 kv unknowns, its residual c' x - center / w; x0 is
 * center on every kv (all commanded alike), 0 elsewhere. */
static void ridge(const lin *L, const ident_set *s, const double *y, const unsigned char *present, double sigma,
                  double w, double center, double *x, double C[NP][NP]) {
  double M[NP][NP] = {{0}}, b[NP] = {0};
  for (int i = 0; i < L->npts; i++) {
    if (!present[i]) continue;
    for (int j = 0; j < NP; j++) {
      b[j] += L->A[i][j] * y[i] / (sigma * sigma);
      for (int k = 0; k < NP; k++) M[j][k] += L->A[i][j] * L->A[i][k] / (sigma * sigma);
    }
  }
  for (int j = 0; j < NP; j++) M[j][j] += 1 / (s->u[j].prior * s->u[j].prior);
  for (int j = 0; j < NP; j++) /* each kv prior centred on the common-Kv centre (equal commanded changes) */
    if (s->u[j].kind == IDENT_U_SERVO && s->u[j].mode == SIM_SENS_KV) b[j] += center / (s->u[j].prior * s->u[j].prior);
  /* the kv whose column is at least IDENT_COMMON_SEEN of the largest kv column */
  double norm[NP] = {0}, mx = 0, c[NP] = {0};
  int in[NP] = {0}, k = 0;
  for (int j = 0; j < NP; j++) {
    if (!(s->u[j].kind == IDENT_U_SERVO && s->u[j].mode == SIM_SENS_KV)) continue;
    for (int i = 0; i < L->npts; i++)
      if (present[i]) norm[j] += L->A[i][j] * L->A[i][j];
    norm[j] = sqrt(norm[j]);
    mx = fmax(mx, norm[j]);
  }
  for (int j = 0; j < NP; j++) {
    in[j] = norm[j] > 0 && norm[j] >= IDENT_COMMON_SEEN * mx;
    k += in[j];
  }
  for (int j = 0; k >= 2 && j < NP; j++)
    if (in[j]) c[j] = 1.0 / (k * w);
  for (int j = 0; j < NP; j++) {
    b[j] += c[j] * center / w;
    for (int i = 0; i < NP; i++) M[j][i] += c[j] * c[i];
  }
  solve_small(NP, M, b, C);
  memcpy(x, b, sizeof b);
}

typedef struct lin_case {
  sim_machine m;
  ident_set s;
  sim_piece pc;
  lin L;
  sim_meas meas;
  double y[200];
  unsigned char present[200];
  int screen;  /* 1: ident_solve screens (the closed-form tests solve every unknown) */
  double level_w;              /* the common-Kv prior's width, 0 = the default */
  double kv_cmd[SIM_NAXES];    /* and its commanded changes */
} lin_case;

/* Four unknowns: X.kv strongly determined, Y.kv weakly (std > 0.5 prior),
 * Z.kv not at all (zero column), A.backlash strongly. */
static void lin_setup(lin_case *c) {
  dyn_err err;
  c->m = load_default();
  assert_int_equal(ident_set_build(&c->m, "X.kv,Y.kv,Z.kv,A.backlash", 0, &c->s, &err), 0);
  assert_int_equal(sim_piece_build(&c->m, SIM_PIECE_S, &c->pc, &err), 0);
  int npts = c->pc.npts;
  assert_true(npts <= 200);
  c->L.s = &c->s;
  c->L.npts = npts;
  const double ptrue[NP] = {-0.12, 0.05, 0.0, 1.5};
  for (int i = 0; i < npts; i++) {
    double t = (double)i / npts;
    c->L.A[i][0] = 20e-6 * sin(6.1 * t + 0.3);
    c->L.A[i][1] = 0.01e-6 * cos(3.3 * t);
    c->L.A[i][2] = 0;
    c->L.A[i][3] = 1e-6 * (t > 0.5 ? 1 : -0.5);
    double noise = 1e-6 * sin(97.0 * i * i + 1.3); /* deterministic misfit, about 0.7 um RMS */
    c->y[i] = noise;
    for (int j = 0; j < NP; j++) c->y[i] += c->L.A[i][j] * ptrue[j];
    c->present[i] = (i % 17) != 3; /* some points missing */
  }
  memset(&c->meas, 0, sizeof c->meas);
  c->meas.npts = npts;
  c->meas.dev = c->y;
  c->meas.present = c->present;
  for (int i = 0; i < npts; i++) c->meas.npresent += c->present[i];
}

static void lin_run(lin_case *c, int solver, double noise, int threads, ident_result *r) {
  ident_model_opts mo;
  ident_model_opts_init(&mo);
  mo.forward = lin_forward;
  mo.forward_ctx = &c->L;
  mo.threads = threads;
  mo.kv_level_prior = c->level_w;
  memcpy(mo.kv_commanded, c->kv_cmd, sizeof c->kv_cmd);
  ident_model *mod = NULL;
  dyn_err err;
  assert_int_equal(ident_model_create(&c->m, &c->s, &c->pc, &c->meas, &mo, &mod, &err), 0);
  assert_int_equal(ident_model_m(mod), c->meas.npresent);
  ident_opts o;
  ident_opts_init(&o);
  o.solver = solver;
  o.noise = noise;
  o.no_screen = !c->screen;
  assert_int_equal(ident_solve(mod, &o, r, &err), 0);
  ident_model_free(&mod);
}

static void check_ridge(lin_case *c, const ident_result *r, double sigma, double xtol, const char *what) {
  double x[NP], C[NP][NP];
  char msg[160];
  ridge(&c->L, &c->s, c->y, c->present, sigma, IDENT_PRIOR_KV_COMMON, 0, x, C);
  for (int j = 0; j < NP; j++) {
    snprintf(msg, sizeof msg, "%s: p[%d] vs ridge closed form", what, j);
    assert_close(r->est[j].p, x[j], xtol, 0, msg);
    snprintf(msg, sizeof msg, "%s: posterior std[%d] vs (A'A/s2 + S^-2)^-1", what, j);
    assert_close(r->est[j].p_std, sqrt(C[j][j]), 0, 1e-5, msg);
  }
  snprintf(msg, sizeof msg, "%s: correlation X.kv, A.backlash", what);
  assert_close(r->corr[0 * NP + 3], C[0][3] / sqrt(C[0][0] * C[3][3]), 1e-6, 0, msg);
}

/* X.kv and Y.kv both seen (Y's column made strong), Z.kv not: the common-Kv
 * prior row holds the mean of X and Y; both solvers against the closed form. */
static void test_linear_common_kv(void **state) {
  (void)state;
  lin_case *c = calloc(1, sizeof *c);
  lin_setup(c);
  for (int i = 0; i < c->L.npts; i++) {
    double t = (double)i / c->L.npts, old = c->L.A[i][1] * 0.05;
    c->L.A[i][1] = 15e-6 * cos(3.3 * t + 0.7);
    c->y[i] += c->L.A[i][1] * 0.05 - old; /* keep the true Y change at +5 % */
  }
  for (int solver = IDENT_SOLVER_CERES; solver <= IDENT_SOLVER_IPOPT; solver++) {
    ident_result r;
    lin_run(c, solver, 1e-6, 1, &r);
    check_ridge(c, &r, 1e-6, solver == IDENT_SOLVER_CERES ? 1e-7 : 1e-5,
                solver == IDENT_SOLVER_CERES ? "ceres, common Kv" : "ipopt, common Kv");
    ident_result_free(&r);
  }
  sim_piece_free(&c->pc);
  free(c);
}

static void test_linear_ceres(void **state) {
  (void)state;
  lin_case *c = calloc(1, sizeof *c);
  lin_setup(c);
  ident_result r;
  lin_run(c, IDENT_SOLVER_CERES, 1e-6, 1, &r);
  assert_true(r.converged);
  check_ridge(c, &r, 1e-6, 1e-7, "ceres, sigma 1 um");
  /* identifiable: X.kv and A.backlash yes; Y.kv weak (prior-dominated); Z.kv undetermined */
  assert_true(r.est[0].identifiable && r.est[3].identifiable);
  assert_false(r.est[1].identifiable);
  assert_false(r.est[1].undetermined);
  assert_true(r.est[2].undetermined);
  assert_false(r.est[2].identifiable);
  assert_close(r.est[2].p_std, c->s.u[2].prior, 0, 1e-6, "Z.kv: posterior std = prior width");
  assert_close(r.est[0].value, c->m.axis[SIM_X].kv * 60.0 / 1000.0 * (1 + r.est[0].p), 0, 1e-12, "X.kv edge value");
  /* determinism: same bits with 2 threads */
  ident_result r2;
  lin_run(c, IDENT_SOLVER_CERES, 1e-6, 2, &r2);
  for (int j = 0; j < NP; j++) {
    assert_memory_equal(&r.est[j].p, &r2.est[j].p, sizeof(double));
    assert_memory_equal(&r.est[j].p_std, &r2.est[j].p_std, sizeof(double));
  }
  ident_result_free(&r);
  ident_result_free(&r2);
  sim_piece_free(&c->pc);
  free(c);
}

static void test_linear_sigma_estimated(void **state) {
  (void)state;
  lin_case *c = calloc(1, sizeof *c);
  lin_setup(c);
  ident_result r;
  lin_run(c, IDENT_SOLVER_CERES, 0, 1, &r);
  /* closed form of the two-pass rule: ridge at 1 um, sigma = RMS misfit there, ridge again */
  double x[NP], C[NP][NP], ss = 0;
  ridge(&c->L, &c->s, c->y, c->present, 1e-6, IDENT_PRIOR_KV_COMMON, 0, x, C);
  int np = 0;
  for (int i = 0; i < c->L.npts; i++) {
    if (!c->present[i]) continue;
    double d = -c->y[i];
    for (int j = 0; j < NP; j++) d += c->L.A[i][j] * x[j];
    ss += d * d;
    np++;
  }
  /* corrected by the unknowns the data fit: peff = tr(C A'A / s^2) at s = that RMS */
  double s0 = sqrt(ss / np), x0[NP], C0[NP][NP], peff = 0;
  ridge(&c->L, &c->s, c->y, c->present, s0, IDENT_PRIOR_KV_COMMON, 0, x0, C0);
  for (int i = 0; i < c->L.npts; i++)
    for (int a = 0; c->present[i] && a < NP; a++)
      for (int b = 0; b < NP; b++) peff += C0[a][b] * c->L.A[i][b] * c->L.A[i][a] / (s0 * s0);
  double sigma = s0 * sqrt(np / (np - peff));
  assert_true(r.sigma_estimated);
  if (!(peff > 1.9 && peff < 2.1)) fail_msg("peff %g: X.kv and A.backlash fitted, Y.kv hardly, Z.kv not", peff);
  assert_close(r.sigma, sigma, 0, 1e-6, "estimated sigma = RMS misfit x sqrt(m / (m - peff))");
  /* both solves stop when a step no longer matters, and the re-solve at the new sigma is left out
   * when its Newton decrement is below 2e-3 (docs/identify.md sec. 7b): each estimate is then within
   * a tenth of its std of the closed form; the std and the correlation as before */
  double x2[NP], C2[NP][NP];
  ridge(&c->L, &c->s, c->y, c->present, sigma, IDENT_PRIOR_KV_COMMON, 0, x2, C2);
  double peff2 = 0; /* reported: the unknowns the data fit at the final sigma */
  for (int i = 0; i < c->L.npts; i++)
    for (int a = 0; c->present[i] && a < NP; a++)
      for (int b2 = 0; b2 < NP; b2++) peff2 += C2[a][b2] * c->L.A[i][b2] * c->L.A[i][a] / (sigma * sigma);
  assert_close(r.effective_unknowns, peff2, 0, 1e-5, "effective unknowns tr(C A'A / s^2) at the final sigma");
  for (int j = 0; j < NP; j++) {
    char msg[96];
    snprintf(msg, sizeof msg, "sigma estimated: p[%d] within 0.1 std of the closed form", j);
    assert_close(r.est[j].p, x2[j], 0.1 * sqrt(C2[j][j]), 0, msg);
  }
  check_ridge(c, &r, sigma, INFINITY, "ceres, sigma estimated");
  ident_result_free(&r);
  sim_piece_free(&c->pc);
  free(c);
}

static void test_linear_ipopt(void **state) {
  (void)state;
  lin_case *c = calloc(1, sizeof *c);
  lin_setup(c);
  ident_result r;
  lin_run(c, IDENT_SOLVER_IPOPT, 1e-6, 2, &r);
  assert_true(r.converged);
  check_ridge(c, &r, 1e-6, 1e-5, "ipopt, sigma 1 um");
  ident_result_free(&r);
  sim_piece_free(&c->pc);
  free(c);
}

/* Screening: the zero column (Z.kv) and the weak one (Y.kv: with every other
 * unknown known its std would be 0.9999 of its prior) are held at p = 0
 * with their prior as std, named as having no effect; X.kv and A.backlash
 * are solved and equal the ridge closed form of the problem without the
 * held columns, and the held ones cost no simulation after the start. */
static void test_linear_screened(void **state) {
  (void)state;
  lin_case *c = calloc(1, sizeof *c);
  lin_setup(c);
  c->screen = 1;
  ident_result r, full;
  lin_run(c, IDENT_SOLVER_CERES, 1e-6, 1, &r);
  c->screen = 0;
  lin_run(c, IDENT_SOLVER_CERES, 1e-6, 1, &full);
  assert_true(r.converged);
  assert_int_equal(r.nheld, 2);
  for (int j = 1; j <= 2; j++) {
    assert_int_equal(r.est[j].held.reason, IDENT_HELD_NO_EFFECT);
    assert_true(r.est[j].held.best_ratio > IDENT_SCREEN_RATIO);
    assert_false(r.est[j].identifiable);
    assert_true(r.est[j].p == 0);
    assert_close(r.est[j].p_std, c->s.u[j].prior, 0, 1e-12, "held: std = prior");
    assert_true(r.corr[j * NP + 0] == 0 && r.corr[j * NP + j] == 1);
  }
  assert_int_equal(r.est[0].held.reason, IDENT_HELD_NO);
  assert_int_equal(r.est[3].held.reason, IDENT_HELD_NO);
  for (int i = 0; i < c->L.npts; i++) c->L.A[i][1] = c->L.A[i][2] = 0; /* the reduced problem's closed form */
  check_ridge(c, &r, 1e-6, 1e-7, "ceres, screened");
  assert_true(r.evals < full.evals);
  ident_result_free(&r);
  ident_result_free(&full);
  sim_piece_free(&c->pc);
  free(c);
}

/* The Kv level and ratios (docs/identify.md, "The common Kv level"): X.kv
 * and Y.kv seen only through their difference (opposite columns), the level
 * prior 5 % centred on +3 % (every MD32200 3 % above the case). Against
 * the closed form: the estimates and their covariance; the level is the
 * prior's (its std within a few per cent of the priors' alone), the
 * absolute kv are the level's, the ratios are the data's, with the
 * delta-method std of the closed-form covariance. */
static void test_linear_kv_level(void **state) {
  (void)state;
  lin_case *c = calloc(1, sizeof *c);
  lin_setup(c);
  const double ptrue[NP] = {-0.12, 0.05, 0.0, 1.5};
  for (int i = 0; i < c->L.npts; i++) {
    c->L.A[i][1] = -c->L.A[i][0];
    c->y[i] = 1e-6 * sin(97.0 * i * i + 1.3);
    for (int j = 0; j < NP; j++) c->y[i] += c->L.A[i][j] * ptrue[j];
  }
  c->level_w = 0.05;
  c->kv_cmd[SIM_X] = c->kv_cmd[SIM_Y] = c->kv_cmd[SIM_Z] = 0.03;
  ident_result r;
  lin_run(c, IDENT_SOLVER_CERES, 1e-6, 1, &r);
  double x[NP], C[NP][NP];
  ridge(&c->L, &c->s, c->y, c->present, 1e-6, 0.05, 0.03, x, C);
  for (int j = 0; j < NP; j++) {
    assert_close(r.est[j].p, x[j], 1e-5, 0, "p vs ridge with the level prior");
    assert_close(r.est[j].p_std, sqrt(C[j][j]), 0, 1e-5, "std vs ridge with the level prior");
  }
  assert_true(r.est[0].in_kv_level && r.est[1].in_kv_level && !r.est[2].in_kv_level);
  assert_close(r.kv_level_prior, 0.05, 0, 0, "level prior width");
  assert_close(r.kv_level_center, 0.03, 0, 1e-15, "level prior centre");
  /* the priors alone on (X, Y): diag(1 / 0.2^2) + a a', a = 1 / (2 w) */
  double P[NP][NP] = {{0}}, Pinv[NP][NP], z[NP] = {0};
  for (int j = 0; j < 2; j++)
    for (int k = 0; k < 2; k++) P[j][k] = (j == k) / (IDENT_PRIOR_KV * IDENT_PRIOR_KV) + 1 / (0.1 * 0.1);
  P[2][2] = P[3][3] = 1;
  solve_small(NP, P, z, Pinv);
  ident_kv_summary k;
  dyn_err err;
  assert_int_equal(ident_kv_summarise(&c->s, &r, IDENT_KV_REF_MEAN, &k, &err), 0);
  double m = (x[0] + x[1]) / 2, var_m = (C[0][0] + 2 * C[0][1] + C[1][1]) / 4;
  assert_int_equal(k.level.naxes, 2);
  assert_true(k.level.has_prior);
  assert_close(k.level.change, m, 1e-5, 0, "level = mean of the kv changes");
  assert_close(k.level.std, sqrt(var_m), 0, 1e-5, "level std, closed form");
  assert_close(k.level.prior_std_ratio, sqrt(var_m / ((Pinv[0][0] + 2 * Pinv[0][1] + Pinv[1][1]) / 4)), 0, 1e-5,
               "level std over its std under the priors alone");
  assert_true(k.level.prior_std_ratio > 0.95 && k.level.prior_dominated);
  assert_close(k.level.change, 0.03, 1e-4, 0, "the level follows the prior's centre");
  /* the ratio X / mean: (1 + x0) / (1 + m), gradient by hand */
  double g0 = 1 / (1 + m) - (1 + x[0]) / (2 * (1 + m) * (1 + m)), g1 = -(1 + x[0]) / (2 * (1 + m) * (1 + m));
  assert_int_equal(k.nratios, 3); /* X, Y and Z (outside the level) */
  assert_close(k.ratio[0].ratio, (1 + x[0]) / (1 + m), 1e-5, 0, "X ratio to the mean");
  assert_close(k.ratio[0].std, sqrt(g0 * g0 * C[0][0] + 2 * g0 * g1 * C[0][1] + g1 * g1 * C[1][1]), 0, 1e-5,
               "X ratio std, delta method");
  assert_false(k.ratio[0].prior_dominated);
  /* the ratio moves with the level only by about (m - x0) / (1 + m) = 0.08 of it (a shift of every p is not
   * a common scale): its posterior slope on the level, by hand */
  double lg[NP] = {0.5, 0.5, 0, 0}, cg = 0, ratio = (1 + x[0]) / (1 + m);
  for (int j = 0; j < NP; j++) cg += (g0 * C[0][j] + g1 * C[1][j]) * lg[j];
  assert_close(k.ratio[0].level_slope, cg / var_m / ratio, 0, 1e-4, "X ratio: slope on the level");
  if (!(fabs(k.ratio[0].level_slope) < 0.15)) fail_msg("X ratio level slope %g", k.ratio[0].level_slope);
  assert_true(k.ratio[2].prior_dominated); /* Z: no data */
  /* the absolute kv rest on the level; the backlash on the data */
  double sl = (C[0][0] + C[0][1]) / 2 / var_m / (1 + x[0]);
  assert_close(r.est[0].level_slope, sl, 0, 1e-4, "X.kv: slope on the level, Cov(p_X, L) / Var(L) / (1 + p_X)");
  assert_true(sl > 0.9 && r.est[0].prior_dominated && !r.est[0].identifiable);
  assert_true(!r.est[3].prior_dominated && r.est[3].identifiable);
  /* the ratio X / Y, and a reference that is not an unknown */
  assert_int_equal(ident_kv_summarise(&c->s, &r, SIM_Y, &k, &err), 0);
  double h0 = 1 / (1 + x[1]), h1 = -(1 + x[0]) / ((1 + x[1]) * (1 + x[1]));
  assert_close(k.ratio[0].ratio, (1 + x[0]) / (1 + x[1]), 1e-5, 0, "X ratio to Y");
  assert_close(k.ratio[0].std, sqrt(h0 * h0 * C[0][0] + 2 * h0 * h1 * C[0][1] + h1 * h1 * C[1][1]), 0, 1e-5,
               "X/Y std, delta method");
  assert_true(k.ratio[1].is_reference && k.ratio[1].ratio == 1);
  assert_int_equal(ident_kv_summarise(&c->s, &r, SIM_A, &k, &err), DYN_EINVAL);
  assert_non_null(strstr(err.msg, "Kv reference A: A.kv is not among the unknowns"));
  ident_result_free(&r);
  sim_piece_free(&c->pc);
  free(c);
}

/* The lack-of-fit test (docs/identify.md sec. 8a): the surrogate with an
 * effect of B's Kv, which is not among the unknowns. Without it in the data
 * (the deterministic 0.7 um misfit against 1 um noise) the fit is not
 * flagged, and chi2 is the closed form RSS / (noise^2 + discrepancy^2); with
 * B Kv +10 % in the data it is flagged, B.kv is named first and explains
 * almost all the residual, and the stds are inflated by the misfit's own
 * sigma sqrt(sum r^2 / dof). */
static void test_linear_lack_of_fit(void **state) {
  (void)state;
  lin_case *c = calloc(1, sizeof *c);
  lin_setup(c);
  c->L.kvb0 = c->m.axis[SIM_B].kv;
  for (int i = 0; i < c->L.npts; i++) c->L.H[i] = 60e-6 * sin(17.3 * (double)i / c->L.npts + 0.4);
  ident_result r;
  lin_run(c, IDENT_SOLVER_CERES, 1e-6, 1, &r);
  double x[NP], C[NP][NP], rss = 0;
  ridge(&c->L, &c->s, c->y, c->present, 1e-6, IDENT_PRIOR_KV_COMMON, 0, x, C);
  for (int i = 0; i < c->L.npts; i++) {
    if (!c->present[i]) continue;
    double d = -c->y[i];
    for (int j = 0; j < NP; j++) d += c->L.A[i][j] * r.est[j].p;
    rss += d * d;
  }
  assert_false(r.fit.flagged);
  assert_close(r.fit.chi2, rss / (1e-12 + CE_FIT_DISCREPANCY_DEFAULT * CE_FIT_DISCREPANCY_DEFAULT), 0, 1e-9,
               "chi2 = RSS / (noise^2 + discrepancy^2)");
  assert_close(r.fit.dof, c->meas.npresent - r.effective_unknowns, 0, 1e-12, "dof = m - p_eff");
  assert_true(r.std_inflation == 1 && r.nsuspects == 0);
  double std0 = r.est[0].p_std;
  ident_result_free(&r);
  /* B Kv +10 % in the data */
  for (int i = 0; i < c->L.npts; i++) c->y[i] += c->L.H[i] * 0.10;
  lin_run(c, IDENT_SOLVER_CERES, 1e-6, 1, &r);
  if (!(r.fit.flagged && r.fit.p_value < 1e-6)) fail_msg("chi2 %g dof %g p %g rms %g um", r.fit.chi2, r.fit.dof, r.fit.p_value, r.rms_um);
  assert_true(r.nsuspects >= 1);
  assert_string_equal(r.suspect[0].label, "B.kv");
  if (!(r.suspect[0].explains > 0.9)) fail_msg("B.kv explains %g of the residual", r.suspect[0].explains);
  double rw = 0;
  for (int i = 0; i < c->L.npts; i++) {
    if (!c->present[i]) continue;
    double d = -c->y[i];
    for (int j = 0; j < NP; j++) d += c->L.A[i][j] * r.est[j].p;
    rw += d * d / 1e-12;
  }
  assert_close(r.std_inflation, sqrt(rw / r.fit.dof), 0, 1e-6, "inflation = the misfit's sigma / the given sigma");
  assert_close(r.est[0].p_std, std0 * r.std_inflation, 0, 1e-3, "X.kv std inflated");
  ident_result_free(&r);
  sim_piece_free(&c->pc);
  free(c);
}

/* ident_screen alone: a column that is a multiple of another, with a prior
 * far narrower than its partner's, is held as collinear and names the
 * partner; an exactly collinear pair of equal priors is not held (holding
 * one would hand its effect to the other; the covariance reports both
 * undetermined); a zero column is held as having no effect. */
static void test_screen_rules(void **state) {
  (void)state;
  enum { M = 30, N = 4 };
  double J[M * N], prior[N] = {1, 1, 1, 1};
  for (int i = 0; i < M; i++) {
    double a = sin(0.7 * i + 0.2), b = cos(1.3 * i);
    J[i * N + 0] = 3 * a;
    J[i * N + 1] = 3 * a; /* the same column as 0 */
    J[i * N + 2] = 2 * b;
    J[i * N + 3] = 0;     /* no effect */
  }
  unsigned char keep[N];
  ident_hold why[N];
  dyn_err err;
  assert_int_equal(ident_screen(N, M, J, prior, IDENT_SCREEN_RATIO, keep, why, &err), 0);
  assert_true(keep[0] && keep[1] && keep[2] && !keep[3]);
  assert_int_equal(why[3].reason, IDENT_HELD_NO_EFFECT);
  assert_close(why[3].best_ratio, 1, 0, 1e-15, "zero column: best ratio 1");
  /* column 1 now 0.1 times column 2 with a prior 10 times its own: collinear */
  for (int i = 0; i < M; i++) J[i * N + 1] = 0.1 * J[i * N + 2];
  prior[2] = 10;
  assert_int_equal(ident_screen(N, M, J, prior, IDENT_SCREEN_RATIO, keep, why, &err), 0);
  assert_true(keep[0] && !keep[1] && keep[2] && !keep[3]);
  assert_int_equal(why[1].reason, IDENT_HELD_COLLINEAR);
  assert_int_equal(why[1].partner, 2);
  assert_true(why[1].best_ratio < IDENT_SCREEN_RATIO && why[1].std_ratio > IDENT_SCREEN_RATIO);
  assert_int_equal(ident_screen(N, M, J, prior, 0, keep, why, &err), DYN_EINVAL);
}

/* ---- the real forward model ------------------------------------------------- */

/* sim_run's stages by hand: piece and tool path of ctl, feed planning with
 * act's axes and ctl's kinematics (the controller's IK), servo of act, the
 * cut through act's kinematics (with ctl == act: the pipeline of sim_run). */
static void stages(const sim_machine *ctl, const sim_machine *act, double *dev) {
  dyn_err err;
  sim_piece pc;
  sim_toolpath tp;
  assert_int_equal(sim_piece_build(ctl, SIM_PIECE_S, &pc, &err), 0);
  assert_int_equal(sim_toolpath_build(ctl, &pc, &tp, &err), 0);
  sim_machine pm = *act;
  pm.kin = ctl->kin;
  memset(dev, 0, (size_t)pc.npts * sizeof *dev);
  for (int k = 0; k < tp.npass; k++) {
    sim_traj cmd = {0};
    assert_int_equal(sim_pass_plan(&pm, &tp.pass[k], NULL, 0, &cmd, &err), 0);
    tu_cut_pass(&pm, act, &pc, &tp.pass[k], &cmd, dev, NULL);
    sim_traj_free(&cmd);
  }
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
}

static void test_forward_matches_sim_run(void **state) {
  (void)state;
  sim_machine m = load_default();
  dyn_err err;
  ident_sim_ctx *c = NULL;
  assert_int_equal(ident_sim_ctx_create(&m, &c, &err), 0);
  const sim_piece *pc = ident_sim_ctx_piece(c);
  double *dev = calloc((size_t)pc->npts, sizeof *dev);
  assert_int_equal(ident_forward_sim(c, &m, &m, dev, &err), 0);
  sim_result r;
  assert_int_equal(sim_run(&m, NULL, &r, &err), 0);
  assert_int_equal(r.piece.npts, pc->npts);
  if (memcmp(dev, r.dev, (size_t)pc->npts * sizeof *dev)) fail_msg("ident_forward_sim vs sim_run: not the same bits");
  double *want = calloc((size_t)pc->npts, sizeof *want);
  stages(&m, &m, want); /* the stages ident_forward_sim ran before it called sim_run_prepared */
  if (memcmp(dev, want, (size_t)pc->npts * sizeof *dev)) fail_msg("ident_forward_sim vs the stages by hand");
  free(want);
  sim_result_free(&r);
  free(dev);
  ident_sim_ctx_free(&c);
  assert_null(c);
}

/* A kinematic error of the actual machine (pivot offset, set-up) shows as
 * the geometric error it makes: ident_forward_sim and sim_run with post_kin
 * equal the stages by hand bit for bit, and b_offset_x +0.01 mm moves the
 * deviations by micrometres (a single machine for IK and FK: 1e-9 um). */
static void test_forward_kinematics(void **state) {
  (void)state;
  sim_machine nom = load_default(), act = nom;
  dyn_err err;
  assert_int_equal(io_case_apply_set(&act, "kinematics.b_offset_x_mm=0.01", &err), 0);
  assert_int_equal(io_case_apply_set(&act, "X.kv*=0.9", &err), 0);
  ident_sim_ctx *c = NULL;
  assert_int_equal(ident_sim_ctx_create(&nom, &c, &err), 0);
  int n = ident_sim_ctx_piece(c)->npts;
  double *dev = calloc((size_t)n, sizeof *dev), *want = calloc((size_t)n, sizeof *want);
  double *dnom = calloc((size_t)n, sizeof *dnom);
  assert_int_equal(ident_forward_sim(c, &nom, &act, dev, &err), 0);
  stages(&nom, &act, want);
  if (memcmp(dev, want, (size_t)n * sizeof *dev)) fail_msg("ident_forward_sim with a pivot offset vs the stages");
  sim_run_opts ro;
  sim_run_opts_init(&ro);
  ro.post_kin = &nom.kin;
  sim_result r;
  assert_int_equal(sim_run(&act, &ro, &r, &err), 0);
  if (memcmp(r.dev, want, (size_t)n * sizeof *dev)) fail_msg("sim_run with post_kin vs the stages");
  sim_result_free(&r);
  /* the same machine without the offset: the pivot error is a geometric one */
  sim_machine act0 = act;
  act0.kin = nom.kin;
  stages(&nom, &act0, dnom);
  double mx = 0;
  for (int i = 0; i < n; i++) mx = fmax(mx, fabs(dev[i] - dnom[i]));
  if (!(mx > 1e-6 && mx < 3e-5)) fail_msg("b_offset_x 0.01 mm moves the deviations by %.3g um (want 1 .. 30 um)", mx * 1e6);
  /* without post_kin the offset cancels (IK and FK of one machine) */
  assert_int_equal(sim_run(&act, NULL, &r, &err), 0);
  for (int i = 0; i < n; i++) assert_close(r.dev[i], dnom[i], 1e-12, 0, "one machine for IK and FK: offset cancels");
  sim_result_free(&r);
  free(dev);
  free(want);
  free(dnom);
  ident_sim_ctx_free(&c);
}

/* ---- the profile check of a planner limit (docs/identify.md sec. 6a) -------- */

/* A piecewise response to A's acceleration limit beside a linear one to X's
 * Kv: dev_i = g_i h(p) + q_i p_x with h(p) = p + K max(0, p - 0.02)^2, p
 * the limit's relative change (steep above 2 %), p_x Kv's. */
typedef struct kink {
  int npts;
  double g[200], q[200], K;
} kink;

static double kink_h(const kink *k, double p) { return p + k->K * fmax(0, p - 0.02) * fmax(0, p - 0.02); }

static int kink_forward(void *ctx, const sim_machine *ctl, const sim_machine *act, double *dev, dyn_err *err) {
  (void)err;
  const kink *k = ctx;
  double p = act->axis[SIM_A].amax / ctl->axis[SIM_A].amax - 1, px = act->axis[SIM_X].kv / ctl->axis[SIM_X].kv - 1;
  for (int i = 0; i < k->npts; i++) dev[i] = k->g[i] * kink_h(k, p) + k->q[i] * px;
  return 0;
}

/* The objective the solver minimises, 1/2 (|r / sigma|^2 + (p / prior)^2 +
 * (px / prior_x)^2), at (p, px); with px < -1 at the best px for that p
 * (linear least squares with its prior). */
static double kink_cost(const kink *k, const double *y, double sigma, const double *prior, double p, double px) {
  if (px < -1) {
    double num = 0, den = 1 / (prior[1] * prior[1]);
    for (int i = 0; i < k->npts; i++) num += k->q[i] * (y[i] - k->g[i] * kink_h(k, p)) / (sigma * sigma);
    for (int i = 0; i < k->npts; i++) den += k->q[i] * k->q[i] / (sigma * sigma);
    px = num / den;
  }
  double ss = 0;
  for (int i = 0; i < k->npts; i++) ss += pow((k->g[i] * kink_h(k, p) + k->q[i] * px - y[i]) / sigma, 2);
  return 0.5 * (ss + pow(p / prior[0], 2) + pow(px / prior[1], 2));
}

/* A.accel measured at p = 8 % (h 0.80 with K = 200) beside X.kv, whose
 * column is correlated with it: the linearised std at the estimate sees
 * the steep slope h' = 25, but holding the limit at its nominal and
 * fitting X.kv again raises the objective only by what h(p) says, so the
 * std is the profile's |p| / sqrt(2 rise), from the closed form of the
 * objective; with K = 0 (linear) the std is the linear one and not
 * flagged. Both solvers (Ceres holds the limit constant, Ipopt fixes it). */
static void test_profile_limit(void **state) {
  (void)state;
  for (int run = 0; run < 4; run++) {
    int kk = run % 2, solver = run < 2 ? IDENT_SOLVER_CERES : IDENT_SOLVER_IPOPT;
    sim_machine m = load_default();
    ident_set s;
    dyn_err err;
    assert_int_equal(ident_set_build(&m, "X.kv,A.accel", 0, &s, &err), 0);
    assert_true(s.u[1].mode == SIM_SENS_ACCEL);
    sim_piece pc;
    assert_int_equal(sim_piece_build(&m, SIM_PIECE_S, &pc, &err), 0);
    kink *k = calloc(1, sizeof *k);
    k->npts = pc.npts;
    k->K = kk == 0 ? 200 : 0;
    double y[200];
    unsigned char present[200];
    double ptrue = kk == 0 ? 0.08 : 0.8; /* the same h: 0.80 */
    for (int i = 0; i < k->npts; i++) {
      k->g[i] = 1e-6 * (0.6 + sin(2.7 * i));
      k->q[i] = 5e-6 * (0.3 + sin(2.7 * i + 0.8));
      y[i] = k->g[i] * kink_h(k, ptrue) + k->q[i] * 0.03 + 1e-6 * sin(97.0 * i * i + 1.3);
      present[i] = 1;
    }
    sim_meas ms = {.npts = k->npts, .npresent = k->npts, .dev = y, .present = present};
    ident_model_opts mo;
    ident_model_opts_init(&mo);
    mo.forward = kink_forward;
    mo.forward_ctx = k;
    ident_model *mod = NULL;
    assert_int_equal(ident_model_create(&m, &s, &pc, &ms, &mo, &mod, &err), 0);
    ident_opts o;
    ident_opts_init(&o);
    o.noise = 1e-6;
    o.no_screen = 1;
    o.solver = solver;
    ident_result r;
    if (ident_solve(mod, &o, &r, &err)) fail_msg("solver %d: %s", solver, err.msg);
    double p = r.est[1].p, px = r.est[0].p, prior[2] = {s.u[1].prior, s.u[0].prior};
    double rise = 2 * (kink_cost(k, y, 1e-6, prior, 0, -2) - kink_cost(k, y, 1e-6, prior, p, px));
    printf("%s, K %g: p %.5f, std %.5f (profile's closed form %.5f), profile flag %d\n",
           solver == IDENT_SOLVER_CERES ? "ceres" : "ipopt", k->K, p, r.est[1].p_std, fabs(p) / sqrt(rise),
           r.est[1].std_profile);
    if (kk == 0) {
      assert_true(r.est[1].std_profile);
      assert_close(r.est[1].p_std, fabs(p) / sqrt(rise), 0, 1e-3, "piecewise: the profile's std");
    } else {
      assert_false(r.est[1].std_profile);
      assert_close(r.est[1].p_std, fabs(p) / sqrt(rise), 0, 1e-3, "linear: the linearised std is the profile's");
    }
    assert_false(r.est[0].std_profile); /* a Kv: never checked */
    ident_result_free(&r);
    ident_model_free(&mod);
    sim_piece_free(&pc);
    free(k);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_mapping_round_trip),     cmocka_unit_test(test_linear_ceres),
      cmocka_unit_test(test_linear_sigma_estimated), cmocka_unit_test(test_linear_ipopt),
      cmocka_unit_test(test_forward_matches_sim_run), cmocka_unit_test(test_linear_common_kv),
      cmocka_unit_test(test_forward_kinematics),     cmocka_unit_test(test_linear_screened), cmocka_unit_test(test_linear_kv_level), cmocka_unit_test(test_linear_lack_of_fit),
      cmocka_unit_test(test_screen_rules),          cmocka_unit_test(test_profile_limit),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
