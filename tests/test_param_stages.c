/* The stage tags of the parameter table (sim_param_desc.stages) against the
 * model: for every numeric parameter (every axis it applies to), a small
 * valid change, then sim_run_prepared on an object prepared for the nominal
 * machine must give bit for bit what a fresh sim_run of the changed machine
 * gives (deviations, ideal-axes deviations, cut time), or, for a parameter
 * the prepared piece and tool path depend on (GEOMETRY; POST_KIN without
 * opts.post_kin), refuse with DYN_EINVAL naming the field. The prepared
 * object's plan cache and geometry check are derived from the tags, and a
 * plan is computed from the prepared machine plus the run's plan-key fields
 * only: a parameter the planning reads without the PLAN tag gives a stale
 * plan here, one tagged GEOMETRY that is not is refused where it should run.
 * Also: every entry has a valid, non-zero mask; a recorded-only parameter
 * changes nothing; the sensitivity key follows exactly the simulation tags.
 *
 * Pieces (about 0.1 s per S-piece simulation): the S piece for every
 * parameter once (per-axis ones on X, rotary-only ones on A) and the
 * plan-stage ones on A too; a smaller cone for every (parameter, axis), with
 * more than SIM_PREPARED_MAX_PLANS plans (so the least recently used one is replaced too);
 * a small circle (whose plan also depends on kv of X, Y, Z: PLAN_CIRCLE) for
 * every (parameter, axis); and
 * the S piece and cone with opts.post_kin for the kinematics. The S-piece
 * sweeps run with opts.reuse_motion: a servo-stage field missing from the
 * kept motion's key gives a stale motion there, and an axis' servo field
 * that another axis' servo run reads (which would break taking the other
 * axes from the kept motion) a stale axis. Every run is repeated with
 * sim_run_prepared_near (each point's cut sought from the sample of the
 * plan's setpoints that generates it): the same bits. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "testutil.h"
#include "fixtures.h"

#include "dynacc/io/case.h"
#include "dynacc/sim/simulate.h"
#include "dynacc/sim/studies/sensitivity.h"


static void field_name(const sim_param_desc *d, int axis, char *buf, size_t n) {
  if (sim_param_is_axis(d)) snprintf(buf, n, "axes.%s.%s", sim_axis_names[axis], d->name);
  else snprintf(buf, n, "%s.%s", d->group, d->name);
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* ---- the tags themselves ----------------------------------------------------- */

/* Every entry: a non-zero mask of known bits; RECORD alone; POST_KIN
 * exactly on the kinematics (and with PLAN and CONTOUR: the planning's
 * inverse and the cut's forward kinematics read them); PLAN_CIRCLE only on
 * per-axis parameters of the linear axes. */
static void test_every_entry_tagged(void **state) {
  (void)state;
  int n = 0;
  for (const sim_param_desc *d = sim_param_table; d->name; d++, n++) {
    char names[128];
    sim_stage_names(d->stages, names, sizeof names);
    if (d->stages == 0) fail_msg("%s.%s: no stage tag (SIM_STAGE_*, sim/machine.c)", d->group, d->name);
    if (d->stages & ~(unsigned)SIM_STAGE_ALL) fail_msg("%s.%s: unknown stage bits 0x%x", d->group, d->name, d->stages);
    if ((d->stages & SIM_STAGE_RECORD) && d->stages != SIM_STAGE_RECORD)
      fail_msg("%s.%s: recorded-only together with stages %s", d->group, d->name, names);
    int kin = strcmp(d->group, "kinematics") == 0;
    if (kin != ((d->stages & SIM_STAGE_POST_KIN) != 0))
      fail_msg("%s.%s: POST_KIN must be set exactly on the kinematics (stages %s)", d->group, d->name, names);
    if (kin && (d->stages & (SIM_STAGE_PLAN | SIM_STAGE_CONTOUR)) != (SIM_STAGE_PLAN | SIM_STAGE_CONTOUR))
      fail_msg("%s.%s: a kinematic parameter without plan and contour (stages %s)", d->group, d->name, names);
    if ((d->stages & SIM_STAGE_PLAN_CIRCLE) && !(sim_param_is_axis(d) && (d->applies & SIM_PA_LINEAR)))
      fail_msg("%s.%s: PLAN_CIRCLE on a parameter of no linear axis", d->group, d->name);
  }
  assert_true(n > 60);
  char buf[160];
  assert_string_equal(sim_stage_names(SIM_STAGE_PLAN | SIM_STAGE_SERVO, buf, sizeof buf), "plan|servo");
  assert_string_equal(sim_stage_names(0, buf, sizeof buf), "");
  assert_string_equal(sim_stage_names(SIM_STAGE_ALL, buf, 8), "geometr"); /* truncated, terminated */
}

/* ---- perturbations ------------------------------------------------------------ */

/* A small valid change of one parameter: +1 % (else -1 %, then larger
 * steps for the controller cycles, which must stay whole multiples of each
 * other), a small absolute step for a zero value, the next integer or enum
 * value; within the range and accepted by sim_machine_check. Returns 0 if
 * there is none. */
static int perturb(const sim_machine *nom, const sim_param_desc *d, int axis, sim_machine *out) {
  double v = sim_param_get(nom, d, axis), lo, hi;
  sim_param_range(d, axis, &lo, &hi);
  double cand[8];
  int nc = 0;
  if (d->type == SIM_PT_ENUM) {
    cand[nc++] = v + 1 <= hi ? v + 1 : lo;
  } else if (d->type == SIM_PT_INT) {
    cand[nc++] = v + 1;
    cand[nc++] = v - 1;
  } else if (v == 0) {
    double step = 1e-4 * (hi - lo);
    cand[nc++] = step;
    cand[nc++] = -step;
  } else {
    static const double f[] = {1.01, 0.99, 2, 0.5, 1.5, 0.75};
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++) cand[nc++] = v * f[i];
  }
  for (int i = 0; i < nc; i++) {
    *out = *nom;
    dyn_err err;
    if (sim_param_set(out, d, axis, cand[i], &err) == DYN_OK && sim_machine_check(out, &err) == DYN_OK) return 1;
  }
  return 0;
}

/* ---- one piece, every selected parameter ------------------------------------- */

static int refused_by_tags(unsigned st, int post_kin) {
  if (st & SIM_STAGE_POST_KIN) return !post_kin;
  return (st & SIM_STAGE_GEOMETRY) != 0;
}

/* Which (parameter, axis) a sweep covers. */
typedef int (*select_fn)(const sim_param_desc *d, int axis);

static void assert_bits(const sim_result *r, const sim_result *ref, const char *what) {
  assert_int_equal(r->piece.npts, ref->piece.npts);
  tu_assert_same_bits(what, ref->piece.npts, r->dev, r->geom, r->cut_time, "prepared", ref->dev, ref->geom,
                      ref->cut_time, "fresh");
}

static int same_bits(const sim_result *a, const sim_result *b) {
  return a->piece.npts == b->piece.npts && !memcmp(a->dev, b->dev, (size_t)a->piece.npts * sizeof(double)) &&
         !memcmp(a->geom, b->geom, (size_t)a->piece.npts * sizeof(double)) &&
         !memcmp(&a->cut_time, &b->cut_time, sizeof(double));
}

/* sim_run_prepared_near of m (each point's cut sought near the sample of
 * the plan's setpoints that generates it) gives the bits of the fresh run
 * f: the cutter passes every measuring point once, so the search near the
 * contact ends where the window search does. */
static void near_bits(sim_prepared *p, const sim_machine *m, const sim_result *f, const char *what) {
  sim_result r;
  dyn_err err;
  char w[360];
  snprintf(w, sizeof w, "%s, near", what);
  if (sim_run_prepared_near(p, m, &r, &err)) fail_msg("%s: sim_run_prepared_near: %s", w, err.msg);
  assert_bits(&r, f, w);
  sim_result_free(&r);
}

typedef struct sweep_count {
  int refused, run, changed, sims;
  long motion_hits;    /* runs that took a kept motion (opts.reuse_motion) */
  long axis_reuses;    /* runs that took a kept motion for the axes whose servo fields it shares */
  unsigned stages_run; /* union of the tags of the parameters run */
} sweep_count;

/* Prepares nom for o, then every selected parameter as above. */
static sweep_count sweep(const char *label, const sim_machine *nom, const sim_run_opts *o, select_fn sel) {
  double t0 = now();
  sweep_count c = {0};
  int post_kin = o->post_kin != NULL;
  dyn_err err;
  sim_prepared *p;
  if (sim_prepared_create(nom, o, &p, &err)) fail_msg("%s: sim_prepared_create: %s", label, err.msg);
  sim_result r0, f0;
  if (sim_run_prepared(p, nom, &r0, &err)) fail_msg("%s: nominal prepared: %s", label, err.msg);
  if (sim_run(nom, o, &f0, &err)) fail_msg("%s: nominal sim_run: %s", label, err.msg);
  assert_bits(&r0, &f0, label);
  sim_result_free(&f0);
  c.sims += 2;
  for (const sim_param_desc *d = sim_param_table; d->name; d++) {
    if (d->type == SIM_PT_STRING) continue;
    for (int a = 0; a < (sim_param_is_axis(d) ? SIM_NAXES : 1); a++) {
      if (!sim_param_applies(d, a) || !sel(d, a)) continue;
      char what[320], field[96], stages[128];
      field_name(d, a, field, sizeof field);
      sim_stage_names(d->stages, stages, sizeof stages);
      snprintf(what, sizeof what, "%s: %s (%s)", label, field, stages);
      sim_machine m;
      if (!perturb(nom, d, a, &m)) fail_msg("%s: no valid change found", what);
      sim_result r, f;
      int rc = sim_run_prepared(p, &m, &r, &err);
      if (refused_by_tags(d->stages, post_kin)) {
        if (rc != DYN_EINVAL) fail_msg("%s: tagged geometry, but sim_run_prepared returned %d, not DYN_EINVAL", what, rc);
        if (!strstr(err.msg, field)) fail_msg("%s: the refusal does not name the field: %s", what, err.msg);
        assert_null(r.dev);
        sim_result_free(&r);
        c.refused++;
        continue;
      }
      if (rc) fail_msg("%s: sim_run_prepared: %s", what, err.msg);
      if (sim_run(&m, o, &f, &err)) fail_msg("%s: sim_run: %s", what, err.msg);
      assert_bits(&r, &f, what);
      near_bits(p, &m, &f, what);
      int changed = !same_bits(&r, &r0);
      if (!(d->stages & SIM_STAGES_SIMULATION) && changed)
        fail_msg("%s: tagged as used by no simulation stage, but the result changed", what);
      c.changed += changed;
      c.run++;
      c.sims += 2;
      c.stages_run |= d->stages;
      sim_result_free(&r);
      sim_result_free(&f);
    }
  }
  sim_result_free(&r0);
  c.motion_hits = sim_prepared_motion_hits(p);
  c.axis_reuses = sim_prepared_axis_reuses(p);
  sim_prepared_free(&p);
  printf("%-22s %3d refused, %3d run (%3d changed the result), %.1f s\n", label, c.refused, c.run, c.changed,
         now() - t0);
  return c;
}

static int sel_all(const sim_param_desc *d, int axis) {
  (void)d, (void)axis;
  return 1;
}

/* every parameter once (per-axis ones on X, or on A where they are of the
 * rotary axes only), and the plan-stage ones (and kv) on A too */
static int sel_once(const sim_param_desc *d, int axis) {
  if (!sim_param_is_axis(d)) return 1;
  int first = (d->applies & SIM_PA_LINEAR) ? SIM_X : SIM_A;
  return axis == first || (axis == SIM_A && (d->stages & (SIM_STAGE_PLAN | SIM_STAGE_PLAN_CIRCLE)));
}

static int sel_kin(const sim_param_desc *d, int axis) {
  (void)axis;
  return (d->stages & SIM_STAGE_POST_KIN) != 0;
}

static void test_s_piece(void **state) {
  (void)state;
  sim_machine nom = tu_default_machine();
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.reuse_motion = 1; /* a servo-stage field missing from the kept motion's key shows as a stale motion */
  sweep_count c = sweep("S piece", &nom, &o, sel_once);
  /* at least one S-piece run per stage that is not refused (and that some parameter has) */
  unsigned want = SIM_STAGE_PLAN | SIM_STAGE_PLAN_CIRCLE | SIM_STAGE_SERVO | SIM_STAGE_RECORD, have = 0;
  for (const sim_param_desc *d = sim_param_table; d->name; d++) have |= d->stages;
  want &= have;
  assert_int_equal(c.stages_run & want, want);
  assert_true(c.refused > 0);
  assert_true(c.changed > 0);
  /* an axis' servo field: the other axes from the kept motion, the same bits as a fresh run (assert_bits) */
  printf("S piece: %ld runs simulated only the axes whose servo fields changed\n", c.axis_reuses);
  assert_true(c.axis_reuses > 0);
}

static void test_cone(void **state) {
  (void)state;
  sim_machine nom = tu_default_machine();
  nom.cone.bottom_diameter = 40e-3; /* a shorter run: 14 s of cut instead of 24 s */
  nom.cone.height = 10e-3;
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.piece = SIM_PIECE_CONE;
  sweep_count c = sweep("cone d 40 mm", &nom, &o, sel_all);
  assert_true(c.changed > 0);
}

/* the circle's ramp reads kv of X, Y, Z: in its plan key, not in the others' */
static void test_circle(void **state) {
  (void)state;
  sim_machine nom = tu_default_machine();
  nom.circle.radius = 10e-3; /* a shorter run */
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.piece = SIM_PIECE_CIRCLE;
  sweep_count c = sweep("circle r 10 mm", &nom, &o, sel_all);
  assert_true(c.stages_run & SIM_STAGE_PLAN_CIRCLE);
  assert_true(c.changed > 0);
}

/* With the post-processor's kinematics given, a run machine may differ in
 * its kinematics (the actual machine): not refused, and its geom is cut
 * again through them. */
static void test_post_kin(void **state) {
  (void)state;
  sim_machine nom = tu_default_machine();
  sim_kinematics post = nom.kin;
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.post_kin = &post;
  o.reuse_motion = 1; /* the identification's nuisance columns: the kept motion, cut through other kinematics */
  sweep_count c = sweep("S piece, post_kin", &nom, &o, sel_kin);
  assert_int_equal(c.refused, 0);
  /* every kinematic change cut the nominal's kept motion, by the window search and by the near one */
  assert_int_equal(c.motion_hits, 2 * c.run);
  assert_true(c.changed > 0);
  o.piece = SIM_PIECE_CONE;
  nom.cone.bottom_diameter = 40e-3;
  nom.cone.height = 10e-3;
  c = sweep("cone d 40 mm, post_kin", &nom, &o, sel_kin);
  assert_int_equal(c.refused, 0);
}

/* The sensitivity key changes with every simulation parameter and with no
 * other (recorded-only, evaluation-only). */
static void test_sens_key(void **state) {
  (void)state;
  sim_machine nom = tu_default_machine();
  sim_sens_opts so;
  sim_sens_opts_init(&so);
  char k0[17], k[17];
  sim_sens_key(&nom, &so, k0);
  for (const sim_param_desc *d = sim_param_table; d->name; d++) {
    if (d->type == SIM_PT_STRING) continue;
    for (int a = 0; a < (sim_param_is_axis(d) ? SIM_NAXES : 1); a++) {
      if (!sim_param_applies(d, a)) continue;
      char field[96];
      field_name(d, a, field, sizeof field);
      sim_machine m;
      if (!perturb(&nom, d, a, &m)) fail_msg("%s: no valid change found", field);
      sim_sens_key(&m, &so, k);
      int in_key = (d->stages & SIM_STAGES_SIMULATION) != 0;
      if (in_key != (strcmp(k, k0) != 0))
        fail_msg("%s: sensitivity key %s with the change, %s without (expected %s)", field, k, k0,
                 in_key ? "a change" : "the same");
    }
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_every_entry_tagged), cmocka_unit_test(test_sens_key), cmocka_unit_test(test_s_piece),
      cmocka_unit_test(test_cone),               cmocka_unit_test(test_circle),   cmocka_unit_test(test_post_kin),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
