/* Sensitivity tables, the fast parts: the affected-zone rule against the
 * source's published Kpp rows, the change each mode applies, the rotary
 * backlash angle against an independent kinematic computation, the table
 * arithmetic on synthetic deviations, and the cache key. The full 26-run
 * study is in long_sensitivity.c. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"
#include "fixtures.h"

#include "studies/sens_impl.h"
#include "dynacc/io/case.h"
#include "dynacc/sim/geometry/kin.h"
#include "dynacc/sim/geometry/piece.h"

/* cases/reference/paper-kpp-rows.csv: the source's Kpp -10 % rows (um) and the
 * zones it calls affected (C = C1+C2, E = E1+E2). */
static void test_rule_reproduces_paper(void **state) {
  (void)state;
  static const double rows[5][9] = {
      {-2.2, -0.5, -10.5, 9.6, 3.0, 13.6, -8.7, -0.9, 0.9}, /* X: C E */
      {2.2, 0.5, 9.5, -8.6, 3.0, -8.6, 9.7, 0.9, 0.9},      /* Y: C E */
      {0, 0, 0, -0.2, 0, -0.7, 0.2, 0, 0},                  /* Z: none */
      {0.2, 0, 0, 0.6, 1.0, 5.2, -6.7, -5.6, 0.1},          /* A: E */
      {4.2, -5.6, 0.1, 5.2, 0.1, -0.1, 7.5, 0.1, 0.1},      /* B: A B C2 E2 */
  };
  /* bits over A B C1 C2 D E1 E2 F G */
  const unsigned paper[5] = {0x6c, 0x6c, 0x00, 0x60, 0x4b};
  sim_sens_opts o;
  sim_sens_opts_init(&o);
  int agree = 0;
  for (int a = 0; a < 5; a++) {
    double d[9];
    for (int z = 0; z < 9; z++) d[z] = rows[a][z] * 1e-6;
    unsigned got = sim_sens_affected(d, 9, o.affected_rel, o.affected_floor);
    printf("axis %s: rule 0x%02x, paper 0x%02x\n", sim_axis_names[a], got, paper[a]);
    agree += got == paper[a];
    /* where they differ (A), the rule adds F (-5.6 um, as large as E1) and keeps E */
    if (got != paper[a]) assert_int_equal(got & paper[a], paper[a]);
  }
  assert_true(agree >= 4);
}

static void test_modes_apply(void **state) {
  (void)state;
  sim_machine m = tu_default_machine(), c;
  sim_sens_opts o;
  sim_sens_opts_init(&o);
  dyn_err err;
  for (int a = 0; a < SIM_NAXES; a++) {
    const sim_axis *x = &m.axis[a];
    assert_int_equal(sim_sens_apply(&m, &o, a, SIM_SENS_KV, &c, &err), DYN_OK);
    assert_close(c.axis[a].kv, 0.9 * x->kv, 0, 1e-15, "kv -10 %");
    assert_int_equal(sim_sens_apply(&m, &o, a, SIM_SENS_VEL_LOOP, &c, &err), DYN_OK);
    assert_close(c.axis[a].kvp, 0.9 * x->kvp, 0, 1e-15, "kvp -10 %");
    assert_close(c.axis[a].ti, 1.1 * x->ti, 0, 1e-15, "ti +10 %");
    assert_int_equal(sim_sens_apply(&m, &o, a, SIM_SENS_ACCEL, &c, &err), DYN_OK);
    assert_close(c.axis[a].amax, 0.6 * x->amax, 0, 1e-15, "accel -40 %");
    assert_int_equal(sim_sens_apply(&m, &o, a, SIM_SENS_JERK, &c, &err), DYN_OK);
    assert_close(c.axis[a].jmax, 0.6 * x->jmax, 0, 1e-15, "jerk -40 %");
    assert_int_equal(sim_sens_apply(&m, &o, a, SIM_SENS_BACKLASH, &c, &err), DYN_OK);
    if (!sim_axis_is_rotary(a)) assert_close(c.axis[a].backlash, x->backlash + 0.05e-3, 0, 1e-15, "backlash");
    for (int b = 0; b < SIM_NAXES; b++)
      if (b != a) assert_memory_equal(&c.axis[b], &m.axis[b], sizeof c.axis[b]);
  }
}

/* The rotary backlash angle gives 0.05 mm at the piece: check it with the
 * kinematics alone. With the tool tip on a measuring point, turning A (or B)
 * by a small delta moves the tip relative to the workpiece by delta times the
 * point's distance from the axis. */
static void test_rotary_backlash_angle(void **state) {
  (void)state;
  sim_machine m = tu_default_machine(), c;
  sim_sens_opts o;
  sim_sens_opts_init(&o);
  dyn_err err;
  sim_piece pc;
  assert_int_equal(sim_piece_build(&m, SIM_PIECE_S, &pc, &err), DYN_OK);
  for (int a = SIM_A; a <= SIM_B; a++) {
    double sum = 0, delta = 1e-7;
    for (int i = 0; i < pc.npts; i++) {
      double q[SIM_NAXES];
      sim_vec3 p0, p1;
      assert_int_equal(sim_ik(&m, pc.pts[i].p, sim_v3(0, 0, 1), NULL, q, &err), DYN_OK);
      sim_fk(&m.kin, q, &p0, NULL);
      q[a] += delta;
      sim_fk(&m.kin, q, &p1, NULL);
      sum += sim_v3_norm(sim_v3_sub(p1, p0)) / delta;
    }
    double mean_r = sum / pc.npts;
    assert_int_equal(sim_sens_apply(&m, &o, a, SIM_SENS_BACKLASH, &c, &err), DYN_OK);
    double angle = c.axis[a].backlash - m.axis[a].backlash;
    printf("axis %s: mean distance %.3f mm, backlash %.5f deg\n", sim_axis_names[a], mean_r * 1e3,
           angle * 180 / M_PI);
    assert_close(angle * mean_r, 0.05e-3, 0, 1e-6, "rotary backlash x mean distance = 0.05 mm");
  }
  sim_piece_free(&pc);
}

/* Table arithmetic on synthetic deviations: row r changes every point of
 * zone z by (r + 1) * (z + 1) um, and boundary points by 5 um more. */
static void test_fill(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  dyn_err err;
  sim_piece pc;
  assert_int_equal(sim_piece_build(&m, SIM_PIECE_S, &pc, &err), DYN_OK);
  int n = pc.npts;
  double *nom = calloc(n, sizeof *nom), *chg = calloc((size_t)SIM_SENS_NROWS * n, sizeof *chg);
  int on_boundary = 0;
  for (int i = 0; i < n; i++) {
    nom[i] = 1e-6 * (i % 7);
    double bump = 0;
    for (int b = 1; b < pc.nzones; b++)
      if (fabs(pc.pts[i].u - pc.zone_u[pc.pts[i].surface][b]) < 1e-12) bump = 5e-6, on_boundary++;
    for (int r = 0; r < SIM_SENS_NROWS; r++) chg[(size_t)r * n + i] = nom[i] + 1e-6 * (r + 1) * (pc.pts[i].zone + 1) + bump;
  }
  assert_int_equal(on_boundary, 8 * 3 * 2);
  sim_sens_opts o;
  sim_sens_opts_init(&o);
  sim_sens_table t;
  memset(&t, 0, sizeof t);
  assert_int_equal(sim_sens_fill(&t, &pc, &o, nom, chg, &err), DYN_OK);
  for (int r = 0; r < SIM_SENS_NROWS; r++) {
    for (int z = 0; z < pc.nzones; z++) {
      int nz = 0, nb = 0;
      for (int i = 0; i < n; i++) {
        if (pc.pts[i].zone != z) continue;
        nz++;
        for (int b = 1; b < pc.nzones; b++)
          if (fabs(pc.pts[i].u - pc.zone_u[pc.pts[i].surface][b]) < 1e-12) nb++;
      }
      double want = 1e-6 * (r + 1) * (z + 1) + 5e-6 * nb / nz;
      assert_close(t.row[r].delta[z], want, 1e-15, 1e-12, "zone mean change");
    }
    /* boundary b lies between zones b and b+1; its points belong to zone b+1 */
    for (int b = 0; b + 1 < pc.nzones; b++)
      assert_close(t.row[r].boundary[b], 1e-6 * (r + 1) * (b + 2) + 5e-6, 1e-15, 1e-12, "boundary change");
  }
  sim_sens_table_free(&t);
  free(nom);
  free(chg);
  sim_piece_free(&pc);
}

static void test_key(void **state) {
  (void)state;
  sim_machine m = tu_default_machine(), m2 = m;
  sim_sens_opts o;
  sim_sens_opts_init(&o);
  char k1[17], k2[17];
  dyn_err err;
  sim_sens_key(&m, &o, k1);
  snprintf(m2.name, sizeof m2.name, "another name");
  snprintf(m2.source, sizeof m2.source, "/elsewhere/x.yaml");
  sim_sens_key(&m2, &o, k2);
  assert_string_equal(k1, k2);
  assert_int_equal(io_case_apply_set(&m2, "Y.motor_friction*=1.01", &err), DYN_OK);
  sim_sens_key(&m2, &o, k2);
  assert_string_not_equal(k1, k2);
  o.kv_change = -0.15;
  sim_sens_key(&m, &o, k2);
  assert_string_not_equal(k1, k2);
  sim_sens_opts_init(&o);
  o.threads = 7;
  sim_sens_key(&m, &o, k2);
  assert_string_equal(k1, k2);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_rule_reproduces_paper), cmocka_unit_test(test_modes_apply),
      cmocka_unit_test(test_rotary_backlash_angle), cmocka_unit_test(test_fill), cmocka_unit_test(test_key)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
