/* Ipopt 3.11 through its C interface for small bounded / constrained NLPs
 * (ident/include/dynacc/ident/nlp.h, docs/solvers.md), and the MAP least-squares
 * objective built from residual / Jacobian callbacks. */
#include "dynacc/ident/nlp.h"

#include <coin/IpStdCInterface.h>

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Ipopt treats |bound| >= 1e19 as infinite ("nlp_*_bound_inf"). */
#define NLP_INF 1e20

/* Sequential MUMPS inside Ipopt 3.11 is not known to be reentrant (Ipopt
 * 3.14 added its own lock for it): one solve at a time per process. */
static pthread_mutex_t nlp_lock = PTHREAD_MUTEX_INITIALIZER;

typedef struct nlp_ctx {
  const ident_nlp_problem *p;
  double gbuf[IDENT_NLP_MAX_M];
  double jbuf[IDENT_NLP_MAX_M * IDENT_NLP_MAX_N];
  int last_iter;
  const ident_nlp_opts *o;
  struct timespec t0;
  int time_up;        /* 1: cb_iter stopped the solve at the time limit */
} nlp_ctx;

static double elapsed_since(const struct timespec *t0) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)(t.tv_sec - t0->tv_sec) + 1e-9 * (double)(t.tv_nsec - t0->tv_nsec);
}

void ident_nlp_opts_init(ident_nlp_opts *o) {
  if (!o) return;
  o->tol = IDENT_NLP_TOL_DEFAULT;
  o->max_iter = IDENT_NLP_MAX_ITER_DEFAULT;
  o->lbfgs_memory = IDENT_NLP_LBFGS_MEMORY_DEFAULT;
  o->max_time_s = 0;
  o->on_iteration = NULL;
  o->on_iteration_user = NULL;
}

const char *ident_nlp_status_name(int status) {
  switch (status) {
    case IDENT_NLP_SOLVED: return "solved";
    case IDENT_NLP_ACCEPTABLE: return "solved to acceptable level";
    case IDENT_NLP_INFEASIBLE: return "infeasible";
    case IDENT_NLP_MAX_ITERATIONS: return "iteration limit reached";
    case IDENT_NLP_STEP_FAILURE: return "step failure";
    case IDENT_NLP_DIVERGING: return "diverging iterates";
    case IDENT_NLP_EVAL_ERROR: return "evaluation error";
    case IDENT_NLP_INVALID_PROBLEM: return "invalid problem";
    case IDENT_NLP_INTERNAL_ERROR: return "internal error";
    case IDENT_NLP_NOT_RUN: return "not run";
    case IDENT_NLP_TIME_LIMIT: return "time limit reached";
    default: return "unknown status";
  }
}

const char *ident_nlp_hint(int status) {
  switch (status) {
    case IDENT_NLP_SOLVED:
    case IDENT_NLP_ACCEPTABLE: return "";
    case IDENT_NLP_INFEASIBLE:
      return "no point satisfies the constraints near the start: check the constraint sides and bounds, or start "
             "from a feasible point";
    case IDENT_NLP_MAX_ITERATIONS:
      return "the estimate is the last iterate; raise the iteration limit or start closer to the solution";
    case IDENT_NLP_TIME_LIMIT: return "the estimate is the last iterate when the time limit was reached; allow more time";
    case IDENT_NLP_STEP_FAILURE:
      return "the line search or restoration phase failed, often from inexact derivatives or a nonsmooth "
             "objective: check the gradient (finite-difference step), or loosen tol";
    case IDENT_NLP_DIVERGING: return "the objective seems unbounded below: add bounds or priors";
    case IDENT_NLP_EVAL_ERROR:
      return "a callback failed or returned NaN/Inf at a trial point: keep the model valid inside the bounds";
    case IDENT_NLP_INVALID_PROBLEM:
      return "the problem is ill-posed: more equality constraints than free variables, or a bound or option "
             "Ipopt rejects";
    case IDENT_NLP_INTERNAL_ERROR: return "an Ipopt exception or out of memory: report it with the problem";
    default: return "";
  }
}

int ident_nlp_status_code(int status) {
  switch (status) {
    case IDENT_NLP_SOLVED:
    case IDENT_NLP_ACCEPTABLE: return DYN_OK;
    case IDENT_NLP_MAX_ITERATIONS:
    case IDENT_NLP_TIME_LIMIT: return DYN_ENOCONV;
    case IDENT_NLP_INVALID_PROBLEM: return DYN_EINVAL;
    default: return DYN_ESOLVER;
  }
}

/* The enumerator name of an Ipopt ApplicationReturnStatus. */
static const char *ipopt_enum_name(enum ApplicationReturnStatus s) {
  switch (s) {
#define IPOPT_NAME(x) \
  case x: return #x;
    IPOPT_NAME(Solve_Succeeded) IPOPT_NAME(Solved_To_Acceptable_Level) IPOPT_NAME(Infeasible_Problem_Detected)
    IPOPT_NAME(Search_Direction_Becomes_Too_Small) IPOPT_NAME(Diverging_Iterates) IPOPT_NAME(User_Requested_Stop)
    IPOPT_NAME(Feasible_Point_Found) IPOPT_NAME(Maximum_Iterations_Exceeded) IPOPT_NAME(Restoration_Failed)
    IPOPT_NAME(Error_In_Step_Computation) IPOPT_NAME(Maximum_CpuTime_Exceeded)
    IPOPT_NAME(Not_Enough_Degrees_Of_Freedom) IPOPT_NAME(Invalid_Problem_Definition) IPOPT_NAME(Invalid_Option)
    IPOPT_NAME(Invalid_Number_Detected) IPOPT_NAME(Unrecoverable_Exception) IPOPT_NAME(NonIpopt_Exception_Thrown)
    IPOPT_NAME(Insufficient_Memory) IPOPT_NAME(Internal_Error)
#undef IPOPT_NAME
  }
  return "unknown";
}

/* Ipopt's own EXIT texts (IpoptApplication), and our status for each. */
static int map_status(enum ApplicationReturnStatus s, const char **text) {
  switch (s) {
    case Solve_Succeeded: *text = "Optimal Solution Found."; return IDENT_NLP_SOLVED;
    case Solved_To_Acceptable_Level: *text = "Solved To Acceptable Level."; return IDENT_NLP_ACCEPTABLE;
    case Infeasible_Problem_Detected:
      *text = "Converged to a point of local infeasibility. Problem may be infeasible.";
      return IDENT_NLP_INFEASIBLE;
    case Search_Direction_Becomes_Too_Small:
      *text = "Search Direction is becoming Too Small.";
      return IDENT_NLP_STEP_FAILURE;
    case Diverging_Iterates: *text = "Iterates diverging; problem might be unbounded."; return IDENT_NLP_DIVERGING;
    case User_Requested_Stop:
      *text = "Stopping optimization at current point as requested by user.";
      return IDENT_NLP_INTERNAL_ERROR;
    case Feasible_Point_Found: *text = "Feasible point for square problem found."; return IDENT_NLP_SOLVED;
    case Maximum_Iterations_Exceeded: *text = "Maximum Number of Iterations Exceeded."; return IDENT_NLP_MAX_ITERATIONS;
    case Restoration_Failed: *text = "Restoration Failed!"; return IDENT_NLP_STEP_FAILURE;
    case Error_In_Step_Computation:
      *text = "Error in step computation (regularization becomes too large?)!";
      return IDENT_NLP_STEP_FAILURE;
    case Maximum_CpuTime_Exceeded: *text = "Maximum CPU time exceeded."; return IDENT_NLP_MAX_ITERATIONS;
    case Not_Enough_Degrees_Of_Freedom:
      *text = "Problem has too few degrees of freedom.";
      return IDENT_NLP_INVALID_PROBLEM;
    case Invalid_Problem_Definition:
      *text = "Problem has inconsistent variable bounds or constraint sides.";
      return IDENT_NLP_INVALID_PROBLEM;
    case Invalid_Option: *text = "Invalid option encountered."; return IDENT_NLP_INVALID_PROBLEM;
    case Invalid_Number_Detected:
      *text = "Invalid number in NLP function or derivative detected.";
      return IDENT_NLP_EVAL_ERROR;
    case Unrecoverable_Exception: *text = "Some uncaught Ipopt exception encountered."; return IDENT_NLP_INTERNAL_ERROR;
    case NonIpopt_Exception_Thrown: *text = "Unknown Exception caught in Ipopt."; return IDENT_NLP_INTERNAL_ERROR;
    case Insufficient_Memory: *text = "Not enough memory."; return IDENT_NLP_INTERNAL_ERROR;
    case Internal_Error: *text = "INTERNAL ERROR: Unknown SolverReturn value."; return IDENT_NLP_INTERNAL_ERROR;
  }
  *text = "Unknown Ipopt return status.";
  return IDENT_NLP_INTERNAL_ERROR;
}

/* ---- Ipopt callbacks: adapt to the problem's callbacks ---- */

static Bool cb_f(Index n, Number *x, Bool new_x, Number *f, UserDataPtr u) {
  (void)n, (void)new_x;
  const nlp_ctx *c = u;
  return c->p->obj(c->p->obj_user, x, f, NULL) == 0 && isfinite(*f);
}

static Bool cb_grad_f(Index n, Number *x, Bool new_x, Number *grad, UserDataPtr u) {
  (void)new_x;
  const nlp_ctx *c = u;
  double f;
  if (c->p->obj(c->p->obj_user, x, &f, grad) != 0) return FALSE;
  for (int j = 0; j < n; j++)
    if (!isfinite(grad[j])) return FALSE;
  return TRUE;
}

static Bool cb_g(Index n, Number *x, Bool new_x, Index m, Number *g, UserDataPtr u) {
  (void)n, (void)new_x, (void)m;
  const nlp_ctx *c = u;
  return c->p->con(c->p->con_user, x, g, NULL) == 0;
}

/* Dense structure: element k = i*n + j is (row i, column j), zero-based. */
static Bool cb_jac_g(Index n, Number *x, Bool new_x, Index m, Index nele, Index *irow, Index *jcol, Number *values,
                     UserDataPtr u) {
  (void)new_x, (void)nele;
  nlp_ctx *c = u;
  if (!values) {
    for (int i = 0; i < m; i++)
      for (int j = 0; j < n; j++) {
        irow[i * n + j] = i;
        jcol[i * n + j] = j;
      }
    return TRUE;
  }
  if (c->p->con(c->p->con_user, x, c->gbuf, c->jbuf) != 0) return FALSE;
  memcpy(values, c->jbuf, sizeof(double) * (size_t)m * (size_t)n);
  return TRUE;
}

/* The caller's Hessian (problem.hess): dense lower triangle, element
 * k = i (i + 1) / 2 + j is (row i, column j <= i). Ipopt calls it only when
 * the problem has one (hessian_approximation exact). */
static Bool cb_h(Index n, Number *x, Bool new_x, Number obj_factor, Index m, Number *lambda, Bool new_lambda,
                 Index nele, Index *irow, Index *jcol, Number *values, UserDataPtr u) {
  (void)new_x, (void)new_lambda, (void)nele;
  const nlp_ctx *c = u;
  if (!c->p->hess) return FALSE;
  if (!values) {
    for (int i = 0, k = 0; i < n; i++)
      for (int j = 0; j <= i; j++, k++) irow[k] = i, jcol[k] = j;
    return TRUE;
  }
  if (c->p->hess(c->p->hess_user, x, obj_factor, m > 0 ? lambda : NULL, values) != 0) return FALSE;
  for (int k = 0; k < n * (n + 1) / 2; k++)
    if (!isfinite(values[k])) return FALSE;
  return TRUE;
}

static Bool cb_iter(Index alg_mod, Index iter, Number obj, Number inf_pr, Number inf_du, Number mu, Number d_norm,
                    Number reg, Number alpha_du, Number alpha_pr, Index ls_trials, UserDataPtr u) {
  (void)alg_mod, (void)obj, (void)inf_pr, (void)inf_du, (void)mu, (void)d_norm, (void)reg, (void)alpha_du;
  (void)alpha_pr, (void)ls_trials;
  nlp_ctx *c = u;
  c->last_iter = iter;
  double t = elapsed_since(&c->t0);
  if (c->o->on_iteration) c->o->on_iteration(c->o->on_iteration_user, iter, obj, t);
  if (c->o->max_time_s > 0 && t >= c->o->max_time_s) {
    c->time_up = 1;
    return FALSE;
  }
  return TRUE;
}

/* ---- checks ---- */

static int check_problem(const ident_nlp_problem *p, const double *x, dyn_err *err) {
  if (p->n < 1 || p->n > IDENT_NLP_MAX_N)
    return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: n = %d is out of range (allowed 1 .. %d)", p->n,
                       IDENT_NLP_MAX_N);
  if (p->m < 0 || p->m > IDENT_NLP_MAX_M)
    return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: m = %d is out of range (allowed 0 .. %d)", p->m,
                       IDENT_NLP_MAX_M);
  if (!p->obj) return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: the objective callback is NULL");
  if (p->m > 0 && !p->con)
    return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: m = %d constraints but the constraint callback is NULL",
                       p->m);
  for (int j = 0; j < p->n; j++) {
    const double lo = p->x_lo ? p->x_lo[j] : -INFINITY, hi = p->x_hi ? p->x_hi[j] : INFINITY;
    if (isnan(lo) || isnan(hi) || lo > hi)
      return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: variable %d: bounds [%g, %g] (need lower <= upper)", j,
                         lo, hi);
    if (!isfinite(x[j])) return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: start x[%d] is not finite", j);
  }
  for (int i = 0; i < p->m; i++) {
    const double lo = p->g_lo ? p->g_lo[i] : -INFINITY, hi = p->g_hi ? p->g_hi[i] : INFINITY;
    if (isnan(lo) || isnan(hi) || lo > hi)
      return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: constraint %d: sides [%g, %g] (need lower <= upper)", i,
                         lo, hi);
  }
  return DYN_OK;
}

static int check_options(const ident_nlp_opts *o, dyn_err *err) {
  if (!(o->tol > 0 && isfinite(o->tol)))
    return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: tol %g must be finite and > 0", o->tol);
  if (o->max_iter < 0) return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: max_iter %d must be >= 0", o->max_iter);
  if (o->lbfgs_memory < 1)
    return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: lbfgs_memory %d must be >= 1", o->lbfgs_memory);
  if (!(o->max_time_s >= 0 && isfinite(o->max_time_s)))
    return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: max_time_s %g must be finite and >= 0 (0: no limit)",
                       o->max_time_s);
  return DYN_OK;
}

static double clamp_inf(double v) {
  if (v <= -NLP_INF) return -NLP_INF;
  if (v >= NLP_INF) return NLP_INF;
  return v;
}

/* Silent, MUMPS; the caller's Hessian or quasi-Newton. Returns 0 when every
 * option took. */
static int set_options(IpoptProblem ip, const ident_nlp_opts *o, int exact) {
  int ok = 1;
  /* Ipopt would otherwise read ./ipopt.opt, which can turn output back on. */
  ok &= AddIpoptStrOption(ip, "option_file_name", "");
  ok &= AddIpoptIntOption(ip, "print_level", 0);
  ok &= AddIpoptStrOption(ip, "sb", "yes");
  ok &= AddIpoptStrOption(ip, "print_user_options", "no");
  ok &= AddIpoptStrOption(ip, "linear_solver", "mumps");
  ok &= AddIpoptStrOption(ip, "hessian_approximation", exact ? "exact" : "limited-memory");
  if (!exact) ok &= AddIpoptIntOption(ip, "limited_memory_max_history", o->lbfgs_memory);
  ok &= AddIpoptNumOption(ip, "tol", o->tol);
  ok &= AddIpoptIntOption(ip, "max_iter", o->max_iter);
  ok &= AddIpoptStrOption(ip, "honor_original_bounds", "yes");
  return ok ? 0 : -1;
}

static double violation(const ident_nlp_problem *p, nlp_ctx *c, const double *x) {
  if (p->m == 0) return 0;
  if (p->con(p->con_user, x, c->gbuf, NULL) != 0) return INFINITY;
  double v = 0;
  for (int i = 0; i < p->m; i++) {
    const double lo = p->g_lo ? p->g_lo[i] : -INFINITY, hi = p->g_hi ? p->g_hi[i] : INFINITY;
    v = fmax(v, fmax(lo - c->gbuf[i], c->gbuf[i] - hi));
  }
  return v;
}

static int solve_locked(const ident_nlp_problem *p, const ident_nlp_opts *o, double *x, ident_nlp_result *res,
                        double *lambda, double *z_lo, double *z_hi, dyn_err *err) {
  double xl[IDENT_NLP_MAX_N], xu[IDENT_NLP_MAX_N], gl[IDENT_NLP_MAX_M + 1], gu[IDENT_NLP_MAX_M + 1];
  for (int j = 0; j < p->n; j++) {
    xl[j] = clamp_inf(p->x_lo ? p->x_lo[j] : -INFINITY);
    xu[j] = clamp_inf(p->x_hi ? p->x_hi[j] : INFINITY);
  }
  for (int i = 0; i < p->m; i++) {
    gl[i] = clamp_inf(p->g_lo ? p->g_lo[i] : -INFINITY);
    gu[i] = clamp_inf(p->g_hi ? p->g_hi[i] : INFINITY);
  }
  int nele_h = p->hess ? p->n * (p->n + 1) / 2 : 0;
  IpoptProblem ip = CreateIpoptProblem(p->n, xl, xu, p->m, gl, gu, p->m * p->n, nele_h, 0, cb_f, cb_g, cb_grad_f,
                                       cb_jac_g, cb_h);
  if (!ip) return dyn_err_set(err, DYN_ESOLVER, "ident_nlp_solve: Ipopt refused to create the problem");
  if (set_options(ip, o, p->hess != NULL) != 0 || !SetIntermediateCallback(ip, cb_iter)) {
    FreeIpoptProblem(ip);
    return dyn_err_set(err, DYN_EINTERNAL, "ident_nlp_solve: Ipopt rejected one of the fixed options");
  }
  nlp_ctx *c = calloc(1, sizeof *c);
  if (!c) {
    FreeIpoptProblem(ip);
    return dyn_err_set(err, DYN_ENOMEM, "ident_nlp_solve: out of memory");
  }
  c->p = p;
  c->o = o;
  c->last_iter = 0;
  clock_gettime(CLOCK_MONOTONIC, &c->t0);
  double obj = NAN;
  enum ApplicationReturnStatus st = IpoptSolve(ip, x, NULL, &obj, lambda, z_lo, z_hi, c);
  FreeIpoptProblem(ip);
  const char *text;
  res->status = map_status(st, &text);
  if (st == User_Requested_Stop && c->time_up) {
    res->status = IDENT_NLP_TIME_LIMIT;
    text = "Stopped at the current iterate: the time limit was reached.";
  }
  res->ipopt_status = (int)st;
  snprintf(res->ipopt_name, sizeof res->ipopt_name, "%s", ipopt_enum_name(st));
  snprintf(res->text, sizeof res->text, "%s", text);
  res->iterations = c->last_iter;
  res->objective = obj;
  res->constr_viol = violation(p, c, x);
  free(c);
  int code = ident_nlp_status_code(res->status);
  if (code == DYN_OK) return DYN_OK;
  return dyn_err_set(err, code, "ident_nlp_solve: Ipopt %s after %d iterations: %s (%s)", res->ipopt_name,
                     res->iterations, text, ident_nlp_hint(res->status));
}

int ident_nlp_solve(const ident_nlp_problem *p, const ident_nlp_opts *o, double *x, ident_nlp_result *res,
                    double *lambda, double *z_lo, double *z_hi, dyn_err *err) {
  ident_nlp_result local;
  if (!res) res = &local;
  memset(res, 0, sizeof *res);
  res->status = IDENT_NLP_NOT_RUN;
  res->objective = NAN;
  if (!p || !x) return dyn_err_set(err, DYN_EINVAL, "ident_nlp_solve: %s is NULL", p ? "x" : "problem");
  ident_nlp_opts def;
  if (!o) {
    ident_nlp_opts_init(&def);
    o = &def;
  }
  int rc = check_problem(p, x, err);
  if (rc == DYN_OK) rc = check_options(o, err);
  if (rc != DYN_OK) return rc;
  pthread_mutex_lock(&nlp_lock);
  rc = solve_locked(p, o, x, res, lambda, z_lo, z_hi, err);
  pthread_mutex_unlock(&nlp_lock);
  return rc;
}

/* ---- MAP objective ---- */

struct ident_map {
  int n, m;
  ident_residual_fn res;
  ident_jacobian_fn jac;
  void *user;
  double fd_rel_step;
  double *x0, *inv_s2;  /* inv_s2[j] = 1 / s_j^2, 0 without a prior */
  double *lo, *hi;
  double *r, *J, *work; /* m, m*n, n + 3m */
  double *jx;           /* n: x of the Jacobian in J */
  int j_valid;
};

void ident_map_free(ident_map **map) {
  if (!map || !*map) return;
  ident_map *q = *map;
  free(q->x0);
  free(q->inv_s2);
  free(q->lo);
  free(q->hi);
  free(q->r);
  free(q->J);
  free(q->work);
  free(q->jx);
  free(q);
  *map = NULL;
}

static int map_check(int n, int m, ident_residual_fn res, const double *x0, const double *s, double fd_rel_step,
                     dyn_err *err) {
  if (n < 1 || m < 1) return dyn_err_set(err, DYN_EINVAL, "ident_map_create: n = %d, m = %d (both must be >= 1)", n, m);
  if (!res) return dyn_err_set(err, DYN_EINVAL, "ident_map_create: the residual callback is NULL");
  if (!(fd_rel_step > 0 && fd_rel_step <= 0.1))
    return dyn_err_set(err, DYN_EINVAL, "ident_map_create: fd_rel_step %g is out of range (allowed (0, 0.1])",
                       fd_rel_step);
  if (s && !x0) return dyn_err_set(err, DYN_EINVAL, "ident_map_create: prior widths s given without prior means x0");
  for (int j = 0; s && j < n; j++) {
    if (!(s[j] > 0)) return dyn_err_set(err, DYN_EINVAL, "ident_map_create: s[%d] = %g must be > 0 (INFINITY: no prior)", j, s[j]);
    if (isfinite(s[j]) && !isfinite(x0[j]))
      return dyn_err_set(err, DYN_EINVAL, "ident_map_create: prior mean x0[%d] is not finite", j);
  }
  return DYN_OK;
}

int ident_map_create(int n, int m, ident_residual_fn res, ident_jacobian_fn jac, void *user, const double *x0,
                     const double *s, double fd_rel_step, const double *lower, const double *upper, ident_map **out,
                     dyn_err *err) {
  if (!out) return dyn_err_set(err, DYN_EINVAL, "ident_map_create: out is NULL");
  *out = NULL;
  int rc = map_check(n, m, res, x0, s, fd_rel_step, err);
  if (rc != DYN_OK) return rc;
  ident_map *q = calloc(1, sizeof *q);
  if (!q) return dyn_err_set(err, DYN_ENOMEM, "ident_map_create: out of memory");
  q->n = n;
  q->m = m;
  q->res = res;
  q->jac = jac;
  q->user = user;
  q->fd_rel_step = fd_rel_step;
  q->x0 = calloc((size_t)n, sizeof(double));
  q->inv_s2 = calloc((size_t)n, sizeof(double));
  q->lo = malloc(sizeof(double) * (size_t)n);
  q->hi = malloc(sizeof(double) * (size_t)n);
  q->r = malloc(sizeof(double) * (size_t)m);
  q->J = malloc(sizeof(double) * (size_t)m * (size_t)n);
  q->work = malloc(sizeof(double) * ((size_t)n + 3 * (size_t)m));
  q->jx = malloc(sizeof(double) * (size_t)n);
  if (!q->x0 || !q->inv_s2 || !q->lo || !q->hi || !q->r || !q->J || !q->work || !q->jx) {
    ident_map_free(&q);
    return dyn_err_set(err, DYN_ENOMEM, "ident_map_create: out of memory");
  }
  for (int j = 0; j < n; j++) {
    q->lo[j] = lower ? lower[j] : -INFINITY;
    q->hi[j] = upper ? upper[j] : INFINITY;
    if (s && isfinite(s[j])) {
      q->x0[j] = x0[j];
      q->inv_s2[j] = 1.0 / (s[j] * s[j]);
    }
  }
  *out = q;
  return DYN_OK;
}

/* The Jacobian at x into q->J (kept for the Hessian at the same x). */
static int map_jacobian(ident_map *q, const double *x) {
  const int n = q->n, m = q->m;
  if (q->j_valid && memcmp(q->jx, x, sizeof(double) * (size_t)n) == 0) return 0;
  q->j_valid = 0;
  int rc = q->jac ? q->jac(q->user, x, q->J)
                  : ident_fd_jacobian(q->res, q->user, n, m, x, q->lo, q->hi, q->fd_rel_step, 0, n, q->J, q->work, NULL);
  if (rc != 0) return -1;
  memcpy(q->jx, x, sizeof(double) * (size_t)n);
  q->j_valid = 1;
  return 0;
}

int ident_map_objective(void *map, const double *x, double *f, double *grad) {
  ident_map *q = map;
  const int n = q->n, m = q->m;
  if (q->res(q->user, x, q->r) != 0) return -1;
  double acc = 0;
  for (int i = 0; i < m; i++) acc += q->r[i] * q->r[i];
  for (int j = 0; j < n; j++) acc += (x[j] - q->x0[j]) * (x[j] - q->x0[j]) * q->inv_s2[j];
  *f = 0.5 * acc;
  if (!grad) return 0;
  if (map_jacobian(q, x) != 0) return -1;
  for (int j = 0; j < n; j++) grad[j] = (x[j] - q->x0[j]) * q->inv_s2[j];
  for (int i = 0; i < m; i++) {
    const double *row = q->J + (size_t)i * (size_t)n;
    for (int j = 0; j < n; j++) grad[j] += row[j] * q->r[i];
  }
  return 0;
}

int ident_map_hessian(void *map, const double *x, double obj_factor, const double *lambda, double *H) {
  (void)lambda;
  ident_map *q = map;
  const int n = q->n, m = q->m;
  if (map_jacobian(q, x) != 0) return -1;
  for (int i = 0, k = 0; i < n; i++)
    for (int j = 0; j <= i; j++, k++) {
      double acc = i == j ? q->inv_s2[i] : 0;
      for (int r = 0; r < m; r++) acc += q->J[(size_t)r * n + i] * q->J[(size_t)r * n + j];
      H[k] = obj_factor * acc;
    }
  return 0;
}
