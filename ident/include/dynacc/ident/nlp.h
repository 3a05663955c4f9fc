/* Bounded and constrained nonlinear programs for the identification module,
 *
 *   min_x f(x)  subject to  x_lo <= x <= x_hi,  g_lo <= g(x) <= g_hi,
 *
 * solved by Ipopt 3.11 through its C interface (ident/ipopt_nlp.c): dense
 * constraint Jacobian (n, m <= IDENT_NLP_MAX_N, IDENT_NLP_MAX_M), Hessian of
 * the Lagrangian from a caller's callback (e.g. the Gauss-Newton matrix of
 * ident_map_hessian) or, without one, by limited-memory quasi-Newton;
 * linear solver MUMPS. Nothing is printed (print_level 0, banner off, no
 * output file). See docs/solvers.md.
 *
 * Threads: Ipopt 3.11 with sequential MUMPS is not known to be reentrant,
 * so solves are serialised by a process-wide mutex; calling from several
 * threads is safe but does not run in parallel. */
#ifndef IDENT_NLP_H
#define IDENT_NLP_H

#include "dynacc/util/err.h"
#include "dynacc/ident/lsq.h"

#ifdef __cplusplus
extern "C" {
#endif

#define IDENT_NLP_MAX_N 50
#define IDENT_NLP_MAX_M 50

/* Objective at x into *f; when grad is not NULL also the gradient (n).
 * Returns 0, or nonzero when x cannot be evaluated (Ipopt then shortens
 * its step; at the start the solve fails). */
typedef int (*ident_nlp_obj_fn)(void *user, const double *x, double *f, double *grad);

/* Constraint values g (m) at x; when J is not NULL also the Jacobian,
 * m x n row-major (J[i*n + j] = dg_i/dx_j). Same return convention. */
typedef int (*ident_nlp_con_fn)(void *user, const double *x, double *g, double *J);

/* Hessian of the Lagrangian at x, obj_factor * H_f(x) + sum_i lambda_i H_gi(x)
 * (lambda: m multipliers, NULL when m = 0), dense lower triangle row by row:
 * H[i (i + 1) / 2 + j] for 0 <= j <= i < n. An approximation such as
 * Gauss-Newton is allowed (Ipopt regularises an indefinite one). Same return
 * convention. */
typedef int (*ident_nlp_hess_fn)(void *user, const double *x, double obj_factor, const double *lambda, double *H);

typedef struct ident_nlp_problem {
  int n;                 /* 1 .. IDENT_NLP_MAX_N variables */
  int m;                 /* 0 .. IDENT_NLP_MAX_M constraints */
  const double *x_lo;    /* n lower bounds, -INFINITY allowed; NULL: none */
  const double *x_hi;    /* n upper bounds, +INFINITY allowed; NULL: none */
  const double *g_lo;    /* m lower sides (equal to g_hi for an equality); NULL: none */
  const double *g_hi;    /* m upper sides; NULL: none */
  ident_nlp_obj_fn obj;  /* required */
  void *obj_user;
  ident_nlp_con_fn con;  /* required when m > 0 */
  void *con_user;
  ident_nlp_hess_fn hess;/* NULL: limited-memory quasi-Newton ("hessian_approximation limited-memory");
                            else Ipopt's exact-Hessian path with this matrix */
  void *hess_user;
} ident_nlp_problem;

#define IDENT_NLP_TOL_DEFAULT 1e-8
#define IDENT_NLP_MAX_ITER_DEFAULT 3000
#define IDENT_NLP_LBFGS_MEMORY_DEFAULT 6

typedef struct ident_nlp_opts {
  double tol;        /* Ipopt "tol", scaled NLP error, > 0 (default IDENT_NLP_TOL_DEFAULT) */
  int max_iter;      /* Ipopt "max_iter", >= 0 (default IDENT_NLP_MAX_ITER_DEFAULT) */
  int lbfgs_memory;  /* Ipopt "limited_memory_max_history", >= 1 (default 6); without hess only */
  double max_time_s; /* > 0: stop after this many seconds of wall time at the current iterate (checked
                        after every iteration; IDENT_NLP_TIME_LIMIT); 0 (default): none */
  void (*on_iteration)(void *user, int iteration, double objective, double elapsed_s); /* NULL or called
                        after every iteration */
  void *on_iteration_user;
} ident_nlp_opts;

void ident_nlp_opts_init(ident_nlp_opts *o);

typedef enum ident_nlp_status {
  IDENT_NLP_SOLVED = 0,       /* optimal to tol */
  IDENT_NLP_ACCEPTABLE,       /* optimal to Ipopt's acceptable level */
  IDENT_NLP_INFEASIBLE,       /* converged to a point of local infeasibility */
  IDENT_NLP_MAX_ITERATIONS,
  IDENT_NLP_STEP_FAILURE,     /* search direction too small, restoration or step computation failed */
  IDENT_NLP_DIVERGING,        /* iterates diverging: unbounded? */
  IDENT_NLP_EVAL_ERROR,       /* a callback failed or returned a non-finite number */
  IDENT_NLP_INVALID_PROBLEM,  /* inconsistent bounds, too few degrees of freedom, bad option */
  IDENT_NLP_INTERNAL_ERROR,   /* Ipopt exception, memory, internal */
  IDENT_NLP_NOT_RUN,
  IDENT_NLP_TIME_LIMIT        /* max_time_s reached: x is the last iterate */
} ident_nlp_status;

typedef struct ident_nlp_result {
  int status;           /* an ident_nlp_status */
  int ipopt_status;     /* Ipopt's ApplicationReturnStatus value */
  char ipopt_name[40];  /* its enumerator name, e.g. "Restoration_Failed" */
  char text[96];        /* Ipopt's exit text for it, e.g. "Optimal Solution Found." */
  int iterations;
  double objective;     /* f at the returned x */
  double constr_viol;   /* max violation of g_lo <= g <= g_hi at x (0 when m = 0) */
} ident_nlp_result;

/* Solves from x (in: start; out: Ipopt's final point, inside the bounds).
 * o NULL: defaults. res (out, may be NULL) is filled also on failure.
 * Multipliers (out, may each be NULL), Ipopt's convention: at a KKT point
 * grad f + J^T lambda - z_lo + z_hi = 0 with z_lo, z_hi >= 0: lambda (m),
 * z_lo (n), z_hi (n). Returns DYN_OK when solved (also to the acceptable
 * level); DYN_ENOCONV at the iteration or time limit (x is Ipopt's last
 * iterate); DYN_EINVAL for a bad problem or option (message names it),
 * also when Ipopt finds too few degrees of freedom or inconsistent bounds;
 * DYN_ESOLVER for the other failures (infeasible, restoration or step
 * failure, diverging, evaluation error). The message names Ipopt's status
 * (ipopt_name) and text and ends with ident_nlp_hint's advice. */
int ident_nlp_solve(const ident_nlp_problem *p, const ident_nlp_opts *o, double *x, ident_nlp_result *res,
                    double *lambda, double *z_lo, double *z_hi, dyn_err *err);

/* Fixed name of an ident_nlp_status; never NULL. */
const char *ident_nlp_status_name(int status);

/* What to do about an ident_nlp_status, one sentence; "" for the solved ones. */
const char *ident_nlp_hint(int status);

/* The dyn_status for an ident_nlp_status (as ident_nlp_solve returns). */
int ident_nlp_status_code(int status);

/* Maximum a posteriori least squares as an NLP objective:
 *   f(x) = 1/2 |r(x)|^2 + 1/2 sum_j ((x_j - x0_j) / s_j)^2,
 *   grad f = J^T r + ((x_j - x0_j) / s_j^2)_j,
 * from the same residual / Jacobian callbacks as ident_lsq (jac NULL:
 * ident_fd_jacobian with fd_rel_step, one-sided at the bounds lower/upper,
 * which may be NULL). x0 and s have n entries (copied); s_j = INFINITY: no
 * prior on x_j; s NULL: no priors. Use with problem.obj = ident_map_objective
 * and problem.obj_user = the ident_map. */
typedef struct ident_map ident_map; /* opaque */

int ident_map_create(int n, int m, ident_residual_fn res, ident_jacobian_fn jac, void *user, const double *x0,
                     const double *s, double fd_rel_step, const double *lower, const double *upper, ident_map **out,
                     dyn_err *err);

/* An ident_nlp_obj_fn; map is an ident_map. Not reentrant per map. */
int ident_map_objective(void *map, const double *x, double *f, double *grad);

/* An ident_nlp_hess_fn for an ident_map: the Gauss-Newton Hessian of its
 * objective, obj_factor (J^T J + diag(1 / s_j^2)), lower triangle, from
 * the Jacobian of the last ident_map_objective gradient at the same x (else
 * evaluated). lambda is not used: constraints are taken as linear (their
 * curvature is left out). Use with problem.hess = ident_map_hessian and
 * problem.hess_user = the ident_map. */
int ident_map_hessian(void *map, const double *x, double obj_factor, const double *lambda, double *H);

/* Frees the map and sets *map to NULL. NULL-safe. */
void ident_map_free(ident_map **map);

#ifdef __cplusplus
}
#endif

#endif
