/* Servo simulation with an external load disturbance (sim_servo_opts.load,
 * the cutting force's reaction on the table): the fast integrator against
 * the CVODES reference and against its own sub-step path with friction and
 * backlash; a constant disturbance at standstill (closed loop: no steady
 * error at the encoder; semi-closed: the load off by force / stiffness plus
 * the lost motion); the area of the error after a step of disturbance
 * against the closed form of the cascade (and its height against the
 * continuous linearised cascade) for Kvp x0.5, x1, x2; no disturbance and a
 * zero one; thread counts and the map cache; argument errors. The machine
 * is the embedded default case (cases/default.yaml, loaded as the fixtures
 * do), with the changes each test states. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"
#include "dynacc/io/case.h"
#include "dynacc/sim/servo/servo.h"

#define DEG (M_PI / 180.0)

/* The embedded default case's machine. */
static void default_case(sim_machine *m) {
  dyn_err err = {0};
  if (io_case_load(NULL, m, &err)) fail_msg("set-up: %s", err.msg);
}

/* assert_close with relative tolerance, reporting the deviation reached. */
static void near(double got, double want, double rel, const char *what) {
  fprintf(stderr, "%s: got %.9g, want %.9g (rel. dev. %.2g, tol %.2g)\n", what, got, want,
          fabs(got - want) / fabs(want), rel);
  assert_close(got, want, 0, rel, what);
}

typedef double (*sig_fn)(double t, const void *ud);

/* Commands at the interpolation cycle (2 ms) for duration T: axis `axis`
 * follows f, the others stand at 0. */
static sim_traj make_cmd(double T, int axis, sig_fn f, const void *ud) {
  sim_traj c;
  double dt = 2e-3;
  int n = (int)lround(T / dt) + 1;
  assert_int_equal(sim_traj_alloc(&c, n, dt, NULL), DYN_OK);
  for (int i = 0; i < n; i++) {
    c.u[i] = (double)i / (n - 1);
    if (f) c.q[i * SIM_NAXES + axis] = f(i * dt, ud);
  }
  return c;
}

/* The load disturbance of the commands cmd: one value per position cycle of
 * m, axis `axis` f(t_i), the others 0. */
static sim_traj make_load(const sim_machine *m, const sim_traj *cmd, int axis, sig_fn f, const void *ud) {
  sim_traj l;
  double tp = m->ctl.posctrl_cycle;
  int k = (int)lround(cmd->dt / tp), n = (cmd->n - 1) * k + 1;
  assert_int_equal(sim_traj_alloc(&l, n, tp, NULL), DYN_OK);
  for (int i = 0; i < n; i++) l.q[i * SIM_NAXES + axis] = f ? f(i * tp, ud) : 0.0;
  return l;
}

typedef struct run_opts {
  unsigned mask;
  int integrator, substeps, threads;
  sim_servo_cache *cache;
  sim_servo_diag *diag;
} run_opts;

static int run(const sim_machine *m, const sim_traj *cmd, const sim_traj *load, const run_opts *r, sim_traj *sp,
               sim_traj *act) {
  sim_servo_opts o;
  dyn_err err;
  sim_servo_opts_init(&o);
  o.axis_mask = r->mask;
  o.integrator = r->integrator;
  o.substeps_only = r->substeps;
  o.threads = r->threads;
  o.cache = r->cache;
  o.diag = r->diag;
  o.load = load;
  int rc = sim_servo_follow(m, cmd, &o, sp, act, &err);
  if (rc) fprintf(stderr, "sim_servo_follow: %s\n", err.msg);
  return rc;
}

/* Largest |a - b| on axis ax and the largest |b - b_0| (the motion). */
static double max_diff(const sim_traj *a, const sim_traj *b, int ax, double *span) {
  double d = 0, s = 0;
  for (int k = 0; k < a->n; k++) {
    d = fmax(d, fabs(a->q[k * SIM_NAXES + ax] - b->q[k * SIM_NAXES + ax]));
    s = fmax(s, fabs(b->q[k * SIM_NAXES + ax] - b->q[ax]));
  }
  if (span) *span = s;
  return d;
}

/* ---- signals ------------------------------------------------------------ */

/* A back-and-forth move h (1 - cos(2 pi 1.5 t)): reversals, friction and
 * backlash crossings. */
static double sine_move(double t, const void *ud) { return *(const double *)ud * (1 - cos(2 * M_PI * 1.5 * t)); }

/* A disturbance of amplitude F: steps +0.6 F at 0.1 s, -F at 0.3 s, a ramp
 * from -F to +0.8 F over 0.45 .. 0.65 s, a step to 0 at 0.7 s. */
static double steps_and_ramp(double t, const void *ud) {
  double F = *(const double *)ud;
  if (t < 0.1) return 0;
  if (t < 0.3) return 0.6 * F;
  if (t < 0.45) return -F;
  if (t < 0.65) return -F + 1.8 * F * (t - 0.45) / 0.2;
  if (t < 0.7) return 0.8 * F;
  return 0;
}

/* A step of F at t0 (struct: F, t0). */
typedef struct { double F, t0; } step_ud;
static double step_at(double t, const void *ud) {
  const step_ud *s = ud;
  return t >= s->t0 ? s->F : 0.0;
}

/* ---- (a) fast vs CVODES, combined maps vs sub-steps --------------------- */

/* Fast path and CVODES on the same disturbed motion of one axis: within
 * 1e-9 of the motion, as tests/test_servo_exact.c asks of the undisturbed
 * nonlinear axes. */
static void fast_vs_cvodes(const sim_machine *m, int axis, double h, double F, const char *what) {
  sim_traj cmd = make_cmd(0.8, axis, sine_move, &h), load = make_load(m, &cmd, axis, steps_and_ramp, &F), a1, a2,
           a0;
  sim_servo_diag d1[SIM_NAXES], d2[SIM_NAXES];
  run_opts r = {.mask = 1u << axis, .diag = d1};
  assert_int_equal(run(m, &cmd, &load, &r, NULL, &a1), DYN_OK);
  r.integrator = SIM_SERVO_CVODES;
  r.diag = d2;
  assert_int_equal(run(m, &cmd, &load, &r, NULL, &a2), DYN_OK);
  r.integrator = SIM_SERVO_FAST;
  r.diag = NULL;
  assert_int_equal(run(m, &cmd, NULL, &r, NULL, &a0), DYN_OK);
  double span, d = max_diff(&a1, &a2, axis, &span), span0, dl = max_diff(&a1, &a0, axis, &span0);
  fprintf(stderr,
          "%s: max |fast - CVODES| = %.3g (%.3g of the motion %.3g; switches %ld / %ld); the disturbance moved "
          "the load by up to %.3g\n",
          what, d, d / span, span, d1[axis].mode_switches, d2[axis].mode_switches, dl);
  assert_close(d / span, 0, 1e-9, 0, what);
  assert_true(dl > 1e3 * d);                               /* the disturbance is far above the difference */
  assert_true(d1[axis].mode_switches > 0 && d1[axis].combined_cycles > 0);
  sim_traj_free(&cmd);
  sim_traj_free(&load);
  sim_traj_free(&a0);
  sim_traj_free(&a1);
  sim_traj_free(&a2);
}

/* X semi-closed with friction and 20 um backlash (15 um compensated), A with
 * friction on all three bodies and backlash in the mesh. */
static void nonlinear_machine(sim_machine *m) {
  default_case(m);
  sim_axis *x = &m->axis[SIM_X];
  x->backlash = 20e-6, x->backlash_comp = 15e-6, x->encoder = SIM_ENC_MOTOR;
  x->load_friction = 500;
  sim_axis *a = &m->axis[SIM_A];
  a->backlash = 0.005 * DEG, a->backlash_comp = 0;
}

static void test_fast_matches_cvodes(void **state) {
  (void)state;
  sim_machine m;
  nonlinear_machine(&m);
  fast_vs_cvodes(&m, SIM_X, 1e-3, 1500, "X sine 1 mm, friction + backlash, 1500 N steps and ramp, fast vs CVODES");
  fast_vs_cvodes(&m, SIM_A, 0.5 * DEG, 300,
                 "A sine 0.5 deg, friction + backlash, 300 N m steps and ramp, fast vs CVODES");
}

/* All five axes disturbed (sine moves, the steps and the ramp): the
 * combined cycle maps with the disturbance in the cycle state against the
 * sub-step path, within 1e-12 of the motion, both paths used. */
static void test_combined_matches_substeps(void **state) {
  (void)state;
  sim_machine m;
  nonlinear_machine(&m);
  sim_traj cmd = make_cmd(1.0, SIM_X, NULL, NULL), load, a1, a2;
  for (int i = 0; i < cmd.n; i++)
    for (int ax = 0; ax < SIM_NAXES; ax++)
      cmd.q[i * SIM_NAXES + ax] = (ax < SIM_A ? 2e-3 : 1 * DEG) * sin(2 * M_PI * (0.7 + 0.3 * ax) * i * cmd.dt);
  double F = 1;
  load = make_load(&m, &cmd, SIM_X, steps_and_ramp, &F);
  const double amp[SIM_NAXES] = {1500, 800, 2000, 300, 60};
  for (int i = 0; i < load.n; i++) {
    double s = steps_and_ramp(i * load.dt, &F);
    for (int ax = 0; ax < SIM_NAXES; ax++) load.q[i * SIM_NAXES + ax] = amp[ax] * s * (ax % 2 ? -1 : 1);
  }
  sim_servo_diag d1[SIM_NAXES], d2[SIM_NAXES];
  run_opts r = {.mask = (1u << SIM_NAXES) - 1, .diag = d1};
  assert_int_equal(run(&m, &cmd, &load, &r, NULL, &a1), DYN_OK);
  r.substeps = 1;
  r.diag = d2;
  assert_int_equal(run(&m, &cmd, &load, &r, NULL, &a2), DYN_OK);
  long kps = lround(m.ctl.posctrl_cycle / m.ctl.speedctrl_cycle);
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    double span, d = max_diff(&a1, &a2, ax, &span);
    long cycles = d1[ax].steps / kps;
    fprintf(stderr, "axis %s disturbed: max |combined - sub-steps| = %.3g (%.3g of the motion); %ld of %ld cycles "
            "combined, %ld / %ld mode switches\n", sim_axis_names[ax], d, d / span, d1[ax].combined_cycles, cycles,
            d1[ax].mode_switches, d2[ax].mode_switches);
    assert_close(d / span, 0, 1e-12, 0, "combined map vs sub-steps with a load disturbance (fraction of the motion)");
    assert_true(d1[ax].combined_cycles > cycles / 2);
    assert_true(d1[ax].combined_cycles < cycles);
    assert_int_equal(d2[ax].combined_cycles, 0);
    assert_int_equal(d1[ax].saturated_samples, d2[ax].saturated_samples);
  }
  sim_traj_free(&cmd);
  sim_traj_free(&load);
  sim_traj_free(&a1);
  sim_traj_free(&a2);
}

/* ---- (b) constant disturbance at standstill ----------------------------- */

/* The axis stands at 0; disturbance F from t0 = 50 ms on for T. Returns the
 * mean of (load - setpoint) over the last 100 ms and the largest deviation
 * from that mean there. */
static void standstill(const sim_machine *m, int axis, double F, double T, double *load_off, double *spread) {
  step_ud s = {F, 0.05};
  sim_traj cmd = make_cmd(T, axis, NULL, NULL), load = make_load(m, &cmd, axis, step_at, &s), sp, act;
  run_opts r = {.mask = 1u << axis};
  assert_int_equal(run(m, &cmd, &load, &r, &sp, &act), DYN_OK);
  int w = (int)lround(0.1 / sp.dt);
  double mean = 0, dev = 0;
  for (int k = sp.n - w; k < sp.n; k++) mean += act.q[k * SIM_NAXES + axis] - sp.q[k * SIM_NAXES + axis];
  mean /= w;
  for (int k = sp.n - w; k < sp.n; k++)
    dev = fmax(dev, fabs(act.q[k * SIM_NAXES + axis] - sp.q[k * SIM_NAXES + axis] - mean));
  *load_off = mean;
  *spread = dev;
  sim_traj_free(&cmd);
  sim_traj_free(&load);
  sim_traj_free(&sp);
  sim_traj_free(&act);
}

/* A of the default case with a table encoder or not, its backlash and
 * compensation as given, and without friction: the regularised Coulomb
 * friction (friction_vel 0.01 deg/s) is a damper of 40 N m / 1.7e-4 rad/s
 * at the standing table, through which the loop creeps for seconds (a slow
 * decaying swing of a few urad; the steady state is the same). */
static void a_frictionless(sim_machine *m, int enc) {
  sim_axis *a = &m->axis[SIM_A];
  a->encoder = enc;
  a->motor_friction = a->worm_friction = a->load_friction = 0;
}

/* Closed loop (load encoder): the PI speed loop's integral takes the whole
 * disturbance over, the position-loop error at the encoder goes to zero (to
 * rounding: below 1e-12 m or rad, against the 2.5 um / 41 urad the
 * transmission gives under these loads). X with its friction, A without
 * (a_frictionless) and without backlash (inside a closed loop with an
 * integrator the lost motion makes the loop hunt). */
static void test_standstill_closed_loop(void **state) {
  (void)state;
  sim_machine m;
  default_case(&m);
  a_frictionless(&m, SIM_ENC_LOAD);
  m.axis[SIM_A].backlash = m.axis[SIM_A].backlash_comp = 0;
  const struct { int axis; double F; const char *unit; } c[] = {
      {SIM_X, 1000, "N"}, {SIM_X, -2500, "N"}, {SIM_A, 200, "N m"}, {SIM_A, -200, "N m"}};
  for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
    double off, spread;
    standstill(&m, c[i].axis, c[i].F, 1.5, &off, &spread);
    fprintf(stderr, "closed-loop %s, %g %s at standstill: steady error at the encoder %.3g (spread %.3g)\n",
            sim_axis_names[c[i].axis], c[i].F, c[i].unit, off, spread);
    assert_true(fabs(off) < 1e-12 && spread < 1e-12);
  }
}

/* Semi-closed (motor encoder): the motor is held where the compensated
 * reading equals the setpoint, the load is off by the transmission's
 * compliance times the disturbance plus half the lost motion on the side it
 * pushes to:
 *   load - setpoint = dir0 bc / 2 + sgn(F) b / 2 + F C,
 * C = 1 / axial_stiffness (ball screw), 1 / mesh_stiffness + 1 / (R_w^2
 * gear_stiffness) (gear - worm - table, the gear stage seen at the table),
 * dir0 = +1 (the axis never moves: contact and compensation positive).
 * X with its friction, A as commissioned (0.017 deg backlash, 0.006 deg
 * compensated) without friction (a_frictionless). */
static void test_standstill_semi_closed(void **state) {
  (void)state;
  sim_machine m;
  default_case(&m);
  a_frictionless(&m, SIM_ENC_MOTOR);
  sim_axis *x = &m.axis[SIM_X], *a = &m.axis[SIM_A];
  x->encoder = SIM_ENC_MOTOR;
  const struct { int axis; double F, b, bc; } c[] = {
      {SIM_X, 1000, 0, 0}, {SIM_X, -2500, 0, 0}, {SIM_X, 1000, 20e-6, 10e-6}, {SIM_X, -1000, 20e-6, 10e-6},
      {SIM_A, 200, -1, -1}, {SIM_A, -200, -1, -1}};
  for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
    sim_axis *ax = &m.axis[c[i].axis];
    if (c[i].b >= 0) ax->backlash = c[i].b, ax->backlash_comp = c[i].bc;
    double C = c[i].axis == SIM_X ? 1 / x->axial_stiffness
                                  : 1 / a->mesh_stiffness + 1 / (a->worm_ratio * a->worm_ratio * a->gear_stiffness);
    double want = ax->backlash_comp / 2 + (c[i].F > 0 ? 1 : -1) * ax->backlash / 2 + c[i].F * C, off, spread;
    standstill(&m, c[i].axis, c[i].F, 1.5, &off, &spread);
    char msg[240];
    snprintf(msg, sizeof msg, "semi-closed %s, %g %s at standstill, backlash %.3g, comp %.3g: load - setpoint vs "
             "bc/2 + sgn(F) b/2 + F C (spread %.2g)", sim_axis_names[c[i].axis], c[i].F,
             c[i].axis == SIM_X ? "N" : "N m", ax->backlash, ax->backlash_comp, spread);
    near(off, want, 1e-6, msg);
  }
}

/* ---- (c) step of disturbance: area and height vs Kvp -------------------- */

/* The area. The loop ends at rest with no error at the encoder, the
 * disturbance F (on the load; F / m at the motor, m motor rad per load
 * unit) held by the motor torque -F / m, i.e. by the PI integral S = -F Ti /
 * (m Kvp) (u = Kvp (e_w + S / Ti), e_w = 0). S sums the speed error, S =
 * integral of (w_set - w_m) dt, and the speed setpoint is m Kv e (e the
 * position-loop error at the encoder), so
 *   -F Ti / (m Kvp) = m Kv integral e dt - Delta th_m,
 * Delta th_m the motor's net motion: with a load encoder the load returns
 * to the setpoint and the motor ends the transmission's twist away,
 * Delta th_m = -m C F (C the compliance, load units per N: 1 / k for the
 * ball screw). Hence
 *   integral e dt = -(F / Kv) (Ti / (m^2 Kvp) + C)                   [m s]
 * whatever the shape of the transient, with damping and friction (neither
 * holds a force at rest), the dead time and the sampling (the sums of the
 * sampled loops are the same; the rectangle rule's share of the motor
 * speed's integral is ~1e-5 of it). The linearised continuous cascade on
 * the rigid axis (J th'' = T + F / m - c th', T' = (u - T) / tc) gives the
 * same: E(s) / F(s) = -(1 / m^2) s Ti (1 + s tc) / D(s), D(s) = Ti s (J s^2 +
 * c s)(1 + s tc) + Kvp (1 + s Ti)(Kv + s), and the area of a step's error is
 * -(F / m^2) Ti (1 + 0) / D(0) = -F Ti / (m^2 Kvp Kv).
 *
 * The height has no closed form; it is the peak of the step response of
 * that continuous cascade, here on the two-mass axis (motor, screw of
 * stiffness k and damping c_i, table with its damping; the rigid axis
 * misses the screw's compliance F / k, 2.5 um at 1000 N, which adds to the
 * peak) with the position loop's sampling and computation as its
 * equivalent dead time Td = dead_time + Tp / 2 on the measured position
 * (the Td of the circle's radius reduction in test_servo_closed.c),
 * integrated by RK4 in 0.5 us steps. */

typedef struct lin2 {
  double Jm, cb, M, ct, k, ci, r, kv, kvp, ti, tc, Td;
} lin2;

/* Peak |table position| of the continuous two-mass cascade after a step F
 * on the table at t = 0 (setpoint 0, table encoder), over 0.3 s; rigid = 1:
 * the rigid axis (inertia and damping reflected to the motor), no dead time. */
static double continuous_peak(const lin2 *a, double F, int rigid) {
  enum { NS = 6 };
  static double hist[4096];
  const double h = 0.5e-6;
  int nd = rigid ? 0 : (int)lround(a->Td / h);
  assert_true(nd < 4096);
  double s[NS] = {0}, peak = 0; /* th_m, w_m, x, v, T, I */
  double J = a->Jm + a->M * a->r * a->r, c = a->cb + a->ct * a->r * a->r;
  long steps = lround(0.3 / h);
  for (long it = 0; it < steps; it++) {
    double k[4][NS], y[NS], xd = it >= nd ? hist[(it - nd) % 4096] : 0; /* measured: x(t - Td), held over h */
    for (int st = 0; st < 4; st++) {
      const double f[4] = {0, 0.5, 0.5, 1};
      for (int i = 0; i < NS; i++) y[i] = s[i] + (st ? f[st] * h * k[st - 1][i] : 0);
      double xm = rigid ? a->r * y[0] : (nd ? xd : y[2]);
      double ew = a->kv / a->r * (0 - xm) - y[1], u = a->kvp * (ew + y[5] / a->ti);
      if (rigid) {
        k[st][1] = (y[4] + F * a->r - c * y[1]) / J;
        k[st][2] = k[st][3] = 0;
      } else {
        double Fs = a->k * (a->r * y[0] - y[2]) + a->ci * (a->r * y[1] - y[3]);
        k[st][1] = (y[4] - a->cb * y[1] - a->r * Fs) / a->Jm;
        k[st][2] = y[3];
        k[st][3] = (Fs - a->ct * y[3] + F) / a->M;
      }
      k[st][0] = y[1];
      k[st][4] = (u - y[4]) / a->tc;
      k[st][5] = ew;
    }
    for (int i = 0; i < NS; i++) s[i] += h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
    double x = rigid ? a->r * s[0] : s[2];
    hist[it % 4096] = x;
    peak = fmax(peak, fabs(x));
  }
  return peak;
}

/* The axis stands at 0, a step of F at 50 ms: the error (setpoint - load)
 * over 1.5 s, its area (m s) and its peak (m). */
static void step_response(const sim_machine *m, int axis, double F, double *area, double *peak) {
  step_ud s = {F, 0.05};
  sim_traj cmd = make_cmd(1.5, axis, NULL, NULL), load = make_load(m, &cmd, axis, step_at, &s), sp, act;
  run_opts r = {.mask = 1u << axis};
  assert_int_equal(run(m, &cmd, &load, &r, &sp, &act), DYN_OK);
  *area = *peak = 0;
  for (int k = 0; k < sp.n; k++) {
    double e = sp.q[k * SIM_NAXES + axis] - act.q[k * SIM_NAXES + axis];
    *area += e * sp.dt;
    *peak = fmax(*peak, fabs(e));
  }
  sim_traj_free(&cmd);
  sim_traj_free(&load);
  sim_traj_free(&sp);
  sim_traj_free(&act);
}

/* X of the default case (table encoder), Kvp x kvp_f, friction on or off,
 * 1000 N step: the area against the closed form within 1e-4 (asked: 1 %;
 * reached ~1e-7); without friction the peak against the continuous
 * two-mass cascade within 1 % (reached ~0.3 %). Returns the peak. */
static double check_x_step(int friction, double kvp_f) {
  sim_machine m;
  default_case(&m);
  sim_axis *a = &m.axis[SIM_X];
  a->kvp *= kvp_f;
  if (!friction) a->motor_friction = a->load_friction = 0;
  double F = 1000, area, peak, mm = 2 * M_PI / a->screw_lead;
  step_response(&m, SIM_X, F, &area, &peak);
  double kvp = sim_axis_kvp_eff(a), ti = sim_axis_ti_eff(a), kv = a->kv;
  double want = -F / kv * (ti / (mm * mm * kvp) + 1 / a->axial_stiffness);
  lin2 l = {a->motor_inertia, a->motor_damping, a->load_mass, a->load_damping, a->axial_stiffness, a->axial_damping,
            1 / mm, kv, kvp, ti, a->t_current, m.ctl.dead_time + m.ctl.posctrl_cycle / 2};
  char msg[240];
  snprintf(msg, sizeof msg, "X, %s, 1000 N step at standstill, Kvp x%.1f: area of the error (m s) vs -(F/Kv) (Ti/(m^2 "
           "Kvp) + 1/k)", friction ? "with friction" : "no friction", kvp_f);
  near(area, want, 1e-4, msg);
  if (!friction) {
    double rigid = continuous_peak(&l, F, 1), cont = continuous_peak(&l, F, 0);
    snprintf(msg, sizeof msg, "X, no friction, 1000 N step, Kvp x%.1f: peak error (m) vs the continuous two-mass "
             "cascade with Td = dead_time + Tp/2 (rigid axis, no Td: %.4g um)", kvp_f, rigid * 1e6);
    near(peak, cont, 1e-2, msg);
  } else {
    fprintf(stderr, "  peak with friction %.4g um\n", peak * 1e6);
  }
  return peak;
}

static void test_step_area_and_peak_vs_kvp(void **state) {
  (void)state;
  double p[3];
  const double f[3] = {0.5, 1, 2};
  for (int i = 0; i < 3; i++) p[i] = check_x_step(0, f[i]);
  /* a stiffer speed loop rejects the step sooner: a lower peak */
  assert_true(p[1] < p[0] && p[2] < p[1]);
  check_x_step(1, 1);
  /* the rotary axis: table encoder, no backlash, frictionless (a_frictionless); C through worm and gear */
  sim_machine m;
  default_case(&m);
  a_frictionless(&m, SIM_ENC_LOAD);
  sim_axis *a = &m.axis[SIM_A];
  a->backlash = a->backlash_comp = 0;
  double T = 200, area, peak, mm = a->gear_ratio * a->worm_ratio;
  step_response(&m, SIM_A, T, &area, &peak);
  double C = 1 / a->mesh_stiffness + 1 / (a->worm_ratio * a->worm_ratio * a->gear_stiffness);
  double want = -T / a->kv * (sim_axis_ti_eff(a) / (mm * mm * sim_axis_kvp_eff(a)) + C);
  char msg[200];
  snprintf(msg, sizeof msg, "A, 200 N m step at standstill: area of the error (rad s) vs -(T/Kv) (Ti/(m^2 Kvp) + C); "
           "peak %.4g urad", peak * 1e6);
  near(area, want, 1e-4, msg);
}

/* ---- (d) no disturbance and a zero one; threads; cache ------------------ */

/* All five axes with friction and backlash on sines: load NULL and load all
 * zeros agree within 1e-12 m (not required to be bit-identical: the plant
 * with the input has wider maps; in fact identical here); with a
 * disturbance, 1, 2, 1 threads give the same bits; a cache kept over calls
 * with, without, with, with the disturbance gives the bits of the calls
 * without a cache (an axis whose maps were built for the other kind
 * rebuilds them). */
static void test_null_zero_threads_cache(void **state) {
  (void)state;
  sim_machine m;
  nonlinear_machine(&m);
  sim_traj cmd = make_cmd(1.0, SIM_X, NULL, NULL), zero, load, a0, az, at[3];
  for (int i = 0; i < cmd.n; i++)
    for (int ax = 0; ax < SIM_NAXES; ax++)
      cmd.q[i * SIM_NAXES + ax] = (ax < SIM_A ? 2e-3 : 1 * DEG) * sin(2 * M_PI * (0.7 + 0.3 * ax) * i * cmd.dt);
  zero = make_load(&m, &cmd, SIM_X, NULL, NULL);
  double F = 1000;
  load = make_load(&m, &cmd, SIM_X, steps_and_ramp, &F);
  for (int i = 0; i < load.n; i++)
    for (int ax = 1; ax < SIM_NAXES; ax++) load.q[i * SIM_NAXES + ax] = (ax < SIM_A ? 0.5 : 0.2) * load.q[i * SIM_NAXES];
  run_opts r = {.mask = (1u << SIM_NAXES) - 1};
  assert_int_equal(run(&m, &cmd, NULL, &r, NULL, &a0), DYN_OK);
  assert_int_equal(run(&m, &cmd, &zero, &r, NULL, &az), DYN_OK);
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    double d = max_diff(&a0, &az, ax, NULL);
    fprintf(stderr, "axis %s: max |load NULL - load zero| = %.3g\n", sim_axis_names[ax], d);
    assert_close(d, 0, 1e-12, 0, "load NULL vs load all zeros");
  }
  const int threads[3] = {1, 2, 1};
  for (int i = 0; i < 3; i++) {
    r.threads = threads[i];
    assert_int_equal(run(&m, &cmd, &load, &r, NULL, &at[i]), DYN_OK);
  }
  size_t bytes = sizeof(double) * at[0].n * SIM_NAXES;
  assert_int_equal(memcmp(at[0].q, at[1].q, bytes), 0);
  assert_int_equal(memcmp(at[0].q, at[2].q, bytes), 0);
  /* a cache kept across calls with and without the disturbance: the same bits as no cache */
  sim_servo_cache *cache = NULL;
  assert_int_equal(sim_servo_cache_create(&cache, NULL), DYN_OK);
  r.cache = cache;
  r.threads = 0;
  const sim_traj *seq[4] = {&load, NULL, &load, &load};
  for (int i = 0; i < 4; i++) {
    sim_traj got;
    assert_int_equal(run(&m, &cmd, seq[i], &r, NULL, &got), DYN_OK);
    assert_int_equal(memcmp(got.q, seq[i] ? at[0].q : a0.q, bytes), 0);
    sim_traj_free(&got);
  }
  sim_servo_cache_free(&cache);
  sim_traj_free(&cmd);
  sim_traj_free(&zero);
  sim_traj_free(&load);
  sim_traj_free(&a0);
  sim_traj_free(&az);
  for (int i = 0; i < 3; i++) sim_traj_free(&at[i]);
}

/* ---- argument errors ---------------------------------------------------- */

static void expect_einval(const sim_machine *m, const sim_traj *cmd, const sim_traj *load, const char *field) {
  sim_servo_opts o;
  sim_traj sp, act;
  dyn_err err;
  sim_servo_opts_init(&o);
  o.load = load;
  assert_int_equal(sim_servo_follow(m, cmd, &o, &sp, &act, &err), DYN_EINVAL);
  fprintf(stderr, "%s\n", err.msg);
  assert_non_null(strstr(err.msg, field));
  assert_null(act.q);
  assert_null(sp.q);
}

static void test_bad_load(void **state) {
  (void)state;
  sim_machine m;
  default_case(&m);
  sim_traj cmd = make_cmd(0.1, SIM_X, NULL, NULL), load = make_load(&m, &cmd, SIM_X, NULL, NULL);
  load.n--;
  expect_einval(&m, &cmd, &load, "load.n");
  load.n++;
  load.dt *= 2;
  expect_einval(&m, &cmd, &load, "load.dt");
  load.dt /= 2;
  load.q[7 * SIM_NAXES + SIM_A] = NAN;
  expect_einval(&m, &cmd, &load, "load.q of axis A at position cycle 7");
  load.q[7 * SIM_NAXES + SIM_A] = INFINITY;
  expect_einval(&m, &cmd, &load, "load.q");
  load.q[7 * SIM_NAXES + SIM_A] = 0;
  double *q = load.q;
  load.q = NULL;
  expect_einval(&m, &cmd, &load, "load.q");
  load.q = q;
  sim_traj act;
  sim_servo_opts o;
  sim_servo_opts_init(&o);
  assert_null(o.load);
  o.load = &load;
  assert_int_equal(sim_servo_follow(&m, &cmd, &o, NULL, &act, NULL), DYN_OK);
  sim_traj_free(&act);
  sim_traj_free(&cmd);
  sim_traj_free(&load);
}

/* A disturbance the torque limit cannot hold (X: 36 N m at 2 pi / 10 mm
 * holds 22.6 kN) pushes the axis away: DYN_EUNSTABLE, the disturbance
 * blamed; just below the limit the axis holds its position. */
static void test_beyond_torque_limit(void **state) {
  (void)state;
  sim_machine m;
  default_case(&m);
  const sim_axis *a = &m.axis[SIM_X];
  double hold = a->torque_max * 2 * M_PI / a->screw_lead;
  step_ud s = {1.2 * hold, 0.05};
  sim_traj cmd = make_cmd(1.0, SIM_X, NULL, NULL), load = make_load(&m, &cmd, SIM_X, step_at, &s), act;
  sim_servo_opts o;
  dyn_err err;
  sim_servo_opts_init(&o);
  o.load = &load;
  assert_int_equal(sim_servo_follow(&m, &cmd, &o, NULL, &act, &err), DYN_EUNSTABLE);
  fprintf(stderr, "%s\n", err.msg);
  assert_non_null(strstr(err.msg, "axis X"));
  assert_non_null(strstr(err.msg, "load disturbance"));
  assert_null(act.q);
  double off, spread;
  sim_traj_free(&load);
  standstill(&m, SIM_X, 0.9 * hold, 1.5, &off, &spread);
  fprintf(stderr, "X with 0.9 of the holdable %.4g N: steady error %.3g m\n", hold, off);
  assert_true(fabs(off) < 1e-12);
  sim_traj_free(&cmd);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_fast_matches_cvodes),
      cmocka_unit_test(test_combined_matches_substeps),
      cmocka_unit_test(test_standstill_closed_loop),
      cmocka_unit_test(test_standstill_semi_closed),
      cmocka_unit_test(test_step_area_and_peak_vs_kvp),
      cmocka_unit_test(test_null_zero_threads_cache),
      cmocka_unit_test(test_bad_load),
      cmocka_unit_test(test_beyond_torque_limit),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
