/* Driver of the servo simulation: fine interpolation, one independent run
 * per axis (OpenMP over the axes), divergence checks, outputs. */
#include "dynacc/sim/servo/servo.h"

#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "servo_impl.h"
#include "dynacc/sim/planning/fineipo.h"

#define KV_EDGE (1000.0 / 60.0) /* 1 (m/min)/mm in 1/s */

void sim_servo_opts_init(sim_servo_opts *o) {
  memset(o, 0, sizeof *o);
  o->integrator = SIM_SERVO_FAST;
  o->axis_mask = (1u << SIM_NAXES) - 1;
  o->event_tol = SIM_SERVO_EVENT_TOL_DEFAULT;
  o->cv_rtol = SIM_SERVO_CV_RTOL_DEFAULT;
  o->cv_max_steps = SIM_SERVO_CV_MAX_STEPS_DEFAULT;
  o->cv_atol = SIM_SERVO_CV_ATOL_DEFAULT;
  o->diverge_factor = SIM_SERVO_DIVERGE_FACTOR_DEFAULT;
  o->diverge_abs_lin = SIM_SERVO_DIVERGE_ABS_LIN_DEFAULT;
  o->diverge_abs_rot = SIM_SERVO_DIVERGE_ABS_ROT_DEFAULT;
  o->osc_reversals = SIM_SERVO_OSC_REVERSALS_DEFAULT;
  o->osc_window = SIM_SERVO_OSC_WINDOW_DEFAULT;
}

/* The parameter most likely at fault when an axis diverges, judged from the
 * speed loop's crossover on the total reflected inertia (wc = kvp / J) and on
 * the motor alone (the part above the mechanical resonance). */
static void blame(const sim_axis *a, const srv_plant *p, const sim_controller *ctl, char *buf, size_t len) {
  double J = 0;
  double refl[3] = {1.0, p->rotary ? a->gear_ratio : p->motor_per_load, p->motor_per_load};
  for (int b = 0; b < p->nbody; b++) J += p->inertia[b] / (refl[b] * refl[b]);
  double kvp = sim_axis_kvp_eff(a), ti = sim_axis_ti_eff(a);
  double wc = kvp / J, wm = kvp / p->inertia[0];
  double lag = ctl->speedctrl_cycle * 1.5 + a->t_current;
  if (a->kv > wc / 4)
    snprintf(buf, len, "Kv %.3g (m/min)/mm too high for the velocity loop (speed-loop crossover ~%.0f rad/s)?",
             a->kv / KV_EDGE, wc);
  else if (wm * lag > 1.0)
    snprintf(buf, len, "kvp %.3g N m s/rad too high for the speed-control cycle and current loop (%.3g ms lag)?",
             kvp, lag * 1e3);
  else if (ti * wc < 2.0)
    snprintf(buf, len, "ti %.3g ms too short for kvp %.3g N m s/rad?", ti * 1e3, kvp);
  else
    snprintf(buf, len, "Kv %.3g (m/min)/mm or kvp %.3g N m s/rad against the mechanical resonance?",
             a->kv / KV_EDGE, kvp);
}

typedef struct axis_job {
  const sim_machine *m;
  const sim_servo_opts *o;
  sim_traj *act;          /* holds the fine setpoints until this axis' column is overwritten */
  const double *s;        /* this axis' setpoints, act->n of them (stride 1) */
  const double *load;     /* this axis' load disturbance per position cycle (stride SIM_NAXES), NULL: none */
  int axis;
  sim_servo_diag diag;
  dyn_err err;
  int rc;
} axis_job;

/* x - x is 0 for a finite value and NaN for inf or NaN: one test for all. */
static int finite_state(const double *x, int n) {
  double z = 0;
  for (int i = 0; i < n; i++) z += x[i] - x[i];
  return z == 0;
}

/* Reversals of the saturated torque command: the last osc_reversals times. */
typedef struct osc_track {
  int last;                 /* sign of the last saturated command, 0 before any */
  int count;
  double t[SRV_OSC_MAX];
} osc_track;

/* Records a saturated command of sign sg at time t; 1 when the reversals are
 * too dense (limit cycle). */
static int osc_reversal(osc_track *o, int sg, double t, int nrev, double window) {
  if (o->last != 0 && sg != o->last) {
    o->t[o->count % nrev] = t;
    o->count++;
    if (o->count >= nrev && t - o->t[o->count % nrev] < window) return 1;
  }
  o->last = sg;
  return 0;
}

/* The likely cause of a failure at time t: a load disturbance that the
 * torque limit cannot hold (its largest |value| so far reflected to the
 * motor, |d| / m, at or above torque_max), else blame's parameter. */
static void blame_job(const axis_job *j, const srv_plant *p, double t, char *buf, size_t len) {
  const sim_axis *a = &j->m->axis[j->axis];
  if (j->load) {
    long last = lround(t / j->m->ctl.posctrl_cycle), n = j->act->n;
    double dmax = 0;
    for (long k = 0; k <= last && k < n; k++) dmax = fmax(dmax, fabs(j->load[k * SIM_NAXES]));
    if (dmax / p->motor_per_load >= a->torque_max) {
      int rot = sim_axis_is_rotary(j->axis);
      snprintf(buf, len, "load disturbance up to %.4g %s, beyond the %.4g %s that torque_max %.3g N m holds?", dmax,
               rot ? "N m" : "N", a->torque_max * p->motor_per_load, rot ? "N m" : "N", a->torque_max);
      return;
    }
  }
  blame(a, p, &j->m->ctl, buf, len);
}

static int oscillating(axis_job *j, const srv_plant *p, double t) {
  const sim_axis *a = &j->m->axis[j->axis];
  char why[256];
  blame_job(j, p, t, why, sizeof why);
  int rot = sim_axis_is_rotary(j->axis);
  return dyn_err_set(&j->err, DYN_EUNSTABLE,
                     "axis %s: oscillating (torque command reversing between +-%.3g N m %d times within %.3g s, "
                     "following error up to %.3g %s, at t=%.4g s); %s",
                     sim_axis_names[j->axis], a->torque_max, j->o->osc_reversals, j->o->osc_window,
                     j->diag.max_follow_err * (rot ? 180.0 / M_PI : 1e3), rot ? "deg" : "mm", t, why);
}

static int diverged(axis_job *j, const srv_plant *p, double t, double e) {
  char why[256];
  blame_job(j, p, t, why, sizeof why);
  int rot = sim_axis_is_rotary(j->axis);
  double shown = isfinite(e) ? e * (rot ? 180.0 / M_PI : 1e3) : e;
  return dyn_err_set(&j->err, DYN_EUNSTABLE, "axis %s: diverging (following error %.3g %s at t=%.4g s); %s",
                     sim_axis_names[j->axis], shown, rot ? "deg" : "mm", t, why);
}

/* Advances the plant by one speed-controller step with either integrator,
 * torque command u and load disturbance d held. */
static int plant_step(axis_job *j, srv_plant *p, srv_cv *cv, double *x, int *region, double u, double d) {
  double h = j->m->ctl.speedctrl_cycle;
  if (cv) return srv_cv_step(cv, x, region, u, d, h, &j->diag.mode_switches, &j->err);
  return srv_fast_step(p, x, region, u, d, h, j->o->event_tol, &j->diag.mode_switches, &j->err);
}

/* The largest following error an axis that follows setpoints of speed up
 * to vmax may show before it counts as diverging. */
static double diverge_bound(const axis_job *j, const sim_axis *a, double vmax, double abs_b) {
  return j->o->diverge_factor * (vmax / a->kv + a->backlash + a->backlash_comp) + abs_b;
}

/* Position cycle by position cycle; a cycle is one combined map (cy, fast
 * path) when that is exact, else speed sample by speed sample. ld: the
 * axis' load disturbance (stride SIM_NAXES), NULL without (run_loop makes a
 * copy for each, so that the loop without one does what it did before the
 * disturbance existed). */
static inline __attribute__((always_inline)) int run_loop_body(axis_job *j, srv_plant *p, srv_ctrl *c, srv_cv *cv,
                                                               srv_cycle *cy, double *x, int *region,
                                                               const double *ld) {
  const sim_axis *a = &j->m->axis[j->axis];
  const double *s = j->s;
  int n = j->act->n, ax = j->axis;
  double abs_b = sim_axis_is_rotary(ax) ? j->o->diverge_abs_rot : j->o->diverge_abs_lin;
  double dmax = 0, bound = diverge_bound(j, a, 0.0, abs_b);
  osc_track osc = {0, 0, {0}};
  for (int k = 0; k < n; k++) {
    if (!finite_state(x, p->n)) return diverged(j, p, k * c->Tp, NAN);
    j->act->q[k * SIM_NAXES + ax] = srv_load_pos(p, x);
    if (k == n - 1) break;
    /* the largest setpoint speed so far, max |ds| / Tp (division is monotonic: the
     * same bits as the largest |ds / Tp|); the bound changes only with it */
    double d = fabs(s[k + 1] - s[k]);
    if (d > dmax) {
      dmax = d;
      bound = diverge_bound(j, a, dmax / c->Tp, abs_b);
    }
    double e = srv_ctrl_position(c, s, 1, n, k, srv_meas_pos(p, x));
    if (fabs(e) > j->diag.max_follow_err) j->diag.max_follow_err = fabs(e);
    if (!(fabs(e) <= bound)) return diverged(j, p, k * c->Tp, e);
    double dk = ld ? ld[(size_t)k * SIM_NAXES] : 0.0; /* held over position cycle k */
    if (cy && srv_cycle_try(cy, p, c, k, x, dk, region, &j->diag.max_torque)) {
      j->diag.steps += c->kps;
      j->diag.combined_cycles++;
      continue;
    }
    for (int i = 0; i < c->kps; i++) {
      long js = (long)k * c->kps + i;
      int sat;
      double u = srv_ctrl_speed(c, srv_ctrl_speed_setpoint(c, js), x[1], &sat);
      j->diag.saturated_samples += sat;
      if (sat && osc_reversal(&osc, u > 0 ? 1 : -1, js * c->Ts, j->o->osc_reversals, j->o->osc_window))
        return oscillating(j, p, js * c->Ts);
      if (fabs(u) > j->diag.max_torque) j->diag.max_torque = fabs(u);
      int rc = plant_step(j, p, cv, x, region, u, dk);
      if (rc) return rc;
      j->diag.steps++;
    }
  }
  return DYN_OK;
}

static int run_loop(axis_job *j, srv_plant *p, srv_ctrl *c, srv_cv *cv, srv_cycle *cy, double *x, int *region) {
  if (j->load) return run_loop_body(j, p, c, cv, cy, x, region, j->load);
  return run_loop_body(j, p, c, cv, cy, x, region, NULL);
}

/* What an axis builds from its parameters alone: the plant with its cached
 * mode maps and the combined cycle maps. Kept in a sim_servo_cache from one
 * call to the next (the passes of one run) while the axis and the
 * controller are the same bytes and the load disturbance is an input of
 * both calls or of neither (the plant's nd); everything in it is a function
 * of these (the cycle maps' references decide only whether a check runs,
 * never its outcome), so a kept slot gives the same bits as a fresh one. */
typedef struct servo_slot {
  int valid, have_cy;
  sim_axis a;
  sim_controller ctl;
  srv_plant p;
  srv_cycle cy;
} servo_slot;

struct sim_servo_cache {
  servo_slot ax[SIM_NAXES];
};

static void slot_drop(servo_slot *s) {
  if (s->have_cy) srv_cycle_free(&s->cy);
  if (s->valid) srv_plant_free(&s->p);
  s->valid = s->have_cy = 0;
}

int sim_servo_cache_create(sim_servo_cache **c, dyn_err *err) {
  if (!c) return dyn_err_set(err, DYN_EINVAL, "servo: cache pointer must not be NULL");
  *c = calloc(1, sizeof **c);
  if (!*c) return dyn_err_set(err, DYN_ENOMEM, "servo: out of memory for the map cache");
  return DYN_OK;
}

void sim_servo_cache_free(sim_servo_cache **c) {
  if (!c || !*c) return;
  for (int ax = 0; ax < SIM_NAXES; ax++) slot_drop(&(*c)->ax[ax]);
  free(*c);
  *c = NULL;
}

/* The slot of axis j: the cache's when it holds the same axis and
 * controller (bytes compared, copied with memcpy) with the same
 * disturbance input, else built anew. */
static int slot_get(axis_job *j, servo_slot *sl) {
  const sim_axis *a = &j->m->axis[j->axis];
  const sim_controller *ctl = &j->m->ctl;
  int nd = j->load != NULL;
  if (sl->valid && (memcmp(&sl->a, a, sizeof *a) || memcmp(&sl->ctl, ctl, sizeof *ctl) || sl->p.nd != nd))
    slot_drop(sl);
  if (sl->valid) return DYN_OK;
  int rc = srv_plant_init(&sl->p, a, j->axis, ctl->speedctrl_cycle, nd, &j->err);
  if (rc) return rc;
  sl->valid = 1;
  memcpy(&sl->a, a, sizeof *a);
  memcpy(&sl->ctl, ctl, sizeof *ctl);
  return DYN_OK;
}

static int run_axis(axis_job *j) {
  const sim_axis *a = &j->m->axis[j->axis];
  const double *s = j->s;
  servo_slot local = {0}, *sl = j->o->cache ? &j->o->cache->ax[j->axis] : &local;
  srv_ctrl c;
  srv_cv *cv = NULL;
  double x[SRV_NMAX];
  int region[SRV_NELEM];
  int rc = slot_get(j, sl);
  if (rc) return rc;
  srv_plant *p = &sl->p;
  int dir0 = srv_first_dir(s, 1, j->act->n);
  rc = srv_ctrl_init(&c, a, &j->m->ctl, p->motor_per_load, dir0, sim_axis_names[j->axis], &j->err);
  if (!rc) {
    srv_equilibrium(p, s[0], dir0, a->backlash_comp, x, region);
    if (j->o->integrator == SIM_SERVO_CVODES)
      rc = srv_cv_create(&cv, p, x, 0.0, j->o->cv_rtol, j->o->cv_atol, j->o->cv_max_steps, &j->err);
  }
  int use_cy = !rc && !cv && !j->o->substeps_only;
  if (use_cy && !sl->have_cy) {
    rc = srv_cycle_init(&sl->cy, p, &c, &j->err);
    sl->have_cy = !rc;
  }
  if (!rc) rc = run_loop(j, p, &c, cv, use_cy ? &sl->cy : NULL, x, region);
  srv_cv_free(&cv);
  if (sl == &local) slot_drop(&local);
  return rc;
}

static int check_inputs(const sim_machine *m, const sim_traj *cmd, const sim_servo_opts *o, dyn_err *err) {
  if (!m || !cmd || !cmd->q || !cmd->u)
    return dyn_err_set(err, DYN_EINVAL, "servo: machine and commands must not be NULL");
  if (cmd->n < 2) return dyn_err_set(err, DYN_EINVAL, "servo: %d commands (need at least 2)", cmd->n);
  for (long i = 0; i < (long)cmd->n * SIM_NAXES; i++)
    if (!isfinite(cmd->q[i]))
      return dyn_err_set(err, DYN_EINVAL, "servo: command %ld of axis %s is not finite", i / SIM_NAXES,
                         sim_axis_names[i % SIM_NAXES]);
  if (!(m->ctl.posctrl_cycle > 0) || !(m->ctl.speedctrl_cycle > 0))
    return dyn_err_set(err, DYN_EINVAL, "servo: controller cycles must be positive");
  if (o->integrator != SIM_SERVO_FAST && o->integrator != SIM_SERVO_CVODES)
    return dyn_err_set(err, DYN_EINVAL, "servo: unknown integrator %d", o->integrator);
  if (o->cv_max_steps < 1)
    return dyn_err_set(err, DYN_EINVAL, "servo: cv_max_steps %ld must be at least 1", o->cv_max_steps);
  if (!(o->event_tol > 0) || !(o->cv_rtol > 0) || !(o->cv_atol > 0) || !(o->diverge_factor > 0) ||
      !(o->osc_window > 0) || o->osc_reversals < 2 || o->osc_reversals > SRV_OSC_MAX)
    return dyn_err_set(err, DYN_EINVAL,
                       "servo: tolerances, divergence factor and oscillation window must be positive, "
                       "osc_reversals in 2 .. %d",
                       SRV_OSC_MAX);
  return DYN_OK;
}

/* The load disturbance: one value per position-control setpoint (n of
 * them, act->n) at the position-control cycle tp, all finite. */
static int check_load(const sim_traj *load, int n, double tp, dyn_err *err) {
  if (!load->q) return dyn_err_set(err, DYN_EINVAL, "servo: load.q must not be NULL");
  if (load->n != n)
    return dyn_err_set(err, DYN_EINVAL,
                       "servo: load.n %d must be the number of position-control setpoints, %d "
                       "((cmd.n - 1) * cmd.dt / posctrl_cycle + 1)",
                       load->n, n);
  if (!(fabs(load->dt - tp) <= 1e-9 * tp))
    return dyn_err_set(err, DYN_EINVAL, "servo: load.dt %g s must be the position-control cycle %g s", load->dt,
                       tp);
  for (long i = 0; i < (long)n * SIM_NAXES; i++)
    if (!isfinite(load->q[i]))
      return dyn_err_set(err, DYN_EINVAL, "servo: load.q of axis %s at position cycle %ld is not finite (%g)",
                         sim_axis_names[i % SIM_NAXES], i / SIM_NAXES, load->q[i]);
  return DYN_OK;
}

/* One axis: its setpoints copied out of act's column (which the run then
 * overwrites with the actual positions) into a scratch of act->n values. */
static int run_axis_column(axis_job *j) {
  int n = j->act->n;
  double *col = malloc(sizeof(double) * (size_t)n);
  if (!col) return dyn_err_set(&j->err, DYN_ENOMEM, "servo: axis %s: out of memory for %d setpoints",
                               sim_axis_names[j->axis], n);
  for (int k = 0; k < n; k++) col[k] = j->act->q[(size_t)k * SIM_NAXES + j->axis];
  j->s = col;
  int rc = run_axis(j);
  j->s = NULL;
  free(col);
  return rc;
}

/* Runs the simulated axes on act (the fine setpoints on entry, the actual
 * motion on return); on failure keeps the lowest failing axis. */
static int run_axes(const sim_machine *m, const sim_servo_opts *o, sim_traj *act, dyn_err *err) {
  axis_job jobs[SIM_NAXES];
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    jobs[ax] = (axis_job){.m = m, .o = o, .act = act, .axis = ax, .load = o->load ? o->load->q + ax : NULL};
    dyn_err_clear(&jobs[ax].err);
  }
  int nt = o->threads > 0 ? o->threads : omp_get_max_threads();
#pragma omp parallel for schedule(static, 1) num_threads(nt)
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    if (o->ideal || !(o->axis_mask & (1u << ax))) continue;
    jobs[ax].diag.simulated = 1;
    jobs[ax].rc = run_axis_column(&jobs[ax]);
  }
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    if (o->diag) o->diag[ax] = jobs[ax].diag;
    if (jobs[ax].rc) {
      if (err) *err = jobs[ax].err;
      return jobs[ax].rc;
    }
  }
  return DYN_OK;
}

int sim_servo_follow(const sim_machine *m, const sim_traj *cmd, const sim_servo_opts *opts, sim_traj *setpoint,
                     sim_traj *act, dyn_err *err) {
  sim_servo_opts def;
  if (!opts) {
    sim_servo_opts_init(&def);
    opts = &def;
  }
  if (setpoint) memset(setpoint, 0, sizeof *setpoint);
  if (!act) return dyn_err_set(err, DYN_EINVAL, "servo: act must not be NULL");
  memset(act, 0, sizeof *act);
  int rc = check_inputs(m, cmd, opts, err);
  if (rc) return rc;
  /* The fine setpoints are written straight into act (u and the axes not
   * simulated stay as they are); each simulated axis keeps a copy of its
   * own column while it overwrites it. */
  rc = sim_fine_interp(cmd, m->ctl.posctrl_cycle, act, err);
  if (!rc && opts->load) rc = check_load(opts->load, act->n, m->ctl.posctrl_cycle, err);
  if (!rc && setpoint) rc = sim_traj_copy(setpoint, act, err);
  if (!rc) rc = run_axes(m, opts, act, err);
  if (rc) {
    sim_traj_free(act);
    if (setpoint) sim_traj_free(setpoint);
  }
  return rc;
}
