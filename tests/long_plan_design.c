/* Measuring-plan design on the real model (about 20 s): the candidate
 * plan reproduces sim_run's default-plan deviations; the Jacobian against an
 * independent secant of sim_run with --set scaling, and the same bits for
 * one and two threads; the designed plan of all 25 servo unknowns on a
 * coarse grid: criterion >= the default plan's, some std shrinks, quotas and
 * the zone minimum hold. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"
#include "fixtures.h"

#include "dynacc/io/case.h"
#include "dynacc/ident/plan_design.h"
#include "dynacc/sim/simulate.h"

static void run_plan(const sim_machine *m, const sim_mpoint *pts, int n, sim_result *r) {
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.plan = pts;
  o.plan_npts = n;
  dyn_err err;
  dyn_err_clear(&err);
  int rc = sim_run(m, &o, r, &err);
  if (rc) fail_msg("sim_run on the candidate plan: %s", err.msg);
}

/* Candidate plan (coarse) vs default plan; Jacobian vs secant; threads. */
static void test_candidates_and_jacobian(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  dyn_err err;
  sim_piece pc;
  ident_pd_cands c;
  assert_int_equal(sim_piece_build(&m, SIM_PIECE_S, &pc, &err), DYN_OK);
  assert_int_equal(ident_pd_candidates(&pc, 20e-3, &c, &err), DYN_OK);
  sim_result r0, rc0;
  sim_run_opts o;
  sim_run_opts_init(&o);
  assert_int_equal(sim_run(&m, &o, &r0, &err), DYN_OK);
  run_plan(&m, c.pts, c.n, &rc0);
  assert_int_equal(rc0.piece.npts, c.n);
  /* a point's deviation does not depend on the other points of the plan */
  for (int i = 0; i < pc.npts; i++)
    if (memcmp(&rc0.dev[c.default_idx[i]], &r0.dev[i], sizeof(double)))
      fail_msg("default point %d: %.17g in the candidate plan, %.17g in the default plan", i + 1,
               rc0.dev[c.default_idx[i]], r0.dev[i]);

  ident_set s;
  assert_int_equal(ident_set_build(&m, "X.kv,A.backlash", 0, &s, &err), DYN_OK);
  double *J1 = malloc((size_t)c.n * 2 * sizeof *J1), *J2 = malloc((size_t)c.n * 2 * sizeof *J2);
  long sims;
  assert_int_equal(ident_pd_jacobian(&m, &s, c.pts, c.n, 1, NULL, NULL, J1, &sims, &err), DYN_OK);
  assert_int_equal(sims, 3);
  assert_int_equal(ident_pd_jacobian(&m, &s, c.pts, c.n, 2, NULL, NULL, J2, NULL, &err), DYN_OK);
  assert_memory_equal(J1, J2, (size_t)c.n * 2 * sizeof *J1);

  /* X.kv column (per +100 %) against the secant of -1 % by the case's --set */
  sim_machine mk = m;
  assert_int_equal(io_case_apply_set(&mk, "X.kv*=0.99", &err), DYN_OK);
  sim_result rk;
  run_plan(&mk, c.pts, c.n, &rk);
  double dmax = 0, emax = 0;
  for (int i = 0; i < c.n; i++) {
    double secant = (rk.dev[i] - rc0.dev[i]) / -0.01;
    dmax = fmax(dmax, fabs(secant));
    emax = fmax(emax, fabs(J1[2 * i] - secant));
  }
  printf("  X.kv column: max |J| %.3f um per +100 %%, max |J - secant(-1 %%)| %.4f um\n", dmax * 1e6, emax * 1e6);
  assert_true(dmax > 10e-6);
  assert_true(emax < 0.03 * dmax);
  sim_result_free(&rk);
  sim_result_free(&r0);
  sim_result_free(&rc0);
  free(J1), free(J2);
  ident_pd_cands_free(&c);
  sim_piece_free(&pc);
}

/* The design of all 25 servo unknowns on a 10 mm grid. */
static void test_design_beats_default(void **state) {
  (void)state;
  sim_machine m = tu_default_machine();
  dyn_err err;
  dyn_err_clear(&err);
  ident_set s;
  assert_int_equal(ident_set_build(&m, NULL, 0, &s, &err), DYN_OK);
  ident_pd_opts o;
  ident_pd_opts_init(&o);
  o.step = 10e-3;
  ident_pd_result r;
  int rc = ident_plan_design(&m, &s, &o, &r, &err);
  if (rc) fail_msg("plan design: %s", err.msg);
  printf("  %d candidates, log det prior %.3f default %.3f optimal %.3f (start %s, %d exchanges)\n", r.ncand,
         r.logdet_prior, r.logdet_default, r.logdet_opt, r.start_kept ? "default" : "greedy", r.swaps);
  assert_true(r.logdet_opt >= r.logdet_default);
  assert_true(r.logdet_default > r.logdet_prior);
  int shrunk = 0;
  for (int j = 0; j < s.n; j++) {
    char lab[64];
    ident_unknown_label(&s.u[j], lab, sizeof lab);
    printf("  %-12s prior %.4g  default %.4g  optimal %.4g  ratio %.3f\n", lab, r.prior[j], r.std_default[j],
           r.std_opt[j], r.std_opt[j] / r.std_default[j]);
    assert_true(r.std_opt[j] <= r.prior[j] * (1 + 1e-12));
    shrunk += r.std_opt[j] < 0.95 * r.std_default[j];
  }
  assert_true(shrunk >= 1);
  /* 50 per surface, 2 or more per zone, distinct points, numbered 1..50 along u */
  assert_int_equal(r.piece.npts, 2 * m.spiece.points_per_surface);
  int cnt[SIM_MAX_SURF][SIM_MAX_ZONES] = {{0}};
  for (int i = 0; i < r.piece.npts; i++) {
    const sim_mpoint *q = &r.piece.pts[i];
    cnt[q->surface][q->zone]++;
    if (i > 0 && q->surface == r.piece.pts[i - 1].surface) {
      assert_int_equal(q->index, r.piece.pts[i - 1].index + 1);
      assert_true(q->u > r.piece.pts[i - 1].u || (q->u == r.piece.pts[i - 1].u && q->v > r.piece.pts[i - 1].v));
    } else {
      assert_int_equal(q->index, 1);
    }
  }
  for (int k = 0; k < r.piece.nsurf; k++)
    for (int z = 0; z < r.piece.nzones; z++)
      if (cnt[k][z] < 2)
        fail_msg("surface %d zone %s: %d points (at least 2)", k + 1, r.piece.zone_names[z], cnt[k][z]);
  ident_pd_result_free(&r);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_candidates_and_jacobian),
      cmocka_unit_test(test_design_beats_default),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
