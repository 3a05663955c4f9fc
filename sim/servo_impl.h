/* Internals of the servo simulation (sim/servo*.c), shared with the tests.
 *
 * Plant of one axis: bodies b = 0..nbody-1 with position x[2b] and speed
 * x[2b+1] (body 0 = motor, the last body = load), and the motor torque
 * x[n-1] (current-loop state). The torque command u is held over a step
 * (zero-order hold). In every mode the plant is affine:
 *     x' = A x + B u + c,
 * written as the augmented (n+2)x(n+2) matrix M acting on z = [x; u; 1]
 * (rows n and n+1 zero), so that z(t) = expm(M t) z(0).
 *
 * Switching elements: friction on a body (regions v < -fv, |v| <= fv, v > fv)
 * and transmissions (regions delta < -gap/2, gap, delta > gap/2). The mode is
 * one region (0, 1, 2) per element; an element that cannot switch (no
 * friction, no backlash) stays in its one region. */
#ifndef SIM_SERVO_IMPL_H
#define SIM_SERVO_IMPL_H

#include "dynacc/err.h"
#include "sim/machine.h"
#include "sim/servo.h"

#define SRV_NMAX 7                 /* states: rotary 3 bodies * 2 + torque */
#define SRV_ZMAX (SRV_NMAX + 2)    /* augmented with u and 1 */
#define SRV_NELEM 5                /* <= 3 friction + 2 transmissions */
#define SRV_OSC_MAX 64             /* largest osc_reversals */

typedef struct srv_fric {
  int body;
  double f;   /* Coulomb force / torque */
  double fv;  /* regularisation speed */
} srv_fric;

/* delta = a1 * x[2 b1] - x[2 b2]; force on b2: k (delta -+ gap/2) + c delta'
 * in contact, 0 in the gap; b1 feels -a1 times that force. */
typedef struct srv_trans {
  int b1, b2;
  double a1, k, c, half_gap;
} srv_trans;

typedef struct srv_plant {
  int n, nbody, rotary;
  double inertia[3], damping[3];
  double t_current;
  double motor_per_load;  /* motor rad per load unit: 2 pi / lead, or R_g R_w */
  int encoder;            /* SIM_ENC_LOAD / SIM_ENC_MOTOR */
  int nfric, ntrans, nelem;
  srv_fric fric[3];
  srv_trans trans[2];
  int can_switch[SRV_NELEM];
  int nmodes;             /* 3^nelem */
  double h_cache;         /* step of the cached maps */
  double *cache;          /* nmodes * n * (n+2): rows 0..n-1 of expm(M h_cache) */
  unsigned char *have;    /* nmodes flags */
} srv_plant;

/* Builds the plant of axis a (rotary or linear) and allocates the map cache
 * for steps of h. Checks the mechanical parameters (DYN_EINVAL, naming the
 * axis). */
int srv_plant_init(srv_plant *p, const sim_axis *a, int axis, double h, dyn_err *err);
void srv_plant_free(srv_plant *p);

int srv_mode_index(const srv_plant *p, const int *region);

/* Augmented matrix M (row-major, (n+2)x(n+2)) of the mode `region`. */
void srv_system(const srv_plant *p, const int *region, double *M);

/* Value of element e (a speed or a twist) and the bounds of its middle region. */
double srv_elem_value(const srv_plant *p, int e, const double *x);
void srv_elem_bounds(const srv_plant *p, int e, double *lo, double *hi);

/* Is x inside the closed region of element e? */
int srv_elem_inside(const srv_plant *p, int e, int region, const double *x);

/* Load position and measured position (load units) of state x. */
double srv_load_pos(const srv_plant *p, const double *x);
double srv_meas_pos(const srv_plant *p, const double *x);

/* Equilibrium at rest: load at `load_pos`... exactly: the measured position
 * minus dir*bc/2 equals s0 (so the controller sees no error), transmissions
 * at the contact edge in direction dir, no forces. */
void srv_equilibrium(const srv_plant *p, double s0, int dir, double bc, double *x, int *region);

/* E = expm(A t) for an n x n row-major matrix (n <= SRV_ZMAX), scaling and
 * squaring with the (6,6) Pade approximant. */
void srv_expm(const double *A, int n, double t, double *E);

/* Fast integrator: advances x (and the mode) by h with the torque command u
 * held. Counts mode switches in *nswitch. */
int srv_fast_step(srv_plant *p, double *x, int *region, double u, double h, double event_tol, long *nswitch,
                  dyn_err *err);

/* CVODES integrator of the same plant. */
typedef struct srv_cv srv_cv;
int srv_cv_create(srv_cv **cv, srv_plant *p, const double *x0, double t0, double rtol, double atol, dyn_err *err);
int srv_cv_step(srv_cv *cv, double *x, int *region, double u, double h, long *nswitch, dyn_err *err);
void srv_cv_free(srv_cv **cv);

/* ---- controller ------------------------------------------------------- */

typedef struct srv_ctrl {
  double kv, kvp, ti, tmax;   /* effective gains (vel_loop applied) */
  double Tp, Ts;
  int kps;                    /* speed samples per position sample */
  int delay;                  /* dead time in speed samples (rounded up) */
  double ffw, ffw_time, bc;
  double motor_per_load;
  double S;                   /* PI integral of the speed error, rad */
  int dir;                    /* current setpoint direction for backlash comp */
  int ring_n;                 /* ring of speed setpoints (motor rad/s) */
  double ring[512];           /* dead time / posctrl cycle <= 320 by the parameter ranges */
} srv_ctrl;

int srv_ctrl_init(srv_ctrl *c, const sim_axis *a, const sim_controller *ctl, double motor_per_load, int dir0,
                  const char *axis_name, dyn_err *err);

/* Position loop at position sample k of the n setpoints s[i*stride]: stores
 * the motor speed setpoint for its application time; returns the
 * position-loop error (load units). y is the measured position. */
double srv_ctrl_position(srv_ctrl *c, const double *s, int stride, int n, int k, double y);

/* Speed setpoint active at speed sample j (0 before the first one arrives). */
double srv_ctrl_speed_setpoint(const srv_ctrl *c, long j);

/* Speed PI at one sample: torque command, clamped to +-tmax with
 * conditional integration; *sat = 1 when clamped. */
double srv_ctrl_speed(srv_ctrl *c, double w_set, double w_meas, int *sat);

/* First direction of motion of the setpoints (+1 if they never move). */
int srv_first_dir(const double *s, int stride, int n);

#endif
