/* Blind identification of the axis limits and the speed loop (docs/identify.md,
 * "The speed loop and the limits"), each cut from its part program with
 * 1 um noise and identified on A's jerk, acceleration, speed loop and
 * backlash:
 *   - machine B (unequal X/Y Kv, where the path speed acts at first order)
 *     with its A jerk limit MD32431 30 % low: recovered within 10 % and
 *     flagged identifiable; the A acceleration limit and speed loop flagged
 *     not identifiable (their zone rows stay below 0.2 um there,
 *     docs/sensitivity.md);
 *   - machine-b-fast with the A acceleration limit MD32300 30 % low, and
 *     with the A speed loop 30 % weak: each recovered within 10 % and 3 std;
 *   - machine-b-soft-a (A's speed loop at half bandwidth) with that loop a
 *     further 20 % weak, every unknown and the nuisance set free: recovered;
 *   - the same two faults over 12 noise seeds each, with the nuisance set as
 *     `dynacc identify` takes it: the normalised errors (estimate - truth) /
 *     std of the speed loop and the acceleration limit have an RMS near 1
 *     (the reported stds neither too small nor inflated) and no bias;
 *   - machine-b-soft-a's weak A loop over 12 seeds, every unknown free: the
 *     same for that loop and the acceleration limits of A and B. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"

#include "dynacc/ident/identify.h"
#include "dynacc/io/case.h"
#include "dynacc/sim/simulate.h"

/* One blind case: the machine of case with the faults (--set syntax, NULL
 * ended) measured with 1 um noise (the seed), identified on params (with the
 * nuisance set if asked) with the noise given. r and s are filled; quiet: no
 * printout. */
static void blind_seed(const char *case_path, const char *const *faults, const char *params, unsigned seed,
                       int nuisance, int quiet, ident_set *s, ident_result *r) {
  sim_machine nom, truth;
  dyn_err err;
  if (io_case_load(tu_src(case_path), &nom, &err)) fail_msg("%s", err.msg);
  truth = nom;
  for (int i = 0; faults[i]; i++)
    if (io_case_apply_set(&truth, faults[i], &err)) fail_msg("%s", err.msg);
  sim_run_opts ro;
  sim_run_opts_init(&ro);
  ro.noise = 1e-6;
  ro.seed = seed;
  sim_result sr;
  if (sim_run(&truth, &ro, &sr, &err)) fail_msg("%s", err.msg);
  sim_meas ms;
  memset(&ms, 0, sizeof ms);
  ms.npts = ms.npresent = sr.piece.npts;
  ms.dev = malloc((size_t)ms.npts * sizeof *ms.dev);
  ms.present = malloc((size_t)ms.npts);
  memcpy(ms.dev, sr.dev, (size_t)ms.npts * sizeof *ms.dev);
  memset(ms.present, 1, (size_t)ms.npts);
  assert_int_equal(ident_set_build(&nom, params, nuisance, s, &err), 0);
  ident_model *mod = NULL;
  if (ident_model_create(&nom, s, &sr.piece, &ms, NULL, &mod, &err)) fail_msg("%s", err.msg);
  ident_opts o;
  ident_opts_init(&o);
  o.noise = 1e-6;
  if (ident_solve(mod, &o, r, &err)) fail_msg("%s", err.msg);
  ident_model_free(&mod);
  sim_meas_free(&ms);
  sim_result_free(&sr);
  if (quiet) return;
  printf("%s with", case_path);
  for (int i = 0; faults[i]; i++) printf(" %s", faults[i]);
  printf(": %s, %d iterations, %ld simulations, %.1f s, rms %.3f um\n", r->status_text, r->iterations, r->evals,
         r->wall_time_s, r->rms_um);
  for (int j = 0; j < s->n; j++) {
    char label[64];
    ident_unknown_label(&s->u[j], label, sizeof label);
    printf("  %-14s value %10.5g std %9.3g %s%s\n", label, r->est[j].value, r->est[j].std,
           r->est[j].identifiable ? "identifiable" : "not identifiable", r->est[j].held.reason ? " (held)" : "");
  }
}

static void blind(const char *case_path, const char *const *faults, const char *params, ident_set *s,
                  ident_result *r) {
  blind_seed(case_path, faults, params, 11, 0, 0, s, r);
}

static int find(const ident_set *s, const char *label) {
  for (int j = 0; j < s->n; j++) {
    char l[64];
    ident_unknown_label(&s->u[j], l, sizeof l);
    if (!strcmp(l, label)) return j;
  }
  fail_msg("unknown %s not in the set", label);
  return -1;
}

/* Recovered within 10 % and 3 std of the truth, and flagged identifiable. */
static void recovered(const ident_result *r, int j, double truth, const char *what) {
  char msg[128];
  snprintf(msg, sizeof msg, "%s within 10 %%", what);
  assert_close(r->est[j].value, truth, 0, 0.10, msg);
  if (!(fabs(r->est[j].value - truth) < 3 * r->est[j].std))
    fail_msg("%s: %g is %.1f std from the truth %g", what, r->est[j].value, fabs(r->est[j].value - truth) / r->est[j].std,
             truth);
  assert_true(r->est[j].identifiable);
}

static void test_a_jerk(void **state) {
  (void)state;
  const char *faults[] = {"A.jerk*=0.7", NULL};
  ident_set s;
  ident_result r;
  blind("cases/machine-b.yaml", faults, "A.jerk,A.accel,A.vel_loop,A.backlash", &s, &r);
  assert_true(r.converged);
  recovered(&r, find(&s, "A.jerk"), 3.0 * 0.7, "A jerk (rev/s^3)");
  assert_false(r.est[find(&s, "A.accel")].identifiable);
  assert_false(r.est[find(&s, "A.vel_loop")].identifiable);
  assert_true(r.est[find(&s, "A.backlash")].identifiable);
  ident_result_free(&r);
}

/* machine-b-fast (3000 mm/min, BRISK, CTOL 1 um: where the rotary axes'
 * acceleration limits act, docs/sensitivity.md): the A acceleration limit
 * 30 % low is recovered; the jerk limit, which BRISK does not use, is held
 * by the screening as having no effect. */
static void test_a_accel(void **state) {
  (void)state;
  const char *faults[] = {"A.accel*=0.7", NULL};
  ident_set s;
  ident_result r;
  blind("cases/machine-b-fast.yaml", faults, "A.jerk,A.accel,A.vel_loop,A.backlash", &s, &r);
  assert_true(r.converged);
  recovered(&r, find(&s, "A.accel"), 0.3 * 0.7, "A accel (rev/s^2)");
  assert_int_equal(r.est[find(&s, "A.jerk")].held.reason, IDENT_HELD_NO_EFFECT);
  /* the healthy speed loop stays within 3 std of its nominal (seeds 11-14 gave -2.3, -0.1, -0.8 and
   * -0.8 std: a bias toward a weaker loop that docs/identify.md sec. 11 reports) */
  int v = find(&s, "A.vel_loop");
  assert_true(fabs(r.est[v].value - 0.9) < 3 * r.est[v].std);
  ident_result_free(&r);
}

/* The same case with the A speed loop 30 % weak (Kvp x 0.7, Ti x 1.3: the
 * vel_loop unknown at p = -0.3) is recovered in Kvp. */
static void test_a_speed_loop(void **state) {
  (void)state;
  const char *faults[] = {"A.kvp*=0.7", "A.ti_ms*=1.3", NULL};
  ident_set s;
  ident_result r;
  blind("cases/machine-b-fast.yaml", faults, "A.jerk,A.accel,A.vel_loop,A.backlash", &s, &r);
  assert_true(r.converged);
  recovered(&r, find(&s, "A.vel_loop"), 0.9 * 0.7, "A speed loop Kvp (N m s/rad)");
  int a = find(&s, "A.accel");
  assert_true(fabs(r.est[a].value - 0.3) < 3 * r.est[a].std);
  ident_result_free(&r);
}

/* The shipped machine-b-soft-a (machine-b-fast with A's speed loop at half
 * bandwidth, where A's velocity-loop row is 1.29 um, docs/sensitivity.md):
 * a further 20 % weaker A loop (Kvp x 0.8, Ti x 1.2) is recovered with every
 * unknown and the nuisance set free, as `dynacc identify` takes them, and the
 * acceleration limits of A and B, whose rows there are 4.3 and 1.5 um, stay
 * identifiable and within 3 std of their nominal. Seed 11 is the one where
 * the linearised std alone put A's untouched limit 8 std off (0.3279 +-
 * 0.0036 rev/s^2); the profile check (docs/identify.md sec. 6a) gives it
 * the std the objective supports (2.7 std here). */
static void test_soft_a_speed_loop(void **state) {
  (void)state;
  const char *faults[] = {"A.kvp*=0.8", "A.ti_ms*=1.2", NULL};
  ident_set s;
  ident_result r;
  blind_seed("cases/machine-b-soft-a.yaml", faults, NULL, 11, 1, 0, &s, &r);
  assert_true(r.converged);
  recovered(&r, find(&s, "A.vel_loop"), 0.45 * 0.8, "A speed loop Kvp (N m s/rad)");
  const char *acc[] = {"A.accel", "B.accel"};
  const double nominal[] = {0.3, 0.5};
  for (int k = 0; k < 2; k++) {
    int j = find(&s, acc[k]);
    assert_true(r.est[j].identifiable);
    if (!(fabs(r.est[j].value - nominal[k]) < 3 * r.est[j].std))
      fail_msg("%s: %g is %.1f std from its nominal %g", acc[k], r.est[j].value,
               fabs(r.est[j].value - nominal[k]) / r.est[j].std, nominal[k]);
  }
  ident_result_free(&r);
}

/* Mean, RMS and largest |z| of n normalised errors. */
static void z_stats(const double *z, int n, double out[3]) {
  out[0] = out[1] = out[2] = 0;
  for (int i = 0; i < n; i++) out[0] += z[i] / n, out[1] += z[i] * z[i] / n, out[2] = fmax(out[2], fabs(z[i]));
  out[1] = sqrt(out[1]);
}

/* The stds against the scatter of the estimates: 12 seeds of each fault on
 * machine-b-fast, with the nuisance set. The RMS of z = (estimate - truth) /
 * std is about 1 when the stds are right (for 12 draws within 0.51 .. 1.54
 * in 99 % of cases: chi-square with 12 dof); a std too small by 2 gives
 * about 2, one inflated by 2 about 0.5. Their mean is about 0 (|mean| <
 * 3 / sqrt(12) = 0.87, here with 20 % room). */
#define NSEED 12
static void test_coverage(void **state) {
  (void)state;
  const char *faults[2][3] = {{"A.accel*=0.7", NULL, NULL}, {"A.kvp*=0.7", "A.ti_ms*=1.3", NULL}};
  const double truth[2][2] = {{0.9, 0.21}, {0.63, 0.3}}; /* A.vel_loop (Kvp, N m s/rad), A.accel (rev/s^2) */
  double z[2][2 * NSEED];
  for (int f = 0; f < 2; f++)
    for (int k = 0; k < NSEED; k++) {
      ident_set s;
      ident_result r;
      blind_seed("cases/machine-b-fast.yaml", faults[f], "A.jerk,A.accel,A.vel_loop,A.backlash", 101 + k, 1, 1, &s,
                 &r);
      const char *names[2] = {"A.vel_loop", "A.accel"};
      for (int u = 0; u < 2; u++) {
        int j = find(&s, names[u]);
        assert_true(r.est[j].identifiable);
        z[u][f * NSEED + k] = (r.est[j].value - truth[f][u]) / r.est[j].std;
      }
      ident_result_free(&r);
    }
  const char *what[2] = {"A speed loop", "A acceleration limit"};
  for (int u = 0; u < 2; u++)
    for (int f = 0; f < 2; f++) {
      double st[3];
      z_stats(z[u] + f * NSEED, NSEED, st);
      printf("%s, %s: z over %d seeds: mean %+.2f, RMS %.2f, largest |z| %.2f\n", what[u],
             f ? "speed-loop fault" : "acceleration fault", NSEED, st[0], st[1], st[2]);
      assert_true(st[1] > 0.45 && st[1] < 1.5);
      assert_true(fabs(st[0]) < 0.87 * 1.2);
      assert_true(st[2] < 3.5);
    }
}

/* The same on machine-b-soft-a with every unknown free, as `dynacc
 * identify` takes them (the case where the profile check was found,
 * docs/identify.md sec. 6a): A's speed loop 20 % weak over 12 seeds; z of
 * that loop and of the untouched acceleration limits of A and B. */
static void test_coverage_soft_a(void **state) {
  (void)state;
  const char *faults[] = {"A.kvp*=0.8", "A.ti_ms*=1.2", NULL};
  const char *names[3] = {"A.vel_loop", "A.accel", "B.accel"};
  const double truth[3] = {0.36, 0.3, 0.5};
  double z[3][NSEED];
  int widened = 0;
  for (int k = 0; k < NSEED; k++) {
    ident_set s;
    ident_result r;
    blind_seed("cases/machine-b-soft-a.yaml", faults, NULL, 101 + k, 1, 1, &s, &r);
    for (int u = 0; u < 3; u++) {
      int j = find(&s, names[u]);
      assert_true(r.est[j].identifiable);
      z[u][k] = (r.est[j].value - truth[u]) / r.est[j].std;
      widened += r.est[j].std_profile;
    }
    ident_result_free(&r);
  }
  for (int u = 0; u < 3; u++) {
    double st[3];
    z_stats(z[u], NSEED, st);
    printf("machine-b-soft-a, %s: z over %d seeds: mean %+.2f, RMS %.2f, largest |z| %.2f\n", names[u], NSEED, st[0],
           st[1], st[2]);
    assert_true(st[1] > 0.45 && st[1] < 1.5);
    assert_true(fabs(st[0]) < 0.87 * 1.2);
    assert_true(st[2] < 3.5);
  }
  printf("machine-b-soft-a: %d of the %d stds widened by the profile check\n", widened, 3 * NSEED);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_a_jerk), cmocka_unit_test(test_a_accel),
                                     cmocka_unit_test(test_a_speed_loop), cmocka_unit_test(test_soft_a_speed_loop),
                                     cmocka_unit_test(test_coverage), cmocka_unit_test(test_coverage_soft_a)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
