/* G1 blocks under TRAORI (sim_feed_plan_blocks with SIM_BLOCKS_TRAORI)
 * against independent truth:
 *   - with a constant orientation the inverse kinematics is affine, so the
 *     plan is that of the same blocks as machine-axis lines (the planner
 *     whose corner, polygon and rounding speeds test_feed_blocks checks
 *     against closed forms), to rounding;
 *   - with the tool turning, the forward kinematics of every commanded
 *     sample lies on the programmed tool-tip line, its tool axis on the
 *     great circle between the block's orientations at the tip's fraction
 *     of the chord (ORIVECT), whereas the same blocks as machine-axis lines
 *     leave the line by micrometres;
 *   - a G642 corner: the tool tip's rounding is the parabola whose distance
 *     from the corner is d |t1 - t0| / 4 within CTOL, the tool axis within
 *     OTOL of the great circles;
 *   - a tighter limit never makes the cut of the S piece's TRAORI program
 *     shorter. */
#include "fixtures.h"
#include "testutil.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/io/case.h"
#include "dynacc/sim/geometry/kin.h"
#include "dynacc/sim/planning/blocks.h"
#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/planning/pass.h"

/* TRAORI blocks through the poses (tip[k], axis[k]), axes by the inverse
 * kinematics; u = chord length. */
static sim_blocks tool_blocks(const sim_machine *m, int n, const sim_vec3 *tip, const sim_vec3 *axis, double ctol,
                              double otol) {
  sim_blocks b = {0};
  sim_blocks_opts_init(&b.opts);
  b.opts.interp = SIM_BLOCKS_TRAORI;
  b.n = n;
  b.b = calloc((size_t)n, sizeof *b.b);
  double s = 0;
  for (int k = 0; k < n; k++) {
    dyn_err err;
    if (k) s += sim_v3_norm(sim_v3_sub(tip[k], tip[k - 1]));
    b.b[k].u = s;
    b.b[k].cl.tip = tip[k];
    b.b[k].cl.axis = sim_v3_unit(axis[k]);
    if (sim_ik(m, tip[k], b.b[k].cl.axis, k ? b.b[k - 1].q : NULL, b.b[k].q, &err)) fail_msg("ik: %s", err.msg);
    b.b[k].ctol = ctol;
    b.b[k].otol = otol;
  }
  return b;
}

static sim_vec3 tilted(double deg_x, double deg_y) {
  double ax = deg_x * M_PI / 180, ay = deg_y * M_PI / 180;
  return sim_v3_unit((sim_vec3){sin(ay), -sin(ax), cos(ax) * cos(ay)});
}

/* Constant orientation: the same motion as the machine-axis lines. */
static void test_translation(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  m.proc.feed = 3000 / 6e4;
  sim_vec3 tip[4] = {
      {0.04, 0.02, 0}, {0.09, 0.02, 0}, {0.09 + 0.05 * cos(0.5), 0.02 + 0.05 * sin(0.5), -0.01}, {0.12, 0.09, -0.01}};
  sim_vec3 ax[4];
  for (int k = 0; k < 4; k++) ax[k] = tilted(5, -3);
  for (int soft = 0; soft <= 1; soft++) {
    sim_blocks b = tool_blocks(&m, 4, tip, ax, 10e-6, 1e-3);
    sim_traj tt = tu_plan_blocks(&m, &b, soft);
    b.opts.interp = SIM_BLOCKS_AXES;
    sim_traj ta = tu_plan_blocks(&m, &b, soft);
    double dq = 0, du = 0;
    assert_int_equal(tt.n, ta.n);
    for (int i = 0; i < tt.n; i++) {
      du = fmax(du, fabs(tt.u[i] - ta.u[i]));
      for (int a = 0; a < SIM_NAXES; a++)
        dq = fmax(dq, fabs(tt.q[(size_t)i * SIM_NAXES + a] - ta.q[(size_t)i * SIM_NAXES + a]));
    }
    printf("constant orientation, %s: %d samples, TRAORI - machine axes: |du| "
           "%.3g m, |dq| %.3g\n",
           soft ? "SOFT" : "BRISK", tt.n, du, dq);
    assert_true(du < 1e-12 && dq < 1e-12);
    sim_traj_free(&tt);
    sim_traj_free(&ta);
    sim_blocks_free(&b);
  }
}

/* Distance of x from the line through p0, p1, and the fraction of its foot. */
static double line_dist(sim_vec3 x, sim_vec3 p0, sim_vec3 p1, double *f) {
  sim_vec3 d = sim_v3_sub(p1, p0);
  *f = sim_v3_dot(sim_v3_sub(x, p0), d) / sim_v3_dot(d, d);
  return sim_v3_norm(sim_v3_sub(x, sim_v3_add(p0, sim_v3_scale(d, *f))));
}

/* Two G64 blocks of 50 mm over which the tool turns by up to 12 deg, at 1500 mm/min. */
static sim_blocks turning_blocks(sim_machine *m) {
  *m = tu_default_machine();
  m->proc.feed = 1500 / 6e4;
  sim_vec3 tip[3] = {{0.03, 0.01, 0}, {0.08, 0.03, -0.005}, {0.11, 0.08, -0.005}};
  sim_vec3 ax[3] = {tilted(0, 0), tilted(8, 4), tilted(-2, 9)};
  return tool_blocks(m, 3, tip, ax, 0, 0);
}

/* The tool turning by 12 deg over two G64 blocks. */
static void test_on_lines(void **state) {
  (void)state;
  sim_machine m;
  sim_blocks b = turning_blocks(&m);
  double worst[2] = {0, 0}, worst_plane = 0, worst_frac = 0;
  for (int interp = SIM_BLOCKS_TRAORI; interp >= SIM_BLOCKS_AXES; interp--) {
    b.opts.interp = interp;
    sim_traj t = tu_plan_blocks(&m, &b, 1);
    int k = 1;
    for (int i = 0; i < t.n; i++) {
      sim_vec3 x, a;
      sim_fk(&m.kin, t.q + (size_t)i * SIM_NAXES, &x, &a);
      while (k < 2 && t.u[i] > b.b[k].u) k++;
      double f, d = line_dist(x, b.b[k - 1].cl.tip, b.b[k].cl.tip, &f);
      worst[interp] = fmax(worst[interp], d);
      if (interp != SIM_BLOCKS_TRAORI) continue;
      sim_vec3 a0 = b.b[k - 1].cl.axis, a1 = b.b[k].cl.axis, nrm = sim_v3_unit(sim_v3_cross(a0, a1));
      worst_plane = fmax(worst_plane, fabs(sim_v3_dot(a, nrm)));
      /* ORIVECT: the angle turned is the tip's fraction of the block's angle */
      double th = acos(sim_v3_dot(a0, a1)), turned = acos(fmin(1.0, sim_v3_dot(a0, a)));
      worst_frac = fmax(worst_frac, fabs(turned - f * th));
    }
    sim_traj_free(&t);
  }
  printf("tool turning: tip off its line %.3g m (TRAORI), %.3g m (machine "
         "axes); axis off the great circle %.3g, "
         "angle against the tip's fraction %.3g rad\n",
         worst[SIM_BLOCKS_TRAORI], worst[SIM_BLOCKS_AXES], worst_plane, worst_frac);
  assert_true(worst[SIM_BLOCKS_TRAORI] < 1e-9);
  assert_true(worst_plane < 1e-9 && worst_frac < 1e-8);
  assert_true(worst[SIM_BLOCKS_AXES] > 1e-6); /* linear axes leave the line: what TRAORI removes */
  sim_blocks_free(&b);
}

/* The smallest angle between the samples' tool axes and a. */
static double nearest_axis(const sim_machine *m, const sim_traj *t, sim_vec3 a) {
  double best = DBL_MAX;
  for (int i = 0; i < t->n; i++) {
    sim_vec3 x, o;
    sim_fk(&m->kin, t->q + (size_t)i * SIM_NAXES, &x, &o);
    best = fmin(best, sim_v3_norm(sim_v3_sub(o, a)));
  }
  return best;
}

static void check_rounding(double otol_deg, int soft, int interp) {
  sim_machine m = tu_default_machine();
  m.proc.feed = 300 / 6e4; /* 10 um per cycle: the samples resolve the rounding */
  double th = 0.5, ctol = 10e-6, otol = otol_deg * M_PI / 180;
  sim_vec3 c = {0.07, 0.03, 0};
  sim_vec3 tip[3] = {{c.x - 0.04, c.y, 0}, c, {c.x + 0.04 * cos(th), c.y + 0.04 * sin(th), 0}};
  sim_vec3 ax[3] = {tilted(0, 0), tilted(6, 3), tilted(2, 12)};
  sim_blocks b = tool_blocks(&m, 3, tip, ax, ctol, otol);
  b.opts.interp = interp;
  sim_vec3 t0 = sim_v3_unit(sim_v3_sub(tip[1], tip[0])), t1 = sim_v3_unit(sim_v3_sub(tip[2], tip[1]));
  sim_vec3 o0 = sim_v3_scale(sim_v3_sub(b.b[1].cl.axis, b.b[0].cl.axis), 1 / 0.04);
  sim_vec3 o1 = sim_v3_scale(sim_v3_sub(b.b[2].cl.axis, b.b[1].cl.axis), 1 / 0.04);
  double dtl = sim_v3_norm(sim_v3_sub(t1, t0)), dol = sim_v3_norm(sim_v3_sub(o1, o0));
  double d = fmin(0.02, fmin(4 * ctol / dtl, 4 * otol / dol)), want = d * dtl / 4, want_o = DBL_MAX;
  /* the orientation's parabola (x - d) o0 + x^2 (o1 - o0) / 4d comes nearest to
   * the corner's axis off its middle where |o0| != |o1|: its minimum, on a fine
   * grid */
  for (int i = 0; i <= 20000; i++) {
    double x = 2 * d * i / 20000;
    want_o = fmin(want_o,
                  sim_v3_norm(sim_v3_add(sim_v3_scale(o0, x - d), sim_v3_scale(sim_v3_sub(o1, o0), x * x / (4 * d)))));
  }
  sim_traj t = tu_plan_blocks(&m, &b, soft);
  double near = DBL_MAX, vmax = 0;
  for (int i = 0; i < t.n; i++) {
    sim_vec3 x, a;
    sim_fk(&m.kin, t.q + (size_t)i * SIM_NAXES, &x, &a);
    near = fmin(near, sim_v3_norm(sim_v3_sub(x, c)));
    if (i) vmax = fmax(vmax, (t.u[i] - t.u[i - 1]) / t.dt);
  }
  double half = 0.5 * vmax * t.dt, near_o = nearest_axis(&m, &t, b.b[1].cl.axis);
  double half_o = half * fmax(sim_v3_norm(o0), sim_v3_norm(o1));
  printf("%s G642 %s, OTOL %.3f deg: rounding half-length %.4f mm; tip nearest to the corner %.6f mm (closed form "
         "%.6f, CTOL %.4f), tool axis %.3g rad (closed form %.3g, OTOL %.3g)\n",
         interp == SIM_BLOCKS_TRAORI ? "ORIVECT" : "ORIAXES", soft ? "SOFT" : "BRISK", otol_deg, d * 1e3, near * 1e3, want * 1e3, ctol * 1e3, near_o, want_o, otol);
  assert_true(want <= ctol * (1 + 1e-9) && d * dol / 4 <= otol * (1 + 1e-9));
  assert_true(near >= want * (1 - 1e-6) && near <= sqrt(want * want + half * half) * (1 + 1e-6));
  /* the orientation's rounding is the parabola's to first order (docs/continuous-path.md); under ORIAXES that
   * of the rotary axes, not checked here */
  if (interp == SIM_BLOCKS_TRAORI) assert_true(near_o >= want_o * 0.97 && near_o <= sqrt(want_o * want_o + half_o * half_o) * 1.03);
  sim_traj_free(&t);
  sim_blocks_free(&b);
}

/* ORIAXES: the tool tip on its line as under ORIVECT, and the rotary axes
 * at the tip's fraction of the block on the line between the block ends'
 * (the closed form of linear axis interpolation), with G64 and under G642
 * the tip's rounding at the parabola's distance from the corner. */
static void test_oriaxes(void **state) {
  (void)state;
  sim_machine m;
  sim_blocks b = turning_blocks(&m);
  b.opts.interp = SIM_BLOCKS_TRAORI_AXES;
  sim_traj t = tu_plan_blocks(&m, &b, 1);
  double off = 0, rot = 0;
  int k = 1;
  for (int i = 0; i < t.n; i++) {
    const double *q = t.q + (size_t)i * SIM_NAXES;
    sim_vec3 x, a;
    sim_fk(&m.kin, q, &x, &a);
    while (k < 2 && t.u[i] > b.b[k].u) k++;
    double f, d = line_dist(x, b.b[k - 1].cl.tip, b.b[k].cl.tip, &f);
    off = fmax(off, d);
    for (int r = SIM_A; r <= SIM_B; r++)
      rot = fmax(rot, fabs(q[r] - (b.b[k - 1].q[r] + f * (b.b[k].q[r] - b.b[k - 1].q[r]))));
  }
  printf("ORIAXES, G64: tip off its line %.3g m, rotary axes off their lines at the tip's fraction %.3g rad\n", off, rot);
  assert_true(off < 1e-9 && rot < 1e-9);
  sim_traj_free(&t);
  sim_blocks_free(&b);
}

/* A block whose end, as given, is another turn of B than the inverse
 * kinematics continued along the block reaches: refused, naming the block
 * and the axis. */
static void test_branch_refused(void **state) {
  (void)state;
  sim_machine m;
  sim_blocks b = turning_blocks(&m);
  b.b[2].q[SIM_B] += 2 * M_PI;
  sim_traj t;
  dyn_err err;
  int rc = sim_feed_plan_blocks(&m, &b, m.proc.feed, 1, m.ctl.ipo_cycle, &t, &err);
  printf("refused (%d): %s\n", rc, err.msg);
  assert_int_equal(rc, DYN_EINVAL);
  assert_non_null(strstr(err.msg, "block 2 ("));
  assert_non_null(strstr(err.msg, "axis B reaches"));
  sim_blocks_free(&b);
}

/* G642 at a corner of the tip's path with the tool turning: once with the
 * rounding's length set by CTOL, once by OTOL. The rounding's middle passes
 * the corner at d |t1 - t0| / 4 (tool tip) and d |o1 - o0| / 4 (tool axis,
 * o the orientation's change per unit chord), the nearest sample within
 * half a cycle's travel of it. */
static void test_rounding(void **state) {
  (void)state;
  for (int bind = 0; bind <= 1; bind++)
    for (int soft = 0; soft <= 1; soft++) check_rounding(bind ? 0.003 : 0.05, soft, SIM_BLOCKS_TRAORI);
  check_rounding(0.05, 1, SIM_BLOCKS_TRAORI_AXES);
}

static double cut_time(const sim_machine *m, const sim_blocks *b, int soft) {
  sim_traj t = tu_plan_blocks(m, b, soft);
  double T = (t.n - 1) * t.dt;
  sim_traj_free(&t);
  return T;
}

/* The S piece's first pass as TRAORI blocks: each limit of each axis
 * lowered by 30 % in turn never shortens the cut (SOFT and BRISK). */
static void test_monotone(void **state) {
  (void)state;
  sim_machine m;
  sim_piece pc;
  sim_toolpath tp;
  tu_piece_load(SIM_PIECE_S, &m, &pc, &tp);
  dyn_err err;
  sim_blocks b;
  m.prog.traori = 1; /* the blocks of program.interpolation: traori */
  if (sim_pass_blocks(&m, &tp.pass[0], &b, &err)) fail_msg("blocks: %s", err.msg);
  m.proc.feed = 3000 / 6e4;
  for (int soft = 0; soft <= 1; soft++) {
    double t0 = cut_time(&m, &b, soft), worst = DBL_MAX;
    for (int ax = 0; ax < SIM_NAXES; ax++)
      for (int lim = 0; lim < 3; lim++) {
        if (lim == 2 && !soft) continue;
        sim_machine mm = m;
        double *p[3] = {&mm.axis[ax].vmax, &mm.axis[ax].amax, &mm.axis[ax].jmax};
        *p[lim] *= 0.7;
        double t1 = cut_time(&mm, &b, soft);
        worst = fmin(worst, t1 - t0);
        if (t1 < t0)
          fail_msg("%s: axis %s limit %d lowered: %.6f s < %.6f s", soft ? "SOFT" : "BRISK", sim_axis_names[ax], lim,
                   t1, t0);
      }
    printf("S piece pass 1, TRAORI, %s at 3000 mm/min: cut %.3f s, the "
           "smallest change with a limit lowered %+.4f s\n",
           soft ? "SOFT" : "BRISK", t0, worst);
  }
  sim_blocks_free(&b);
  tu_piece_free(&pc, &tp);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_translation),
      cmocka_unit_test(test_on_lines),
      cmocka_unit_test(test_rounding),
      cmocka_unit_test(test_oriaxes),
      cmocka_unit_test(test_branch_refused),
      cmocka_unit_test(test_monotone),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
