/* The contour-error engine: zero error on the developable cone, agreement
 * with a brute-force swept-cutter computation on the S piece, exact response
 * to rigid tool offsets and radius offsets, zone statistics by hand, the
 * circle's radial deviation, the error for a point that is never cut, and
 * the search from a known contact against the window search. */
#include "testutil.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dynacc/io/case.h"
#include "dynacc/sim/contour/contour.h"
#include "dynacc/sim/geometry/kin.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/geometry/toolpath.h"
#include "dynacc/sim/simulate.h"

#define UM 1e-6

static sim_machine machine(void) {
  sim_machine m;
  dyn_err err;
  int rc = io_case_load_embedded("default.yaml", &m, &err);
  if (rc) fail_msg("default case: %s", err.msg);
  return m;
}

typedef struct fixture {
  sim_machine m;
  sim_piece pc;
  sim_toolpath tp;
  sim_traj act[SIM_MAX_SURF];
} fixture;

/* Ideal axes: the path sampled at n equal steps of u, inverse kinematics
 * along it (continuous branch), one sample per "millisecond". */
static void ideal_motion(const sim_machine *m, const sim_path *path, int n, sim_traj *t) {
  dyn_err err;
  assert_int_equal(sim_traj_alloc(t, n, 1e-3, &err), DYN_OK);
  for (int i = 0; i < n; i++) {
    double u = path->u0 + (path->u1 - path->u0) * i / (n - 1);
    sim_cl cl;
    assert_int_equal(path->eval(path->ctx, u, &cl), DYN_OK);
    t->u[i] = u;
    int rc = sim_ik(m, cl.tip, cl.axis, i ? t->q + (size_t)(i - 1) * SIM_NAXES : NULL, t->q + (size_t)i * SIM_NAXES,
                    &err);
    if (rc) fail_msg("ideal motion: IK at u=%g: %s", u, err.msg);
  }
}

static void setup_piece(fixture *f, int kind, int samples) {
  dyn_err err;
  memset(f, 0, sizeof *f);
  f->m = machine();
  if (sim_piece_build(&f->m, kind, &f->pc, &err)) fail_msg("piece: %s", err.msg);
  if (sim_toolpath_build(&f->m, &f->pc, &f->tp, &err)) fail_msg("tool path: %s", err.msg);
  for (int k = 0; k < f->tp.npass; k++) ideal_motion(&f->m, &f->tp.pass[k], samples, &f->act[k]);
}

static void teardown_piece(fixture *f) {
  for (int k = 0; k < SIM_MAX_SURF; k++) sim_traj_free(&f->act[k]);
  sim_toolpath_free(&f->tp);
  sim_piece_free(&f->pc);
}

/* Deviations of all passes with the given options. */
static void eval_all(fixture *f, const sim_contour_opts *opt, double *dev) {
  dyn_err err;
  for (int j = 0; j < f->pc.npts; j++) dev[j] = NAN;
  for (int k = 0; k < f->tp.npass; k++) {
    int rc = sim_contour_eval(&f->m, &f->pc, &f->tp.pass[k], &f->act[k], opt, dev, &err);
    if (rc) fail_msg("contour of pass %d: %s", k + 1, err.msg);
  }
  for (int j = 0; j < f->pc.npts; j++)
    if (isnan(dev[j])) fail_msg("point %d of surface %d got no deviation", f->pc.pts[j].index, f->pc.pts[j].surface + 1);
}

/* ---- the cone: developable, ideal axes leave no error ----------------------- */

static void test_cone_ideal_zero(void **state) {
  (void)state;
  fixture f;
  setup_piece(&f, SIM_PIECE_CONE, 20000);
  double *dev = malloc((size_t)f.pc.npts * sizeof *dev);
  eval_all(&f, NULL, dev);
  double mx = 0;
  for (int j = 0; j < f.pc.npts; j++) mx = fmax(mx, fabs(dev[j]));
  printf("cone, ideal axes: max |dev| = %.3g um over %d points\n", mx / UM, f.pc.npts);
  assert_close(mx, 0, 0.1 * UM, 0, "cone: max |deviation| with ideal axes (m)");
  free(dev);
  teardown_piece(&f);
}

/* ---- the S piece against brute force ------------------------------------------ */

/* Signed distance from x to the flank of the cutter at axis positions q
 * (|x - axis| - R), +inf where x is not beside the flank. */
static double flank_dist(const sim_machine *m, const double *q, sim_vec3 x) {
  sim_vec3 tip, ax;
  sim_fk(&m->kin, q, &tip, &ax);
  sim_vec3 w = sim_v3_sub(x, tip);
  double h = sim_v3_dot(w, ax);
  if (h < 0 || h > m->proc.flute_length) return INFINITY;
  return sim_v3_norm(sim_v3_axpy(-h, ax, w)) - 0.5 * m->proc.cutter_diameter;
}

/* Brute force: every sample, then 20 sub-steps (axes linear in between)
 * around every sample within 5 um of the best one. */
static double brute_dev(const sim_machine *m, const sim_traj *t, sim_vec3 x) {
  double *d = malloc((size_t)t->n * sizeof *d), best = INFINITY;
  for (int i = 0; i < t->n; i++) {
    d[i] = flank_dist(m, t->q + (size_t)i * SIM_NAXES, x);
    best = fmin(best, d[i]);
  }
  double fine = best;
  for (int i = 0; i + 1 < t->n; i++) {
    if (!(fmin(d[i], d[i + 1]) < best + 5 * UM)) continue;
    for (int k = 1; k < 20; k++) {
      double q[SIM_NAXES], f = k / 20.0;
      for (int a = 0; a < SIM_NAXES; a++)
        q[a] = t->q[(size_t)i * SIM_NAXES + a] + f * (t->q[(size_t)(i + 1) * SIM_NAXES + a] - t->q[(size_t)i * SIM_NAXES + a]);
      fine = fmin(fine, flank_dist(m, q, x));
    }
  }
  free(d);
  return fine;
}

static void test_s_brute_force(void **state) {
  (void)state;
  fixture f;
  setup_piece(&f, SIM_PIECE_S, 50000);
  double *dev = malloc((size_t)f.pc.npts * sizeof *dev);
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  eval_all(&f, NULL, dev);
  clock_gettime(CLOCK_MONOTONIC, &t1);
  double ms = (t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) * 1e-6;
  printf("S piece: %d points, 2 passes of %d samples: contour evaluation %.1f ms\n", f.pc.npts, f.act[0].n, ms);
  double worst = 0;
  for (int j = 0; j < f.pc.npts; j++) {
    const sim_mpoint *pt = &f.pc.pts[j];
    double b = brute_dev(&f.m, &f.act[pt->surface], pt->p);
    worst = fmax(worst, fabs(dev[j] - b));
    char what[128];
    snprintf(what, sizeof what, "S surface %d point %d (u=%.4f v=%.3f): engine vs brute force (m)", pt->surface + 1,
             pt->index, pt->u, pt->v);
    assert_close(dev[j], b, 0.1 * UM, 0, what);
  }
  printf("S piece: engine vs brute force: max difference %.3g um\n", worst / UM);
  int jw = 0;
  for (int j = 0; j < f.pc.npts; j++)
    if (fabs(dev[j]) > fabs(dev[jw])) jw = j;
  printf("S piece: largest principle error %.3f um at surface %d point %d (u=%.4f v=%.2f)\n", dev[jw] / UM,
         f.pc.pts[jw].surface + 1, f.pc.pts[jw].index, f.pc.pts[jw].u, f.pc.pts[jw].v);
  /* the principle error of the tool positioning, per zone (docs/toolpath.md) */
  sim_zone_stat zs[SIM_MAX_ZONES];
  double mean_abs, max_abs;
  sim_zone_stats(&f.pc, dev, zs, &mean_abs, &max_abs);
  printf("S piece principle error (ideal axes): mean |dev| %.3f um, max |dev| %.3f um\n", mean_abs / UM, max_abs / UM);
  printf("zone   n   mean(um)  mean|.|(um)  max|.|(um)  rms(um)\n");
  for (int z = 0; z < f.pc.nzones; z++)
    printf("%-4s %3d  %8.3f  %10.3f  %10.3f  %7.3f\n", f.pc.zone_names[z], zs[z].n, zs[z].mean / UM,
           zs[z].mean_abs / UM, zs[z].max_abs / UM, zs[z].rms / UM);
  /* speed is recorded in bench/, never asserted in a test */
  free(dev);
  teardown_piece(&f);
}

/* ---- rigid offsets ------------------------------------------------------------ */

/* A small translation d of the cutter moves the cut by d: change = d.n. */
static void check_translation(int kind, sim_vec3 d, double tol) {
  fixture f;
  setup_piece(&f, kind, kind == SIM_PIECE_S ? 50000 : 20000);
  double *d0 = malloc((size_t)f.pc.npts * sizeof *d0), *d1 = malloc((size_t)f.pc.npts * sizeof *d1);
  eval_all(&f, NULL, d0);
  sim_contour_opts opt = {d, 0, NULL, NULL};
  eval_all(&f, &opt, d1);
  for (int j = 0; j < f.pc.npts; j++) {
    char what[128];
    snprintf(what, sizeof what, "piece %d point %d of surface %d: change of deviation for a tool offset (m)", kind,
             f.pc.pts[j].index, f.pc.pts[j].surface + 1);
    assert_close(d1[j] - d0[j], sim_v3_dot(d, f.pc.pts[j].n), tol, 0, what);
  }
  free(d0);
  free(d1);
  teardown_piece(&f);
}

static void test_translation_cone(void **state) {
  (void)state;
  check_translation(SIM_PIECE_CONE, sim_v3(3 * UM, -4 * UM, 2 * UM), 1e-3 * UM);
}

static void test_translation_s(void **state) {
  (void)state;
  check_translation(SIM_PIECE_S, sim_v3(0.6 * UM, -0.8 * UM, 0.3 * UM), 1e-3 * UM);
}

/* An error of the actual machine's workpiece set-up (errors.wp_origin, the
 * case group `errors`): the piece sits delta further along the table axes
 * than the controller's work offset says, so against the piece the cutter is
 * offset by -delta, and every deviation changes by exactly -delta . n (the
 * set-up has no rotation: the piece's axes are the table's). The
 * controller's model (m->kin) is left as it is. */
static void test_setup_error(void **state) {
  (void)state;
  fixture f;
  setup_piece(&f, SIM_PIECE_S, 50000);
  double *d0 = malloc((size_t)f.pc.npts * sizeof *d0), *d1 = malloc((size_t)f.pc.npts * sizeof *d1);
  eval_all(&f, NULL, d0);
  sim_vec3 delta = sim_v3(0.7 * UM, -0.5 * UM, 0.4 * UM);
  f.m.kin_err.wp_origin = delta;
  eval_all(&f, NULL, d1);
  for (int j = 0; j < f.pc.npts; j++) {
    char what[128];
    snprintf(what, sizeof what, "point %d of surface %d: change for a set-up error (m)", f.pc.pts[j].index,
             f.pc.pts[j].surface + 1);
    assert_close(d1[j] - d0[j], -sim_v3_dot(delta, f.pc.pts[j].n), 1e-3 * UM, 0, what);
  }
  sim_kinematics k;
  sim_machine_actual_kin(&f.m, &k);
  assert_close(k.wp_origin.x, f.m.kin.wp_origin.x + delta.x, 0, 1e-15, "actual = model + error");
  free(d0);
  free(d1);
  teardown_piece(&f);
}

/* Sliding the cutter 2 mm along its own axis (the flank still covers the
 * point) leaves the cut where it was; cone: the axis is along the ruling. */
static void test_axial_translation(void **state) {
  (void)state;
  fixture f;
  setup_piece(&f, SIM_PIECE_CONE, 20000);
  double *d0 = malloc((size_t)f.pc.npts * sizeof *d0), *d1 = malloc((size_t)f.pc.npts * sizeof *d1);
  eval_all(&f, NULL, d0);
  int tested = 0;
  for (int j = 0; j < f.pc.npts; j += 7) {
    const sim_mpoint *pt = &f.pc.pts[j];
    sim_cl cl;
    f.tp.pass[pt->surface].eval(f.tp.pass[pt->surface].ctx, pt->u, &cl);
    double h = sim_v3_dot(sim_v3_sub(pt->p, cl.tip), cl.axis);
    double shift = (h > 0.5 * f.m.proc.flute_length) ? -2e-3 : 2e-3;
    sim_contour_opts opt = {sim_v3_scale(cl.axis, shift), 0, NULL, NULL};
    dyn_err err;
    if (sim_contour_eval(&f.m, &f.pc, &f.tp.pass[pt->surface], &f.act[pt->surface], &opt, d1, &err))
      fail_msg("axial shift: %s", err.msg);
    char what[128];
    snprintf(what, sizeof what, "cone point %d: change for a 2 mm shift along the tool axis (m)", pt->index);
    assert_close(d1[j] - d0[j], 0, 1e-3 * UM, 0, what);
    tested++;
  }
  assert_true(tested >= 5);
  free(d0);
  free(d1);
  teardown_piece(&f);
}

/* A larger cutter radius cuts deeper by exactly the increase. */
static void test_radius_offset(void **state) {
  (void)state;
  for (int kind = SIM_PIECE_S; kind <= SIM_PIECE_CONE; kind++) {
    fixture f;
    setup_piece(&f, kind, kind == SIM_PIECE_S ? 50000 : 20000);
    double *d0 = malloc((size_t)f.pc.npts * sizeof *d0), *d1 = malloc((size_t)f.pc.npts * sizeof *d1);
    eval_all(&f, NULL, d0);
    sim_contour_opts opt = {sim_v3(0, 0, 0), 5 * UM, NULL, NULL};
    eval_all(&f, &opt, d1);
    for (int j = 0; j < f.pc.npts; j++) {
      char what[128];
      snprintf(what, sizeof what, "piece %d point %d: change for a +5 um radius (m)", kind, f.pc.pts[j].index);
      assert_close(d1[j] - d0[j], -5 * UM, 1e-3 * UM, 0, what);
    }
    free(d0);
    free(d1);
    teardown_piece(&f);
  }
}

/* ---- the search from a known contact (sim_contour_opts.start) --------------------- */

/* On the servo's actual motion of the default S piece: started from each
 * point's generating sample, from a sample 200 samples (about 2.7 mm of
 * travel) off it, or from a sample whose cutter misses the
 * point's normal line (infinite entry: the window search), the deviation and
 * the generating sample are those of the window search, bit for bit; the
 * same with a rigid tool offset (the derivative's step of a set-up
 * column), whose change is the closed form d.n (within the ripples). */
static void check_near_start(int kind) {
  fixture f;
  setup_piece(&f, kind, 2);
  /* the servo's actual motion: ripples of the fine-interpolated IPO polyline on each point's dip */
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.keep_motion = 1;
  o.piece = kind;
  sim_result r;
  dyn_err err;
  if (sim_run(&f.m, &o, &r, &err)) fail_msg("sim_run: %s", err.msg);
  assert_int_equal(r.npass, f.tp.npass);
  for (int k = 0; k < f.tp.npass; k++) sim_traj_free(&f.act[k]), f.act[k] = r.actual[k], r.actual[k] = (sim_traj){0};
  sim_result_free(&r);
  int n = f.pc.npts;
  double *d0 = malloc((size_t)n * sizeof *d0), *d1 = malloc((size_t)n * sizeof *d1);
  int *g0 = malloc((size_t)n * sizeof *g0), *g1 = malloc((size_t)n * sizeof *g1), *st = malloc((size_t)n * sizeof *st);
  sim_contour_opts full = {sim_v3(0, 0, 0), 0, g0, NULL};
  eval_all(&f, &full, d0);
  /* the S piece's passes start beyond every point's reach: sample 0 is a start of infinite entry (a cone's
   * pass starts beside its first points, where a start at sample 0 finds another dip: not a start near the
   * contact, which is what the option is for) */
  const int shifts[] = {0, 200, -200, -1000000};
  size_t nshift = kind == SIM_PIECE_S ? 4 : 3;
  for (size_t k = 0; k < nshift; k++) {
    for (int j = 0; j < n; j++) st[j] = shifts[k] == -1000000 ? 0 : g0[j] + shifts[k];
    sim_contour_opts near = {sim_v3(0, 0, 0), 0, g1, st};
    eval_all(&f, &near, d1);
    char what[96];
    snprintf(what, sizeof what, "start at the contact %+d samples", shifts[k]);
    tu_assert_same_bits(what, n, d1, d1, 0, "near", d0, d0, 0, "window");
    assert_memory_equal(g1, g0, (size_t)n * sizeof *g0);
  }
  sim_vec3 d = sim_v3(0.6 * UM, -0.8 * UM, 0.3 * UM);
  sim_contour_opts off = {d, 0, g1, NULL};
  double *d2 = malloc((size_t)n * sizeof *d2);
  eval_all(&f, &off, d2);
  sim_contour_opts near = {d, 0, g1, g0};
  eval_all(&f, &near, d1);
  tu_assert_same_bits("tool offset, start at the contact", n, d1, d1, 0, "near", d2, d2, 0, "window");
  /* d.n up to the ripples, which the offset's tangential part moves under the point (a few nm) */
  for (int j = 0; j < n; j++) assert_close(d1[j] - d0[j], sim_v3_dot(d, f.pc.pts[j].n), 0.02 * UM, 0, "offset: d.n");
  free(d0), free(d1), free(d2), free(g0), free(g1), free(st);
  teardown_piece(&f);
}

static void test_near_start(void **state) {
  (void)state;
  check_near_start(SIM_PIECE_S);
  check_near_start(SIM_PIECE_CONE);
}

/* ---- a point the cutter never reaches --------------------------------------------- */

static void test_never_cut(void **state) {
  (void)state;
  fixture f;
  setup_piece(&f, SIM_PIECE_CONE, 20000);
  sim_traj *t = &f.act[0];
  t->n /= 2;  /* the motion stops half-way round */
  double *dev = malloc((size_t)f.pc.npts * sizeof *dev);
  dyn_err err;
  int rc = sim_contour_eval(&f.m, &f.pc, &f.tp.pass[0], t, NULL, dev, &err);
  assert_int_equal(rc, DYN_EINVAL);
  printf("never cut: %s\n", err.msg);
  assert_non_null(strstr(err.msg, "never reached"));
  assert_non_null(strstr(err.msg, "measuring point"));
  free(dev);
  teardown_piece(&f);
}

/* ---- zone statistics by hand ------------------------------------------------------ */

static void test_zone_stats(void **state) {
  (void)state;
  sim_piece pc;
  memset(&pc, 0, sizeof pc);
  pc.nzones = 3;
  sim_mpoint pts[6];
  memset(pts, 0, sizeof pts);
  int zone[6] = {0, 0, 1, 1, 1, 2};
  double dev[6] = {1e-6, -3e-6, 2e-6, 2e-6, -5e-6, 4e-6};
  for (int j = 0; j < 6; j++) pts[j].zone = zone[j];
  pc.npts = 6;
  pc.pts = pts;
  sim_zone_stat zs[3];
  double mean_abs, max_abs;
  sim_zone_stats(&pc, dev, zs, &mean_abs, &max_abs);
  /* zone 0: {1, -3}; zone 1: {2, 2, -5}; zone 2: {4} (um) */
  assert_int_equal(zs[0].n, 2);
  assert_int_equal(zs[1].n, 3);
  assert_int_equal(zs[2].n, 1);
  assert_close(zs[0].mean, -1e-6, 1e-18, 0, "zone 0 mean");
  assert_close(zs[0].mean_abs, 2e-6, 1e-18, 0, "zone 0 mean |dev|");
  assert_close(zs[0].max_abs, 3e-6, 1e-18, 0, "zone 0 max |dev|");
  assert_close(zs[0].rms, sqrt(5.0) * 1e-6, 1e-18, 0, "zone 0 rms");
  assert_close(zs[1].mean, -1.0 / 3 * 1e-6, 1e-18, 0, "zone 1 mean");
  assert_close(zs[1].mean_abs, 3e-6, 1e-18, 0, "zone 1 mean |dev|");
  assert_close(zs[1].max_abs, 5e-6, 1e-18, 0, "zone 1 max |dev|");
  assert_close(zs[1].rms, sqrt(11.0) * 1e-6, 1e-18, 0, "zone 1 rms");
  assert_close(zs[2].mean, 4e-6, 1e-18, 0, "zone 2 mean");
  assert_close(zs[2].rms, 4e-6, 1e-18, 0, "zone 2 rms");
  assert_close(mean_abs, 17.0 / 6 * 1e-6, 1e-18, 0, "piece mean |dev|");
  assert_close(max_abs, 5e-6, 1e-18, 0, "piece max |dev|");
}

/* ---- the circle ------------------------------------------------------------------- */

/* Ideal axes along the circle with the radius changed by dr. */
static void circle_motion(const sim_machine *m, const sim_piece *pc, const sim_path *path, int n, double dr,
                          sim_traj *t) {
  dyn_err err;
  assert_int_equal(sim_traj_alloc(t, n, 1e-3, &err), DYN_OK);
  for (int i = 0; i < n; i++) {
    double u = path->u0 + (path->u1 - path->u0) * i / (n - 1);
    sim_cl cl;
    path->eval(path->ctx, u, &cl);
    sim_vec3 radial = sim_v3_unit(sim_v3_sub(cl.tip, pc->centre));
    cl.tip = sim_v3_axpy(dr, radial, cl.tip);
    t->u[i] = u;
    if (sim_ik(m, cl.tip, cl.axis, i ? t->q + (size_t)(i - 1) * SIM_NAXES : NULL, t->q + (size_t)i * SIM_NAXES, &err))
      fail_msg("circle motion: %s", err.msg);
  }
}

static void test_circle(void **state) {
  (void)state;
  sim_machine m = machine();
  sim_piece pc;
  sim_toolpath tp;
  dyn_err err;
  if (sim_piece_build(&m, SIM_PIECE_CIRCLE, &pc, &err)) fail_msg("circle piece: %s", err.msg);
  if (sim_toolpath_build(&m, &pc, &tp, &err)) fail_msg("circle path: %s", err.msg);
  double *dev = malloc((size_t)pc.npts * sizeof *dev);
  const double drs[3] = {0, 7.5 * UM, -12 * UM};
  for (int c = 0; c < 3; c++) {
    sim_traj t;
    circle_motion(&m, &pc, &tp.pass[0], 30000, drs[c], &t);
    if (sim_contour_eval(&m, &pc, &tp.pass[0], &t, NULL, dev, &err)) fail_msg("circle contour: %s", err.msg);
    for (int j = 0; j < pc.npts; j++) {
      char what[96];
      snprintf(what, sizeof what, "circle point %d: radial deviation for a radius error of %g um (m)", j + 1,
               drs[c] / UM);
      /* chords between samples are 10 um long: linear interpolation of the
       * radius in angle is exact for a circle */
      assert_close(dev[j], drs[c], 1e-6 * UM, 0, what);
    }
    sim_traj_free(&t);
  }
  free(dev);
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_zone_stats),        cmocka_unit_test(test_cone_ideal_zero),
      cmocka_unit_test(test_s_brute_force),     cmocka_unit_test(test_translation_cone),
      cmocka_unit_test(test_translation_s),     cmocka_unit_test(test_axial_translation),
      cmocka_unit_test(test_radius_offset),     cmocka_unit_test(test_never_cut),
      cmocka_unit_test(test_near_start),
      cmocka_unit_test(test_circle),            cmocka_unit_test(test_setup_error),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
