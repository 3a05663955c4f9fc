/* The feed planner on the real test pieces of the default machine: the S
 * piece (both side surfaces), the cone frustum and the ISO 230-4 circle.
 * Every axis' velocity, acceleration and jerk, by backward differences of
 * the interpolator samples (counting the rest before the start and after
 * the end), stay within the machine's limits; the pass starts and ends at
 * rest at the ends of its path; the tool tip runs at most at the programmed
 * feed (to 1e-3, the resolution of the planner's arc-length table). Also with
 * tight limits: on the S piece and the cone they bind (acceleration and jerk
 * reach 0.97 and 0.99 of their limits, the tool tip slows below 85 % of the
 * feed); on the circle they do not (0.77 and 0.80, the feed is held). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "testutil.h"
#include "fixtures.h"

#include "dynacc/io/case.h"
#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/geometry/kin.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/geometry/toolpath.h"

/* The worst ratio |difference| / limit of order k (1 v, 2 a, 3 j) over all
 * axes and samples; rest is assumed outside the samples. */
static double worst_ratio(const sim_machine *m, const sim_traj *t, int k) {
  double worst = 0;
  int n = t->n;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &m->axis[ax];
    double lim = k == 1 ? a->vmax : k == 2 ? a->amax : a->jmax;
    for (int i = 0; i < n + k; i++) {
      double q[4];
      for (int j = 0; j <= k; j++) {
        int s = i - j;
        s = s < 0 ? 0 : s >= n ? n - 1 : s;
        q[j] = t->q[s * SIM_NAXES + ax];
      }
      double d = k == 1 ? q[0] - q[1] : k == 2 ? q[0] - 2 * q[1] + q[2] : q[0] - 3 * q[1] + 3 * q[2] - q[3];
      worst = fmax(worst, fabs(d) / pow(t->dt, k) / lim);
    }
  }
  return worst;
}

/* Highest tool-tip speed over the samples, from forward kinematics. */
static double max_tip_speed(const sim_machine *m, const sim_traj *t) {
  double vmax = 0;
  sim_vec3 prev, tip;
  sim_fk(&m->kin, t->q, &prev, NULL);
  for (int i = 1; i < t->n; i++) {
    sim_fk(&m->kin, t->q + (size_t)i * SIM_NAXES, &tip, NULL);
    vmax = fmax(vmax, sim_v3_norm(sim_v3_sub(tip, prev)) / t->dt);
    prev = tip;
  }
  return vmax;
}

/* What the planner reached on a piece, over all its passes: the worst ratio
 * to the limit of velocity, acceleration and jerk, and the highest tip speed
 * (m/s). */
typedef struct {
  double v, a, j, tip;
} reached;

static reached check_piece(const sim_machine *m, int kind, const char *what) {
  reached r = {0, 0, 0, 0};
  sim_piece pc;
  sim_toolpath tp;
  dyn_err err;
  assert_int_equal(sim_piece_build(m, kind, &pc, &err), DYN_OK);
  assert_int_equal(sim_toolpath_build(m, &pc, &tp, &err), DYN_OK);
  for (int p = 0; p < tp.npass; p++) {
    sim_traj t;
    int rc = sim_feed_plan(m, &tp.pass[p], m->proc.feed, m->ctl.ipo_cycle, &t, &err);
    if (rc) fail_msg("%s pass %d: %s", what, p + 1, err.msg);
    double rv = worst_ratio(m, &t, 1), ra = worst_ratio(m, &t, 2), rj = worst_ratio(m, &t, 3);
    double tip = max_tip_speed(m, &t);
    printf("%s pass %d: %d samples, v %.3f a %.3f j %.3f of the limits, tip speed max %.6g mm/min\n", what, p + 1,
           t.n, rv, ra, rj, tip * 60e3);
    r.v = fmax(r.v, rv);
    r.a = fmax(r.a, ra);
    r.j = fmax(r.j, rj);
    r.tip = fmax(r.tip, tip);
    assert_true(rv <= 1 + 1e-9 && ra <= 1 + 1e-9 && rj <= 1 + 1e-9);
    assert_close(t.u[0], tp.pass[p].u0, 0, 1e-12, "starts at u0");
    assert_close(t.u[t.n - 1], tp.pass[p].u1, 1e-12, 1e-12, "ends at u1");
    /* the planner holds the feed on its arc-length table (nodes every 0.1 mm
     * or 1 mrad of tool rotation); where the tool axis turns fast the true
     * tip speed exceeds it by a few 1e-4 (docs/feed-planning.md) */
    assert_true(tip <= m->proc.feed * (1 + 1e-3));
    sim_traj_free(&t);
  }
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
  return r;
}

static void test_default_limits(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  check_piece(&m, SIM_PIECE_S, "S piece");
  check_piece(&m, SIM_PIECE_CONE, "cone");
  check_piece(&m, SIM_PIECE_CIRCLE, "circle");
}

/* Tight limits: rotary axes slow, linear acceleration and jerk low. On the S
 * piece and the cone the acceleration and jerk limits bind (reached to within
 * 3 % and 1 %) and slow the tool tip below 85 % of the 800 mm/min feed
 * (S piece 650 mm/min at most, cone 623). On the circle they do not bind: its
 * steady revolution needs only v^2/R = 0.0036 m/s^2 and its start and stop
 * ramps reach 0.77 of the acceleration and 0.80 of the jerk limit, so it runs
 * at the programmed feed. */
static void test_binding_limits(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  dyn_err err;
  const char *sets[] = {"A.accel=0.002", "B.accel=0.002", "A.jerk=0.02", "B.jerk=0.02",
                        "X.jerk=0.05",   "Y.jerk=0.05",   "X.accel=0.02", "Y.accel=0.02"};
  for (size_t i = 0; i < sizeof sets / sizeof sets[0]; i++)
    assert_int_equal(io_case_apply_set(&m, sets[i], &err), DYN_OK);
  const double feed = m.proc.feed;
  reached s = check_piece(&m, SIM_PIECE_S, "S piece, tight limits");
  assert_true(s.a >= 0.97 && s.j >= 0.99);
  assert_true(s.tip < 0.85 * feed);
  reached c = check_piece(&m, SIM_PIECE_CONE, "cone, tight limits");
  assert_true(c.a >= 0.97 && c.j >= 0.99);
  assert_true(c.tip < 0.85 * feed);
  reached o = check_piece(&m, SIM_PIECE_CIRCLE, "circle, tight limits");
  assert_true(o.a > 0.72 && o.a < 0.82);
  assert_true(o.j > 0.75 && o.j < 0.85);
  assert_true(o.tip > (1 - 1e-3) * feed);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_default_limits), cmocka_unit_test(test_binding_limits)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
