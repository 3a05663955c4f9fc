/* Blind identification of an axis limit (docs/identify.md, "The speed loop
 * and the limits"): machine B (unequal X/Y Kv, where the path speed acts at
 * first order) with its A jerk limit MD32431 30 % low, cut from its part
 * program with 1 um noise. The identification must recover the A jerk limit
 * within 10 % and flag it identifiable, and it must flag the A acceleration
 * limit and the A speed loop not identifiable: on this piece their zone
 * rows stay below 0.2 um (docs/sensitivity.md), so the data cannot tell. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"

#include "dynacc/ident/identify.h"
#include "dynacc/io/case.h"
#include "dynacc/sim/simulate.h"

static void test_a_jerk(void **state) {
  (void)state;
  sim_machine nom, truth;
  dyn_err err;
  if (io_case_load(tu_src("cases/machine-b.yaml"), &nom, &err)) fail_msg("%s", err.msg);
  truth = nom;
  if (io_case_apply_set(&truth, "A.jerk*=0.7", &err)) fail_msg("%s", err.msg);
  sim_run_opts ro;
  sim_run_opts_init(&ro);
  ro.noise = 1e-6;
  ro.seed = 11;
  sim_result sr;
  if (sim_run(&truth, &ro, &sr, &err)) fail_msg("%s", err.msg);
  sim_meas ms;
  memset(&ms, 0, sizeof ms);
  ms.npts = ms.npresent = sr.piece.npts;
  ms.dev = malloc((size_t)ms.npts * sizeof *ms.dev);
  ms.present = malloc((size_t)ms.npts);
  memcpy(ms.dev, sr.dev, (size_t)ms.npts * sizeof *ms.dev);
  memset(ms.present, 1, (size_t)ms.npts);
  ident_set s;
  assert_int_equal(ident_set_build(&nom, "A.jerk,A.accel,A.vel_loop,A.backlash", 0, &s, &err), 0);
  ident_model *mod = NULL;
  if (ident_model_create(&nom, &s, &sr.piece, &ms, NULL, &mod, &err)) fail_msg("%s", err.msg);
  ident_opts o;
  ident_opts_init(&o);
  o.noise = 1e-6;
  ident_result r;
  if (ident_solve(mod, &o, &r, &err)) fail_msg("%s", err.msg);
  printf("ceres: %s, %d iterations, %ld simulations, %.1f s, rms %.3f um\n", r.status_text, r.iterations, r.evals,
         r.wall_time_s, r.rms_um);
  int jerk = -1, accel = -1, vel = -1, back = -1;
  for (int j = 0; j < s.n; j++) {
    char label[64];
    ident_unknown_label(&s.u[j], label, sizeof label);
    printf("  %-14s value %10.5g std %9.3g %s\n", label, r.est[j].value, r.est[j].std,
           r.est[j].identifiable ? "identifiable" : "not identifiable");
    if (!strcmp(label, "A.jerk")) jerk = j;
    if (!strcmp(label, "A.accel")) accel = j;
    if (!strcmp(label, "A.vel_loop")) vel = j;
    if (!strcmp(label, "A.backlash")) back = j;
  }
  assert_true(jerk >= 0 && accel >= 0 && vel >= 0 && back >= 0);
  assert_true(r.converged);
  /* values in the edge units of the unknowns: jerk rev/s^3, truth 3 x 0.7 */
  assert_close(r.est[jerk].value, 3.0 * 0.7, 0, 0.10, "A jerk within 10 %");
  assert_true(fabs(r.est[jerk].value - 2.1) < 3 * r.est[jerk].std);
  assert_true(r.est[jerk].identifiable);
  assert_false(r.est[accel].identifiable);
  assert_false(r.est[vel].identifiable);
  assert_true(r.est[back].identifiable);
  ident_result_free(&r);
  ident_model_free(&mod);
  sim_meas_free(&ms);
  sim_result_free(&sr);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_a_jerk)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
