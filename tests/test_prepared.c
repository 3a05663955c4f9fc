/* Prepared simulations (sim_prepared_create / sim_run_prepared) against the forward
 * model composed here stage by stage from the public stage functions (piece,
 * tool path, feed plan, servo, contour: the pipeline of docs/model.md):
 * bit for bit for the nominal machine, a kv change (servo only), an
 * acceleration change (a new plan) and back, also from two OpenMP threads on
 * one prepared object; a kinematics change is refused. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"
#include "fixtures.h"

#include "dynacc/io/case.h"
#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/planning/pass.h"
#include "dynacc/sim/servo/servo.h"
#include "dynacc/sim/simulate.h"

typedef struct ref_result {
  int npts;
  double *dev, *geom;
  double cut_time;
} ref_result;

/* The forward model from the stage functions: every pass planned, run
 * through the servo, cut with the setpoints (geom) and the actual motion. */
static void reference_run(const sim_machine *m, ref_result *out) {
  dyn_err err;
  sim_piece pc;
  sim_toolpath tp;
  if (sim_piece_build(m, SIM_PIECE_S, &pc, &err)) fail_msg("piece: %s", err.msg);
  if (sim_toolpath_build(m, &pc, &tp, &err)) fail_msg("tool path: %s", err.msg);
  out->npts = pc.npts;
  out->dev = calloc((size_t)pc.npts, sizeof *out->dev);
  out->geom = calloc((size_t)pc.npts, sizeof *out->geom);
  out->cut_time = 0;
  assert_non_null(out->dev);
  assert_non_null(out->geom);
  for (int p = 0; p < tp.npass; p++) {
    sim_traj cmd, set;
    if (sim_pass_plan(m, &tp.pass[p], NULL, 0, &cmd, &err)) fail_msg("plan: %s", err.msg);
    tu_cut_pass(m, m, &pc, &tp.pass[p], &cmd, out->dev, &set);
    if (sim_contour_eval(m, &pc, &tp.pass[p], &set, NULL, out->geom, &err)) fail_msg("contour: %s", err.msg);
    out->cut_time += (set.n - 1) * set.dt;
    sim_traj_free(&cmd);
    sim_traj_free(&set);
  }
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
}

static void ref_free(ref_result *r) {
  free(r->dev);
  free(r->geom);
}

/* Every deviation and the cut time equal bit for bit. */
static void assert_same(const sim_result *r, const ref_result *ref, const char *what) {
  assert_int_equal(r->piece.npts, ref->npts);
  tu_assert_same_bits(what, ref->npts, r->dev, r->geom, r->cut_time, "", ref->dev, ref->geom, ref->cut_time,
                      "stage by stage");
}

static double max_abs_diff(const double *a, const double *b, int n) {
  double d = 0;
  for (int i = 0; i < n; i++) d = fmax(d, fabs(a[i] - b[i]));
  return d;
}

static void run_prepared(sim_prepared *p, const sim_machine *m, sim_result *r) {
  dyn_err err;
  if (sim_run_prepared(p, m, r, &err)) fail_msg("sim_run_prepared: %s", err.msg);
}

/* Nominal, kv -10 % on X, amax -40 % on A (X's limit does not bind), nominal again: one prepared
 * object, each against the stage-by-stage model; sim_run too. */
static void test_prepared_equals_stages(void **state) {
  (void)state;
  sim_machine nom = tu_default_machine(), kv = nom, acc = nom;
  kv.axis[SIM_X].kv *= 0.9;
  acc.axis[SIM_A].amax *= 0.6;
  ref_result ref_nom, ref_kv, ref_acc;
  reference_run(&nom, &ref_nom);
  reference_run(&kv, &ref_kv);
  reference_run(&acc, &ref_acc);
  /* the changes are visible: otherwise equality would prove nothing */
  double d_kv = max_abs_diff(ref_nom.dev, ref_kv.dev, ref_nom.npts);
  double d_acc = max_abs_diff(ref_nom.dev, ref_acc.dev, ref_nom.npts);
  printf("stage by stage: max |dev change| kv %.3g um, accel %.3g um\n", d_kv * 1e6, d_acc * 1e6);
  assert_true(d_kv > 1e-9);
  assert_true(d_acc > 1e-9);
  /* (a different plan: the servo parameters are the same; its cut time may round to the same cycles) */

  dyn_err err;
  sim_prepared *p;
  if (sim_prepared_create(&nom, NULL, &p, &err)) fail_msg("sim_prepared_create: %s", err.msg);
  sim_result r;
  run_prepared(p, &nom, &r);
  assert_same(&r, &ref_nom, "prepared, nominal");
  sim_result_free(&r);
  run_prepared(p, &kv, &r);
  assert_same(&r, &ref_kv, "prepared, X kv -10 % (cached plan)");
  sim_result_free(&r);
  run_prepared(p, &acc, &r);
  assert_same(&r, &ref_acc, "prepared, X amax -40 % (new plan)");
  sim_result_free(&r);
  run_prepared(p, &nom, &r);
  assert_same(&r, &ref_nom, "prepared, nominal after the others");
  sim_result_free(&r);
  if (sim_run(&kv, NULL, &r, &err)) fail_msg("sim_run: %s", err.msg);
  assert_same(&r, &ref_kv, "sim_run, X kv -10 %");
  sim_result_free(&r);
  sim_prepared_free(&p);
  assert_null(p);
  ref_free(&ref_nom);
  ref_free(&ref_kv);
  ref_free(&ref_acc);
}

/* Two threads at once on one prepared object, the plans filled on demand
 * by whichever thread comes first (jerk change: a plan nobody prepared). */
static void test_prepared_threads(void **state) {
  (void)state;
  sim_machine m[4];
  m[0] = m[1] = m[2] = m[3] = tu_default_machine();
  m[1].axis[SIM_Y].kv *= 0.9;
  m[2].axis[SIM_B].jmax *= 0.6;
  m[3].axis[SIM_B].jmax *= 0.6;
  m[3].axis[SIM_B].kv *= 0.9;
  ref_result ref[4];
  for (int k = 0; k < 4; k++) reference_run(&m[k], &ref[k]);
  dyn_err err;
  sim_prepared *p;
  if (sim_prepared_create(&m[0], NULL, &p, &err)) fail_msg("sim_prepared_create: %s", err.msg);
  sim_result r[4];
  int rc[4];
  dyn_err errs[4];
#pragma omp parallel for num_threads(2) schedule(static, 1)
  for (int k = 0; k < 4; k++) rc[k] = sim_run_prepared(p, &m[k], &r[k], &errs[k]);
  for (int k = 0; k < 4; k++) {
    if (rc[k]) fail_msg("run %d: %s", k, errs[k].msg);
    char what[64];
    snprintf(what, sizeof what, "2 threads, run %d", k);
    assert_same(&r[k], &ref[k], what);
    sim_result_free(&r[k]);
    ref_free(&ref[k]);
  }
  sim_prepared_free(&p);
}

/* Geometry the tool path depends on: refused, never a stale path. */
static void test_prepared_refuses_geometry(void **state) {
  (void)state;
  sim_machine nom = tu_default_machine(), kin = nom, cut = nom;
  kin.kin.wp_origin.x += 1e-3;
  cut.proc.cutter_diameter += 1e-3;
  dyn_err err;
  sim_prepared *p;
  if (sim_prepared_create(&nom, NULL, &p, &err)) fail_msg("sim_prepared_create: %s", err.msg);
  sim_result r;
  assert_int_equal(sim_run_prepared(p, &kin, &r, &err), DYN_EINVAL);
  printf("kinematics change: %s\n", err.msg);
  assert_non_null(strstr(err.msg, "kinematics"));
  assert_null(r.dev);
  sim_result_free(&r);
  assert_int_equal(sim_prepared_plan(p, &cut, &err), DYN_EINVAL);
  assert_non_null(strstr(err.msg, "cutter_diameter"));
  /* a valid plan request still works after the refusals */
  assert_int_equal(sim_prepared_plan(p, &nom, &err), DYN_OK);
  assert_non_null(sim_prepared_piece(p));
  assert_int_equal(sim_prepared_piece(p)->npts, 2 * nom.spiece.points_per_surface);
  sim_prepared_free(&p);
  sim_prepared_free(&p); /* NULL-safe */
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_prepared_equals_stages),
      cmocka_unit_test(test_prepared_threads),
      cmocka_unit_test(test_prepared_refuses_geometry),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
