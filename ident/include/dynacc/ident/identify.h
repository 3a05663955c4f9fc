/* Identification of servo parameters from a measured S piece (issue 5,
 * docs/identify.md): the forward model (sim/) as a function of a vector of
 * dimensionless unknowns, whitened residuals with priors toward the nominal
 * machine, a parallel finite-difference Jacobian, a solve by Ceres
 * (ident_lsq) or Ipopt (ident_nlp, MAP objective), and the estimate with its
 * posterior std, correlations and an identifiable flag per unknown.
 *
 * Life (as SUNDIALS):
 *   ident_set_build -> ident_model_create -> ident_solve -> ident_result_free,
 *   ident_model_free.
 * Nothing here prints. Results do not depend on the thread count. */
#ifndef IDENT_IDENTIFY_H
#define IDENT_IDENTIFY_H

#include "dynacc/util/err.h"
#include "dynacc/sim/machine.h"
#include "dynacc/sim/contour/measurement.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/studies/sensitivity.h"
#include "dynacc/ce/fit_test.h"

#ifdef __cplusplus
extern "C" {
#endif

#define IDENT_MAX_UNKNOWNS 64

/* ---- the unknowns (ident/ident_params.c) -------------------------------- */

enum { IDENT_U_SERVO = 0, IDENT_U_NUISANCE = 1 };

/* Unit of the additive unknowns (backlash, set-up and axis-location
 * positions): p = 1 is 0.01 mm, or 0.01 deg for angles. Rotary backlash:
 * p = 1 is the angle that moves the measuring points by 0.01 mm on average
 * (sim_sens_apply's rule). */
#define IDENT_LEN_UNIT_MM 0.01
#define IDENT_ANG_UNIT_DEG 0.01

/* Prior widths (1 sigma) in edge terms, docs/identify.md sec. 4. */
#define IDENT_PRIOR_KV 0.20            /* relative, per axis */
/* relative, the mean Kv change of the identified axes: a single axis 15 % off moves the mean of four by
 * 3.75 %, and the ratios feel a level held too tightly at second order (docs/identify.md sec. 4a) */
#define IDENT_PRIOR_KV_COMMON 0.05
#define IDENT_PRIOR_VEL_LOOP 0.30      /* relative change of Kvp (Ti the opposite) */
#define IDENT_PRIOR_ACCEL 0.50         /* relative */
#define IDENT_PRIOR_JERK 0.50          /* relative */
/* A planner limit farther than this many stds from its nominal is checked by
 * its profile (docs/identify.md sec. 6a). */
#define IDENT_PROFILE_Z 2.0
/* ... and its std replaced by the profile's when that is more than this many
 * times the linearised one. */
#define IDENT_PROFILE_WIDEN 1.05
#define IDENT_PRIOR_BACKLASH_MM 0.05   /* mm at the piece */
#define IDENT_PRIOR_SETUP_MM 0.05
#define IDENT_PRIOR_SETUP_DEG 0.02
#define IDENT_PRIOR_AXLOC_MM 0.02
#define IDENT_PRIOR_AXLOC_DEG 0.01

/* One unknown. Servo unknowns are relative (edge = nominal (1 + p)) except
 * backlash (edge = nominal + p unit_edge); nuisance unknowns are additive
 * (edge = nominal + p unit_edge). vel_loop moves two table entries:
 * Kvp = Kvp0 (1 + p), Ti = Ti0 (1 - p) (sim_sens_apply with s = 1 + p). */
typedef struct ident_unknown {
  int kind;                   /* IDENT_U_SERVO or IDENT_U_NUISANCE */
  int axis;                   /* SIM_X..SIM_B (servo); -1 (nuisance) */
  int mode;                   /* SIM_SENS_* (servo); -1 (nuisance) */
  const sim_param_desc *desc; /* table entry changed (vel_loop: kvp) */
  const sim_param_desc *desc2;/* second entry (vel_loop: ti_ms), else NULL */
  char name[40];              /* "kv", "vel_loop", ... or the table name ("wp_origin_x_mm") */
  char unit[24];              /* edge unit of nominal, value and std */
  int relative;               /* 1: edge = nominal (1 + p); 0: edge = nominal + p unit_edge */
  double nominal;             /* edge units (vel_loop: Kvp) */
  double nominal2;            /* vel_loop: Ti in ms */
  double unit_edge;           /* additive: edge change of p = 1; relative: nominal */
  double prior;               /* prior sigma in p units */
  double lo, hi;              /* bounds in p units */
  double fd_step;             /* finite-difference step in p units */
} ident_unknown;

typedef struct ident_set {
  int n;                      /* unknowns: servo ones first (axis-major), then nuisance */
  int nservo;
  ident_unknown u[IDENT_MAX_UNKNOWNS];
} ident_set;

/* The unknowns for machine m (its values are the nominal). params: NULL or
 * "" = all five modes of all five axes; else a comma-separated list of
 * AXIS.MODE (X.kv, A.backlash; MODE one of kv, vel_loop, accel, jerk,
 * backlash), in any order (stored axis-major, duplicates rejected).
 * nuisance 1 appends the workpiece set-up (wp_origin_x/y/z_mm, wp_rot_x/y/z_deg),
 * the rotary-axis positions a_offset_y/z_mm, b_offset_x/z_mm and those of the
 * orientation parameters a_tilt_y_deg, a_tilt_z_deg, b_tilt_x_deg,
 * b_tilt_z_deg that the parameter table has (looked up by name). Returns
 * DYN_OK, DYN_EINVAL naming the bad item of params (ident_params_check's
 * messages), or an error of building an unknown. */
int ident_set_build(const sim_machine *m, const char *params, int nuisance, ident_set *s, dyn_err *err);

/* Checks a parameter list as ident_set_build reads it, without a machine.
 * Returns DYN_OK or DYN_EINVAL naming the item: "parameter list item 'X.kvv'
 * is not AXIS.MODE (allowed axes X Y Z A B, modes ...)", "parameter list
 * item 'X.kv' is given twice", "parameter list: an empty item (...)". */
int ident_params_check(const char *params, dyn_err *err);

/* The machine nominal with the unknowns at p (n entries) applied through the
 * parameter table, into *out. Returns DYN_OK, or DYN_ERANGE from the table
 * or sim_machine_check (message names the unknown). */
int ident_set_apply(const ident_set *s, const sim_machine *nominal, const double *p, sim_machine *out,
                    dyn_err *err);

/* Edge value of unknown j at p_j, and the edge change of dp_j (for std). */
double ident_unknown_edge(const ident_unknown *u, double p);
double ident_unknown_edge_scale(const ident_unknown *u);

/* The inverse of ident_set_apply: p (out, n) of machine m read through the
 * table against the set's nominal values. */
void ident_set_read(const ident_set *s, const sim_machine *m, double *p);

/* "X.kv", "kinematics.wp_origin_x_mm" into buf. */
void ident_unknown_label(const ident_unknown *u, char *buf, size_t n);

/* ---- the model (ident/ident_model.c) ------------------------------------ */

/* The forward model: the deviation per measuring point (m, npts) of machine
 * act cut with the tool path of the controller machine ctl. A hook so that
 * tests can put a surrogate in; NULL in ident_model_opts = ident_forward_sim. */
typedef int (*ident_forward_fn)(void *ctx, const sim_machine *ctl, const sim_machine *act, double *dev,
                                dyn_err *err);

/* The simulation: piece and tool path (inverse kinematics) from ctl, the
 * controller's view; feed planning and servo simulation with act's axes;
 * the cut through act's kinematics (forward kinematics). So a kinematic
 * difference between act and ctl (set-up, axis location) shows up as a
 * geometric error, which a single sim_run (IK and FK of one machine) cannot
 * show. ctl == act gives sim_run's dev (no noise). ctx is a
 * const ident_sim_ctx *. */
int ident_forward_sim(void *ctx, const sim_machine *ctl, const sim_machine *act, double *dev, dyn_err *err);
/* ident_forward_sim for a derivative's step (sim_run_prepared_near: each
 * point's cut sought near the sample of the plan's setpoints that generates
 * it; the same bits where the cutter sweeps past each point once). The
 * model uses it for the Jacobian's columns when it builds its own forward. */
int ident_forward_sim_near(void *ctx, const sim_machine *ctl, const sim_machine *act, double *dev, dyn_err *err);

/* Piece and tool path of the controller machine, built once, read-only and
 * shared by all threads. */
typedef struct ident_sim_ctx ident_sim_ctx;
int ident_sim_ctx_create(const sim_machine *ctl, ident_sim_ctx **out, dyn_err *err);
const sim_piece *ident_sim_ctx_piece(const ident_sim_ctx *c);
void ident_sim_ctx_free(ident_sim_ctx **c);

typedef void (*ident_progress_fn)(void *ctx, const char *stage, int evals);

typedef struct ident_model_opts {
  int zones;                  /* 1: one residual per zone mean instead of per point */
  int threads;                /* OpenMP threads of the Jacobian, 0 = default */
  ident_forward_fn forward;   /* NULL: ident_forward_sim with forward_ctx built from the machine */
  void *forward_ctx;
  ident_progress_fn progress; /* called after each residual or Jacobian (serial), may be NULL */
  void *progress_ctx;
  double kv_level_prior;      /* 1 sigma of the common-Kv prior (relative), 0 = IDENT_PRIOR_KV_COMMON */
  double kv_commanded[SIM_NAXES]; /* commanded relative Kv change per axis (MD32200 / case Kv - 1, 0 = the
                                 case's): each kv prior is centred on its axis' value, the level prior on
                                 their mean over its axes */
} ident_model_opts;

void ident_model_opts_init(ident_model_opts *o);

typedef struct ident_model ident_model; /* opaque */

/* A model of machine m (the nominal: the controller's view and p = 0), the
 * unknowns s (copied), the measurement meas (deviations and present mask,
 * copied) on the plan pc (zones). sigma > 0 is set later
 * (ident_model_set_sigma; starts at 1 um). Returns DYN_OK, DYN_EINVAL (sizes,
 * no present point, a zone without points with zones = 1), DYN_ENOMEM, or an
 * error of building the piece and tool path. */
int ident_model_create(const sim_machine *m, const ident_set *s, const sim_piece *pc, const sim_meas *meas,
                       const ident_model_opts *o, ident_model **out, dyn_err *err);
void ident_model_free(ident_model **mod);

/* Sizes: unknowns n, data residuals m (present points or zones). A new
 * sigma keeps the cached residual and Jacobian (they are kept before
 * whitening): no simulation is repeated for it. */
int ident_model_n(const ident_model *mod);
const sim_machine *ident_model_nominal(const ident_model *mod);
const ident_set *ident_model_set(const ident_model *mod);
int ident_model_m(const ident_model *mod);
void ident_model_set_sigma(ident_model *mod, double sigma);
double ident_model_sigma(const ident_model *mod);

/* Data residuals r (m) at p: (dev_model - dev_meas) / sigma per present point,
 * or (zone mean model - zone mean measured) / (sigma / sqrt(n_z)) per zone.
 * An ident_residual_fn (mod is the user pointer). Returns 0 or nonzero when
 * the simulation fails at p (error kept, ident_model_last_error). */
int ident_model_residual(void *mod, const double *p, double *r);
/* The data Jacobian (m x n) by forward differences, one simulation per
 * column in parallel, each with its own machine copy (deterministic). */
int ident_model_jacobian(void *mod, const double *p, double *J);
/* A kv unknown takes part in the common-Kv prior when its Jacobian column at
 * the start is at least this fraction of the largest kv column: the axes the
 * piece sees. An axis it does not see (Z on the S piece) would otherwise
 * absorb the prior on the mean and leave the common level free. */
#define IDENT_COMMON_SEEN 0.1

/* Chooses the kv unknowns of the common-Kv prior from the Jacobian at p0
 * (one Jacobian evaluation, which the first solver step then reuses).
 * Called by ident_solve before solving; until then all kv take part. */
int ident_model_fix_common(ident_model *mod, const double *p0, dyn_err *err);

/* Number of coupled prior rows (0 or 1): the common-Kv prior, when two or
 * more kv unknowns are identified. */
int ident_model_ncoupled(const ident_model *mod);

/* The centre of unknown j's own prior (p units): the commanded change of a
 * kv (ident_model_opts.kv_commanded), 0 for every other unknown. */
double ident_model_prior_center(const ident_model *mod, int j);

/* The common-Kv prior: returns its width (relative, 1 sigma); in (out, n,
 * may be NULL): 1 for the kv unknowns in it (none when fewer than two);
 * *center (may be NULL): its centre, the mean commanded change over them. */
double ident_model_kv_level(const ident_model *mod, unsigned char *in, double *center);

/* The data residuals with the coupled prior rows appended: m + ncoupled
 * residuals, the last (mean kv change - centre) / level width. These go
 * to Ipopt's MAP objective, whose own priors are the diagonal ones. */
int ident_model_residual_coupled(void *mod, const double *p, double *r);
int ident_model_jacobian_coupled(void *mod, const double *p, double *J);

/* All priors appended: m + ncoupled + n residuals, the last n
 * (p_j - centre_j) / prior_j (ident_model_prior_center). */
int ident_model_residual_prior(void *mod, const double *p, double *r);
int ident_model_jacobian_prior(void *mod, const double *p, double *J);
/* Forward-model evaluations so far (simulations, one per residual vector). */
long ident_model_evals(const ident_model *mod);
const dyn_err *ident_model_last_error(const ident_model *mod);

/* The lack-of-fit test of the misfits at p (the cached residual when p is
 * its point): per residual the noise sigma noise (points) or noise /
 * sqrt(n_z) (zone means), the discrepancy added in quadrature to each, dof
 * = m - fitted (ce_fit_test_run). Returns DYN_OK, a simulation's status, or
 * DYN_EINVAL. */
int ident_model_fit_test(ident_model *mod, const double *p, double noise, double discrepancy, double fitted,
                         double alpha, ce_fit_test *t, dyn_err *err);

/* The whitened misfit columns J (m x cand->n, row-major) of other unknowns
 * cand at the model's nominal (cand's p = 0, forward differences with
 * their fd_step), in parallel as the Jacobian (deterministic); costs
 * cand->n + 1 simulations. Returns DYN_OK or a simulation's status. */
int ident_model_other_columns(ident_model *mod, const ident_set *cand, double *J, dyn_err *err);

/* Restricts the model to the unknowns with keep[j] != 0 (in their order),
 * the others held at p = 0, their nominal value: afterwards the model's
 * set, n and every vector are those of the kept unknowns. The cached
 * residual and Jacobian stay valid where the held entries of their point
 * are 0 (no simulation is repeated). Returns DYN_OK, or DYN_EINVAL when no
 * unknown is kept. */
int ident_model_restrict(ident_model *mod, const unsigned char *keep, dyn_err *err);

/* ---- screening (ident/ident_screen.c) ----------------------------------- */

/* An unknown is held at its nominal value before the solve when its
 * posterior std at the start, in the linearised problem with every prior,
 * exceeds IDENT_SCREEN_RATIO times its prior: the piece tells almost
 * nothing about it (docs/identify.md sec. 7a). Far above the identifiable
 * rule's 0.5, so that an unknown that would be flagged identifiable is never
 * held, except through non-linearity between the start and the solution;
 * 0.99 rather than 0.9 because several unknowns held together shift the
 * free ones they are correlated with (by up to 0.6 std at 0.9 on the blind
 * case, within 0.1 std at 0.99). */
#define IDENT_SCREEN_RATIO 0.99

/* Ceres stops (converged) when a successful step lowers the cost 1/2 |r|^2
 * (whitened, priors included) by less than this: the minimum is then
 * within about sqrt(2 x 1e-3) = 0.045 posterior standard deviations, far
 * below what the result reports, and further steps only chase the
 * finite-difference noise (docs/identify.md, "When the solve stops"). */
#define IDENT_COST_CHANGE_STOP 1e-3

enum { IDENT_HELD_NO = 0, IDENT_HELD_NO_EFFECT, IDENT_HELD_COLLINEAR };

typedef struct ident_hold {
  int reason;        /* IDENT_HELD_*: NO_EFFECT when even with every other unknown known its std
                        would exceed the ratio (a zero or tiny column); COLLINEAR when only
                        the others make it so (its column is nearly a combination of theirs) */
  int partner;       /* COLLINEAR: the unknown most correlated with it when it was held, else -1 */
  double corr;       /* that correlation at the start */
  double std_ratio;  /* its posterior std / prior at the start when it was held */
  double best_ratio; /* 1 / sqrt(1 + |J_j prior_j|^2): the ratio with every other unknown known */
} ident_hold;

/* Screens the n unknowns with the whitened Jacobian J (m x n, row-major; data
 * rows and coupled prior rows) and the priors (n, in p units): holds the
 * unknown of largest scaled posterior variance above ratio^2, recomputes,
 * and repeats until none is above. keep (out, n): 1 kept, 0 held; why (out,
 * n): the reason of each held unknown (reason IDENT_HELD_NO for the kept).
 * Deterministic. Returns DYN_OK, DYN_EINVAL, DYN_ENOMEM or DYN_EINTERNAL. */
int ident_screen(int n, int m, const double *J, const double *prior, double ratio, unsigned char *keep,
                 ident_hold *why, dyn_err *err);

/* ---- the identification (ident/identify.c) ------------------------------ */

enum { IDENT_SOLVER_CERES = 0, IDENT_SOLVER_IPOPT };

/* Where an identification is, after every solver iteration. */
typedef struct ident_progress_info {
  const char *phase;          /* "solve from the nominal", "solve from the CE start",
                                 "solve with the estimated sigma" */
  int iteration;              /* of this solve (0: its start) */
  int max_iterations;         /* of this solve */
  double cost;                /* 1/2 |r|^2 with priors (Ceres) or the MAP objective (Ipopt) */
  double elapsed_s;           /* since ident_solve began */
  double time_limit_s;        /* the limit, 0 = none */
  long simulations;           /* so far */
  int solves_left;            /* solves still to come after this one (at most) */
} ident_progress_info;

typedef void (*ident_iteration_fn)(void *user, const ident_progress_info *p);

typedef struct ident_opts {
  int solver;                 /* IDENT_SOLVER_CERES (default) or IDENT_SOLVER_IPOPT */
  double noise;               /* m, > 0: the measurement sigma; 0 (default): estimated (docs sec. 3) */
  double noise_floor;         /* m, floor of the estimate (default 0.1 um) */
  const double *start;        /* a second start (n, p units, e.g. ident_ce_start), NULL: nominal only */
  int max_iterations;         /* per solve (default 50) */
  double identifiable_ratio;  /* identifiable: posterior std < ratio * prior (default 0.5) */
  int no_screen;              /* 1: iterate on every unknown (no screening) */
  double time_limit_s;        /* > 0: stop at the best point after this many seconds of wall time
                                 (DYN_ENOCONV, solver_status "TIME_LIMIT"); 0 (default): none */
  ident_iteration_fn on_iteration; /* NULL or called after every solver iteration */
  void *on_iteration_user;
  double screen_ratio;        /* held when the start's std > ratio * prior (default IDENT_SCREEN_RATIO) */
  /* the lack-of-fit test (docs/identify.md sec. 8a): the noise it tests against is noise when given, else
   * fit_noise (the CMM's repeatability; 0 = CE_FIT_NOISE_DEFAULT); the model discrepancy (m, >= 0,
   * default CE_FIT_DISCREPANCY_DEFAULT); the significance level (default CE_FIT_ALPHA) */
  double fit_noise;
  double fit_discrepancy;
  double fit_alpha;
  int no_suspects;            /* 1: when flagged, do not look for the unknowns outside the set that explain it */
} ident_opts;

void ident_opts_init(ident_opts *o);

typedef struct ident_estimate {
  double p;                   /* the dimensionless unknown */
  double value, std;          /* edge units */
  double p_std;               /* posterior std of p */
  int undetermined;           /* the data alone leave it undetermined (covariance null space) */
  int identifiable;           /* !undetermined, !prior_dominated and p_std < identifiable_ratio * prior */
  int at_bound;               /* -1 lower, +1 upper, 0 inside */
  int std_profile;            /* std widened by the profile check (a planner limit whose objective rises
                                 less toward its nominal than the linearised std says; docs/identify.md
                                 sec. 6a) */
  double prior_std_ratio;     /* posterior std / its std under the priors alone (ident_prior_std) */
  double level_slope;         /* a kv of the level: how its relative change moves with the level */
  int prior_dominated;        /* held, or ident_prior_dominated: "determined_by": "prior" */
  int in_kv_level;            /* a kv unknown in the common-Kv prior */
  ident_hold held;            /* held.reason != IDENT_HELD_NO: held at the nominal by the screening (p = 0,
                                 std = prior, not identifiable, uncorrelated) */
} ident_estimate;

/* An unknown outside the identified set whose effect best explains the
 * residual of a flagged fit. */
#define IDENT_MAX_SUSPECTS 3
typedef struct ident_suspect {
  char label[64];             /* "B.kv", "kinematics.b_offset_x_mm" */
  double explains;            /* share of the residual sum of squares its column, orthogonal to the
                                 identified ones, would remove */
} ident_suspect;

typedef struct ident_result {
  int n;
  int nheld;                  /* unknowns held by the screening */
  ident_estimate est[IDENT_MAX_UNKNOWNS];
  double *corr;               /* n x n correlation of the posterior */
  double *cov;                /* n x n posterior covariance of p */
  int converged;
  int status;                 /* IDENT_LSQ_* termination or IDENT_NLP_* status of the kept solve */
  char status_text[320];      /* "our status name: the solver's text" */
  int solver_code;            /* dyn_status of the kept solve: DYN_OK (converged), DYN_ENOCONV (iteration
                                 limit: the best point found), DYN_ESOLVER (failure), DYN_EINVAL
                                 (Ipopt: ill-posed problem); the CLI's exit code when not converged */
  char solver_status[40];     /* the solver's own status name: Ceres' TerminationType ("NO_CONVERGENCE")
                                 or Ipopt's ApplicationReturnStatus ("Restoration_Failed") */
  char hint[240];             /* what to do about it (ident_lsq_hint / ident_nlp_hint); "" when converged */
  int iterations;             /* of the kept start, all its solves */
  int profile_iterations;     /* of the profile checks' solves (docs/identify.md sec. 6a) */
  int nstarts;                /* starts tried */
  int start_kept;             /* 0 nominal, 1 CE */
  double rms_um;              /* RMS of the data residuals (dev_model - dev_meas), um */
  double sigma;               /* m, sigma used for whitening at the end */
  int sigma_estimated;
  double effective_unknowns;  /* tr((J'J + P)^-1 J'J), the unknowns the data fit (at the final sigma); an
                                 estimated sigma is the misfit's RMS x sqrt(m / (m - p_eff)) with the
                                 p_eff of the first solve */
  double cost;                /* 1/2 |r|^2 with priors at the solution */
  double kv_level_prior;      /* the common-Kv prior: width (relative, 1 sigma) and centre; */
  double kv_level_center;     /* its unknowns are those with est[j].in_kv_level */
  ce_fit_test fit;            /* the lack-of-fit test at the solution (docs/identify.md sec. 8a) */
  double std_inflation;       /* >= 1: the factor on every std after a flagged fit, else 1 */
  int nsuspects;              /* flagged: the unknowns outside the set that best explain the residual */
  ident_suspect suspect[IDENT_MAX_SUSPECTS];
  long evals;                 /* simulations run */
  int time_limited;           /* 1: stopped by o->time_limit_s */
  double wall_time_s;
} ident_result;

/* Identifies the unknowns of mod from its measurement (docs/identify.md).
 * r is filled (free with ident_result_free, also after failure). o NULL:
 * defaults. Returns DYN_OK (also when the solver did not converge:
 * r->converged says so, r->solver_code, solver_status and hint say how),
 * DYN_EINVAL, DYN_ENOMEM, or DYN_ESOLVER when no start could be evaluated
 * (the message names the simulation error). */
/* The CE start (docs/identify.md sec. 7): ce_evaluate on the sensitivity
 * tables t of the nominal machine and the measurement meas on plan pc; the
 * best model's parameter changes mapped onto the unknowns of s (p0, n
 * entries, others 0), clamped into the bounds. *found (out) is 0 when no
 * cause of the best model is among the unknowns (p0 is then all 0).
 * Returns DYN_OK or the error of the evaluation. */
int ident_ce_start(const ident_set *s, const sim_piece *pc, const sim_sens_table *t, const sim_meas *meas,
                   double *p0, int *found, dyn_err *err);

/* Before the solve, unless o->no_screen, the unknowns are screened at p = 0
 * (ident_screen on the Jacobian that ident_model_fix_common computes) and
 * the model is restricted to the kept ones (ident_model_restrict: after
 * the call the model holds only those); r covers every unknown of the set
 * the model was created with, the held ones with est[j].held set. */
int ident_solve(ident_model *mod, const ident_opts *o, ident_result *r, dyn_err *err);
void ident_result_free(ident_result *r);

/* ---- set by the data or by the prior (ident/ident_prior.c) --------------- */

/* An estimate, or a combination c' p of estimates (the common Kv level, a
 * Kv ratio), is "determined by the prior" when
 *   - the data shrink its std by less than half: posterior std > 0.5 x its
 *     std under the priors alone (for one unknown with its own prior this is
 *     the identifiable rule: std > 0.5 x prior), or
 *   - it is a relative Kv quantity (a kv of the common-Kv level, a Kv ratio),
 *     the level is determined by the prior (first rule), and the quantity
 *     moves with the level by at least half as much as the level itself:
 *     |slope| >= 0.5, slope = Cov(q, L) / Var(L) in the posterior (L the
 *     level, q the relative change). The absolute Kv of the axes the piece
 *     sees move one for one with the level (slope about 1) and so rest on
 *     its prior; their ratios hardly move with it (slope about the Kv
 *     deviation, because the piece sees lag differences, 1/Kv_i - 1/Kv_j).
 * docs/identify.md, "Set by the data or by the prior". */
#define IDENT_PRIOR_STD_RATIO 0.5
#define IDENT_LEVEL_SLOPE 0.5

/* The std of c' p under the priors alone (the diagonal priors and the
 * common-Kv row of r: kv_level_prior, est[].in_kv_level); c: n weights. */
double ident_prior_std(const ident_set *s, const ident_result *r, const double *c);

/* 1 when r has a common-Kv prior and the level (the mean of its unknowns)
 * is determined by the prior (first rule above). */
int ident_level_prior_dominated(const ident_set *s, const ident_result *r);

/* The posterior regression slope Cov(c' p, L) / Var(L) of c' p on the
 * level L; 0 without a level prior. */
double ident_level_slope(const ident_set *s, const ident_result *r, const double *c);

/* 1 when c' p is determined by the prior (the rules above; relative_kv: c
 * is a relative Kv quantity, to which the second applies); its posterior
 * std over its prior-only std and its level slope into the out values. */
int ident_prior_dominated(const ident_set *s, const ident_result *r, const double *c, int relative_kv,
                          double *std_ratio, double *level_slope);

/* Two free unknowns whose posterior correlation is at least this, in
 * magnitude, are confounded: the piece tells only a combination of them. */
#define IDENT_CONFOUNDED_CORR 0.95

typedef struct ident_confounded {
  int a, b;                   /* the unknowns (a < b) */
  double corr;                /* their posterior correlation */
  int sign;                   /* the combination the data tell: change_a + sign x change_b (sign = -sign(corr)) */
  int same_unit;              /* 1: both in the same edge unit, so value and std below are meaningful */
  double value, std;          /* that combination of the changes from the nominal, edge units, and its std */
} ident_confounded;

/* The confounded pairs of r (neither held), at most max, the strongest
 * first; returns their number. */
int ident_confounded_pairs(const ident_set *s, const ident_result *r, ident_confounded *out, int max);

/* Sets est[j].prior_std_ratio, level_slope and prior_dominated from r->cov
 * (held unknowns: dominated) and clears identifiable where the prior
 * dominates. ident_solve calls it; a result read back from a file too. */
void ident_result_shares(const ident_set *s, ident_result *r);

#ifdef __cplusplus
}
#endif

#endif
