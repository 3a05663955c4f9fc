/* Internals of the servo simulation (sim/servo*.c), shared with the tests.
 *
 * Plant of one axis: bodies b = 0..nbody-1 with position x[2b] and speed
 * x[2b+1] (body 0 = motor, the last body = load), and the motor torque
 * x[n-1] (current-loop state). The torque command u is held over a step
 * (zero-order hold). In every mode the plant is affine:
 *     x' = A x + B u + c (+ E d),
 * written as the augmented w x w matrix M acting on z = [x; u; 1] (w = n+2,
 * rows n and n+1 zero), so that z(t) = expm(M t) z(0). A plant built with
 * the load disturbance (nd = 1: sim_servo_opts.load given) has one more held
 * input, the external force / torque d on the load body, E = e_v / m_load
 * (v the load's speed): z = [x; u; 1; d], w = n+3, row n+2 zero as well.
 * Without it (nd = 0) every matrix, map and operation is the one of the
 * plant without a disturbance.
 *
 * Switching elements: friction on a body (regions v < -fv, |v| <= fv, v > fv)
 * and transmissions (regions delta < -gap/2, gap, delta > gap/2). The mode is
 * one region (0, 1, 2) per element; an element that cannot switch (no
 * friction, no backlash) stays in its one region. */
#ifndef SIM_SERVO_IMPL_H
#define SIM_SERVO_IMPL_H

#include "dynacc/util/err.h"
#include "dynacc/sim/machine.h"
#include "dynacc/sim/servo/servo.h"

#define SRV_NMAX 7                 /* states: rotary 3 bodies * 2 + torque */
#define SRV_ZMAX (SRV_NMAX + 3)    /* augmented with u, 1 and the load disturbance d */
#define SRV_NELEM 5                /* <= 3 friction + 2 transmissions */
#define SRV_OSC_MAX 64             /* largest osc_reversals */
#define SRV_QUARTERS 3             /* inner scan points of a step with a switch */
#define SRV_QSLOTS 64              /* modes with cached scan-point maps and squaring levels */
#define SRV_TLEV_MAX 30            /* squaring levels kept per mode (||M h|| up to 2^29) */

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

/* The maps a mode needs when a step of it switches, kept for a few recently
 * switching modes (slot = mode index mod SRV_QSLOTS; filled by
 * sim/servo/servo_fast.c, the storage on the heap so that only the slots
 * used are touched). The scan maps and the levels of a slot may belong to
 * different modes (each is filled on its own first use). */
typedef struct srv_switch_slot {
  int scan_mode;          /* mode whose scan maps are in `scan`; -1 none yet */
  int levels_mode;        /* mode whose squaring levels are in `levels`; -1 none yet */
  int deepest;            /* deepest level j in `levels`; -1: more than SRV_TLEV_MAX, not used */
  double *scan;           /* SRV_QUARTERS maps to the scan points t_i = i h_cache / (SRV_QUARTERS + 1),
                           * i = 1..SRV_QUARTERS: rows 0..n-1 of expm(M t_i) (z(0) -> x(t_i)), n x w
                           * row-major, map i - 1 at scan + (i - 1) SRV_QMAP */
  double *levels;         /* the squaring levels expm(M h_cache 2^-j), j = 0..deepest: full w x w
                           * row-major matrices, level j at levels + j w^2 (room for SRV_TLEV_MAX + 1) */
} srv_switch_slot;

#define SRV_QMAP (SRV_NMAX * SRV_ZMAX) /* doubles per scan-point map in srv_switch_slot.scan */

typedef struct srv_plant {
  int n, nbody, rotary;
  int nd;                /* 1: the load disturbance d is an input (z = [x; u; 1; d]), 0: none */
  int w;                 /* augmented size n + 2 + nd */
  int axis;              /* SIM_X .. SIM_B, for messages */
  double inertia[3], damping[3];
  double t_current;
  double motor_per_load;  /* motor rad per load unit: 2 pi / lead, or R_g R_w */
  int encoder;            /* SIM_ENC_LOAD / SIM_ENC_MOTOR */
  int nfric, ntrans, nelem;
  srv_fric fric[3];
  srv_trans trans[2];
  int can_switch[SRV_NELEM];
  int nmodes;             /* 3^nelem */
  double h_cache;         /* step of the cached maps (s) */
  double **step_map;      /* per mode: rows 0..n-1 of expm(M h_cache), the map z -> x of one
                           * speed-controller step, n x w row-major (in step_pool); NULL until built */
  double *step_pool;      /* storage of the step maps, n w doubles per mode (not zeroed: a map is
                           * read only once built, and a zeroed block for all 3^nelem modes is ~120 KB
                           * of fresh pages per axis) */
  srv_switch_slot sw_slot[SRV_QSLOTS]; /* maps of recently switching modes (srv_plant_init: empty) */
  double *sw_pool;        /* storage of the slots' scan maps and levels */
} srv_plant;

/* Builds the plant of axis a (rotary or linear) and allocates the map cache
 * for steps of h; nd = 1 with the load disturbance as an input, 0 without.
 * Checks the mechanical parameters (DYN_EINVAL, naming the axis). */
int srv_plant_init(srv_plant *p, const sim_axis *a, int axis, double h, int nd, dyn_err *err);
void srv_plant_free(srv_plant *p);

/* The index of mode `region` (0 .. nmodes-1; inline: taken once per cycle). */
static inline int srv_mode_index(const srv_plant *p, const int *region) {
  int idx = 0;
  for (int e = p->nelem - 1; e >= 0; e--) idx = 3 * idx + region[e];
  return idx;
}

/* Augmented matrix M (row-major, w x w) of the mode `region`. */
void srv_system(const srv_plant *p, const int *region, double *M);

/* Value of element e (a speed or a twist) and the bounds of its middle region. */
double srv_elem_value(const srv_plant *p, int e, const double *x);
void srv_elem_bounds(const srv_plant *p, int e, double *lo, double *hi);

/* Is x inside the closed region of element e? */
int srv_elem_inside(const srv_plant *p, int e, int region, const double *x);

/* Load position and measured position (load units) of state x. */
static inline double srv_load_pos(const srv_plant *p, const double *x) { return x[2 * (p->nbody - 1)]; }
static inline double srv_meas_pos(const srv_plant *p, const double *x) {
  return p->encoder == SIM_ENC_MOTOR ? x[0] / p->motor_per_load : srv_load_pos(p, x);
}

/* Equilibrium at rest: load at `load_pos`... exactly: the measured position
 * minus dir*bc/2 equals s0 (so the controller sees no error), transmissions
 * at the contact edge in direction dir, no forces. */
void srv_equilibrium(const srv_plant *p, double s0, int dir, double bc, double *x, int *region);

/* E = expm(A t) for an n x n row-major matrix (n <= SRV_ZMAX), scaling and
 * squaring with the (6,6) Pade approximant. */
void srv_expm(const double *A, int n, double t, double *E);

/* The number of squarings srv_expm(A, n, t) takes. With t = T 2^-j and
 * srv_expm_squarings(A, n, T) - j squarings, srv_expm(A, n, t) is level j of
 * srv_expm_levels(A, n, T) bit for bit (the same scaled matrix, the same
 * operations). */
int srv_expm_squarings(const double *A, int n, double t);

/* The squaring levels of srv_expm(A, n, t): L + j n n = expm(A t 2^-j) for
 * j = 0..s, s the number of squarings srv_expm takes (level 0 is
 * srv_expm's result bit for bit). Returns s, or -1 (L untouched) when s >
 * smax; L must hold (smax + 1) n n doubles. */
int srv_expm_levels(const double *A, int n, double t, int smax, double *L);

/* Rows 0..n-1 of expm(M h_cache) of the mode `region` (the map z -> x of
 * one speed-controller step, n x w), computed on first use and cached. */
const double *srv_step_map(srv_plant *p, const int *region);

/* Fast integrator: advances x (and the mode) by h with the torque command u
 * and the load disturbance d held (d is not read when p->nd = 0). Counts
 * mode switches in *nswitch. */
int srv_fast_step(srv_plant *p, double *x, int *region, double u, double d, double h, double event_tol,
                  long *nswitch, dyn_err *err);

/* CVODES integrator of the same plant (d as in srv_fast_step). */
typedef struct srv_cv srv_cv;
int srv_cv_create(srv_cv **cv, srv_plant *p, const double *x0, double t0, double rtol, double atol, long max_steps,
                  dyn_err *err);
int srv_cv_step(srv_cv *cv, double *x, int *region, double u, double d, double h, long *nswitch, dyn_err *err);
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
  double fc, fc_time;         /* friction compensation pulse: amplitude (load units/s), time constant (s) */
  int fc_k0;                  /* position sample of the last setpoint reversal, -1 before the first */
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

/* ---- combined map of one position-control cycle (sim/servo/servo_cycle.c) ---- */

#define SRV_CMAX (SRV_NMAX + 5)   /* cycle state zeta = [x; S; wA; wB; 1] (+ d with the disturbance) */
#define SRV_CPAD ((SRV_CMAX + 4) & ~3) /* a cycle state padded with zeros to whole blocks of 4, at least one
                                        * zero beyond it (srv_cycle.cpad: the padding a cycle uses) */
#define SRV_KPS_MAX 64            /* longest cycle (speed samples) with a combined map */
#define SRV_CYCLE_SLOTS 32        /* mode blocks kept at once; a further mode replaces the oldest */

/* Per mode, the kps speed-loop sub-steps of one position cycle with the
 * unsaturated PI in the loop are one linear map of zeta = [x; S; wA; wB; 1]
 * (wA the speed setpoint of the sub-steps before the dead-time boundary d,
 * wB of the others), with the load disturbance zeta = [x; S; wA; wB; 1; d]
 * (d is held over the whole position cycle). A mode's block (srv_cycle_mode) holds the combined map
 * (rows x and S), the check rows (per sub-step i the torque command u_i and
 * the value of every switching element at the end of sub-step i), the bound
 * rows (per checked quantity, every element and the torque, the largest
 * |coefficient| over the sub-steps, which bounds how far the quantity can
 * move between two cycle states) and two references: the cycle state of the
 * last row-by-row check of the elements with each element's distance to its
 * limits there, and the cycle state of the last evaluation of the torque
 * rows with the largest |u_i| there.
 *
 * Row blocks are stored column by column for the vectorised products: a
 * block of R rows has column j (the coefficients of zeta[j]) at
 * [j * pad4(R)], rows padded with zeros to a multiple of 4, every block
 * starting on a 32-byte boundary. Vectors of cycle-state length (references,
 * bound rows used with them) hold SRV_CPAD values, zero beyond N. */
typedef struct srv_cycle_mode {
  int mode;               /* the mode whose maps these are (srv_mode_index) */
  /* rows: pointers into the slot's part of srv_cycle.pool */
  double *map;            /* combined map zeta -> [x; S] of the whole cycle: n + 1 rows, column stride
                           * srv_cycle.rows_map (x in plant units, S in rad) */
  double *torque;         /* torque command u_i (N m) of sub-step i = 0..kps-1: row i, column stride
                           * srv_cycle.rows_torque */
  double *elem;           /* value (speed or twist) of switching element q at the end of sub-step i:
                           * row i nsw + q, column stride srv_cycle.rows_elem */
  double *elem_bound;     /* bound row b_q of element q (max_i |c_ij| with the rounding allowance, the
                           * rigid-motion coefficient in column 0): row q, column stride 4 (rows nsw..3 zero) */
  double *torque_bound;   /* bound row b_u of the torque, the same way: SRV_CPAD values */
  double *elem_abs;       /* a_q[j] = max_i |c_ij| of element q's rows: nsw rows of N, row-major (the
                           * rounding allowance at a reference) */
  double *torque_abs;     /* a_u[j] = max_i |c_ij| of the torque rows: N values */
  /* reference of the elements (the state of the last row-by-row check) */
  int have_elem_ref;      /* 0: none yet, the bound cannot decide */
  double elem_ref[SRV_CPAD];  /* zeta_r */
  double elem_margin[4];  /* element q's smallest distance to its shrunk limits over the sub-steps at
                           * zeta_r, less the rounding; +inf for q >= nsw (lanes without an element) */
  /* reference of the torque (the state of the last evaluation of the torque rows) */
  int have_torque_ref;    /* 0: none yet */
  double torque_ref[SRV_CPAD]; /* zeta_u */
  double torque_ref_max;  /* U: bound on every |u_i| at zeta_u, rounding included (N m) */
} srv_cycle_mode;

typedef struct srv_cycle {
  int enabled;            /* 0: kps too large (or nsw > 4), every cycle takes the sub-step path */
  int n, N, kps, d;       /* states, cycle-state size n+4+nd, sub-steps, first sub-step with wB */
  int nd;                 /* the plant's: 1 with the load disturbance (zeta[n+4] = d) */
  int cpad;               /* N padded to whole blocks of 4 with at least one zero: (N + 4) & ~3 (12 or 16) */
  int nsw, sw[SRV_NELEM]; /* switching elements (can_switch) */
  int nchk;               /* check rows per sub-step: 1 + nsw */
  double kvp, ti, Ts;
  double umax;            /* |u_i| must stay below this (torque limit less a rounding margin) */
  double lo[SRV_NELEM][3], hi[SRV_NELEM][3]; /* region of switching element q shrunk by the margin */
  double t[SRV_CMAX];     /* rigid motion of the positions: no element value changes along it */
  int dq;                 /* whole position cycles of the dead time: delay / kps */
  int vb1[SRV_NELEM], vb2[SRV_NELEM]; /* switching element q = va1 x[vb1] - x[vb2] (friction: vb2 =
                                       * SRV_CPAD - 1, a zero of the padded cycle state) */
  double va1[SRV_NELEM];
  double clo[SRV_NELEM][3], chi[SRV_NELEM][3]; /* closed regions of switching element q */
  double tr[SRV_CPAD];    /* t with tr[0] = 0 (zero beyond N): the positions' part off the rigid motion */
  int rows_map, rows_torque, rows_elem; /* padded row counts (column strides) of map, torque, elem */
  size_t slot_doubles;    /* doubles of one slot's rows in pool (a multiple of 8: 64-byte aligned) */
  int nslots;             /* mode blocks held at once (all modes when they fit in SRV_CYCLE_SLOTS) */
  int nfilled;            /* slots in use: 0..nfilled-1 (filled in order) */
  int next_slot;          /* the slot a new mode takes when all are in use (round robin) */
  srv_cycle_mode *slots;  /* the mode blocks (a slot is written when a mode first takes it) */
  srv_cycle_mode **by_mode; /* per mode: its block, NULL when not built */
  double *pool;           /* the rows of every slot, nslots x slot_doubles (64-byte aligned) */
  double *work;           /* a map being built (row-major) */
  long used;              /* cycles taken with the combined map */
  long exact;             /* of these, cycles whose element rows were evaluated one by one */
  long exact_u;           /* torque rows evaluated one by one (also in cycles then not taken) */
} srv_cycle;

/* Sets up the cache for plant p and controller c (after both are set up).
 * enabled = 0 (and no memory) when c->kps > SRV_KPS_MAX. */
int srv_cycle_init(srv_cycle *cy, const srv_plant *p, const srv_ctrl *c, dyn_err *err);
void srv_cycle_free(srv_cycle *cy);

/* Tries position cycle k (speed samples k*kps .. k*kps+kps-1, load
 * disturbance d held over it; not read when cy->nd = 0) with the combined
 * map of the current mode: taken (returns 1: x, c->S advanced,
 * *max_torque raised to the largest |u_i|) only if no torque command
 * saturates and every switching element stays inside its region (with a
 * rounding margin) at the end of every sub-step, i.e. exactly when the
 * sub-step path would neither clamp nor switch. Otherwise returns 0 and
 * changes nothing. */
int srv_cycle_try(srv_cycle *cy, srv_plant *p, srv_ctrl *c, long k, double *x, double d, const int *region,
                  double *max_torque);

#endif
