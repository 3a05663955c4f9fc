/* Issue test 6: the S-piece contour error is converged in the integrator.
 *
 * The pipeline of sim_run (sim/simulate.c: piece -> cutter locations -> feed
 * plan -> servo -> contour) is run here stage by stage so that the servo
 * options can be chosen: the CVODES reference at its default tolerances
 * (rtol 1e-11, atol 1e-14), CVODES with both tolerances halved, and the fast
 * exact-discretisation integrator (the default of sim_run), all on the
 * embedded default machine (friction, semi-closed rotary axes with lost
 * motion). Truth: halving the tolerances of a converged integration changes
 * the result by much less than its accuracy requirement, and the fast path
 * must agree with the converged reference; requirement 1e-3 um at every
 * measuring point of both sides. */
#include "testutil.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dynacc/io/case.h"
#include "dynacc/sim/contour/contour.h"
#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/planning/pass.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/servo/servo.h"
#include "dynacc/sim/geometry/toolpath.h"

#define UM 1e-6
#define TOL_UM 1e-3
/* Share of each pass simulated (from its start). 1: the whole S piece (with
 * the part program's block transitions, model version 5, the whole test
 * takes more than 11 min CPU, too long for CI's 30 min with the other
 * stages). Below 1 the check runs on the first FRACTION of each pass and on
 * the measuring points that part cuts completely (the cutter has moved on
 * by a tenth of the simulated time); 0.25 takes about a quarter of the time. */
#define FRACTION 0.25

typedef struct fixture {
  sim_machine m;
  sim_piece pc;
  sim_toolpath tp;
  sim_traj cmd[SIM_MAX_SURF];
} fixture;

static fixture fx;

/* Truncates every pass to its first FRACTION of samples and keeps the
 * measuring points cut before the last tenth of what is left. */
static void keep_first_part(void) {
  dyn_err err = {0};
  sim_mpoint *keep = calloc((size_t)fx.pc.npts, sizeof *keep);
  assert_non_null(keep);
  int nk = 0;
  for (int p = 0; p < fx.tp.npass; p++) {
    sim_traj *c = &fx.cmd[p];
    const sim_path *path = &fx.tp.pass[p];
    c->n = (int)(FRACTION * c->n);
    double u_done = c->u[(int)(0.9 * (c->n - 1))];
    for (int i = 0; i < fx.pc.npts; i++) {
      const sim_mpoint *q = &fx.pc.pts[i];
      if (q->surface == path->surface && sim_path_param_of(path, q->u) < u_done) keep[nk++] = *q;
    }
  }
  if (nk < 10) fail_msg("only %d measuring points in the first %.0f %% of the passes", nk, 100 * FRACTION);
  if (sim_piece_set_points(&fx.pc, keep, nk, &err)) fail_msg("sub-range plan: %s", err.msg);
  free(keep);
}

static int setup(void **state) {
  (void)state;
  dyn_err err = {0};
  memset(&fx, 0, sizeof fx);
  if (io_case_load_embedded("default.yaml", &fx.m, &err)) fail_msg("default case: %s", err.msg);
  if (sim_piece_build(&fx.m, SIM_PIECE_S, &fx.pc, &err)) fail_msg("S piece: %s", err.msg);
  if (sim_toolpath_build(&fx.m, &fx.pc, &fx.tp, &err)) fail_msg("toolpath: %s", err.msg);
  for (int p = 0; p < fx.tp.npass; p++)
    if (sim_pass_plan(&fx.m, &fx.tp.pass[p], NULL, 0, &fx.cmd[p], &err))
      fail_msg("pass %d: feed plan: %s", p + 1, err.msg);
  if (FRACTION < 1) keep_first_part();
  return 0;
}

static int teardown(void **state) {
  (void)state;
  for (int p = 0; p < fx.tp.npass; p++) sim_traj_free(&fx.cmd[p]);
  sim_toolpath_free(&fx.tp);
  sim_piece_free(&fx.pc);
  return 0;
}

/* Contour error of every measuring point (dev, pc.npts entries) with the
 * given servo options; returns the wall time in s. */
static double cut(const sim_servo_opts *so, double *dev, const char *what) {
  dyn_err err = {0};
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (int i = 0; i < fx.pc.npts; i++) dev[i] = NAN;
  for (int p = 0; p < fx.tp.npass; p++) {
    sim_traj act = {0};
    if (sim_servo_follow(&fx.m, &fx.cmd[p], so, NULL, &act, &err))
      fail_msg("%s, pass %d: servo: %s", what, p + 1, err.msg);
    if (sim_contour_eval(&fx.m, &fx.pc, &fx.tp.pass[p], &act, NULL, dev, &err))
      fail_msg("%s, pass %d: contour: %s", what, p + 1, err.msg);
    sim_traj_free(&act);
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  for (int i = 0; i < fx.pc.npts; i++)
    if (!isfinite(dev[i])) fail_msg("%s: point %d was not cut", what, i);
  return (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
}

/* Largest pointwise difference, um; *at = its point. */
static double max_diff_um(const double *a, const double *b, int n, int *at) {
  double worst = 0;
  *at = 0;
  for (int i = 0; i < n; i++) {
    double d = fabs(a[i] - b[i]) / UM;
    if (d > worst) {
      worst = d;
      *at = i;
    }
  }
  return worst;
}

static void test_converged(void **state) {
  (void)state;
  int n = fx.pc.npts;
  double *ref = calloc((size_t)n, sizeof *ref), *half = calloc((size_t)n, sizeof *half);
  double *fast = calloc((size_t)n, sizeof *fast);
  assert_non_null(ref);
  assert_non_null(half);
  assert_non_null(fast);
  sim_servo_opts so;
  sim_servo_opts_init(&so);
  double tf = cut(&so, fast, "fast");
  so.integrator = SIM_SERVO_CVODES;
  double tr = cut(&so, ref, "CVODES default tolerances");
  so.cv_rtol = 0.5 * SIM_SERVO_CV_RTOL_DEFAULT;
  so.cv_atol = 0.5 * SIM_SERVO_CV_ATOL_DEFAULT;
  double th = cut(&so, half, "CVODES halved tolerances");
  int at_h, at_f;
  double dh = max_diff_um(half, ref, n, &at_h), df = max_diff_um(fast, half, n, &at_f);
  printf("S piece, first %.0f %% of each pass, %d points, both sides: fast %.1f s, CVODES %.1f s, CVODES tol/2 %.1f s\n",
         100 * FRACTION, n, tf, tr, th);
  printf("max |CVODES tol/2 - CVODES| %.3g um (point %d); max |fast - CVODES tol/2| %.3g um (point %d)\n", dh,
         at_h, df, at_f);
  if (dh >= TOL_UM)
    fail_msg("halving the CVODES tolerances changes the contour error by %.3g um at point %d (dev %.4f um), "
             "allowed < %g um",
             dh, at_h, ref[at_h] / UM, TOL_UM);
  if (df >= TOL_UM)
    fail_msg("fast integrator differs from CVODES by %.3g um at point %d (fast %.4f, CVODES %.4f um), allowed < %g um",
             df, at_f, fast[at_f] / UM, half[at_f] / UM, TOL_UM);
  free(ref);
  free(half);
  free(fast);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_converged),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
