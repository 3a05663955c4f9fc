/* Servo simulation against exact solutions: the linear cascade (no
 * friction, no backlash) of a linear and a rotary axis against an
 * independent simulation written here (own plant matrices, own Taylor
 * scaling-and-squaring matrix exponential, own controller loop); the fast
 * integrator against CVODES on the same and on nonlinear cases; determinism
 * over thread counts; the ideal flag and argument errors. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "testutil.h"
#include "dynacc/sim/servo/servo.h"
#include "../sim/servo/servo_impl.h"

#define KV(edge) ((edge) * 1000.0 / 60.0)
#define DEG (M_PI / 180.0)
#define NZ 9 /* largest augmented size: 7 states + u + 1 */

static void machine(sim_machine *m) {
  memset(m, 0, sizeof *m);
  m->ctl.ipo_cycle = 2e-3;
  m->ctl.posctrl_cycle = 1e-3;
  m->ctl.speedctrl_cycle = 125e-6;
  m->ctl.dead_time = 0.5e-3;
  for (int i = 0; i < SIM_NAXES; i++) {
    sim_axis *a = &m->axis[i];
    a->travel_min = -10;
    a->travel_max = 10;
    a->kv = KV(2.5);
    a->vel_loop = 1;
    a->t_current = 0.4e-3;
    a->motor_damping = 0.002;
    a->encoder = SIM_ENC_LOAD;
    a->friction_vel = 1e-4;
  }
  sim_axis *x = &m->axis[SIM_X];
  x->kvp = 2.6, x->ti = 13e-3, x->torque_max = 36, x->motor_inertia = 0.0065;
  x->load_mass = 1200, x->load_damping = 400, x->screw_lead = 10e-3;
  x->axial_stiffness = 400e6, x->axial_damping = 40000;
  m->axis[SIM_Y] = m->axis[SIM_Z] = *x;
  sim_axis *a = &m->axis[SIM_A];
  a->kvp = 1.3, a->ti = 15e-3, a->torque_max = 20, a->motor_inertia = 0.0025;
  a->load_mass = 30, a->load_damping = 50, a->friction_vel = 0.01 * DEG;
  a->gear_ratio = 2, a->gear_stiffness = 20000, a->gear_damping = 4;
  a->worm_inertia = 0.004, a->worm_damping = 0.01, a->worm_ratio = 90;
  a->mesh_stiffness = 2e6, a->mesh_damping = 2000;
  m->axis[SIM_B] = *a;
}

/* ---- independent reference ------------------------------------------- */

/* Augmented continuous matrix [A B 0; 0 0 0] of the linear cascade's plant,
 * states linear [th_m w_m x v T], rotary [th_m w_m th_w w_w th_t w_t T]. */
static int plant_matrix(const sim_axis *a, int rotary, double *Z) {
  int n = rotary ? 7 : 5, w = n + 2;
  memset(Z, 0, sizeof(double) * NZ * NZ);
#define E(i, j) Z[(i) * w + (j)]
  double Jm = a->motor_inertia, tc = a->t_current;
  E(0, 1) = 1;
  E(1, 1) = -a->motor_damping / Jm;
  E(1, n - 1) = 1 / Jm;
  E(n - 1, n - 1) = -1 / tc;
  E(n - 1, n) = 1 / tc;
  if (!rotary) {
    double r = a->screw_lead / (2 * M_PI), K = a->axial_stiffness, c = a->axial_damping, M = a->load_mass;
    /* Jm w' = T - cb w - r (K (r th - x) + c (r w - v)); M v' = K (r th - x) + c (r w - v) - ct v */
    E(1, 0) += -r * K * r / Jm, E(1, 1) += -r * c * r / Jm, E(1, 2) += r * K / Jm, E(1, 3) += r * c / Jm;
    E(2, 3) = 1;
    E(3, 0) = K * r / M, E(3, 1) = c * r / M, E(3, 2) = -K / M, E(3, 3) = (-c - a->load_damping) / M;
  } else {
    double g = 1 / a->gear_ratio, q = 1 / a->worm_ratio, kg = a->gear_stiffness, cg = a->gear_damping;
    double km = a->mesh_stiffness, cm = a->mesh_damping, Jw = a->worm_inertia, Jt = a->load_mass;
    /* Tg = kg (g th_m - th_w) + cg (g w_m - w_w); Tw = km (q th_w - th_t) + cm (q w_w - w_t) */
    E(1, 0) += -g * kg * g / Jm, E(1, 1) += -g * cg * g / Jm, E(1, 2) += g * kg / Jm, E(1, 3) += g * cg / Jm;
    E(2, 3) = 1;
    E(3, 0) = kg * g / Jw, E(3, 1) = cg * g / Jw, E(3, 2) = (-kg - q * km * q) / Jw;
    E(3, 3) = (-cg - a->worm_damping - q * cm * q) / Jw, E(3, 4) = q * km / Jw, E(3, 5) = q * cm / Jw;
    E(4, 5) = 1;
    E(5, 2) = km * q / Jt, E(5, 3) = cm * q / Jt, E(5, 4) = -km / Jt, E(5, 5) = (-cm - a->load_damping) / Jt;
  }
#undef E
  return n;
}

/* expm by Taylor series on A t / 2^s with ||.||_1 <= 1/8, 24 terms, squared back. */
static void taylor_expm(const double *A, int w, double t, double *E) {
  double X[NZ * NZ], T[NZ * NZ], P[NZ * NZ];
  double nrm = 0;
  for (int j = 0; j < w; j++) {
    double s = 0;
    for (int i = 0; i < w; i++) s += fabs(A[i * w + j] * t);
    nrm = fmax(nrm, s);
  }
  int s = 0;
  while (nrm / ldexp(1, s) > 0.125) s++;
  for (int i = 0; i < w * w; i++) X[i] = A[i] * t / ldexp(1, s);
  memset(E, 0, sizeof(double) * w * w);
  memset(P, 0, sizeof(double) * w * w);
  for (int i = 0; i < w; i++) E[i * w + i] = P[i * w + i] = 1;
  for (int k = 1; k <= 24; k++) {
    for (int i = 0; i < w; i++)
      for (int j = 0; j < w; j++) {
        double acc = 0;
        for (int l = 0; l < w; l++) acc += P[i * w + l] * X[l * w + j];
        T[i * w + j] = acc / k;
      }
    memcpy(P, T, sizeof(double) * w * w);
    for (int i = 0; i < w * w; i++) E[i] += P[i];
  }
  for (int q = 0; q < s; q++) {
    for (int i = 0; i < w; i++)
      for (int j = 0; j < w; j++) {
        double acc = 0;
        for (int l = 0; l < w; l++) acc += E[i * w + l] * E[l * w + j];
        T[i * w + j] = acc;
      }
    memcpy(E, T, sizeof(double) * w * w);
  }
}

/* The sampled cascade as docs/servo-model.md states it, on setpoints s
 * (stride SIM_NAXES), load position out at every position sample. */
static void reference(const sim_machine *m, int axis, const double *s, int n, double *out) {
  const sim_axis *a = &m->axis[axis];
  int rot = sim_axis_is_rotary(axis);
  static double vset[200000];
  double Z[NZ * NZ], Phi[NZ * NZ], x[NZ] = {0}, xn[NZ];
  int ns = plant_matrix(a, rot, Z), w = ns + 2, load = rot ? 4 : 2;
  double mpl = rot ? a->gear_ratio * a->worm_ratio : 2 * M_PI / a->screw_lead;
  double Tp = m->ctl.posctrl_cycle, Ts = m->ctl.speedctrl_cycle, S = 0;
  int kps = (int)lround(Tp / Ts), D = (int)ceil(m->ctl.dead_time / Ts - 1e-9);
  taylor_expm(Z, w, Ts, Phi);
  x[load] = s[0];
  x[0] = s[0] * mpl;
  if (rot) x[2] = s[0] * a->worm_ratio;
  assert_true(n <= 200000);
  for (int k = 0; k < n; k++) {
    out[k] = x[load];
    if (k == n - 1) break;
    double r = s[k * SIM_NAXES];
    if (a->ffw > 0) { /* position setpoint delayed by ffw_time, linear interpolation */
      double tt = k * Tp - a->ffw_time;
      int i = (int)floor(tt / Tp);
      r = tt <= 0 ? s[0] : s[i * SIM_NAXES] + (tt / Tp - i) * (s[(i + 1) * SIM_NAXES] - s[i * SIM_NAXES]);
    }
    int k0 = k > 0 ? k - 1 : 0;
    double vff = (s[(k + 1) * SIM_NAXES] - s[k0 * SIM_NAXES]) / ((k + 1 - k0) * Tp);
    vset[k] = (a->kv * (r - x[load]) + a->ffw * vff) * mpl;
    for (int i = 0; i < kps; i++) {
      long j = (long)k * kps + i - D;
      double ws = j < 0 ? 0 : vset[j / kps], e = ws - x[1];
      S += Ts * e;
      double u = a->kvp * (e + S / a->ti);
      assert_true(fabs(u) < a->torque_max);
      x[ns] = u;
      x[ns + 1] = 1;
      for (int p = 0; p < ns; p++) {
        xn[p] = 0;
        for (int q = 0; q < w; q++) xn[p] += Phi[p * w + q] * x[q];
      }
      memcpy(x, xn, sizeof(double) * ns);
    }
  }
}

/* ---- commands ---------------------------------------------------------- */

/* kind 0: step of h at 10 ms; kind 1: ramp at speed h from 10 ms; kind 2: a
 * back-and-forth sine of amplitude h (1.5 Hz). */
static sim_traj command(int axis, int kind, double h, double T) {
  sim_traj c;
  int n = (int)lround(T / 2e-3) + 1;
  assert_int_equal(sim_traj_alloc(&c, n, 2e-3, NULL), DYN_OK);
  for (int i = 0; i < n; i++) {
    double t = i * 2e-3;
    c.u[i] = t;
    double q = kind == 0 ? (t >= 0.01 ? h : 0) : kind == 1 ? (t > 0.01 ? h * (t - 0.01) : 0)
                                                           : h * (1 - cos(2 * M_PI * 1.5 * t));
    c.q[i * SIM_NAXES + axis] = q;
  }
  return c;
}

static double act_buf[200000];

static void check_exact(sim_machine *m, int axis, int kind, double h, const char *what) {
  sim_traj cmd = command(axis, kind, h, 0.25), sp, act;
  sim_servo_opts o;
  sim_servo_opts_init(&o);
  o.axis_mask = 1u << axis;
  assert_int_equal(sim_servo_follow(m, &cmd, &o, &sp, &act, NULL), DYN_OK);
  reference(m, axis, sp.q + axis, sp.n, act_buf);
  double d = 0;
  for (int k = 0; k < sp.n; k++) d = fmax(d, fabs(act.q[k * SIM_NAXES + axis] - act_buf[k]));
  fprintf(stderr, "%s: max |fast - independent LTI| = %.3g\n", what, d);
  assert_close(d, 0, 1e-9 * (sim_axis_is_rotary(axis) ? 1e-3 : 1), 0, what);
  sim_traj_free(&cmd);
  sim_traj_free(&sp);
  sim_traj_free(&act);
}

static void test_linear_cascade_exact(void **state) {
  (void)state;
  sim_machine m;
  machine(&m);
  check_exact(&m, SIM_X, 0, 10e-6, "X 10 um step vs exact LTI (m)");
  check_exact(&m, SIM_X, 1, 0.05, "X 3 m/min ramp vs exact LTI (m)");
  check_exact(&m, SIM_A, 0, 0.01 * DEG, "A 0.01 deg step vs exact LTI (rad)");
  check_exact(&m, SIM_A, 1, 5 * DEG, "A 5 deg/s ramp vs exact LTI (rad)");
  m.axis[SIM_X].ffw = 1;
  m.axis[SIM_X].ffw_time = 1.3e-3;
  check_exact(&m, SIM_X, 2, 1e-3, "X sine with feedforward 1, ffw_time 1.3 ms vs exact LTI (m)");
  m.ctl.posctrl_cycle = 2e-3;
  m.ctl.dead_time = 0.3e-3; /* not a multiple of the speed cycle: acts from the next speed sample */
  check_exact(&m, SIM_X, 2, 1e-3, "X sine, posctrl 2 ms, dead time 0.3 ms vs exact LTI (m)");
}

/* ---- fast vs CVODES ---------------------------------------------------- */

static void fast_vs_cvodes(const sim_machine *m, int axis, int kind, double h, double T, double rel,
                           double rtol, const char *what) {
  sim_traj cmd = command(axis, kind, h, T), a1, a2;
  sim_servo_opts o;
  sim_servo_diag d1[SIM_NAXES], d2[SIM_NAXES];
  dyn_err err;
  sim_servo_opts_init(&o);
  o.axis_mask = 1u << axis;
  o.diag = d1;
  assert_int_equal(sim_servo_follow(m, &cmd, &o, NULL, &a1, &err), DYN_OK);
  o.integrator = SIM_SERVO_CVODES;
  o.cv_rtol = rtol;
  o.diag = d2;
  int rc = sim_servo_follow(m, &cmd, &o, NULL, &a2, &err);
  if (rc) fprintf(stderr, "%s\n", err.msg);
  assert_int_equal(rc, DYN_OK);
  double d = 0, span = 0, q0 = a1.q[axis];
  for (int k = 0; k < a1.n; k++) {
    d = fmax(d, fabs(a1.q[k * SIM_NAXES + axis] - a2.q[k * SIM_NAXES + axis]));
    span = fmax(span, fabs(a1.q[k * SIM_NAXES + axis] - q0));
  }
  fprintf(stderr, "%s: max |fast - CVODES| = %.3g (%.3g of the motion; switches %ld / %ld)\n", what, d, d / span,
          d1[axis].mode_switches, d2[axis].mode_switches);
  assert_close(d / span, 0, rel, 0, what);
  sim_traj_free(&cmd);
  sim_traj_free(&a1);
  sim_traj_free(&a2);
}

static void test_fast_matches_cvodes_linear(void **state) {
  (void)state;
  sim_machine m;
  machine(&m);
  fast_vs_cvodes(&m, SIM_X, 0, 0.1e-3, 0.1, 1e-9, 1e-12, "X step, linear, fast vs CVODES");
  fast_vs_cvodes(&m, SIM_X, 1, 0.05, 0.1, 1e-9, 1e-12, "X ramp, linear, fast vs CVODES");
  fast_vs_cvodes(&m, SIM_A, 1, 5 * DEG, 0.1, 1e-9, 1e-12, "A ramp, linear, fast vs CVODES");
}

/* CVODES that may not take the internal steps it needs reports it: the flag's
 * name, the axis and a hint, as DYN_ENOCONV, and no trajectory. One internal
 * step per speed-control step cannot reach 1e-12 on a step response. */
static void test_cvodes_too_much_work(void **state) {
  (void)state;
  sim_machine m;
  machine(&m);
  sim_traj cmd = command(SIM_Y, 0, 0.1e-3, 0.05), act;
  memset(&act, 0, sizeof act);
  sim_servo_opts o;
  dyn_err err;
  sim_servo_opts_init(&o);
  o.axis_mask = 1u << SIM_Y;
  o.integrator = SIM_SERVO_CVODES;
  o.cv_rtol = 1e-12;
  o.cv_max_steps = 1;
  assert_int_equal(sim_servo_follow(&m, &cmd, &o, NULL, &act, &err), DYN_ENOCONV);
  fprintf(stderr, "too much work: %s\n", err.msg);
  assert_non_null(strstr(err.msg, "CV_TOO_MUCH_WORK"));
  assert_non_null(strstr(err.msg, "axis Y"));
  assert_non_null(strstr(err.msg, "raise cv_max_steps"));
  o.cv_max_steps = 0;
  assert_int_equal(sim_servo_follow(&m, &cmd, &o, NULL, &act, &err), DYN_EINVAL);
  assert_non_null(strstr(err.msg, "cv_max_steps"));
  sim_traj_free(&cmd);
  sim_traj_free(&act);
}

static void test_fast_matches_cvodes_nonlinear(void **state) {
  (void)state;
  sim_machine m;
  machine(&m);
  sim_axis *x = &m.axis[SIM_X];
  x->motor_friction = 0.25, x->load_friction = 500, x->backlash = 20e-6, x->encoder = SIM_ENC_MOTOR;
  x->backlash_comp = 15e-6;
  fast_vs_cvodes(&m, SIM_X, 2, 1e-3, 0.8, 1e-9, 1e-11, "X sine with friction and backlash, fast vs CVODES");
  sim_axis *a = &m.axis[SIM_A];
  a->motor_friction = 0.15, a->worm_friction = 0.3, a->load_friction = 40, a->backlash = 0.005 * DEG;
  fast_vs_cvodes(&m, SIM_A, 2, 0.5 * DEG, 0.8, 1e-9, 1e-11, "A sine with friction and backlash, fast vs CVODES");
}

/* ---- determinism, ideal, arguments ------------------------------------ */

static sim_traj all_axes(double T) {
  sim_traj c;
  int n = (int)lround(T / 2e-3) + 1;
  assert_int_equal(sim_traj_alloc(&c, n, 2e-3, NULL), DYN_OK);
  for (int i = 0; i < n; i++) {
    double t = i * 2e-3;
    c.u[i] = t;
    for (int ax = 0; ax < SIM_NAXES; ax++)
      c.q[i * SIM_NAXES + ax] = (ax < SIM_A ? 5e-3 : 2 * DEG) * sin(2 * M_PI * (0.7 + 0.3 * ax) * t);
  }
  return c;
}

/* ---- combined cycle maps vs sub-steps ---------------------------------- */

/* The combined map of a position cycle must reproduce the sub-step path to
 * rounding, and the run must exercise both paths (cycles with friction
 * reversals, backlash crossings and torque saturation fall back). */
static void combined_vs_substeps(const sim_machine *m, const char *what) {
  sim_traj cmd = all_axes(2.0), a1, a2;
  sim_servo_opts o;
  sim_servo_diag d1[SIM_NAXES], d2[SIM_NAXES];
  dyn_err err;
  sim_servo_opts_init(&o);
  o.diag = d1;
  int rc = sim_servo_follow(m, &cmd, &o, NULL, &a1, &err);
  if (rc) fprintf(stderr, "%s: %s\n", what, err.msg);
  assert_int_equal(rc, DYN_OK);
  o.substeps_only = 1;
  o.diag = d2;
  assert_int_equal(sim_servo_follow(m, &cmd, &o, NULL, &a2, &err), DYN_OK);
  long kps = lround(m->ctl.posctrl_cycle / m->ctl.speedctrl_cycle), sat = 0;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    double d = 0, span = 0, q0 = a1.q[ax];
    for (int k = 0; k < a1.n; k++) {
      d = fmax(d, fabs(a1.q[k * SIM_NAXES + ax] - a2.q[k * SIM_NAXES + ax]));
      span = fmax(span, fabs(a2.q[k * SIM_NAXES + ax] - q0));
    }
    long cycles = d1[ax].steps / kps;
    fprintf(stderr,
            "%s, axis %s: max |combined - sub-steps| = %.3g (%.3g of the motion); %ld of %ld cycles combined, "
            "%ld / %ld mode switches, %ld saturated samples, max torque %.3g N m\n",
            what, sim_axis_names[ax], d, d / span, d1[ax].combined_cycles, cycles, d1[ax].mode_switches,
            d2[ax].mode_switches, d1[ax].saturated_samples, d1[ax].max_torque);
    assert_close(d / span, 0, 1e-12, 0, "combined map vs sub-steps (fraction of the motion)");
    assert_true(d1[ax].combined_cycles > cycles / 2);   /* the combined path carries the run */
    assert_true(d1[ax].combined_cycles < cycles);       /* and falls back where it must */
    assert_true(d1[ax].mode_switches > 0);
    assert_int_equal(d2[ax].combined_cycles, 0);
    assert_int_equal(d1[ax].steps, d2[ax].steps);
    assert_int_equal(d1[ax].saturated_samples, d2[ax].saturated_samples);
    assert_close(d1[ax].max_torque, d2[ax].max_torque, 0, 1e-12, "max torque command, combined vs sub-steps");
    sat += d1[ax].saturated_samples;
  }
  assert_true(sat > 0); /* the torque limit was reached somewhere */
  sim_traj_free(&cmd);
  sim_traj_free(&a1);
  sim_traj_free(&a2);
}

/* The test machine with Coulomb friction on motor and load and backlash on
 * every axis: the nonlinear modes are reached. */
static void nonlinear_machine(sim_machine *m) {
  machine(m);
  for (int i = 0; i < SIM_NAXES; i++) {
    m->axis[i].motor_friction = 0.1;
    m->axis[i].load_friction = sim_axis_is_rotary(i) ? 20 : 100;
    m->axis[i].backlash = sim_axis_is_rotary(i) ? 0.003 * DEG : 5e-6;
  }
}

static void test_combined_matches_substeps(void **state) {
  (void)state;
  sim_machine m;
  nonlinear_machine(&m);
  sim_axis *x = &m.axis[SIM_X];
  x->encoder = SIM_ENC_MOTOR;
  x->backlash_comp = 4e-6;
  m.axis[SIM_Y].torque_max = 8.5; /* saturates at the acceleration peaks (1.4 N m unlimited) */
  combined_vs_substeps(&m, "posctrl 1 ms, dead time 0.5 ms");
  m.ctl.posctrl_cycle = 2e-3;
  m.ctl.dead_time = 0.3e-3; /* setpoint changes inside the cycle after 3 of 16 sub-steps */
  m.axis[SIM_A].ffw = 1;
  m.axis[SIM_A].ffw_time = 1.5e-3;
  /* No backlash on X here: at 2 ms its contact chatters at the gap edge
   * (motor encoder: rounding-level differences change the number of switches,
   * the runs differ by 7e-12 of the motion; load encoder: more than 1000
   * switches in one step, DYN_ESOLVER, on either path). */
  x->backlash = 0;
  x->backlash_comp = 0;
  combined_vs_substeps(&m, "posctrl 2 ms, dead time 0.3 ms, A with feedforward");
}

/* The bound that lets srv_cycle_try skip the row-by-row check must be
 * conservative: driven through a sine with direction reversals (friction
 * regions crossed, backlash contact changing), a cycle object keeping its
 * references decides every cycle exactly like a fresh object (no reference,
 * always the row-by-row check), with the same bits of state, integral and
 * largest torque; and the bound does decide most cycles. */
static void bound_vs_rows(const sim_machine *m, int axis, double amp) {
  enum { NS = 3001 };
  static double s[NS];
  const sim_axis *a = &m->axis[axis];
  srv_plant p;
  srv_ctrl c;
  srv_cycle keep;
  dyn_err err;
  double x[SRV_NMAX], mt_fresh = 0, mt_keep = 0;
  int region[SRV_NELEM];
  long differ = 0, taken = 0, fallback = 0, nsw = 0;
  for (int i = 0; i < NS; i++) s[i] = amp * sin(2 * M_PI * i * m->ctl.posctrl_cycle / 1.0);
  assert_int_equal(srv_plant_init(&p, a, axis, m->ctl.speedctrl_cycle, 0, &err), 0);
  int dir0 = srv_first_dir(s, 1, NS);
  assert_int_equal(srv_ctrl_init(&c, a, &m->ctl, p.motor_per_load, dir0, sim_axis_names[axis], &err), 0);
  srv_equilibrium(&p, s[0], dir0, a->backlash_comp, x, region);
  assert_int_equal(srv_cycle_init(&keep, &p, &c, &err), 0);
  for (int k = 0; k < NS - 1; k++) {
    srv_ctrl_position(&c, s, 1, NS, k, srv_meas_pos(&p, x));
    srv_cycle fresh;
    srv_ctrl cf = c, ck = c;
    double xf[SRV_NMAX], xk[SRV_NMAX];
    memcpy(xf, x, sizeof xf);
    memcpy(xk, x, sizeof xk);
    assert_int_equal(srv_cycle_init(&fresh, &p, &c, &err), 0);
    int okf = srv_cycle_try(&fresh, &p, &cf, k, xf, 0.0, region, &mt_fresh);
    int okk = srv_cycle_try(&keep, &p, &ck, k, xk, 0.0, region, &mt_keep);
    srv_cycle_free(&fresh);
    if (okf != okk || memcmp(xf, xk, sizeof(double) * p.n) || cf.S != ck.S || mt_fresh != mt_keep) differ++;
    if (okf) {
      memcpy(x, xf, sizeof xf);
      c = cf;
      taken++;
      continue;
    }
    fallback++;
    for (int i = 0; i < c.kps; i++) {
      int sat;
      double u = srv_ctrl_speed(&c, srv_ctrl_speed_setpoint(&c, (long)k * c.kps + i), x[1], &sat);
      assert_int_equal(srv_fast_step(&p, x, region, u, 0.0, c.Ts, 1e-12, &nsw, &err), 0);
    }
  }
  printf("  axis %s: %ld cycles combined (%ld checked row by row), %ld by sub-steps, %ld mode switches, %ld differ\n",
         sim_axis_names[axis], taken, keep.exact, fallback, nsw, differ);
  assert_int_equal(differ, 0);
  assert_true(fallback > 0 && nsw > 0);      /* the limits were reached */
  assert_true(keep.exact * 3 < taken * 2);    /* and the bound decided a third of the cycles or more */
  srv_cycle_free(&keep);
  srv_plant_free(&p);
}

static void test_cycle_bound_conservative(void **state) {
  (void)state;
  sim_machine m;
  nonlinear_machine(&m);
  bound_vs_rows(&m, SIM_X, 2e-3);
  bound_vs_rows(&m, SIM_A, 2 * DEG);
}

static void test_deterministic_over_threads(void **state) {
  (void)state;
  sim_machine m;
  nonlinear_machine(&m);
  sim_traj cmd = all_axes(1.0), a[3];
  sim_servo_opts o;
  sim_servo_opts_init(&o);
  int threads[3] = {1, 1, 2};
  for (int r = 0; r < 3; r++) {
    o.threads = threads[r];
    assert_int_equal(sim_servo_follow(&m, &cmd, &o, NULL, &a[r], NULL), DYN_OK);
  }
  size_t bytes = sizeof(double) * a[0].n * SIM_NAXES;
  assert_int_equal(memcmp(a[0].q, a[1].q, bytes), 0);
  assert_int_equal(memcmp(a[0].q, a[2].q, bytes), 0);
  for (int r = 0; r < 3; r++) sim_traj_free(&a[r]);
  sim_traj_free(&cmd);
}

/* A cache kept across calls gives the same bits as no cache: twice the
 * same machine (the second call reuses every map), then X with another
 * kvp and A with another mesh stiffness (those axes rebuild, the others
 * reuse), each against a run without a cache. */
static void test_cache_bit_identical(void **state) {
  (void)state;
  sim_machine m;
  nonlinear_machine(&m);
  sim_traj cmd = all_axes(1.0), ref, got;
  sim_servo_opts o;
  sim_servo_cache *cache = NULL;
  sim_servo_diag d0[SIM_NAXES], d1[SIM_NAXES];
  dyn_err err;
  assert_int_equal(sim_servo_cache_create(&cache, &err), DYN_OK);
  for (int r = 0; r < 3; r++) {
    if (r == 2) {
      m.axis[SIM_X].kvp *= 1.1;
      m.axis[SIM_A].mesh_stiffness *= 0.8;
    }
    sim_servo_opts_init(&o);
    o.diag = d0;
    assert_int_equal(sim_servo_follow(&m, &cmd, &o, NULL, &ref, NULL), DYN_OK);
    o.cache = cache;
    o.diag = d1;
    assert_int_equal(sim_servo_follow(&m, &cmd, &o, NULL, &got, NULL), DYN_OK);
    size_t bytes = sizeof(double) * ref.n * SIM_NAXES;
    printf("  call %d: with cache %s without (X: %ld of %ld cycles combined, %ld mode switches)\n", r + 1,
           memcmp(ref.q, got.q, bytes) ? "differs from" : "bit-identical to", d1[SIM_X].combined_cycles,
           (long)(ref.n - 1), d1[SIM_X].mode_switches);
    assert_int_equal(memcmp(ref.q, got.q, bytes), 0);
    assert_int_equal(memcmp(d0, d1, sizeof d0), 0);
    assert_true(d1[SIM_X].mode_switches > 0 && d1[SIM_A].mode_switches > 0);
    sim_traj_free(&ref);
    sim_traj_free(&got);
  }
  sim_servo_cache_free(&cache);
  assert_null(cache);
  sim_servo_cache_free(&cache); /* NULL-safe */
  assert_int_equal(sim_servo_cache_create(NULL, &err), DYN_EINVAL);
  sim_traj_free(&cmd);
}

/* srv_expm on the augmented matrix of a plant (its last two rows zero, the
 * products skip the zero terms) against the independent Taylor exponential
 * of this file, and on a full matrix (no zero rows); and the claim the scan
 * points rest on: with t = h 2^-j and j fewer squarings, srv_expm(M, t) is
 * level j of srv_expm_levels(M, h), bit for bit. */
static void test_expm_structured(void **state) {
  (void)state;
  sim_machine m;
  nonlinear_machine(&m);
  double Z[NZ * NZ], E[NZ * NZ], T[NZ * NZ], L[31 * NZ * NZ];
  for (int rot = 0; rot < 2; rot++) {
    const sim_axis *a = &m.axis[rot ? SIM_A : SIM_X];
    int n = plant_matrix(a, rot, Z), w = n + 2;
    double h = m.ctl.speedctrl_cycle, err = 0, big = 0;
    srv_expm(Z, w, h, E);
    taylor_expm(Z, w, h, T);
    for (int i = 0; i < w * w; i++) {
      err = fmax(err, fabs(E[i] - T[i]));
      big = fmax(big, fabs(T[i]));
    }
    printf("  %s: |srv_expm - Taylor| = %.3g of %.3g\n", rot ? "A" : "X", err, big);
    assert_true(err <= 1e-10 * big); /* both square ~12 times: a few 1e-12 of the largest entry */
    for (int i = n; i < w; i++)
      for (int j = 0; j < w; j++) assert_true(E[i * w + j] == (i == j ? 1.0 : 0.0));
    int s = srv_expm_levels(Z, w, h, 30, L);
    assert_true(s >= 2);
    for (int j = 1; j <= 2; j++) {
      double t = h * (j == 1 ? 2 : 1) / 4;
      assert_int_equal(srv_expm_squarings(Z, w, t), s - j);
      srv_expm(Z, w, t, E);
      assert_int_equal(memcmp(E, L + (size_t)j * w * w, sizeof(double) * w * w), 0);
    }
  }
  /* a full 3x3 matrix: rotation with decay, expm = e^-t [cos t, sin t; -sin t, cos t] (+) e^2t */
  double A[9] = {-1, 1, 0, -1, -1, 0, 0, 0, 2}, t = 0.7, ex[9] = {0};
  ex[0] = ex[4] = exp(-t) * cos(t);
  ex[1] = exp(-t) * sin(t);
  ex[3] = -ex[1];
  ex[8] = exp(2 * t);
  srv_expm(A, 3, t, E);
  for (int i = 0; i < 9; i++) assert_close(E[i], ex[i], 1e-15, 1e-14, "expm of a full 3x3 matrix");
}

static void test_ideal_and_errors(void **state) {
  (void)state;
  sim_machine m;
  machine(&m);
  sim_traj cmd = all_axes(0.1), sp, act;
  sim_servo_opts o;
  sim_servo_opts_init(&o);
  o.ideal = 1;
  assert_int_equal(sim_servo_follow(&m, &cmd, &o, &sp, &act, NULL), DYN_OK);
  assert_int_equal(sp.n, (cmd.n - 1) * 2 + 1);
  assert_int_equal(memcmp(sp.q, act.q, sizeof(double) * sp.n * SIM_NAXES), 0);
  assert_int_equal(memcmp(sp.u, act.u, sizeof(double) * sp.n), 0);
  sim_traj_free(&sp);
  sim_traj_free(&act);
  dyn_err err;
  assert_int_equal(sim_servo_follow(&m, NULL, NULL, NULL, &act, &err), DYN_EINVAL);
  m.axis[SIM_Y].motor_inertia = 0;
  assert_int_equal(sim_servo_follow(&m, &cmd, NULL, NULL, &act, &err), DYN_EINVAL);
  assert_non_null(strstr(err.msg, "Y.motor_inertia"));
  assert_null(act.q);
  sim_traj_free(&cmd);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_linear_cascade_exact),
      cmocka_unit_test(test_fast_matches_cvodes_linear),
      cmocka_unit_test(test_fast_matches_cvodes_nonlinear),
      cmocka_unit_test(test_cvodes_too_much_work),
      cmocka_unit_test(test_combined_matches_substeps),
      cmocka_unit_test(test_cycle_bound_conservative),
      cmocka_unit_test(test_deterministic_over_threads),
      cmocka_unit_test(test_ideal_and_errors),
      cmocka_unit_test(test_cache_bit_identical),
      cmocka_unit_test(test_expm_structured),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
