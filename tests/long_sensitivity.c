/* The full sensitivity study on the default machine (26 simulations, twice):
 * the same bits for one and for two threads; the cache returns exactly what
 * was computed and recomputes when the machine changes; the physics of the Kv
 * rows: a lagging X or Y axis displaces the cutter along that axis, and on a
 * planar contour v_x n_x = -v_y n_y, so the X and Y rows have opposite signs
 * wherever both are large; on the cone every axis' Kv row touches every
 * sector (the source's point: the cone cannot tell axes apart by location). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "testutil.h"
#include "fixtures.h"

#include "dynacc/io/case.h"
#include "dynacc/io/sens_cache.h"

static void assert_same_table(const sim_sens_table *a, const sim_sens_table *b) {
  assert_int_equal(a->npts, b->npts);
  assert_string_equal(a->key, b->key);
  assert_memory_equal(a->nominal_dev, b->nominal_dev, (size_t)a->npts * sizeof(double));
  assert_memory_equal(a->point_delta, b->point_delta, (size_t)SIM_SENS_NROWS * a->npts * sizeof(double));
  for (int r = 0; r < SIM_SENS_NROWS; r++) {
    assert_memory_equal(a->row[r].delta, b->row[r].delta, sizeof a->row[r].delta);
    assert_int_equal(a->row[r].affected, b->row[r].affected);
  }
}

static const sim_sens_row *row(const sim_sens_table *t, int axis, int mode) {
  return &t->row[axis * SIM_SENS_NMODES + mode];
}

static void test_threads_cache_physics(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  sim_sens_opts o;
  sim_sens_opts_init(&o);
  dyn_err err;
  sim_sens_table t1, t2, tc;
  o.threads = 1;
  assert_int_equal(sim_sensitivity(&m, &o, &t1, &err), DYN_OK);
  o.threads = 2;
  char dir[512];
  snprintf(dir, sizeof dir, "%s/cache", tu_tmpdir());
  int hit = -1;
  assert_int_equal(io_sensitivity_cached(&m, &o, dir, &t2, &hit, &err), DYN_OK);
  assert_int_equal(hit, 0);
  assert_same_table(&t1, &t2);
  assert_int_equal(io_sensitivity_cached(&m, &o, dir, &tc, &hit, &err), DYN_OK);
  assert_int_equal(hit, 1);
  assert_same_table(&t1, &tc);

  /* X and Y Kv rows: opposite signs in every zone where both exceed 2 um */
  const sim_sens_row *x = row(&t1, SIM_X, SIM_SENS_KV), *y = row(&t1, SIM_Y, SIM_SENS_KV);
  int both = 0;
  for (int z = 0; z < t1.nzones; z++) {
    printf("%-3s X %+7.2f  Y %+7.2f um\n", t1.zone_names[z], x->delta[z] * 1e6, y->delta[z] * 1e6);
    if (fabs(x->delta[z]) > 2e-6 && fabs(y->delta[z]) > 2e-6) {
      both++;
      assert_true(x->delta[z] * y->delta[z] < 0);
    }
  }
  assert_true(both >= 3);
  /* a slower Kv lags more: the Z axis moves little on this piece and its row is small */
  double zmax = 0;
  for (int z = 0; z < t1.nzones; z++) zmax = fmax(zmax, fabs(row(&t1, SIM_Z, SIM_SENS_KV)->delta[z]));
  assert_true(zmax < 1e-6);
  /* on the S piece the rotary axes' Kv rows land in other zones than X's */
  assert_int_not_equal(row(&t1, SIM_X, SIM_SENS_KV)->affected, row(&t1, SIM_A, SIM_SENS_KV)->affected);
  assert_int_not_equal(row(&t1, SIM_A, SIM_SENS_KV)->affected, row(&t1, SIM_B, SIM_SENS_KV)->affected);
  sim_sens_table_free(&t1);
  sim_sens_table_free(&t2);
  sim_sens_table_free(&tc);

  /* a changed machine is not served from the cache */
  assert_int_equal(io_case_apply_set(&m, "X.kv*=1.05", &err), DYN_OK);
  assert_int_equal(io_sensitivity_cached(&m, &o, dir, &tc, &hit, &err), DYN_OK);
  assert_int_equal(hit, 0);
  sim_sens_table_free(&tc);
}

/* On the cone the Kv rows of X, Y, A and B all touch every sector; on the S
 * piece the affected zones differ from axis to axis. */
static void test_cone_vs_s(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  sim_sens_opts o;
  sim_sens_opts_init(&o);
  o.piece = SIM_PIECE_CONE;
  dyn_err err;
  sim_sens_table t;
  assert_int_equal(sim_sensitivity(&m, &o, &t, &err), DYN_OK);
  unsigned all = (1u << t.nzones) - 1;
  const int axes[4] = {SIM_X, SIM_Y, SIM_A, SIM_B};
  for (int i = 0; i < 4; i++) assert_int_equal(row(&t, axes[i], SIM_SENS_KV)->affected, all);
  sim_sens_table_free(&t);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_threads_cache_physics), cmocka_unit_test(test_cone_vs_s)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
