/* Continuous-path control over G1 blocks (sim_feed_plan_blocks) against
 * closed forms: the speed at a single corner under each rule (G64 kink,
 * G642 rounding, SOFT / BRISK, overload factor 1), a G1 polygon of a circle
 * (the kink rule, the one-cycle-per-block rule, the rounding approaching the
 * smooth circle), the limits at every interpolation cycle on the S piece's
 * program, and monotonicity in every limit over random limit sets. */
#include "testutil.h"
#include "fixtures.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/io/case.h"
#include "dynacc/sim/planning/blocks.h"
#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/planning/pass.h"

/* The planner's design margins (sim/planning/feed_impl.h) and the share of
 * amax it gives the curvature inside a rounding. */
#define MARGIN 0.99
#define SHARE_A 0.75

/* Blocks through the points (x, y) of the X-Y plane: the machine axes X, Y
 * and the tool tip equal them, the other axes stand; u = chord length. */
static sim_blocks xy_blocks(int n, const double *x, const double *y, double ctol) {
  sim_blocks b = {0};
  b.n = n;
  b.b = calloc((size_t)n, sizeof *b.b);
  double s = 0;
  for (int k = 0; k < n; k++) {
    if (k) s += hypot(x[k] - x[k - 1], y[k] - y[k - 1]);
    b.b[k].u = s;
    b.b[k].q[SIM_X] = x[k];
    b.b[k].q[SIM_Y] = y[k];
    b.b[k].cl.tip = (sim_vec3){x[k], y[k], 0};
    b.b[k].cl.axis = (sim_vec3){0, 0, 1};
    b.b[k].ctol = ctol;
    b.b[k].otol = ctol > 0 ? 1 : 0;
  }
  return b;
}

/* Path speed of sample i (first difference of u = chord length). */
static double speed_at(const sim_traj *t, int i) { return (t->u[i] - t->u[i - 1]) / t->dt; }

/* The smallest speed of the samples whose u lies within [u0, u1]. */
static double min_speed(const sim_traj *t, double u0, double u1) {
  double v = DBL_MAX;
  for (int i = 1; i < t->n; i++)
    if (t->u[i] >= u0 && t->u[i - 1] <= u1) v = fmin(v, speed_at(t, i));
  return v;
}

/* Two 100 mm blocks, +X then turned by theta. */
static sim_blocks corner(double theta, double ctol) {
  double x[3] = {0, 0.1, 0.1 + 0.1 * cos(theta)}, y[3] = {0, 0, 0.1 * sin(theta)};
  return xy_blocks(3, x, y, ctol);
}

/* G64: the path speed at the kink lets every axis' velocity jump stay within
 * amax (MD32310 - 1) ipo_cycle: v = margin amax (ovl - 1) dt / |delta g_i|, the
 * smallest over X (delta g = cos theta - 1) and Y (sin theta). */
static void test_corner_kink(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  m.proc.feed = 5000 / 6e4;
  const double thetas[] = {0.02, 0.1, 0.5, 1.5};
  for (size_t i = 0; i < sizeof thetas / sizeof thetas[0]; i++) {
    double th = thetas[i], dt = m.ctl.ipo_cycle;
    double vx = MARGIN * m.axis[SIM_X].amax * (m.axis[SIM_X].accel_ovl - 1) * dt / (1 - cos(th));
    double vy = MARGIN * m.axis[SIM_Y].amax * (m.axis[SIM_Y].accel_ovl - 1) * dt / sin(th);
    double want = fmin(m.proc.feed, fmin(vx, vy));
    for (int soft = 0; soft <= 1; soft++) {
      sim_blocks b = corner(th, 0);
      sim_traj t = tu_plan_blocks(&m, &b, soft);
      double got = min_speed(&t, 0.1 - 1e-3, 0.1 + 1e-3);
      printf("kink %.2f rad %s: corner speed %.4f mm/s, closed form %.4f mm/s\n", th, soft ? "SOFT" : "BRISK",
             got * 1e3, want * 1e3);
      /* the samples straddle the corner: their speed is the profile's within a cycle's change */
      assert_close(got, want, 0, 0.02, "speed at the kink");
      sim_traj_free(&t);
      sim_blocks_free(&b);
    }
  }
}

/* MD32310 = 1: only tangential transitions at speed; a kink stops the path. */
static void test_corner_no_overload(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  for (int ax = 0; ax < SIM_NAXES; ax++) m.axis[ax].accel_ovl = 1;
  sim_blocks b = corner(0.1, 0);
  sim_traj t = tu_plan_blocks(&m, &b, 1);
  assert_true(min_speed(&t, 0.1 - 1e-5, 0.1 + 1e-5) < 1e-3 * m.proc.feed);
  sim_traj_free(&t);
  sim_blocks_free(&b);
}

/* G642: a rounding over +-d with d = min(L / 2, 4 CTOL / |delta t|), the
 * tool tip within CTOL of the corner; its speed sqrt(share margin amax 2 d /
 * |delta g_i|) and, under SOFT, at its ends sqrt(margin MD32432 dt 2 d /
 * |delta g_i|). The deviation from the corner is d |delta t| / 4 = CTOL. */
static void test_corner_rounding(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  m.proc.feed = 5000 / 6e4;
  double th = 0.5, ctol = 0.01e-3, dt = m.ctl.ipo_cycle, dtl = 2 * sin(th / 2);
  double d = fmin(0.05, 4 * ctol / dtl), dg[2] = {1 - cos(th), sin(th)};
  for (int soft = 0; soft <= 1; soft++) {
    double want = m.proc.feed;
    for (int ax = SIM_X; ax <= SIM_Y; ax++) {
      const sim_axis *a = &m.axis[ax];
      want = fmin(want, sqrt(SHARE_A * MARGIN * a->amax * 2 * d / dg[ax]));
      double jt = a->trans_jerk > 0 ? a->trans_jerk : a->jmax;
      if (soft) want = fmin(want, sqrt(MARGIN * jt * dt * 2 * d / dg[ax]));
    }
    sim_blocks b = corner(th, ctol);
    sim_traj t = tu_plan_blocks(&m, &b, soft);
    double got = min_speed(&t, 0.1 - d, 0.1 + d);
    /* the deviation of the commanded tool tip from the corner point */
    double dev = DBL_MAX;
    for (int i = 0; i < t.n; i++)
      dev = fmin(dev, hypot(t.q[(size_t)i * SIM_NAXES + SIM_X] - 0.1, t.q[(size_t)i * SIM_NAXES + SIM_Y]));
    printf("rounding %s: d %.4f mm, speed %.4f mm/s (closed form %.4f), corner deviation %.5f mm (CTOL %.5f)\n",
           soft ? "SOFT" : "BRISK", d * 1e3, got * 1e3, want * 1e3, dev * 1e3, ctol * 1e3);
    assert_close(got, want, 0, 0.02, "speed in the rounding");
    /* the nearest sample is within a cycle's travel of the middle of the blend */
    assert_close(dev, ctol, got * dt, 0, "deviation of the rounding from the corner");
    /* faster than the kink rule allows: G642 rounds only where that pays */
    double vk = MARGIN * m.axis[SIM_Y].amax * (m.axis[SIM_Y].accel_ovl - 1) * dt / sin(th);
    assert_true(got > vk);
    sim_traj_free(&t);
    sim_blocks_free(&b);
  }
}

/* A G1 polygon of a circle of radius R with N blocks (G64): the kink rule
 * gives v = margin amax (ovl - 1) dt / |delta g|, |delta g_i| <= 2 sin(pi / N),
 * and a block must last one cycle: v <= L / dt. The steady speed on the
 * circle is the smallest of these and the feed. */
static sim_blocks polygon(int nseg, double r, double turns, double ctol) {
  int n = (int)(nseg * turns) + 1;
  double *x = malloc((size_t)n * sizeof *x), *y = malloc((size_t)n * sizeof *y);
  for (int k = 0; k < n; k++) {
    double a = 2 * M_PI * k / nseg;
    x[k] = r * cos(a);
    y[k] = r * sin(a);
  }
  sim_blocks b = xy_blocks(n, x, y, ctol);
  free(x);
  free(y);
  return b;
}

static void test_polygon(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  m.proc.feed = 3000 / 6e4;
  double r = 0.05, dt = m.ctl.ipo_cycle;
  const int nseg[] = {64, 512, 4096, 20000};
  for (size_t i = 0; i < sizeof nseg / sizeof nseg[0]; i++) {
    int n = nseg[i];
    double len = 2 * r * sin(M_PI / n), dg = 2 * sin(M_PI / n);
    double vk = MARGIN * fmin(m.axis[SIM_X].amax * (m.axis[SIM_X].accel_ovl - 1),
                              m.axis[SIM_Y].amax * (m.axis[SIM_Y].accel_ovl - 1)) * dt / dg;
    double want = fmin(m.proc.feed, fmin(vk, len / dt));
    sim_blocks b = polygon(n, r, 3, 0);
    sim_traj t = tu_plan_blocks(&m, &b, 1);
    /* the second turn: steady */
    double s_turn = b.b[b.n - 1].u / 3, got = min_speed(&t, s_turn, 2 * s_turn);
    printf("polygon N %d (block %.4f mm): speed %.3f mm/s, kink %.3f, one block per cycle %.3f, feed %.3f\n", n,
           len * 1e3, got * 1e3, vk * 1e3, len / dt * 1e3, m.proc.feed * 1e3);
    /* the kink bound holds at the worst-aligned corners; corners between
     * them allow more, so the minimum over a turn equals it within the
     * alignment of the corners with the axes (2 % for N >= 64) */
    assert_close(got, want, 0, 0.02, "steady speed on the polygon");
    sim_traj_free(&t);
    sim_blocks_free(&b);
  }
}

/* G642 on the polygon: the roundings, d = min(L / 2, 4 CTOL / |delta t|),
 * cover more of the blocks as N grows, and the speed approaches the smooth
 * circle's curvature limit sqrt(share margin amax R) (reached once d = L / 2),
 * until a block lasts less than a cycle (v = L / dt). */
static void test_polygon_rounding(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  m.proc.feed = 18000 / 6e4;
  m.ctl.lookahead_blocks = 100000; /* the look-ahead sees the whole circle */
  double r = 0.02, ctol = 0.02e-3, amin = fmin(m.axis[SIM_X].amax, m.axis[SIM_Y].amax), dt = m.ctl.ipo_cycle;
  double circle = sqrt(SHARE_A * MARGIN * amin * r);
  const int nseg[] = {32, 64, 128, 512};
  for (size_t i = 0; i < sizeof nseg / sizeof nseg[0]; i++) {
    int n = nseg[i];
    double len = 2 * r * sin(M_PI / n), dg = 2 * sin(M_PI / n), d = fmin(len / 2, 4 * ctol / dg);
    double want = fmin(fmin(m.proc.feed, len / dt), sqrt(SHARE_A * MARGIN * amin * 2 * d / dg));
    sim_blocks b = polygon(n, r, 3, ctol);
    sim_traj t = tu_plan_blocks(&m, &b, 0);
    double s_turn = b.b[b.n - 1].u / 3, got = min_speed(&t, s_turn, 2 * s_turn);
    printf("rounded polygon N %d: d %.4f mm of %.4f, speed %.3f mm/s (closed form %.3f), smooth circle %.3f mm/s\n",
           n, d * 1e3, len * 1e3, got * 1e3, want * 1e3, circle * 1e3);
    assert_close(got, want, 0, 0.02, "steady speed on the rounded polygon");
    if (d == len / 2 && len / dt > circle) assert_close(got, circle, 0, 0.02, "the smooth circle's speed");
    sim_traj_free(&t);
    sim_blocks_free(&b);
  }
}

/* The look-ahead: collinear blocks (no transition slows the path) of length
 * L, seen la at a time, let the path stop within the last one it sees:
 * v <= sqrt(2 a (la - 1) L) at a block's end, a = margin amax. */
static void test_lookahead(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  m.proc.feed = 20000 / 6e4;
  double len = 0.2e-3, x[401], y[401];
  for (int k = 0; k <= 400; k++) x[k] = k * len, y[k] = 0;
  const int las[] = {2, 5, 20, 1000};
  for (size_t i = 0; i < sizeof las / sizeof las[0]; i++) {
    m.ctl.lookahead_blocks = las[i];
    sim_blocks b = xy_blocks(401, x, y, 0);
    sim_traj t = tu_plan_blocks(&m, &b, 0);
    double want = fmin(fmin(m.proc.feed, len / m.ctl.ipo_cycle), sqrt(2 * MARGIN * m.axis[SIM_X].amax * (las[i] - 1) * len));
    double got = 0;
    for (int k = 1; k < t.n; k++) got = fmax(got, speed_at(&t, k));
    printf("look-ahead %d blocks of %.2f mm: top speed %.3f mm/s, closed form %.3f mm/s\n", las[i], len * 1e3,
           got * 1e3, want * 1e3);
    /* the limit holds on nodes every 0.1 mm: between them the bound of the
     * block start (one block further) applies */
    assert_true(got <= sqrt(2 * MARGIN * m.axis[SIM_X].amax * las[i] * len) * (1 + 1e-9));
    assert_true(got >= want * (1 - 0.02));
    sim_traj_free(&t);
    sim_blocks_free(&b);
  }
}

/* The S piece's program, machine axes and TRAORI: every axis' backward differences within the
 * limits at every cycle, except near block ends: there acceleration within
 * amax MD32310 and jerk within jmax + 2 amax (MD32310 - 1) / dt + MD32432. */
static void check_limits(const sim_machine *m, const sim_blocks *b, const sim_traj *t, int soft) {
  double dt = t->dt;
  int kb = 1;
  for (int i = 3; i < t->n; i++) {
    while (kb < b->n - 1 && b->b[kb].u < t->u[i - 3]) kb++;
    int near = kb < b->n - 1 && b->b[kb].u <= t->u[i];
    /* roundings start up to half a block before the end: widen to the neighbours' ends */
    near |= kb > 0 && t->u[i - 3] - b->b[kb - 1].u < 0.5 * (b->b[kb].u - b->b[kb - 1].u);
    near |= kb < b->n - 1 && b->b[kb].u - t->u[i] < 0.5 * (b->b[kb + 1].u - b->b[kb].u);
    for (int ax = 0; ax < SIM_NAXES; ax++) {
      const sim_axis *a = &m->axis[ax];
      const double *q = t->q + (size_t)i * SIM_NAXES + ax;
      double v = (q[0] - q[-SIM_NAXES]) / dt, acc = (q[0] - 2 * q[-SIM_NAXES] + q[-2 * SIM_NAXES]) / (dt * dt);
      double jrk = (q[0] - 3 * q[-SIM_NAXES] + 3 * q[-2 * SIM_NAXES] - q[-3 * SIM_NAXES]) / (dt * dt * dt);
      double jt = a->trans_jerk > 0 ? a->trans_jerk : a->jmax;
      double alim = near ? a->amax * a->accel_ovl : a->amax;
      double jlim = near ? a->jmax + 2 * a->amax * (a->accel_ovl - 1) / dt + jt : a->jmax;
      if (!(fabs(v) <= a->vmax * (1 + 1e-9)) || !(fabs(acc) <= alim * (1 + 1e-9)) ||
          (soft && !(fabs(jrk) <= jlim * (1 + 1e-9))))
        fail_msg("sample %d axis %s: v %g a %g j %g (limits %g %g %g)", i, sim_axis_names[ax], v, acc, jrk, a->vmax,
                 alim, jlim);
    }
  }
}

static void test_s_piece_limits(void **state) {
  (void)state;
  sim_machine m;
  sim_piece pc;
  sim_toolpath tp;
  tu_piece_load(SIM_PIECE_S, &m, &pc, &tp);
  dyn_err err;
  for (int traori = 0; traori <= 1; traori++)
    for (int soft = 0; soft <= 1; soft++)
      for (int p = 0; p < tp.npass; p++) {
        sim_blocks b;
        m.prog.traori = traori; /* the axes on lines, or on TRAORI's curves */
        if (sim_pass_blocks(&m, &tp.pass[p], &b, &err)) fail_msg("blocks: %s", err.msg);
        m.proc.feed = 2000 / 6e4; /* fast enough that the limits bind */
        sim_traj t = tu_plan_blocks(&m, &b, soft);
        check_limits(&m, &b, &t, soft);
        assert_close(t.u[0], b.b[0].u, 0, 1e-15, "starts at the first block");
        assert_close(t.u[t.n - 1], b.b[b.n - 1].u, 0, 1e-12, "ends at the last block");
        sim_traj_free(&t);
        sim_blocks_free(&b);
      }
  tu_piece_free(&pc, &tp);
}

/* A tighter limit never makes the motion shorter: random limit sets on a
 * wavy five-axis block sequence, each limit of each axis lowered in turn. */
static sim_blocks wavy_blocks(int n) {
  sim_blocks b = {0};
  b.n = n;
  b.b = calloc((size_t)n, sizeof *b.b);
  double s = 0;
  for (int k = 0; k < n; k++) {
    double t = k * 0.01;
    double q[SIM_NAXES] = {0.05 * t, 0.02 * sin(3 * t), 0.005 * cos(2 * t), 0.2 * sin(t), 0.3 * sin(1.7 * t)};
    memcpy(b.b[k].q, q, sizeof q);
    b.b[k].cl.tip = (sim_vec3){q[0], q[1], q[2]};
    b.b[k].cl.axis = sim_v3_unit((sim_vec3){sin(q[4]), -sin(q[3]), 1});
    if (k) s += sim_v3_norm(sim_v3_sub(b.b[k].cl.tip, b.b[k - 1].cl.tip));
    b.b[k].u = s;
    b.b[k].ctol = (k % 3) ? 5e-6 : 0; /* some G642, some G64 transitions */
    b.b[k].otol = 1e-3;
  }
  return b;
}

static double uniform(unsigned *st) {
  *st = *st * 1103515245u + 12345u;
  return ((*st >> 8) & 0xffffff) / (double)0x1000000;
}

static void test_monotone(void **state) {
  (void)state;
  sim_machine m0 = tu_default_machine();
  m0.proc.feed = 3000 / 6e4;
  sim_blocks b = wavy_blocks(400);
  unsigned st = 12345;
  int checked = 0, slower = 0;
  for (int trial = 0; trial < 12; trial++) {
    sim_machine m = m0;
    for (int ax = 0; ax < SIM_NAXES; ax++) {
      m.axis[ax].vmax *= 0.05 + 0.95 * uniform(&st);
      m.axis[ax].amax *= 0.05 + 0.95 * uniform(&st);
      m.axis[ax].jmax *= 0.05 + 0.95 * uniform(&st);
      m.axis[ax].accel_ovl = 1 + 0.5 * uniform(&st);
    }
    int soft = trial % 2;
    sim_traj t0 = tu_plan_blocks(&m, &b, soft);
    for (int ax = 0; ax < SIM_NAXES; ax++)
      for (int which = 0; which < 4; which++) {
        sim_machine mt = m;
        double f = 0.5 + 0.45 * uniform(&st);
        double *lim[4] = {&mt.axis[ax].vmax, &mt.axis[ax].amax, &mt.axis[ax].jmax, &mt.axis[ax].accel_ovl};
        *lim[which] = which == 3 ? 1 + (*lim[which] - 1) * f : *lim[which] * f;
        sim_traj t1 = tu_plan_blocks(&mt, &b, soft);
        if (t1.n < t0.n)
          fail_msg("trial %d, axis %s, limit %d x %.3f: %d samples, %d before", trial, sim_axis_names[ax], which, f,
                   t1.n, t0.n);
        checked++;
        slower += t1.n > t0.n;
        sim_traj_free(&t1);
      }
    sim_traj_free(&t0);
  }
  printf("monotone: %d lowered limits, %d made the motion longer, none shorter\n", checked, slower);
  /* the check can fail: most lowered limits bind somewhere */
  assert_true(slower > checked / 4);
  sim_blocks_free(&b);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_corner_kink),    cmocka_unit_test(test_corner_no_overload),
      cmocka_unit_test(test_corner_rounding), cmocka_unit_test(test_polygon),
      cmocka_unit_test(test_polygon_rounding), cmocka_unit_test(test_lookahead),
      cmocka_unit_test(test_s_piece_limits),
      cmocka_unit_test(test_monotone),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
