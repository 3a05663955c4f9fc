/* Servo simulation of every axis: the sampled control cascade (position loop,
 * speed loop, current loop) driving the two-mass ball screw of a linear axis
 * or the three-inertia gear + worm drive of a rotary axis, with backlash and
 * friction. The equations, the sampling and the checks are in
 * docs/servo-model.md; this header is the manual of the entry point.
 *
 * The axes are independent single-input single-output systems. Each one is
 * piecewise linear (Coulomb friction is regularised linearly, backlash is a
 * dead zone), so between two speed-controller samples the plant is solved
 * exactly in each linear mode (SIM_SERVO_FAST); SIM_SERVO_CVODES integrates the
 * same equations with SUNDIALS CVODES as a reference. An external load
 * disturbance (sim_servo_opts.load: the cutting force's reaction on the
 * table) is one more input of the plant, held over each position cycle. */
#ifndef SIM_SERVO_H
#define SIM_SERVO_H

#include "dynacc/util/err.h"
#include "dynacc/sim/machine.h"
#include "dynacc/sim/planning/traj.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Integrators of the plant between controller samples. */
enum {
  SIM_SERVO_FAST = 0,  /* exact discretisation per linear mode, switching times located, whole
                        * position cycles by one combined map while nothing switches (default) */
  SIM_SERVO_CVODES = 1 /* CVODES BDF with root finding on the mode switches (reference, slow) */
};

/* What one axis did during a run (filled for every simulated axis). */
typedef struct sim_servo_diag {
  int simulated;          /* 1 if the axis was simulated, 0 if it was copied (ideal or masked out) */
  double max_follow_err;  /* max |position-loop error| over the run, m or rad */
  double max_torque;      /* max |motor torque command|, N m */
  long saturated_samples; /* speed-controller samples with the torque command at its limit */
  long mode_switches;     /* friction / backlash mode changes inside the plant */
  long steps;             /* plant steps (speed-controller samples) */
  long combined_cycles;   /* position cycles advanced by one combined map (fast path), the others
                           * were stepped speed sample by speed sample */
} sim_servo_diag;

/* Maps kept from one sim_servo_follow call to the next (sim_servo_cache_create):
 * the exact plant maps of every mode visited and the combined cycle maps,
 * per axis, reused while the axis' parameters and the controller cycles are
 * the same and the call has a load disturbance (sim_servo_opts.load) if the
 * previous one had (otherwise rebuilt: the plant with the disturbance input
 * has maps of its own; a caller that disturbs only some passes may pass an
 * all-zero load on the others to keep them). The passes of one run share
 * them. Results are bit-identical with and without a cache. Not for two
 * calls at once. */
typedef struct sim_servo_cache sim_servo_cache;

typedef struct sim_servo_opts {
  int ideal;              /* 1: act = setpoint exactly, no dynamics (default 0) */
  int integrator;         /* SIM_SERVO_FAST (default) or SIM_SERVO_CVODES */
  unsigned axis_mask;     /* bit i set: simulate axis i; others are copied ideal (default all) */
  int threads;            /* OpenMP threads over the axes, 0 = OpenMP default; results do not depend on it */
  int substeps_only;      /* fast path: 1 = never use the combined map of a position cycle, step every
                           * speed sample (for checks; same results to rounding; default 0) */
  double event_tol;       /* s, width of the bracket of a located mode switch (fast path; default 1e-12) */
  double cv_rtol;         /* CVODES relative tolerance (default 1e-11) */
  double cv_atol;         /* CVODES absolute tolerance of a load position, m or rad (default 1e-14);
                           * the other states get it scaled by their natural units */
  long cv_max_steps;      /* CVODES internal steps allowed per speed-control step (default 200000);
                           * more: DYN_ENOCONV "CV_TOO_MUCH_WORK" naming the axis, with a hint */
  double diverge_factor;  /* divergence bound: factor * (max setpoint speed / kv + backlash) ... (default 20) */
  double diverge_abs_lin; /* ... + this, m (default 5e-3) on linear axes */
  double diverge_abs_rot; /* ... + this, rad (default 0.05) on rotary axes */
  int osc_reversals;      /* limit-cycle bound: this many reversals of the torque command between its two
                           * limits ... (default 8) */
  double osc_window;      /* ... within this time, s, mean the axis oscillates (default 1) */
  sim_servo_diag *diag;   /* out, may be NULL: SIM_NAXES entries, filled by sim_servo_follow */
  sim_servo_cache *cache; /* may be NULL (default): maps kept across calls, see sim_servo_cache */
  const sim_traj *load;   /* external load disturbance, may be NULL (default: none, the results are those
                           * of a run without this field bit for bit). Else one sample per position-control
                           * setpoint: load->n = (cmd->n - 1) * (cmd->dt / posctrl_cycle) + 1 (setpoint's n),
                           * load->dt = posctrl_cycle, and load->q[i*SIM_NAXES + ax] the force (N, linear
                           * axes) or torque (N m, rotary axes) acting on axis ax's load (table / slide)
                           * during position cycle i: zero-order held from setpoint instant i to i+1 (the
                           * last sample is not used), positive = pushing the load in the +axis direction.
                           * load->u is not read. It acts on the load body of the plant, between the
                           * transmission's stiffness and the load's friction, and the cascade rejects it
                           * (docs/servo-model.md, "Load disturbance"); ideal and masked-out axes ignore it.
                           * Every value must be finite. */
} sim_servo_opts;

#define SIM_SERVO_EVENT_TOL_DEFAULT 1e-12
#define SIM_SERVO_CV_RTOL_DEFAULT 1e-11
#define SIM_SERVO_CV_ATOL_DEFAULT 1e-14
#define SIM_SERVO_CV_MAX_STEPS_DEFAULT 200000L
#define SIM_SERVO_DIVERGE_FACTOR_DEFAULT 20.0
#define SIM_SERVO_DIVERGE_ABS_LIN_DEFAULT 5e-3
#define SIM_SERVO_DIVERGE_ABS_ROT_DEFAULT 0.05
#define SIM_SERVO_OSC_REVERSALS_DEFAULT 8
#define SIM_SERVO_OSC_WINDOW_DEFAULT 1.0

/* Fills *opts with the defaults above (all axes, fast integrator, not ideal, no cache, no load). */
void sim_servo_opts_init(sim_servo_opts *opts);

/* An empty cache for opts->cache (DYN_EINVAL for NULL c, DYN_ENOMEM); free
 * it with sim_servo_cache_free (NULL-safe, sets *c to NULL) after the last
 * call that uses it. */
int sim_servo_cache_create(sim_servo_cache **c, dyn_err *err);
void sim_servo_cache_free(sim_servo_cache **c);

/* Simulates every axis of machine m following the commands cmd.
 *
 * cmd:      the interpolator's output: cmd->n >= 2 samples at the interpolation
 *           cycle cmd->dt (a whole multiple of m->ctl.posctrl_cycle), axis
 *           positions in m (X, Y, Z) and rad (A, B), path parameter u.
 * opts:     NULL means sim_servo_opts_init.
 * setpoint: out, may be NULL: the position controller's setpoints, i.e. cmd
 *           fine-interpolated (sim_fine_interp) to the position-control cycle;
 *           n = (cmd->n - 1) * (cmd->dt / posctrl_cycle) + 1 samples.
 * act:      out: the actual load positions (table position, table angle) at
 *           the same instants, whatever the position encoder; act->u = the
 *           setpoint's u.
 * setpoint and act are allocated here (sim_traj_free them); on error neither
 * is allocated (both are zeroed).
 *
 * Initial state: every axis at rest at the first command, in equilibrium (no
 * force in the transmission, integrators empty), backlash taken up in the
 * direction of the axis' first motion (positive if it never moves). A load
 * disturbance is not part of that equilibrium: a non-zero load->q at
 * sample 0 acts as a step at t = 0.
 *
 * Returns DYN_OK;
 *   DYN_EINVAL   NULL m/cmd/act, fewer than 2 commands, non-finite commands,
 *                cycles that are not whole multiples of each other,
 *                non-positive mechanical parameters of a simulated axis,
 *                a load disturbance with the wrong n or dt, NULL q or a
 *                non-finite value (the message names the field: load.n,
 *                load.dt, load.q);
 *   DYN_EUNSTABLE an axis diverged (following error beyond the bound of the
 *                options, or a non-finite state) or oscillates (the torque
 *                command bangs between its limits, osc_reversals reversals
 *                within osc_window: the limit cycle an unstable loop settles
 *                into under the torque limit): the message names the axis,
 *                the time, the error and the parameter that is likely at fault
 *                (or the load disturbance, when torque_max cannot hold it);
 *   DYN_ESOLVER  CVODES failed, or too many mode switches in one step;
 *   DYN_ENOMEM.
 * No output ever holds NaN. With several failing axes the lowest axis index
 * is reported, for any thread count. */
int sim_servo_follow(const sim_machine *m, const sim_traj *cmd, const sim_servo_opts *opts, sim_traj *setpoint,
                     sim_traj *act, dyn_err *err);

#ifdef __cplusplus
}
#endif

#endif
