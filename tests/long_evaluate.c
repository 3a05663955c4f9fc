/* End to end on the real model (slow: the sensitivity tables, 26
 * simulations, unless cached under $DYNACC_CACHE_DIR): a machine with known
 * faults cuts the S piece, the measurement (1 um noise) goes through the CSV
 * writer and reader, and the evaluation must name the faults. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/io/case.h"
#include "dynacc/eval/input.h"
#include "dynacc/io/meas.h"
#include "dynacc/io/sens_cache.h"
#include "dynacc/sim/simulate.h"
#include "testutil.h"

static sim_machine nominal;
static sim_sens_opts so;
static sim_sens_table table;

static int setup(void **state) {
  (void)state;
  dyn_err err = {0};
  const char *dir = getenv("DYNACC_CACHE_DIR");
  sim_sens_opts_init(&so);
  if (io_case_load(NULL, &nominal, &err) ||
      io_sensitivity_cached(&nominal, &so, dir && *dir ? dir : tu_tmpdir(), &table, NULL, &err)) {
    fprintf(stderr, "setup: %s\n", err.msg);
    return -1;
  }
  return 0;
}

static int teardown(void **state) {
  (void)state;
  sim_sens_table_free(&table);
  return 0;
}

/* Cuts the piece on m, writes the measurement, reads it back, evaluates. */
static void cut_and_evaluate(const sim_machine *m, const char *what, ce_eval_result *res) {
  sim_run_opts ro;
  sim_run_opts_init(&ro);
  ro.noise = 1e-6;
  ro.seed = 1;
  sim_result r;
  dyn_err err = {0};
  if (sim_run(m, &ro, &r, &err)) fail_msg("%s: simulation failed: %s", what, err.msg);
  char path[4096];
  snprintf(path, sizeof path, "%s/meas.csv", tu_tmpdir());
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  assert_int_equal(io_meas_write_csv(f, &r.piece, r.dev, r.geom, r.defl), 0);
  fclose(f);
  sim_meas ms;
  eval_input c;
  if (io_meas_read_csv(path, &r.piece, &ms, &err) || eval_input_init(&c, &r.piece, &table, &ms, &err) ||
      ce_evaluate(&c.in, NULL, res, &err))
    fail_msg("%s: evaluation failed: %s", what, err.msg);
  printf("%s: vector [%.3f %.3f %.3f %.3f %.3f], sigma %.2f um; causes:", what, res->vector[0], res->vector[1],
         res->vector[2], res->vector[3], res->vector[4], res->sigma * 1e6);
  for (int i = 0; i < 4; i++)
    printf(" %s %s %.3f (alpha %.2f)", sim_axis_names[res->cause[i].axis], sim_sens_mode_names[res->cause[i].mode],
           res->cause[i].prob, res->cause[i].alpha);
  printf("\n");
  eval_input_free(&c);
  sim_meas_free(&ms);
  sim_result_free(&r);
}

static int rank_of(const ce_eval_result *r, int axis, int mode) {
  for (int i = 0; i < r->ncauses; i++)
    if (r->cause[i].axis == axis && r->cause[i].mode == mode) return i;
  return -1;
}

/* Noise of the amplitude of row (axis, mode) fitted alone: sigma / |row|
 * (least squares over the table's point changes). */
static double alpha_sd(const ce_eval_result *r, int axis, int mode) {
  const double *pd = table.point_delta + (size_t)(axis * SIM_SENS_NMODES + mode) * table.npts;
  double s = 0;
  for (int i = 0; i < table.npts; i++) s += pd[i] * pd[i];
  return r->sigma / sqrt(s);
}

static void set(sim_machine *m, const char *a) {
  dyn_err err = {0};
  if (io_case_apply_set(m, a, &err)) fail_msg("--set %s: %s", a, err.msg);
}

static void test_x_kv(void **state) {
  (void)state;
  sim_machine m = nominal;
  set(&m, "X.kv*=0.9");
  ce_eval_result r;
  cut_and_evaluate(&m, "X kv -10 %", &r);
  assert_int_equal(rank_of(&r, SIM_X, SIM_SENS_KV), 0);
  assert_close(r.cause[0].alpha, 1.0, 4 * alpha_sd(&r, SIM_X, SIM_SENS_KV), 0, "X kv amplitude (one table step, 4 sd)");
  assert_close(r.sigma, 1e-6, 0.2e-6, 0, "estimated noise sigma (1 um added)");
  assert_true(r.level > 1.0);
  ce_eval_result_free(&r);
}

static void test_a_backlash(void **state) {
  (void)state;
  sim_machine m;
  dyn_err err = {0};
  if (sim_sens_apply(&nominal, &so, SIM_A, SIM_SENS_BACKLASH, &m, &err)) fail_msg("A backlash: %s", err.msg);
  ce_eval_result r;
  cut_and_evaluate(&m, "A backlash 0.05 mm-equivalent", &r);
  assert_int_equal(rank_of(&r, SIM_A, SIM_SENS_BACKLASH), 0);
  assert_close(r.cause[0].alpha, 1.0, 4 * alpha_sd(&r, SIM_A, SIM_SENS_BACKLASH), 0,
               "A backlash amplitude (one table step, 4 sd)");
  printf("A backlash amplitude sd %.3f\n", alpha_sd(&r, SIM_A, SIM_SENS_BACKLASH));
  ce_eval_result_free(&r);
}

static void test_two_faults(void **state) {
  (void)state;
  sim_machine m = nominal;
  set(&m, "X.kv*=0.9");
  set(&m, "B.kv*=1.1");
  ce_eval_result r;
  cut_and_evaluate(&m, "X kv -10 % and B kv +10 %", &r);
  int rx = rank_of(&r, SIM_X, SIM_SENS_KV), rb = rank_of(&r, SIM_B, SIM_SENS_KV);
  assert_true(rx >= 0 && rx < 3);
  assert_true(rb >= 0 && rb < 3);
  assert_int_equal(r.model[0].ncause, 2);
  ce_eval_result_free(&r);
}

/* The identification blind study's machine (long_identify.c): X kv -15 %,
 * Y kv +10 %, A backlash 0.03 deg. CE must rank the two Kv faults first and
 * A backlash among the next two: with the cutting torque on the table
 * (model version 5) the backlash's effect is less linear in the table's row,
 * and A kv alone explains the rest about as well (chi2 3072 against A
 * backlash 3120 over 100 points, seed 1); the identification separates them
 * and gives the amounts. */
static void test_blind_study_faults(void **state) {
  (void)state;
  sim_machine m = nominal;
  set(&m, "X.kv*=0.85");
  set(&m, "Y.kv*=1.10");
  set(&m, "A.backlash=0.03");
  ce_eval_result r;
  cut_and_evaluate(&m, "X kv -15 %, Y kv +10 %, A backlash 0.03 deg", &r);
  int rx = rank_of(&r, SIM_X, SIM_SENS_KV), ry = rank_of(&r, SIM_Y, SIM_SENS_KV);
  int ra = rank_of(&r, SIM_A, SIM_SENS_BACKLASH);
  printf("ranks: X kv %d, Y kv %d, A backlash %d\n", rx + 1, ry + 1, ra + 1);
  assert_true(rx >= 0 && rx < 2);
  assert_true(ry >= 0 && ry < 2);
  assert_true(ra >= 0 && ra < 4);
  ce_eval_result_free(&r);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_x_kv),
    cmocka_unit_test(test_a_backlash),
    cmocka_unit_test(test_two_faults),
    cmocka_unit_test(test_blind_study_faults),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
