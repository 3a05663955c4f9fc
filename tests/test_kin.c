/* Kinematics: closed-form FK against the 4x4 transform product, the paper's
 * expansion, IK round trips, branch continuity over B = 180 deg, the
 * singularity and the travel messages. */
#include "testutil.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "sim/kin.h"

#define DEG (M_PI / 180.0)

/* Deterministic uniform numbers in [lo, hi) (xorshift64*). */
static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double urand(double lo, double hi) {
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  uint64_t r = rng_state * 2685821657736338717ull;
  return lo + (hi - lo) * ((double)(r >> 11) / 9007199254740992.0);
}

static sim_vec3 rand_vec(double s) { return sim_v3(urand(-s, s), urand(-s, s), urand(-s, s)); }

/* A machine with wide travels and the default case's workpiece origin. */
static sim_machine test_machine(int with_offsets) {
  sim_machine m;
  memset(&m, 0, sizeof m);
  m.kin.tool_length = 0.12;
  m.kin.wp_origin = sim_v3(-0.153, -0.097, 0.1);
  if (with_offsets) {
    m.kin.a_offset = sim_v3(0.004, -0.012, 0.25);
    m.kin.b_offset = sim_v3(-0.0021, 0.0033, -0.15);
    m.kin.wp_rot = sim_v3(0.002, -0.0013, 0.03);
  }
  for (int i = 0; i < SIM_NAXES; i++) {
    m.axis[i].travel_min = -5.0;
    m.axis[i].travel_max = 5.0;
  }
  m.axis[SIM_A].travel_min = -110 * DEG;
  m.axis[SIM_A].travel_max = 110 * DEG;
  m.axis[SIM_B].travel_min = -1e4;
  m.axis[SIM_B].travel_max = 1e4;
  return m;
}

static void rand_q(double q[SIM_NAXES], double a_lo, double a_hi, double b_lo, double b_hi) {
  q[SIM_X] = urand(-0.4, 0.4);
  q[SIM_Y] = urand(-0.3, 0.3);
  q[SIM_Z] = urand(-0.6, 0.05);
  q[SIM_A] = urand(a_lo, a_hi);
  q[SIM_B] = urand(b_lo, b_hi);
}

static void test_fk_closed_form_equals_transforms(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  for (int it = 0; it < 2000; it++) {
    m.kin.a_offset = rand_vec(0.3);
    m.kin.b_offset = rand_vec(0.3);
    m.kin.wp_origin = rand_vec(0.3);
    m.kin.wp_rot = rand_vec(0.5);
    m.kin.tool_length = urand(0.05, 0.3);
    double q[SIM_NAXES];
    rand_q(q, -M_PI, M_PI, -4 * M_PI, 4 * M_PI);
    sim_vec3 t1, k1, t2, k2;
    sim_fk(&m.kin, q, &t1, &k1);
    sim_fk_transforms(&m.kin, q, &t2, &k2);
    assert_close(t1.x, t2.x, 1e-12, 0, "FK tip x: closed form vs transform product");
    assert_close(t1.y, t2.y, 1e-12, 0, "FK tip y: closed form vs transform product");
    assert_close(t1.z, t2.z, 1e-12, 0, "FK tip z: closed form vs transform product");
    assert_close(k1.x, k2.x, 1e-12, 0, "FK axis x: closed form vs transform product");
    assert_close(k1.y, k2.y, 1e-12, 0, "FK axis y: closed form vs transform product");
    assert_close(k1.z, k2.z, 1e-12, 0, "FK axis z: closed form vs transform product");
    assert_close(sim_v3_norm(k1), 1.0, 1e-14, 0, "FK axis is a unit vector");
  }
}

/* With all offsets zero both FK versions equal the paper's expansion
 * (with the Y sinA sinB term the paper misprints). */
static void test_fk_zero_offsets_equals_paper(void **state) {
  (void)state;
  sim_machine m = test_machine(0);
  m.kin.wp_origin = sim_v3(0, 0, 0);
  for (int it = 0; it < 1000; it++) {
    double q[SIM_NAXES];
    rand_q(q, -M_PI, M_PI, -M_PI, M_PI);
    double X = q[SIM_X], Y = q[SIM_Y], LZ = m.kin.tool_length + q[SIM_Z];
    double ca = cos(q[SIM_A]), sa = sin(q[SIM_A]), cb = cos(q[SIM_B]), sb = sin(q[SIM_B]);
    sim_vec3 want_t = sim_v3(X * cb + Y * sa * sb + LZ * ca * sb, Y * ca - LZ * sa, X * sb - Y * sa * cb - LZ * ca * cb);
    sim_vec3 want_k = sim_v3(-ca * sb, sa, ca * cb);
    sim_vec3 t, k, t2, k2;
    sim_fk(&m.kin, q, &t, &k);
    sim_fk_transforms(&m.kin, q, &t2, &k2);
    assert_close(t.x, want_t.x, 1e-13, 0, "X_P closed form vs paper");
    assert_close(t.y, want_t.y, 1e-13, 0, "Y_P closed form vs paper");
    assert_close(t.z, want_t.z, 1e-13, 0, "Z_P closed form vs paper");
    assert_close(t2.x, want_t.x, 1e-13, 0, "X_P transforms vs paper");
    assert_close(t2.y, want_t.y, 1e-13, 0, "Y_P transforms vs paper");
    assert_close(t2.z, want_t.z, 1e-13, 0, "Z_P transforms vs paper");
    assert_close(k.x, want_k.x, 1e-14, 0, "k_x vs paper");
    assert_close(k.y, want_k.y, 1e-14, 0, "k_y vs paper");
    assert_close(k.z, want_k.z, 1e-14, 0, "k_z vs paper");
  }
}

static void assert_q_equal(const double *got, const double *want, double tol, const char *what) {
  static const char *names[SIM_NAXES] = {"X", "Y", "Z", "A", "B"};
  char buf[128];
  for (int i = 0; i < SIM_NAXES; i++) {
    snprintf(buf, sizeof buf, "%s: axis %s", what, names[i]);
    assert_close(got[i], want[i], tol, 0, buf);
  }
}

/* Without q_prev: poses with |A| < 90 deg and B in (-180, 180] are recovered. */
static void test_ik_roundtrip_no_prev(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  for (int it = 0; it < 2000; it++) {
    double q[SIM_NAXES], r[SIM_NAXES];
    rand_q(q, -89 * DEG, 89 * DEG, -M_PI + 1e-6, M_PI);
    sim_vec3 t, k;
    sim_fk(&m.kin, q, &t, &k);
    dyn_err err = {0};
    assert_int_equal(sim_ik(&m, t, sim_v3_scale(k, 2.5), NULL, r, &err), DYN_OK);
    assert_q_equal(r, q, 1e-9, "IK(FK(q)) without q_prev");
  }
}

/* With q_prev near q: the whole A travel (both branches) and several B turns. */
static void test_ik_roundtrip_with_prev(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  int n = 0;
  while (n < 2000) {
    double q[SIM_NAXES], r[SIM_NAXES], prev[SIM_NAXES];
    rand_q(q, -110 * DEG, 110 * DEG, -6 * M_PI, 6 * M_PI);
    if (fabs(cos(q[SIM_A])) < 0.01) continue;
    for (int i = 0; i < SIM_NAXES; i++) prev[i] = q[i] + urand(-0.05, 0.05);
    sim_vec3 t, k;
    sim_fk(&m.kin, q, &t, &k);
    dyn_err err = {0};
    assert_int_equal(sim_ik(&m, t, k, prev, r, &err), DYN_OK);
    assert_q_equal(r, q, 1e-9, "IK(FK(q)) with q_prev");
    n++;
  }
}

/* Without q_prev and A beyond 90 deg the other branch (smaller |A|) is
 * chosen; it reaches the same tip and axis. */
static void test_ik_branch_smallest_a(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  double q[SIM_NAXES] = {0.01, -0.02, -0.3, 100 * DEG, 30 * DEG}, r[SIM_NAXES];
  sim_vec3 t, k, t2, k2;
  sim_fk(&m.kin, q, &t, &k);
  dyn_err err = {0};
  assert_int_equal(sim_ik(&m, t, k, NULL, r, &err), DYN_OK);
  assert_close(r[SIM_A], 80 * DEG, 1e-9, 0, "A of the cos A > 0 branch");
  assert_close(r[SIM_B], -150 * DEG, 1e-9, 0, "B of the cos A > 0 branch (B + 180 wrapped)");
  sim_fk(&m.kin, r, &t2, &k2);
  assert_close(sim_v3_norm(sim_v3_sub(t2, t)), 0, 1e-12, 0, "other branch reaches the same tip");
  assert_close(sim_v3_norm(sim_v3_sub(k2, k)), 0, 1e-12, 0, "other branch has the same tool axis");
}

/* Tool axis whose B angle runs from 160 to 200 deg at A = 20 deg. */
static int march_b(sim_machine *m, double *b_last, double *max_jump, dyn_err *err) {
  m->kin.wp_rot = sim_v3(0, 0, 0); /* so the B angle of the tool axis is the B axis */
  double prev[SIM_NAXES], q[SIM_NAXES];
  *max_jump = 0;
  for (int i = 0; i <= 400; i++) {
    double b = (160.0 + 40.0 * i / 400.0) * DEG, a = 20 * DEG;
    sim_vec3 k = sim_v3(-cos(a) * sin(b), sin(a), cos(a) * cos(b));
    sim_vec3 tip = sim_v3(0.01 + 1e-4 * i, 0.02, 0.01);
    int rc = sim_ik(m, tip, k, i ? prev : NULL, q, err);
    if (rc) return rc;
    if (i) {
      for (int j = SIM_A; j <= SIM_B; j++) {
        double d = fabs(q[j] - prev[j]);
        if (d > *max_jump) *max_jump = d;
      }
    }
    memcpy(prev, q, sizeof q);
  }
  *b_last = q[SIM_B];
  return DYN_OK;
}

static void test_ik_continuity_b_endless(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  double b_last, jump;
  dyn_err err = {0};
  assert_int_equal(march_b(&m, &b_last, &jump, &err), DYN_OK);
  assert_close(b_last, 200 * DEG, 1e-3, 0, "endless B runs on past 180 deg to 200 deg");
  assert_true(jump < 0.2 * DEG); /* steps are 0.1 deg */
}

static void test_ik_continuity_b_limited(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  m.axis[SIM_B].travel_min = -M_PI;
  m.axis[SIM_B].travel_max = M_PI;
  double b_last, jump;
  dyn_err err = {0};
  assert_int_equal(march_b(&m, &b_last, &jump, &err), DYN_ETRAVEL);
  assert_non_null(strstr(err.msg, "IK: axis B = 180.1"));
  assert_non_null(strstr(err.msg, "outside travel -180 .. 180 deg"));
}

static void test_ik_singular(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  double q[SIM_NAXES] = {0.01, 0.02, -0.2, 90 * DEG - 2e-5, 10 * DEG}, r[SIM_NAXES];
  sim_vec3 t, k;
  sim_fk(&m.kin, q, &t, &k);
  dyn_err err = {0};
  assert_int_equal(sim_ik(&m, t, k, NULL, r, &err), DYN_ESINGULAR);
  assert_non_null(strstr(err.msg, "A = 89.999 deg"));
  assert_non_null(strstr(err.msg, "singularity"));
  /* just outside the threshold it still solves */
  q[SIM_A] = 90 * DEG - 2e-4;
  sim_fk(&m.kin, q, &t, &k);
  assert_int_equal(sim_ik(&m, t, k, NULL, r, &err), DYN_OK);
  assert_close(r[SIM_A], q[SIM_A], 1e-9, 0, "A just outside the singular band");
}

static void test_ik_travel_messages(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  /* continuing from A = 100 deg to a tool axis at A = 125.3 deg */
  double q[SIM_NAXES] = {0.01, 0.02, -0.2, 125.3 * DEG, 10 * DEG}, prev[SIM_NAXES], r[SIM_NAXES];
  memcpy(prev, q, sizeof q);
  prev[SIM_A] = 100 * DEG;
  sim_vec3 t, k;
  sim_fk(&m.kin, q, &t, &k);
  dyn_err err = {0};
  assert_int_equal(sim_ik(&m, t, k, prev, r, &err), DYN_ETRAVEL);
  assert_string_equal(err.msg, "IK: axis A = 125.300 deg outside travel -110 .. 110 deg");
  /* a linear axis: Z beyond its upper limit */
  m.axis[SIM_Z].travel_min = -0.7;
  m.axis[SIM_Z].travel_max = 0.1;
  double qz[SIM_NAXES] = {0.01, 0.02, 0.15, 10 * DEG, 10 * DEG};
  sim_fk(&m.kin, qz, &t, &k);
  assert_int_equal(sim_ik(&m, t, k, NULL, r, &err), DYN_ETRAVEL);
  assert_string_equal(err.msg, "IK: axis Z = 150.000 mm outside travel -700 .. 100 mm");
  /* no branch inside: A travel -30 .. 110 and a tool axis at A = -50 deg */
  m.axis[SIM_A].travel_min = -30 * DEG;
  double qa[SIM_NAXES] = {0.01, 0.02, -0.2, -50 * DEG, 10 * DEG};
  sim_fk(&m.kin, qa, &t, &k);
  assert_int_equal(sim_ik(&m, t, k, NULL, r, &err), DYN_ETRAVEL);
  assert_string_equal(err.msg, "IK: axis A = -50.000 deg outside travel -30 .. 110 deg");
}

static void test_ik_bad_axis(void **state) {
  (void)state;
  sim_machine m = test_machine(1);
  double r[SIM_NAXES];
  dyn_err err = {0};
  assert_int_equal(sim_ik(&m, sim_v3(0, 0, 0), sim_v3(0, 0, 0), NULL, r, &err), DYN_EINVAL);
  assert_non_null(strstr(err.msg, "tool axis"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_fk_closed_form_equals_transforms),
      cmocka_unit_test(test_fk_zero_offsets_equals_paper),
      cmocka_unit_test(test_ik_roundtrip_no_prev),
      cmocka_unit_test(test_ik_roundtrip_with_prev),
      cmocka_unit_test(test_ik_branch_smallest_a),
      cmocka_unit_test(test_ik_continuity_b_endless),
      cmocka_unit_test(test_ik_continuity_b_limited),
      cmocka_unit_test(test_ik_singular),
      cmocka_unit_test(test_ik_travel_messages),
      cmocka_unit_test(test_ik_bad_axis),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
