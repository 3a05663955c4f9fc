/* The identification driver: starts, noise sigma, the Ceres or Ipopt solve,
 * posterior covariance and the identifiable rule (docs/identify.md). */
#include "dynacc/ident/identify.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dynacc/ce/evaluate.h"
#include "dynacc/eval/input.h"
#include "dynacc/ident/lsq.h"
#include "dynacc/ident/nlp.h"
#include "ident_chol_impl.h"
#include "ident_fit_impl.h"

void ident_opts_init(ident_opts *o) {
  memset(o, 0, sizeof *o);
  o->solver = IDENT_SOLVER_CERES;
  o->noise_floor = 1e-7;
  o->max_iterations = 50;
  o->identifiable_ratio = 0.5;
  o->fit_discrepancy = CE_FIT_DISCREPANCY_DEFAULT;
  o->fit_alpha = CE_FIT_ALPHA;
}

void ident_result_free(ident_result *r) {
  if (!r) return;
  free(r->corr);
  free(r->cov);
  r->corr = r->cov = NULL;
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double clampd(double v, double lo, double hi) { return v < lo ? lo : v > hi ? hi : v; }

/* ---- the CE start -------------------------------------------------------- */

static int find_unknown(const ident_set *s, int axis, int mode) {
  for (int j = 0; j < s->nservo; j++)
    if (s->u[j].axis == axis && s->u[j].mode == mode) return j;
  return -1;
}

int ident_ce_start(const ident_set *s, const sim_piece *pc, const sim_sens_table *t, const sim_meas *meas,
                   double *p0, int *found, dyn_err *err) {
  for (int j = 0; j < s->n; j++) p0[j] = 0;
  *found = 0;
  eval_input c;
  ce_eval_result r;
  memset(&r, 0, sizeof r);
  int rc = eval_input_init(&c, pc, t, meas, err);
  if (!rc) rc = ce_evaluate(&c.in, NULL, &r, err);
  for (int k = 0; !rc && k < r.model[0].ncause; k++) {
    int row = r.model[0].row[k];
    int j = find_unknown(s, row / SIM_SENS_NMODES, row % SIM_SENS_NMODES);
    if (j < 0) continue;
    const ident_unknown *u = &s->u[j];
    double change = r.model[0].change[k]; /* relative, or mm / deg of backlash */
    double p = u->relative ? change : change / u->unit_edge;
    p0[j] = clampd(p, u->lo, u->hi);
    *found = 1;
  }
  ce_eval_result_free(&r);
  eval_input_free(&c);
  return rc ? dyn_err_prefix(err, "identify: CE start") : DYN_OK;
}

/* ---- one solve ----------------------------------------------------------- */

/* A solve's place in the identification, for progress and the time limit. */
typedef struct solve_ctx {
  ident_model *mod;
  const ident_opts *o;
  const char *phase;
  double t0;          /* when ident_solve began */
  int solves_left;
  int skipped;        /* a start or the sigma re-solve was left out at the time limit */
  const int *held;    /* NULL, or n flags: unknowns the solve holds where they start (a profile) */
} solve_ctx;

/* Seconds the next solve may take: 0 = no limit, < 0 = none left. */
static double time_left(const solve_ctx *c);

/* The solver's own limit: 0 = none; a limit already reached is a tiny one
 * (the solver then stops at its start), never "none". */
static double solver_time_limit(const solve_ctx *c) {
  double left = time_left(c);
  return left < 0 ? 1e-6 : left;
}

static double time_left(const solve_ctx *c) {
  if (!(c->o->time_limit_s > 0)) return 0;
  double left = c->o->time_limit_s - (now_s() - c->t0);
  return left > 0 ? left : -1;
}

static void on_iteration(void *user, int iteration, double cost, double elapsed_s) {
  (void)elapsed_s;
  const solve_ctx *c = user;
  ident_progress_info p = {.phase = c->phase, .iteration = iteration, .max_iterations = c->o->max_iterations,
                           .cost = cost, .elapsed_s = now_s() - c->t0, .time_limit_s = c->o->time_limit_s,
                           .simulations = ident_model_evals(c->mod), .solves_left = c->solves_left};
  c->o->on_iteration(c->o->on_iteration_user, &p);
}

typedef struct solve_out {
  int rc;          /* DYN_OK converged, DYN_ENOCONV / DYN_ESOLVER not (x usable: best point or start),
                      other: failure */
  int status;
  char text[320];
  char solver_status[40];
  const char *hint;
  int iterations;
  double cost;     /* 1/2 |r|^2 including priors */
} solve_out;

static void bounds(const ident_set *s, double *lo, double *hi) {
  for (int j = 0; j < s->n; j++) lo[j] = s->u[j].lo, hi[j] = s->u[j].hi;
}

static void solve_ceres(ident_model *mod, const ident_set *s, const ident_opts *o, double *x, solve_out *so,
                        solve_ctx *c, dyn_err *err) {
  int n = s->n, m = ident_model_m(mod);
  double lo[IDENT_MAX_UNKNOWNS], hi[IDENT_MAX_UNKNOWNS];
  bounds(s, lo, hi);
  ident_lsq *p = NULL;
  ident_lsq_opts lo_opts;
  ident_lsq_opts_init(&lo_opts);
  lo_opts.max_iterations = o->max_iterations;
  /* Forward differences give J to about 1e-3 relative: tolerances far below
   * the posterior std, loose enough not to chase the difference noise. */
  lo_opts.function_tolerance = 1e-10;
  lo_opts.gradient_tolerance = 1e-8;
  lo_opts.parameter_tolerance = 1e-7;
  lo_opts.cost_change_stop = IDENT_COST_CHANGE_STOP;
  lo_opts.max_time_s = solver_time_limit(c);
  if (o->on_iteration) lo_opts.on_iteration = on_iteration, lo_opts.on_iteration_user = c;
  ident_lsq_summary sum;
  memset(&sum, 0, sizeof sum);
  int mc = m + ident_model_ncoupled(mod);
  so->rc = ident_lsq_create(n, mc + n, ident_model_residual_prior, ident_model_jacobian_prior, mod, &p, err);
  if (!so->rc) so->rc = ident_lsq_set_bounds(p, lo, hi, err);
  if (!so->rc && c->held) so->rc = ident_lsq_set_constant(p, c->held, err);
  if (!so->rc) {
    so->rc = ident_lsq_solve(p, &lo_opts, x, &sum, err);
    so->status = sum.termination;
    snprintf(so->text, sizeof so->text, "%s: %s", ident_lsq_termination_name(sum.termination), sum.message);
    snprintf(so->solver_status, sizeof so->solver_status, "%s", sum.solver_status);
    so->hint = ident_lsq_hint(sum.termination);
    so->iterations = sum.iterations;
    so->cost = sum.final_cost;
  }
  ident_lsq_free(&p);
}

static void solve_ipopt(ident_model *mod, const ident_set *s, const ident_opts *o, double *x, solve_out *so,
                        solve_ctx *c, dyn_err *err) {
  int n = s->n, m = ident_model_m(mod);
  double lo[IDENT_MAX_UNKNOWNS], hi[IDENT_MAX_UNKNOWNS], x0[IDENT_MAX_UNKNOWNS] = {0}, sd[IDENT_MAX_UNKNOWNS];
  bounds(s, lo, hi);
  for (int j = 0; j < n; j++) sd[j] = s->u[j].prior, x0[j] = ident_model_prior_center(mod, j);
  ident_map *map = NULL;
  int mc = m + ident_model_ncoupled(mod);
  so->rc = ident_map_create(n, mc, ident_model_residual_coupled, ident_model_jacobian_coupled, mod, x0, sd, 1e-6, lo,
                            hi, &map, err);
  if (so->rc) return;
  /* a held unknown (a profile): its bounds closed on its start, which Ipopt takes as fixed */
  double xl[IDENT_MAX_UNKNOWNS], xh[IDENT_MAX_UNKNOWNS];
  for (int j = 0; j < n; j++) xl[j] = c->held && c->held[j] ? x[j] : lo[j], xh[j] = c->held && c->held[j] ? x[j] : hi[j];
  /* Gauss-Newton Hessian from the same forward-difference Jacobian as the
   * gradient (docs/solvers.md): Newton-like steps, few iterations. */
  ident_nlp_problem pr = {.n = n, .m = 0, .x_lo = xl, .x_hi = xh, .obj = ident_map_objective, .obj_user = map,
                          .hess = ident_map_hessian, .hess_user = map};
  ident_nlp_opts no;
  ident_nlp_opts_init(&no);
  no.tol = 1e-6;
  no.max_iter = o->max_iterations;
  no.max_time_s = solver_time_limit(c);
  if (o->on_iteration) no.on_iteration = on_iteration, no.on_iteration_user = c;
  ident_nlp_result res;
  memset(&res, 0, sizeof res);
  so->rc = ident_nlp_solve(&pr, &no, x, &res, NULL, NULL, NULL, err);
  so->status = res.status;
  snprintf(so->text, sizeof so->text, "%s: %s", ident_nlp_status_name(res.status), res.text);
  snprintf(so->solver_status, sizeof so->solver_status, "%s", res.ipopt_name);
  so->hint = ident_nlp_hint(res.status);
  so->iterations = res.iterations;
  so->cost = res.objective;
  ident_map_free(&map);
}

static void solve_one(ident_model *mod, const ident_set *s, const ident_opts *o, double *x, solve_out *so,
                      solve_ctx *c, dyn_err *err) {
  memset(so, 0, sizeof *so);
  if (o->solver == IDENT_SOLVER_IPOPT) solve_ipopt(mod, s, o, x, so, c, err);
  else solve_ceres(mod, s, o, x, so, c, err);
}

/* The solve stopped at the time limit (x is its best point). */
static int timed_out(const solve_out *so, int solver) {
  return solver == IDENT_SOLVER_IPOPT ? so->status == IDENT_NLP_TIME_LIMIT : so->status == IDENT_LSQ_TIME_LIMIT;
}

/* ---- residual RMS and sigma ---------------------------------------------- */

/* RMS of the data misfit at x in metres (r_i sigma, zone residuals
 * un-whitened back to the zone mean differences). */
static int data_rms(ident_model *mod, const double *x, double *rms) {
  int m = ident_model_m(mod);
  double *r = malloc((size_t)m * sizeof *r);
  if (!r) return DYN_ENOMEM;
  int rc = ident_model_residual(mod, x, r);
  double ss = 0;
  for (int i = 0; !rc && i < m; i++) ss += r[i] * r[i];
  free(r);
  *rms = sqrt(ss / m) * ident_model_sigma(mod);
  return rc;
}

/* -1 when p sits on u's lower bound, +1 on its upper, 0 inside (within 1e-9
 * of the larger bound's size). */
static int bound_side(const ident_unknown *u, double p) {
  double tol = 1e-9 * fmax(1, fmax(fabs(u->lo), fabs(u->hi)));
  return p <= u->lo + tol ? -1 : p >= u->hi - tol ? 1 : 0;
}

/* ---- is a re-solve needed? ------------------------------------------------ */

/* The Gauss-Newton decrement g^T H^-1 g at x of the problem with priors
 * (H = J^T J, g = J^T r over the unknowns not on a bound): twice the cost
 * decrease a Newton step would bring. From the model's cached residual and
 * Jacobian when x is where they were last computed (no simulation); when
 * they are not, they are computed here (the re-solve then starts from them)
 * and *d2 is HUGE_VAL, as when H is singular, so that the caller solves. */
static int newton_decrement(ident_model *mod, const ident_set *s, const double *x, double *d2, dyn_err *err) {
  int n = s->n, mr = ident_model_m(mod) + ident_model_ncoupled(mod) + n, k = 0, idx[IDENT_MAX_UNKNOWNS];
  *d2 = HUGE_VAL;
  long before = ident_model_evals(mod);
  double *r = malloc((size_t)mr * sizeof *r), *J = malloc((size_t)mr * n * sizeof *J);
  double H[IDENT_MAX_UNKNOWNS * IDENT_MAX_UNKNOWNS], g[IDENT_MAX_UNKNOWNS], y[IDENT_MAX_UNKNOWNS];
  int rc = !r || !J ? dyn_err_set(err, DYN_ENOMEM, "identify: out of memory") : DYN_OK;
  if (!rc && (ident_model_residual_prior(mod, x, r) || ident_model_jacobian_prior(mod, x, J)))
    rc = dyn_err_set(err, DYN_ESOLVER, "identify: residual at the solution: %s", ident_model_last_error(mod)->msg);
  for (int j = 0; !rc && j < n; j++) {
    if (!bound_side(&s->u[j], x[j])) idx[k++] = j;
  }
  for (int a = 0; !rc && a < k; a++) {
    g[a] = 0;
    for (int i = 0; i < mr; i++) g[a] += J[(size_t)i * n + idx[a]] * r[i];
  }
  if (!rc) ident_normal_matrix(J, mr, n, idx, k, H);
  if (!rc && ident_model_evals(mod) == before && k > 0 && !ident_chol(H, k, NULL)) {
    ident_chol_lsolve(H, k, g, y);
    double d = 0;
    for (int a = 0; a < k; a++) d += y[a] * y[a];
    *d2 = d;
  }
  free(r);
  free(J);
  return rc;
}

/* ---- covariance and the result ------------------------------------------- */

/* Posterior covariance (data + priors, whitened: sigma2 = 1) and the
 * data-only undetermined flags, both by ident_lsq_covariance at x. */
static int covariance(ident_model *mod, const ident_set *s, const double *x, double *cov, int *undet,
                      dyn_err *err) {
  int n = s->n, m = ident_model_m(mod);
  ident_lsq *pf = NULL, *pd = NULL;
  ident_lsq_cov_opts co;
  ident_lsq_cov_opts_init(&co);
  co.sigma2 = 1;
  int flags[IDENT_MAX_UNKNOWNS];
  int mc = m + ident_model_ncoupled(mod);
  int rc = ident_lsq_create(n, mc + n, ident_model_residual_prior, ident_model_jacobian_prior, mod, &pf, err);
  if (!rc) rc = ident_lsq_covariance(pf, x, &co, cov, NULL, NULL, err);
  if (!rc) rc = ident_lsq_create(n, m, ident_model_residual, ident_model_jacobian, mod, &pd, err);
  if (!rc) rc = ident_lsq_covariance(pd, x, &co, NULL, flags, NULL, err);
  for (int j = 0; !rc && j < n; j++) undet[j] = flags[j] == IDENT_PARAM_UNDETERMINED;
  ident_lsq_free(&pf);
  ident_lsq_free(&pd);
  return rc;
}

static void fill_estimates(const ident_set *s, const ident_opts *o, const double *x, const int *undet,
                           ident_result *r) {
  int n = s->n;
  for (int j = 0; j < n; j++) {
    const ident_unknown *u = &s->u[j];
    ident_estimate *e = &r->est[j];
    e->p = x[j];
    e->value = ident_unknown_edge(u, x[j]);
    e->p_std = sqrt(fmax(0, r->cov[(size_t)j * n + j]));
    e->std = e->p_std * ident_unknown_edge_scale(u);
    e->undetermined = undet[j];
    e->identifiable = ident_std_identifiable(e, u, o);
    e->at_bound = bound_side(u, x[j]);
  }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double d = r->est[i].p_std * r->est[j].p_std;
      r->corr[(size_t)i * n + j] = d > 0 ? r->cov[(size_t)i * n + j] / d : (i == j);
    }
}

/* ---- the profile check of the planner limits ------------------------------ */

/* A solve whose x is a result: converged, stopped at the limit, or a solver
 * failure with its status (Ipopt's last iterate, Ceres' start). */
static int usable(const solve_out *so) {
  return so->rc == DYN_OK || so->rc == DYN_ENOCONV || so->rc == DYN_ESOLVER;
}

/* The cost 1/2 |r|^2 (data, coupled and diagonal priors) at x; HUGE_VAL
 * when the simulation fails there. */
static double cost_at(ident_model *mod, const double *x) {
  int n = ident_model_n(mod), mr = ident_model_m(mod) + ident_model_ncoupled(mod) + n;
  double *r = malloc((size_t)mr * sizeof *r), c = 0;
  if (!r || ident_model_residual_prior(mod, x, r)) c = HUGE_VAL;
  for (int i = 0; c < HUGE_VAL && i < mr; i++) c += 0.5 * r[i] * r[i];
  free(r);
  return c;
}

/* Unknown j's std widened to sec (p units), its covariances scaled alike (the correlations stay). */
static void widen(const ident_set *s, int j, double sec, ident_result *r) {
  int n = s->n;
  ident_estimate *e = &r->est[j];
  double f = sec / e->p_std;
  for (int i = 0; i < n; i++) r->cov[(size_t)i * n + j] *= f, r->cov[(size_t)j * n + i] *= f;
  e->p_std = sec;
  e->std = sec * ident_unknown_edge_scale(&s->u[j]);
  e->std_profile = 1;
}

/* For each planner limit (accel, jerk: a piecewise response, sec. 6a) more
 * than IDENT_PROFILE_Z of its std from the nominal at the solution x: the
 * solve again with it held at the nominal and the others free, from x. When
 * the objective rises by less than the linearised std says (its std more
 * than IDENT_PROFILE_WIDEN times larger: below that, the finite-difference
 * Jacobian's own error), its std becomes |p| / sqrt(2 rise) (the
 * profile's; times the lack-of-fit inflation, so after ident_fit_check),
 * and identifiable is judged again; a held solve that ends below the
 * solution gives |p|. A profile solve that fails, or none left at the time
 * limit, leaves the linearised std (a solve stopped by the limit marks the
 * result time-limited). Ceres holds it constant, Ipopt takes it as a fixed
 * variable; alone (n = 1) it is only evaluated at the nominal. */
static int profile_limits(ident_model *mod, const ident_set *s, const ident_opts *o, const double *x,
                          ident_result *r, solve_ctx *c, dyn_err *err) {
  int n = s->n, checked = 0;
  double c1 = 0, f = r->std_inflation > 0 ? r->std_inflation : 1;
  for (int j = 0; j < n; j++) {
    const ident_unknown *u = &s->u[j];
    ident_estimate *e = &r->est[j];
    if (u->kind != IDENT_U_SERVO || (u->mode != SIM_SENS_ACCEL && u->mode != SIM_SENS_JERK)) continue;
    if (e->at_bound || !(fabs(x[j]) > IDENT_PROFILE_Z * e->p_std) || time_left(c) < 0) continue;
    if (!checked++ && (c1 = cost_at(mod, x)) == HUGE_VAL)
      return dyn_err_set(err, DYN_ESOLVER, "identify: residual at the solution: %s", ident_model_last_error(mod)->msg);
    double xp[IDENT_MAX_UNKNOWNS], cp;
    int held[IDENT_MAX_UNKNOWNS] = {0};
    memcpy(xp, x, (size_t)n * sizeof *xp);
    xp[j] = 0, held[j] = 1;
    solve_ctx pc = *c;
    pc.phase = "profile of a limit", pc.held = held, pc.solves_left = 0;
    solve_out so = {.rc = DYN_OK};
    dyn_err perr;
    dyn_err_clear(&perr);
    if (n > 1) solve_one(mod, s, o, xp, &so, &pc, &perr); /* alone, it has nothing else to fit */
    if (timed_out(&so, o->solver)) c->skipped = 1;
    if (!usable(&so) || (cp = cost_at(mod, xp)) == HUGE_VAL) continue;
    r->profile_iterations += so.iterations;
    double chi2 = 2 * (cp - c1), sec = f * (chi2 > 0 ? fabs(x[j]) / sqrt(chi2) : fabs(x[j]));
    if (sec > IDENT_PROFILE_WIDEN * e->p_std) widen(s, j, sec, r);
    e->identifiable = ident_std_identifiable(e, u, o);
  }
  return DYN_OK;
}

/* ---- the driver ---------------------------------------------------------- */

/* Solves from the start of lower cost (the nominal, or o->start: the CE
 * start) with the current sigma, and from the other only when that solve
 * fails (docs/identify.md sec. 7); x gets the result, *kept its start. */
static int multistart(ident_model *mod, const ident_set *s, const ident_opts *o, double *x, solve_out *best,
                      int *kept, int *nstarts, solve_ctx *c, dyn_err *err) {
  int n = s->n, nst = o->start ? 2 : 1, order[2] = {0, 1};
  double xs[2][IDENT_MAX_UNKNOWNS];
  for (int k = 0; k < nst; k++)
    for (int j = 0; j < n; j++) xs[k][j] = k ? clampd(o->start[j], s->u[j].lo, s->u[j].hi) : 0;
  if (nst == 2 && cost_at(mod, xs[1]) < cost_at(mod, xs[0])) order[0] = 1, order[1] = 0;
  dyn_err e1;
  dyn_err_clear(&e1);
  for (int i = 0; i < nst; i++) {
    int k = order[i];
    if (i && time_left(c) < 0) {
      c->skipped = 1;
      break;
    }
    solve_out so;
    dyn_err ek;
    dyn_err_clear(&ek);
    c->phase = k ? "solve from the CE start" : "solve from the nominal";
    c->solves_left = !(o->noise > 0);
    solve_one(mod, s, o, xs[k], &so, c, &ek);
    (*nstarts)++;
    if (usable(&so)) {
      *best = so;
      *kept = k;
      memcpy(x, xs[k], (size_t)n * sizeof *x);
      return DYN_OK;
    }
    if (!i) e1 = ek;
  }
  *err = e1;
  return dyn_err_prefix(err, "identify: no start could be solved");
}

/* Marks r as stopped by the time limit (the best point is its result). */
static void mark_time_limited(const ident_opts *o, ident_result *r) {
  r->time_limited = 1;
  r->converged = 0;
  r->solver_code = DYN_ENOCONV;
  snprintf(r->solver_status, sizeof r->solver_status, "TIME_LIMIT");
  snprintf(r->status_text, sizeof r->status_text, "time limit reached: stopped after %.3g s at the best point found",
           o->time_limit_s);
  snprintf(r->hint, sizeof r->hint, "the estimate is the best point found within the time limit; allow more time "
                                    "(--time-limit) for a converged result");
}

/* The kept solve's outcome into r. */
static void take_status(const solve_out *best, ident_result *r) {
  r->converged = best->rc == DYN_OK;
  r->status = best->status;
  snprintf(r->status_text, sizeof r->status_text, "%s", best->text);
  r->solver_code = best->rc;
  snprintf(r->solver_status, sizeof r->solver_status, "%s", best->solver_status);
  snprintf(r->hint, sizeof r->hint, "%s", best->hint ? best->hint : "");
  r->cost = best->cost;
}

/* The solve on the model's (kept) unknowns from the nominal and from start
 * (NULL: nominal only), sigma, covariance and estimates into r. */
static int solve_kept(ident_model *mod, const ident_opts *o, const ident_set *full, const double *start,
                      ident_result *r, solve_ctx *c, dyn_err *err) {
  const ident_set *s = ident_model_set(mod);
  int n = s->n;
  r->n = n;
  r->cov = calloc((size_t)n * n, sizeof *r->cov);
  r->corr = calloc((size_t)n * n, sizeof *r->corr);
  if (!r->cov || !r->corr) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  double x[IDENT_MAX_UNKNOWNS], rms;
  solve_out best;
  ident_opts ok = *o;
  ok.start = start;
  int rc = multistart(mod, s, &ok, x, &best, &r->start_kept, &r->nstarts, c, err);
  if (rc) return rc;
  int iterations = best.iterations, stopped = timed_out(&best, o->solver);
  if (!(o->noise > 0)) {
    /* sigma from the misfit of the first solve, then once more with it (not after the time limit) */
    if ((rc = data_rms(mod, x, &rms))) return dyn_err_set(err, rc, "identify: residual at the solution");
    /* the misfit's RMS is sigma sqrt(1 - peff / m): corrected by the unknowns the data fit (sec. 3) */
    double peff = 0;
    int m = ident_model_m(mod);
    ident_model_set_sigma(mod, fmax(o->noise_floor, rms));
    if (ident_effective_unknowns(mod, x, &peff)) return dyn_err_set(err, DYN_EINTERNAL, "identify: the effective unknowns");
    ident_model_set_sigma(mod, fmax(o->noise_floor, rms * sqrt(m / fmax(1, m - peff))));
    r->sigma_estimated = 1;
    double d2 = HUGE_VAL;
    if (o->solver == IDENT_SOLVER_CERES && (rc = newton_decrement(mod, s, x, &d2, err))) return rc;
    if (stopped || time_left(c) < 0) c->skipped = 1;
    else if (d2 < 2 * IDENT_COST_CHANGE_STOP) {
      /* the new weighting moves the minimum by less than the solve's own stop (docs/identify.md sec. 7b) */
    } else {
      c->phase = "solve with the estimated sigma";
      c->solves_left = 0;
      solve_one(mod, s, o, x, &best, c, err);
      if (!usable(&best)) return best.rc;
      iterations += best.iterations;
      stopped = timed_out(&best, o->solver);
    }
  }
  r->sigma = ident_model_sigma(mod);
  if ((rc = data_rms(mod, x, &rms))) return dyn_err_set(err, rc, "identify: residual at the solution");
  int undet[IDENT_MAX_UNKNOWNS];
  if ((rc = covariance(mod, s, x, r->cov, undet, err))) return rc;
  fill_estimates(s, o, x, undet, r);
  unsigned char in[IDENT_MAX_UNKNOWNS];
  r->kv_level_prior = ident_model_kv_level(mod, in, &r->kv_level_center);
  for (int j = 0; j < n; j++) r->est[j].in_kv_level = in[j];
  ident_opts fo = *o; /* past the time limit: the test, but no simulations for the suspects */
  if (stopped || c->skipped || time_left(c) < 0) fo.no_suspects = 1;
  if ((rc = ident_fit_check(mod, &fo, full, x, r, err))) return rc;
  /* last: its solves leave the model's caches elsewhere than x */
  if ((rc = profile_limits(mod, s, o, x, r, c, err))) return rc;
  take_status(&best, r);
  if (stopped || c->skipped) mark_time_limited(o, r);
  r->iterations = iterations;
  r->rms_um = rms * 1e6;
  return DYN_OK;
}

/* Screens the unknowns at p = 0 (docs/identify.md, "Screening") from the
 * Jacobian ident_model_fix_common left in the model's cache: keep and why. */
static int screen(ident_model *mod, const ident_opts *o, unsigned char *keep, ident_hold *why, dyn_err *err) {
  const ident_set *s = ident_model_set(mod);
  int n = s->n, mc = ident_model_m(mod) + ident_model_ncoupled(mod);
  double p0[IDENT_MAX_UNKNOWNS] = {0}, prior[IDENT_MAX_UNKNOWNS];
  for (int j = 0; j < n; j++) prior[j] = s->u[j].prior;
  double *J = malloc((size_t)mc * n * sizeof *J);
  if (!J) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  int rc = ident_model_jacobian_coupled(mod, p0, J);
  if (rc) *err = *ident_model_last_error(mod);
  else rc = ident_screen(n, mc, J, prior, o->screen_ratio > 0 ? o->screen_ratio : IDENT_SCREEN_RATIO, keep, why, err);
  free(J);
  return rc;
}

/* The result of the kept unknowns rk spread onto the full set: held ones at
 * p = 0 with their prior as std, uncorrelated. */
static void expand(const ident_set *full, const unsigned char *keep, const ident_hold *why, const ident_result *rk,
                   ident_result *r) {
  int n = full->n, idx[IDENT_MAX_UNKNOWNS], k = 0;
  double *cov = r->cov, *corr = r->corr;
  *r = *rk;
  r->n = n;
  r->cov = cov, r->corr = corr;
  for (int j = 0; j < n; j++) {
    ident_estimate *e = &r->est[j];
    if (keep[j]) {
      idx[k] = j;
      *e = rk->est[k++];
      continue;
    }
    const ident_unknown *u = &full->u[j];
    memset(e, 0, sizeof *e);
    e->value = ident_unknown_edge(u, 0);
    e->p_std = u->prior;
    e->std = u->prior * ident_unknown_edge_scale(u);
    e->held = why[j];
    r->nheld++;
  }
  for (int j = 0; j < n; j++) cov[(size_t)j * n + j] = keep[j] ? 0 : full->u[j].prior * full->u[j].prior;
  for (int j = 0; j < n; j++) corr[(size_t)j * n + j] = 1;
  for (int a = 0; a < k; a++)
    for (int b = 0; b < k; b++) {
      cov[(size_t)idx[a] * n + idx[b]] = rk->cov[(size_t)a * k + b];
      corr[(size_t)idx[a] * n + idx[b]] = rk->corr[(size_t)a * k + b];
    }
}

int ident_solve(ident_model *mod, const ident_opts *o, ident_result *r, dyn_err *err) {
  memset(r, 0, sizeof *r);
  if (!mod) return dyn_err_set(err, DYN_EINVAL, "identify: NULL model");
  ident_opts def;
  if (!o) ident_opts_init(&def), o = &def;
  if (o->solver != IDENT_SOLVER_CERES && o->solver != IDENT_SOLVER_IPOPT)
    return dyn_err_set(err, DYN_EINVAL, "identify: solver %d (allowed ceres, ipopt)", o->solver);
  double t0 = now_s();
  ident_set full = *ident_model_set(mod);
  int n = full.n;
  r->n = n;
  r->cov = calloc((size_t)n * n, sizeof *r->cov);
  r->corr = calloc((size_t)n * n, sizeof *r->corr);
  if (!r->cov || !r->corr) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  ident_model_set_sigma(mod, o->noise > 0 ? o->noise : 1e-6);
  double p0[IDENT_MAX_UNKNOWNS] = {0};
  int rc = ident_model_fix_common(mod, p0, err);
  unsigned char keep[IDENT_MAX_UNKNOWNS];
  ident_hold why[IDENT_MAX_UNKNOWNS];
  memset(keep, 1, sizeof keep);
  memset(why, 0, sizeof why);
  if (!rc && !o->no_screen) rc = screen(mod, o, keep, why, err);
  int k = 0;
  for (int j = 0; j < n; j++) k += keep[j];
  if (!rc && k == 0) { /* every one held: the best informed is solved for, so that a result exists */
    int b = 0;
    for (int j = 1; j < n; j++)
      if (why[j].std_ratio < why[b].std_ratio) b = j;
    keep[b] = 1, k = 1;
    memset(&why[b], 0, sizeof why[b]);
  }
  if (!rc && k < n) rc = ident_model_restrict(mod, keep, err);
  if (rc) return rc;
  double start[IDENT_MAX_UNKNOWNS];
  for (int j = 0, c = 0; j < n && o->start; j++)
    if (keep[j]) start[c++] = o->start[j];
  ident_result rk;
  memset(&rk, 0, sizeof rk);
  solve_ctx c = {.mod = mod, .o = o, .t0 = t0};
  rc = solve_kept(mod, o, &full, o->start ? start : NULL, &rk, &c, err);
  if (!rc) expand(&full, keep, why, &rk, r);
  if (!rc) ident_result_shares(&full, r);
  ident_result_free(&rk);
  r->evals = ident_model_evals(mod);
  r->wall_time_s = now_s() - t0;
  return rc;
}
