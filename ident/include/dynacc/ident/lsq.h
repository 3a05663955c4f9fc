/* Bounded nonlinear least squares for the identification module:
 *
 *   min_x  F(x) = 1/2 sum_i rho(r_i(x)^2)   subject to  lower <= x <= upper,
 *
 * with n parameters and m residuals, solved by Ceres 2.1 (Levenberg-Marquardt
 * or dogleg) behind a C interface (ident/ceres_shim.cc). Nothing is printed:
 * Ceres' log (glog) is silenced once per process, results come back in a
 * summary struct. See docs/solvers.md.
 *
 * Life of a problem (as SUNDIALS):
 *   ident_lsq_create -> ident_lsq_set_bounds / ident_lsq_set_constant ->
 *   ident_lsq_solve (any number of times) -> ident_lsq_covariance,
 *   ident_lsq_get_bound_state -> ident_lsq_free.
 *
 * Threads: different handles may be used at the same time from different
 * threads; one handle is used by one thread at a time. The callbacks are
 * called from the thread that calls ident_lsq_solve. */
#ifndef IDENT_LSQ_H
#define IDENT_LSQ_H

#include "dynacc/util/err.h"

#ifdef __cplusplus
extern "C" {
#endif

/* All m residuals at the n parameters x, into r[m]. Returns 0 on success,
 * nonzero when x cannot be evaluated (the solver then treats the step as
 * failed and shortens it; at the starting point the solve fails). */
typedef int (*ident_residual_fn)(void *user, const double *x, double *r);

/* The Jacobian dr/dx at x into J, m x n row-major (J[i*n + j] = dr_i/dx_j).
 * Same return convention. A caller with an expensive residual can compute
 * the columns in parallel itself, e.g. with ident_fd_jacobian on column
 * ranges from several threads. */
typedef int (*ident_jacobian_fn)(void *user, const double *x, double *J);

typedef struct ident_lsq ident_lsq; /* opaque */

enum { IDENT_LSQ_LM = 0, IDENT_LSQ_DOGLEG };
enum { IDENT_LOSS_NONE = 0, IDENT_LOSS_HUBER, IDENT_LOSS_CAUCHY };

/* How a solve ended (Ceres' termination type, in our names). */
typedef enum ident_lsq_termination {
  IDENT_LSQ_CONVERGENCE = 0,   /* a tolerance was met */
  IDENT_LSQ_MAX_ITERATIONS,    /* iteration limit reached; x is the best point found */
  IDENT_LSQ_FAILURE,           /* numerical failure or a failing callback at the start */
  IDENT_LSQ_NOT_RUN,           /* no solve yet */
  IDENT_LSQ_TIME_LIMIT         /* the time limit was reached; x is the best point found */
} ident_lsq_termination;

/* Called after every iteration of a solve (one call at a time): its
 * number (0 = the start), the cost F there and the seconds since the
 * solve began. */
typedef void (*ident_lsq_iter_fn)(void *user, int iteration, double cost, double elapsed_s);

#define IDENT_LSQ_MAX_ITER_DEFAULT 200
#define IDENT_LSQ_FTOL_DEFAULT 1e-12     /* |dF| / F */
#define IDENT_LSQ_GTOL_DEFAULT 1e-12     /* max-norm of the projected gradient, absolute */
#define IDENT_LSQ_XTOL_DEFAULT 1e-10     /* |dx| <= xtol (|x| + xtol) */
#define IDENT_LSQ_FD_REL_STEP_DEFAULT 1e-6
#define IDENT_LSQ_BOUND_TOL_DEFAULT 1e-12
#define IDENT_LSQ_COV_RCOND_DEFAULT 1e-8
#define IDENT_LSQ_COV_NULL_TOL_DEFAULT 1e-6

typedef struct ident_lsq_opts {
  int method;                 /* IDENT_LSQ_LM (default) or IDENT_LSQ_DOGLEG */
  int loss;                   /* IDENT_LOSS_NONE (default), IDENT_LOSS_HUBER, IDENT_LOSS_CAUCHY */
  double loss_scale;          /* a > 0: residual size where the loss turns robust (default 1) */
  int max_iterations;         /* per solve, >= 1 (default IDENT_LSQ_MAX_ITER_DEFAULT) */
  double function_tolerance;  /* > 0 (default IDENT_LSQ_FTOL_DEFAULT) */
  double gradient_tolerance;  /* > 0 (default IDENT_LSQ_GTOL_DEFAULT); absolute, so whiten residuals */
  double parameter_tolerance; /* > 0 (default IDENT_LSQ_XTOL_DEFAULT) */
  int threads;                /* Ceres threads, >= 1 (default 1; > 1 requires a thread-safe callback) */
  double fd_rel_step;         /* finite-difference step h_j = fd_rel_step * |x_j| (fd_rel_step when
                                 x_j = 0), used when there is no Jacobian callback; in (0, 0.1]
                                 (default IDENT_LSQ_FD_REL_STEP_DEFAULT) */
  int bound_resolve;          /* 1 (default): after the solve, hold the parameters that sit on a bound
                                 and solve again from the result; keep the better (docs/solvers.md: an active bound) */
  double bound_tol;           /* x_j is on its bound when within bound_tol * max(1, |bound|)
                                 (default IDENT_LSQ_BOUND_TOL_DEFAULT) */
  double max_time_s;          /* > 0: stop after this many seconds of wall time, at the best point
                                 (checked between iterations; IDENT_LSQ_TIME_LIMIT); 0 (default): none */
  double cost_change_stop;    /* > 0: converged when a successful step lowers F by less than this
                                 (absolute, in F's units; for whitened residuals 1e-3 means the
                                 minimum is within a few hundredths of a standard deviation);
                                 0 (default): Ceres' tolerances only */
  ident_lsq_iter_fn on_iteration; /* NULL (default) or called after every iteration */
  void *on_iteration_user;
} ident_lsq_opts;

/* Fills every field with its default. */
void ident_lsq_opts_init(ident_lsq_opts *o);

typedef struct ident_lsq_summary {
  int termination;            /* an ident_lsq_termination of the kept solve */
  char message[256];          /* Ceres' text for the kept solve */
  char solver_status[24];     /* Ceres' own TerminationType name of the kept solve ("CONVERGENCE",
                                 "NO_CONVERGENCE", "FAILURE", "USER_FAILURE"); "NOT_RUN" */
  int iterations;             /* iterations of all solves run (first + second) */
  double initial_cost;        /* F at the starting point */
  double final_cost;          /* F at the returned x */
  double first_solve_cost;    /* F after the first solve */
  int second_solve_run;       /* 1 when the bound re-solve ran */
  int second_solve_kept;      /* 1 when it was better and its result is returned */
  long residual_evaluations;  /* residual vectors Ceres asked for */
  long jacobian_evaluations;  /* Jacobians Ceres asked for (each 2n residual calls by differences) */
  long residual_calls;        /* all calls of the residual callback, differences included */
  double wall_time_s;         /* s, the whole ident_lsq_solve */
  int n_free;                 /* parameters not held constant by the caller */
  int n_at_bound;             /* free parameters that end on a bound (0: none) */
  int n_kkt_wrong;            /* of those, how many have a gradient that points into the box,
                                 i.e. would lower F by leaving the bound (0 at a true minimum) */
} ident_lsq_summary;

/* A problem with n >= 1 parameters and m >= 1 residuals. res is required;
 * jac may be NULL (central differences by the residual callback, step
 * fd_rel_step, one-sided at a bound). user is passed to both. *out gets the
 * handle (free with ident_lsq_free). Returns DYN_OK, DYN_EINVAL (bad
 * argument, message names it) or DYN_ENOMEM. */
int ident_lsq_create(int n, int m, ident_residual_fn res, ident_jacobian_fn jac, void *user,
                     ident_lsq **out, dyn_err *err);

/* Per-parameter bounds, copied. lower or upper NULL: no bound on that side;
 * entries may be -INFINITY / +INFINITY; lower[j] < upper[j]. Returns DYN_OK
 * or DYN_EINVAL naming the index. */
int ident_lsq_set_bounds(ident_lsq *p, const double *lower, const double *upper, dyn_err *err);

/* held[j] nonzero: parameter j keeps its starting value. NULL: none held.
 * Copied. Returns DYN_OK or DYN_EINVAL. */
int ident_lsq_set_constant(ident_lsq *p, const int *held, dyn_err *err);

/* Solves from x (in: start, inside the bounds; out: the solution). o NULL:
 * defaults. s (out, may be NULL) gets the summary, also on failure.
 * Returns DYN_OK when the kept solve converged; DYN_ENOCONV when it stopped
 * at the iteration limit (x is the best point found); DYN_ESOLVER when it
 * failed (x is the start) - the message names Ceres' status
 * (s->solver_status) and text and ends with ident_lsq_hint's advice;
 * DYN_EINVAL / DYN_ERANGE for bad
 * options or a start outside the bounds; DYN_ENOMEM. */
int ident_lsq_solve(ident_lsq *p, const ident_lsq_opts *o, double *x, ident_lsq_summary *s,
                    dyn_err *err);

/* Bound state of each parameter after the last solve (out, n entries):
 * -1 on the lower bound, +1 on the upper, 0 inside or held. Returns DYN_OK,
 * or DYN_EINVAL before any solve. */
int ident_lsq_get_bound_state(const ident_lsq *p, int *state, dyn_err *err);

/* Parameter flags of the covariance. */
enum { IDENT_PARAM_DETERMINED = 0, IDENT_PARAM_UNDETERMINED = 1, IDENT_PARAM_HELD = 2 };

#define IDENT_SIGMA2_ESTIMATE 0.0

typedef struct ident_lsq_cov_opts {
  double sigma2;   /* variance of one residual: > 0 as given (1 for whitened residuals);
                      IDENT_SIGMA2_ESTIMATE (default): 2 F / (m - rank) */
  double rcond;    /* singular values of the column-scaled Jacobian below rcond * the largest
                      span the null space (default IDENT_LSQ_COV_RCOND_DEFAULT) */
  double null_tol; /* parameter j is undetermined when |P_null e_j|^2 > null_tol in the
                      scaled coordinates (default IDENT_LSQ_COV_NULL_TOL_DEFAULT) */
} ident_lsq_cov_opts;

void ident_lsq_cov_opts_init(ident_lsq_cov_opts *o);

typedef struct ident_lsq_cov_info {
  int rank;            /* numerical rank of the Jacobian in the free parameters */
  int n_undetermined;  /* parameters flagged IDENT_PARAM_UNDETERMINED */
  double sigma2;       /* the residual variance used */
  double rcond;        /* smallest kept / largest singular value of the scaled Jacobian */
} ident_lsq_cov_info;

/* Covariance of the estimate at x (normally the solution):
 * C = sigma2 (J^T J)^+ over the parameters not held, J the Jacobian of the
 * (loss-weighted) residuals, the pseudo-inverse taken in column-scaled
 * coordinates by SVD. cov (out, n x n row-major, may be NULL); flags (out,
 * n, may be NULL): IDENT_PARAM_* per parameter; rows and columns of held
 * parameters are 0; for undetermined parameters the entries are the
 * minimum-norm (pseudo-inverse) values, not variances. info (out, may be
 * NULL). o NULL: defaults. A rank-deficient Jacobian is not an error.
 * Returns DYN_OK; DYN_EINVAL for bad options; DYN_ERANGE when sigma2 is to
 * be estimated and m <= rank; DYN_ESOLVER when the callbacks fail at x;
 * DYN_ENOMEM. */
int ident_lsq_covariance(ident_lsq *p, const double *x, const ident_lsq_cov_opts *o, double *cov,
                         int *flags, ident_lsq_cov_info *info, dyn_err *err);

/* Frees the problem and sets *p to NULL. NULL-safe. */
void ident_lsq_free(ident_lsq **p);

/* Fixed text of an ident_lsq_termination; never NULL. */
const char *ident_lsq_termination_name(int t);

/* What to do about an ident_lsq_termination, one sentence; "" for convergence. */
const char *ident_lsq_hint(int t);

/* Finite-difference Jacobian columns col_begin .. col_end-1 of the residual
 * res at x into J (m x n row-major; other columns untouched): central
 * differences with step h_j = rel_step * |x_j| (rel_step when x_j = 0);
 * one-sided (forward or backward, second order by three points) when a
 * central step would leave [lower_j, upper_j] (lower / upper may be NULL).
 * work: n + 3m doubles, one per concurrent caller; x is not modified. The
 * callback is called 2 (col_end - col_begin) times, plus once at x when a
 * column is one-sided. Returns DYN_OK,
 * DYN_EINVAL, or DYN_ESOLVER when the callback fails (message names the
 * column). In ident/ident_jacobian.c with the module's other
 * finite-difference Jacobians. */
int ident_fd_jacobian(ident_residual_fn res, void *user, int n, int m, const double *x,
                      const double *lower, const double *upper, double rel_step, int col_begin,
                      int col_end, double *J, double *work, dyn_err *err);

#ifdef __cplusplus
}
#endif

#endif
