/* The calibration of the embedded cases (docs/default-machine.md) and the
 * measurement-noise semantics of sim_run.
 *
 * The bands on the default machine's mean and max |error| are NOT closed-form
 * truth: they pin the calibration that docs/default-machine.md describes
 * (a well-tuned machine of the source's class after adjustment, source: mean
 * 8.5 / 8.8 um, max 28.4 / 27.3 um; this model reaches the mean but only about
 * 19 um max). A change of the model or of cases/default.yaml that leaves the
 * band must update the docs, the band and this comment together.
 *
 * The Kv check is physics: a lower Kv on X makes X lag further behind the
 * others, which displaces the cutter along X; where the S wall turns (C1/C2,
 * E1/E2) the X direction has opposite components along the wall normal on the
 * two sides of the turn, so the zone means move in opposite directions.
 *
 * Noise truth: dev with noise minus dev without noise is the added noise; its
 * sample standard deviation over the 100 points estimates S (relative
 * standard error 1/sqrt(2*99) = 7 %, so a 20 % band fails only for a broken
 * generator or scaling). */
#include "testutil.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dynacc/io/case.h"
#include "dynacc/sim/simulate.h"

#define UM 1e-6

static sim_machine load(const char *name) {
  sim_machine m;
  dyn_err err = {0};
  if (io_case_load_embedded(name, &m, &err)) fail_msg("embedded case %s: %s", name, err.msg);
  return m;
}

static void run(const sim_machine *m, const sim_run_opts *o, sim_result *r, const char *what) {
  dyn_err err = {0};
  if (sim_run(m, o, r, &err)) fail_msg("%s: sim_run: %s", what, err.msg);
}

static int zone(const sim_result *r, const char *name) {
  int z = sim_piece_zone_index(&r->piece, name);
  if (z < 0) fail_msg("zone %s not found on the S piece", name);
  return z;
}

static void print_zones(const char *what, const sim_result *r) {
  printf("%s: mean |error| %.2f um, max %.2f um; zone means (um):", what, r->mean_abs / UM, r->max_abs / UM);
  for (int z = 0; z < r->piece.nzones; z++) printf(" %.2f", r->zone[z].mean / UM);
  printf("\n");
}

/* The default machine's calibration band (see the top of the file). */
static void test_default_band(void **state) {
  (void)state;
  sim_machine m = load("default.yaml");
  sim_result r;
  run(&m, NULL, &r, "default");
  print_zones("default", &r);
  assert_int_equal(r.piece.npts, 100);
  assert_close(r.mean_abs / UM, 8.5, 1.5, 0, "default machine: mean |error| (um) against the calibration band 8.5 +- 1.5");
  assert_close(r.max_abs / UM, 20.0, 5.0, 0, "default machine: max |error| (um) against the calibration band 20 +- 5");
  /* the machine's part dominates: with ideal axes (the flank-milling
   * principle error, the program's chords and roundings) about 3.5 um, the
   * tool's deflection about 1.7 um */
  assert_true(r.mean_abs > 2 * r.geom_mean_abs);
  assert_true(r.defl_mean_abs > 0.5 * UM && r.defl_mean_abs < r.mean_abs);
  sim_result_free(&r);
}

/* X Kv -10 %: opposite shifts on the two sides of a turn of the wall. */
static void test_x_kv_zone_shifts(void **state) {
  (void)state;
  sim_machine m = load("default.yaml");
  sim_result r0, r1;
  dyn_err err = {0};
  run(&m, NULL, &r0, "default");
  if (io_case_apply_set(&m, "X.kv*=0.9", &err)) fail_msg("--set X.kv*=0.9: %s", err.msg);
  run(&m, NULL, &r1, "X kv -10 %");
  int large = 0;
  double d[SIM_MAX_ZONES];
  for (int z = 0; z < r0.piece.nzones; z++) {
    d[z] = (r1.zone[z].mean - r0.zone[z].mean) / UM;
    if (fabs(d[z]) > 3) large++;
  }
  printf("X kv -10 %%: zone-mean changes (um):");
  for (int z = 0; z < r0.piece.nzones; z++) printf(" %s %.2f", r0.piece.zone_names[z], d[z]);
  printf("\n");
  assert_true(large >= 2);
  double c1 = d[zone(&r0, "C1")], c2 = d[zone(&r0, "C2")];
  double e1 = d[zone(&r0, "E1")], e2 = d[zone(&r0, "E2")];
  int c_split = c1 * c2 < 0 && fabs(c1) > 3 && fabs(c2) > 3;
  int e_split = e1 * e2 < 0 && fabs(e1) > 3 && fabs(e2) > 3;
  if (!c_split && !e_split)
    fail_msg("X kv -10 %%: expected opposite shifts > 3 um in C1/C2 or E1/E2, got C1 %.2f C2 %.2f E1 %.2f E2 %.2f um",
             c1, c2, e1, e2);
  sim_result_free(&r0);
  sim_result_free(&r1);
}

/* machine-b (Kv mismatch + more A lost motion) is worse than the default,
 * in its own calibration band (source: 11.9 / 11.6 um mean); default-ffw runs. */
static void test_variant_cases(void **state) {
  (void)state;
  sim_machine d = load("default.yaml"), b = load("machine-b.yaml"), f = load("default-ffw.yaml");
  assert_true(b.axis[SIM_X].kv > d.axis[SIM_X].kv && b.axis[SIM_Y].kv < d.axis[SIM_Y].kv);
  assert_true(f.axis[SIM_X].ffw == 1 && f.axis[SIM_B].ffw_time > 0);
  sim_result rb, rf;
  run(&b, NULL, &rb, "machine-b");
  run(&f, NULL, &rf, "default-ffw");
  print_zones("machine-b", &rb);
  print_zones("default-ffw", &rf);
  assert_close(rb.mean_abs / UM, 12.0, 1.5, 0, "machine-b: mean |error| (um) against the calibration band 12 +- 1.5");
  assert_close(rb.max_abs / UM, 31.0, 5.0, 0, "machine-b: max |error| (um) against the calibration band 31 +- 5");
  assert_true(rf.mean_abs > 0 && rf.max_abs < 40 * UM);
  sim_result_free(&rb);
  sim_result_free(&rf);
}

/* --noise-um / --seed at library level, on ideal axes (fast; the noise is
 * added after the cut, whatever the axes). */
static void test_noise_seed(void **state) {
  (void)state;
  sim_machine m = load("default.yaml");
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.ideal = 1;
  sim_result clean, zero, a1, a2, b;
  run(&m, &o, &clean, "no noise");
  o.noise = 0;
  o.seed = 7;
  run(&m, &o, &zero, "noise 0, seed 7");
  const double S = 2 * UM;
  o.noise = S;
  run(&m, &o, &a1, "noise 2 um seed 7");
  run(&m, &o, &a2, "noise 2 um seed 7 again");
  o.seed = 8;
  run(&m, &o, &b, "noise 2 um seed 8");
  size_t bytes = (size_t)clean.piece.npts * sizeof(double);
  assert_memory_equal(zero.dev, clean.dev, bytes);
  assert_memory_equal(a1.dev, a2.dev, bytes);
  assert_memory_not_equal(a1.dev, b.dev, bytes);
  /* the principle error is untouched by the noise */
  assert_memory_equal(a1.geom, clean.geom, bytes);
  int n = clean.piece.npts;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; i++) sum += a1.dev[i] - clean.dev[i];
  double mean = sum / n;
  for (int i = 0; i < n; i++) {
    double e = a1.dev[i] - clean.dev[i] - mean;
    sum2 += e * e;
  }
  double sd = sqrt(sum2 / (n - 1));
  printf("noise S 2 um over %d points: sample sd %.3f um, mean %.3f um\n", n, sd / UM, mean / UM);
  assert_int_equal(n, 100);
  assert_close(sd, S, 0, 0.2, "sample standard deviation of the added noise (seed 7) against S = 2 um");
  sim_result_free(&clean);
  sim_result_free(&zero);
  sim_result_free(&a1);
  sim_result_free(&a2);
  sim_result_free(&b);
}

int main(void) {
  const struct CMUnitTest tests[] = {
    cmocka_unit_test(test_default_band),
    cmocka_unit_test(test_x_kv_zone_shifts),
    cmocka_unit_test(test_variant_cases),
    cmocka_unit_test(test_noise_seed),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
