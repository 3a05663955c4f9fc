/* Cutting forces and tool deflection (sim/process, docs/cutting-forces.md)
 * against closed-form truth: the closed-form mean force against the average
 * of the numerically integrated instantaneous force, the textbook slot and
 * half-immersion means, the uniform mean distribution along the tool, the
 * cantilever formulas for point, band and full-length loads, the holder
 * springs, bad inputs, and the worked example the documentation quotes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"
#include "dynacc/sim/process/cutting.h"

#define DEG (M_PI / 180.0)

static const double gl_x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
static const double gl_w[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};

typedef struct setup {
  sim_cut_material m;
  sim_cut_tool t;
  sim_cut_engagement e;
} setup;

static void make(setup *s, double helix_deg, sim_cut_mode mode, double ae, double ap, double z0) {
  sim_cut_material_init(&s->m);
  sim_cut_tool_init(&s->t);
  s->t.helix = helix_deg * DEG;
  s->e.ae = ae;
  s->e.ap = ap;
  s->e.z0 = z0;
  s->e.feed_per_tooth = 0.1e-3;
  s->e.mode = mode;
}

static double norm3(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Breakpoints in [0, period) of the force at heights z[0..nz-1] as a function
 * of the spindle angle: where an element at one of those heights crosses the
 * entry or exit angle. Sorted, framed by 0 and the period; returns the count. */
static int breakpoints(const setup *s, const double *z, int nz, double *bp) {
  double st, ex, period = 2 * M_PI / s->t.teeth, k = tan(s->t.helix) / (0.5 * s->t.diameter);
  assert_int_equal(sim_cut_immersion(&s->t, &s->e, &st, &ex, NULL), DYN_OK);
  int n = 0;
  bp[n++] = 0;
  bp[n++] = period;
  for (int i = 0; i < nz; i++)
    for (int b = 0; b < 2; b++) bp[n++] = fmod(fmod((b ? ex : st) + k * z[i], period) + period, period);
  qsort(bp, n, sizeof *bp, cmp_double);
  return n;
}

typedef int (*force_fn)(const setup *s, double phi, double z, double out[3]);
static int total_force(const setup *s, double phi, double z, double out[3]) {
  (void)z;
  return sim_cut_force_time(&s->m, &s->t, &s->e, phi, out, NULL);
}
static int line_force(const setup *s, double phi, double z, double out[3]) {
  return sim_cut_force_line(&s->m, &s->t, &s->e, phi, z, out, NULL);
}

/* Mean of fn over a tooth period: composite 8-point Gauss-Legendre, 32 panels
 * between consecutive breakpoints (the force is smooth between them). */
static void period_mean(const setup *s, force_fn fn, const double *z, int nz, double zf, double out[3]) {
  double bp[16], f[3], period = 2 * M_PI / s->t.teeth;
  int nb = breakpoints(s, z, nz, bp);
  out[0] = out[1] = out[2] = 0;
  for (int b = 0; b + 1 < nb; b++) {
    double hw = 0.5 * (bp[b + 1] - bp[b]) / 32;
    if (!(hw > 0)) continue;
    for (int p = 0; p < 32; p++)
      for (int q = 0; q < 8; q++) {
        double phi = bp[b] + (2 * p + 1) * hw + (q < 4 ? -gl_x[q] : gl_x[q - 4]) * hw;
        assert_int_equal(fn(s, phi, zf, f), DYN_OK);
        for (int i = 0; i < 3; i++) out[i] += gl_w[q % 4] * hw * f[i] / period;
      }
  }
}

/* Mean of the total force over a tooth period by n equally spaced samples. */
static void uniform_mean(const setup *s, int n, double out[3]) {
  double f[3], period = 2 * M_PI / s->t.teeth;
  out[0] = out[1] = out[2] = 0;
  for (int i = 0; i < n; i++) {
    assert_int_equal(sim_cut_force_time(&s->m, &s->t, &s->e, (i + 0.5) * period / n, f, NULL), DYN_OK);
    for (int c = 0; c < 3; c++) out[c] += f[c] / n;
  }
}

static void assert_vec_close(const double *got, const double *want, int n, double tol, const char *what) {
  double scale = 0;
  for (int i = 0; i < n; i++) scale = fmax(scale, fabs(want[i]));
  for (int i = 0; i < n; i++) assert_close(got[i], want[i], tol * scale, 0, what);
}

/* (a) the closed-form mean equals the average of the instantaneous force,
 * straight and helical flutes, up and down milling, several ae. */
static void test_mean_closed_form_vs_time(void **state) {
  (void)state;
  const double helix[] = {0, 30, -20, 45};
  const double ae[] = {0.2e-3, 0.5e-3, 3e-3, 10e-3, 15e-3, 20e-3};
  double worst = 0, worst_uniform = 0;
  for (int h = 0; h < 4; h++)
    for (int mode = 0; mode < 2; mode++)
      for (int a = 0; a < 6; a++) {
        setup s;
        /* 45 deg: a long band whose flutes turn more than once inside it */
        make(&s, helix[h], (sim_cut_mode)mode, ae[a], h == 3 ? 48e-3 : 30e-3, h == 2 ? 5e-3 : 0);
        double mean[3], avg[3], z[2] = {s.e.z0, s.e.z0 + s.e.ap};
        assert_int_equal(sim_cut_force_mean(&s.m, &s.t, &s.e, mean, NULL), DYN_OK);
        period_mean(&s, total_force, z, 2, 0, avg);
        for (int i = 0; i < 3; i++) worst = fmax(worst, fabs(avg[i] - mean[i]) / norm3(mean));
        assert_vec_close(avg, mean, 3, 1e-6, "mean force: closed form vs period average");
        if (helix[h] != 0) { /* continuous in the spindle angle: plain dense sampling converges too */
          uniform_mean(&s, 5000, avg);
          for (int i = 0; i < 3; i++) worst_uniform = fmax(worst_uniform, fabs(avg[i] - mean[i]) / norm3(mean));
          assert_vec_close(avg, mean, 3, 1e-6, "mean force: closed form vs 5000 samples");
        }
      }
  fprintf(stderr, "closed-form mean vs period average: worst deviation %.2e of |F| (Gauss-Legendre between "
          "breakpoints), %.2e (5000 equal samples, helical)\n", worst, worst_uniform);
}

/* (b) straight-flute textbook means. Integrating the element forces over
 * phi from phi_st to phi_ex and multiplying by N ap / (2 pi):
 * slot (0 .. pi):  Fx = -N ap krc c / 4 - N ap kre / pi,
 *                  Fy =  N ap ktc c / 4 + N ap kte / pi,
 *                  Fz =  N ap kac c / pi + N ap kae / 2;
 * half immersion, up milling (0 .. pi/2):
 *                  Fx = -N ap c (2 ktc + pi krc) / (8 pi) - N ap (kte + kre) / (2 pi),
 *                  Fy =  N ap c (pi ktc - 2 krc) / (8 pi) + N ap (kte - kre) / (2 pi),
 *                  Fz =  N ap (kac c + kae pi / 2) / (2 pi). */
static void test_textbook_slot_and_half(void **state) {
  (void)state;
  for (int mode = 0; mode < 2; mode++)
    for (int helical = 0; helical < 2; helical++) {
      setup s;
      make(&s, helical ? 30 : 0, (sim_cut_mode)mode, 20e-3, 25e-3, 0);
      const sim_cut_material *m = &s.m;
      double N = s.t.teeth, ap = s.e.ap, c = s.e.feed_per_tooth, got[3];
      double want[3] = {-N * ap * m->krc * c / 4 - N * ap * m->kre / M_PI,
                        N * ap * m->ktc * c / 4 + N * ap * m->kte / M_PI,
                        N * ap * m->kac * c / M_PI + N * ap * m->kae / 2};
      assert_int_equal(sim_cut_force_mean(&s.m, &s.t, &s.e, got, NULL), DYN_OK);
      assert_vec_close(got, want, 3, 1e-12, "slot mean force vs textbook");
    }
  setup s;
  make(&s, 0, SIM_CUT_UP, 10e-3, 25e-3, 0);
  const sim_cut_material *m = &s.m;
  double N = s.t.teeth, ap = s.e.ap, c = s.e.feed_per_tooth, got[3];
  double want[3] = {-N * ap * c * (2 * m->ktc + M_PI * m->krc) / (8 * M_PI) - N * ap * (m->kte + m->kre) / (2 * M_PI),
                    N * ap * c * (M_PI * m->ktc - 2 * m->krc) / (8 * M_PI) + N * ap * (m->kte - m->kre) / (2 * M_PI),
                    N * ap * (m->kac * c + m->kae * M_PI / 2) / (2 * M_PI)};
  assert_int_equal(sim_cut_force_mean(&s.m, &s.t, &s.e, got, NULL), DYN_OK);
  assert_vec_close(got, want, 3, 1e-12, "half-immersion mean force vs textbook");
  double st, ex;
  assert_int_equal(sim_cut_immersion(&s.t, &s.e, &st, &ex, NULL), DYN_OK);
  assert_close(st, 0, 1e-15, 0, "up milling entry");
  assert_close(ex, M_PI / 2, 1e-15, 0, "half immersion exit");
}

/* The mean force per unit length is uniform over the band (exactly: every
 * element sweeps the whole immersion once per revolution), its integral is
 * the mean force and its line of action the band's centre; the instantaneous
 * distribution integrates to the instantaneous force. */
static void test_mean_distribution_uniform(void **state) {
  (void)state;
  for (int mode = 0; mode < 2; mode++) {
    setup s;
    make(&s, 30, (sim_cut_mode)mode, 1e-3, 30e-3, 4e-3);
    double mean[3], lm[3], avg[3];
    sim_cut_load load;
    assert_int_equal(sim_cut_force_mean(&s.m, &s.t, &s.e, mean, NULL), DYN_OK);
    for (int k = 0; k <= 6; k++) {
      double z = s.e.z0 + s.e.ap * k / 6.0;
      assert_int_equal(sim_cut_force_line_mean(&s.m, &s.t, &s.e, z, lm, NULL), DYN_OK);
      for (int i = 0; i < 3; i++) assert_close(lm[i] * s.e.ap, mean[i], 1e-12 * norm3(mean), 0, "line mean x ap");
      period_mean(&s, line_force, &z, 1, z, avg);
      assert_vec_close(avg, lm, 3, 1e-9, "period average of the force per length at z");
    }
    assert_int_equal(sim_cut_force_line_mean(&s.m, &s.t, &s.e, s.e.z0 - 1e-4, lm, NULL), DYN_OK);
    assert_true(lm[0] == 0 && lm[1] == 0 && lm[2] == 0);
    assert_int_equal(sim_cut_load_mean(&s.m, &s.t, &s.e, &load, NULL), DYN_OK);
    assert_vec_close(load.f, mean, 3, 0, "load force");
    assert_close(load.z_lo, 4e-3, 1e-18, 0, "load band start");
    assert_close(load.z_hi, 34e-3, 1e-18, 0, "load band end");
    assert_close(load.z_action, 19e-3, 1e-18, 0, "line of action");
    /* instantaneous: the force per length integrated over z is the force */
    for (int k = 0; k < 5; k++) {
      double phi = 0.37 + 0.29 * k, f[3], sum[3] = {0, 0, 0}, fl[3];
      int n = 40000;
      assert_int_equal(sim_cut_force_time(&s.m, &s.t, &s.e, phi, f, NULL), DYN_OK);
      for (int i = 0; i < n; i++) {
        assert_int_equal(sim_cut_force_line(&s.m, &s.t, &s.e, phi, s.e.z0 + (i + 0.5) * s.e.ap / n, fl, NULL),
                         DYN_OK);
        for (int c = 0; c < 3; c++) sum[c] += fl[c] * s.e.ap / n;
      }
      assert_vec_close(sum, f, 3, 1e-4, "force per length integrated over the band");
    }
  }
}

/* The helix lag's sense: one flute, up milling, its tip at phi = 0.1 rad just
 * inside the cut (entry 0). Higher up it lags (phi = 0.1 - z tan(helix)/R),
 * so it is in the cut up to z = 0.1 R / tan(helix) and out above; the force
 * is the element force integrated over that stretch (closed form here). */
static void test_instantaneous_helix_lag(void **state) {
  (void)state;
  setup s;
  make(&s, 30, SIM_CUT_UP, 0.5e-3, 30e-3, 0);
  s.t.teeth = 1;
  const sim_cut_material *m = &s.m;
  double R = 0.5 * s.t.diameter, k = tan(30 * DEG) / R, c = s.e.feed_per_tooth, th = 0.1, zc = th / k;
  double f[3], fl[3];
  assert_int_equal(sim_cut_force_line(&s.m, &s.t, &s.e, th, 0.9 * zc, fl, NULL), DYN_OK);
  assert_true(fl[0] < 0 && fl[1] < 0);
  assert_int_equal(sim_cut_force_line(&s.m, &s.t, &s.e, th, 1.1 * zc, fl, NULL), DYN_OK);
  assert_true(fl[0] == 0 && fl[1] == 0 && fl[2] == 0);
  /* integral over z in [0, zc] of the element at 0.1 - k z = (1/k) x integral over phi in [0, 0.1] */
  double p = th, want[3] = {(0.25 * c * (m->ktc * (cos(2 * p) - 1) - m->krc * (2 * p - sin(2 * p))) -
                             m->kte * sin(p) + m->kre * (cos(p) - 1)) / k,
                            (0.25 * c * (m->ktc * (2 * p - sin(2 * p)) + m->krc * (cos(2 * p) - 1)) -
                             m->kte * (cos(p) - 1) - m->kre * sin(p)) / k,
                            (-m->kac * c * (cos(p) - 1) + m->kae * p) / k};
  assert_int_equal(sim_cut_force_time(&s.m, &s.t, &s.e, th, f, NULL), DYN_OK);
  assert_vec_close(f, want, 3, 1e-12, "instantaneous force of a lagging helical flute");
}

/* Point load P at distance a from the clamp, deflection at x (6 EI y). */
static double point_kernel(double x, double a) { return x <= a ? x * x * (3 * a - x) : a * a * (3 * x - a); }

static void rigid_holder(sim_cut_tool *t) {
  sim_cut_tool_init(t);
  t->k_radial = INFINITY;
  t->k_rot = INFINITY;
}

static double tool_ei(const sim_cut_tool *t) {
  double d = t->bend_factor * t->diameter;
  return t->youngs * M_PI * pow(d, 4) / 64;
}

/* (c) the cantilever: point loads, a full-length load, a band. */
static void test_deflection_cantilever(void **state) {
  (void)state;
  sim_cut_tool t;
  rigid_holder(&t);
  double L = t.stickout, ei = tool_ei(&t), F[2] = {120, -45}, d[2];
  /* point load at the tip: F L^3 / (3 EI) */
  assert_int_equal(sim_cut_deflection(&t, F, 0, 0, 0, d, NULL), DYN_OK);
  for (int i = 0; i < 2; i++) assert_close(d[i], F[i] * L * L * L / (3 * ei), 0, 1e-12, "tip load, tip");
  assert_int_equal(sim_cut_deflection(&t, F, 0, 1e-7 * L, 0, d, NULL), DYN_OK);
  for (int i = 0; i < 2; i++) assert_close(d[i], F[i] * L * L * L / (3 * ei), 0, 1e-6, "narrow band at the tip");
  /* point load at a from the clamp: F x^2 (3a - x) / 6EI inside, F a^2 (3x - a) / 6EI beyond */
  const double zq[] = {10e-3, 25e-3, 40e-3};
  for (int q = 0; q < 3; q++)
    for (int k = 0; k <= 10; k++) {
      double a = L - zq[q], z = L * k / 10.0, x = L - z;
      double want = x <= a ? x * x * (3 * a - x) / (6 * ei) : a * a * (3 * x - a) / (6 * ei);
      assert_int_equal(sim_cut_deflection(&t, F, zq[q], zq[q], z, d, NULL), DYN_OK);
      assert_close(d[0], F[0] * want, 1e-12 * fabs(F[0]) * L * L * L / ei, 0, "point load elsewhere");
    }
  /* the whole length loaded: q x^2 (6 L^2 - 4 L x + x^2) / (24 EI), q = F / L */
  for (int k = 0; k <= 10; k++) {
    double z = L * k / 10.0, x = L - z;
    assert_int_equal(sim_cut_deflection(&t, F, 0, L, z, d, NULL), DYN_OK);
    double want = F[1] / L * x * x * (6 * L * L - 4 * L * x + x * x) / (24 * ei);
    assert_close(d[1], want, 1e-12 * fabs(F[1]) * L * L * L / ei, 0, "uniform load over the length");
  }
  /* a band [10, 40] mm: superposition of point loads by quadrature (split at x) */
  double z_lo = 10e-3, z_hi = 40e-3;
  for (int k = 0; k <= 10; k++) {
    double z = L * k / 10.0, x = L - z, s1 = L - z_hi, s2 = L - z_lo, sum = 0;
    double cut[3] = {s1, fmin(fmax(x, s1), s2), s2};
    for (int part = 0; part < 2; part++) {
      double hw = 0.5 * (cut[part + 1] - cut[part]) / 50;
      for (int p = 0; p < 50 && hw > 0; p++)
        for (int g = 0; g < 8; g++) {
          double a = cut[part] + (2 * p + 1) * hw + (g < 4 ? -gl_x[g] : gl_x[g - 4]) * hw;
          sum += gl_w[g % 4] * hw * point_kernel(x, a);
        }
    }
    double want = F[0] / (s2 - s1) * sum / (6 * ei);
    assert_int_equal(sim_cut_deflection(&t, F, z_lo, z_hi, z, d, NULL), DYN_OK);
    assert_close(d[0], want, 1e-12 * fabs(F[0]) * L * L * L / ei, 0, "band load vs superposed point loads");
    assert_close(d[1] * F[0], d[0] * F[1], 1e-12 * fabs(d[0] * F[1]), 0, "deflection along the force");
  }
}

/* (c) the holder: a rigid holder of length h on springs at the gauge line
 * adds F / k_r + F (h + s_c)(h + s_e) / k_theta (s_c, s_e: distances of the
 * load's centre and of the evaluated point from the clamp). */
static void test_deflection_holder(void **state) {
  (void)state;
  sim_cut_tool rigid, t;
  rigid_holder(&rigid);
  const double h[] = {0, 70e-3};
  for (int k = 0; k < 2; k++) {
    sim_cut_tool_init(&t);
    t.holder_length = rigid.holder_length = h[k];
    double L = t.stickout, F[2] = {-80, 300}, z_lo = 0, z_hi = 30e-3, z = 0, d[2], dr[2];
    assert_int_equal(sim_cut_deflection(&t, F, z_lo, z_hi, z, d, NULL), DYN_OK);
    assert_int_equal(sim_cut_deflection(&rigid, F, z_lo, z_hi, z, dr, NULL), DYN_OK);
    double s_c = L - 0.5 * (z_lo + z_hi), s_e = L - z;
    for (int i = 0; i < 2; i++) {
      double want = F[i] / t.k_radial + F[i] * (h[k] + s_c) * (h[k] + s_e) / t.k_rot;
      assert_close(d[i] - dr[i], want, 0, 1e-9, "holder springs");
    }
  }
  /* springs only: a point load at the tip with h = 0 gives F/k_r + F L L / k_theta */
  t.holder_length = 0;
  double F[2] = {100, 0}, d[2], dr[2];
  rigid.holder_length = 0;
  assert_int_equal(sim_cut_deflection(&t, F, 0, 0, 0, d, NULL), DYN_OK);
  assert_int_equal(sim_cut_deflection(&rigid, F, 0, 0, 0, dr, NULL), DYN_OK);
  double L = t.stickout;
  assert_close(d[0] - dr[0], 100 / t.k_radial + 100 * L * L / t.k_rot, 0, 1e-9, "tip load on the springs");
}

typedef struct bad_case {
  const char *name;
  int field; /* what to break */
  double value;
  int want;
  const char *msg;
} bad_case;

enum { B_DIA, B_TEETH, B_HELIX, B_AE, B_AP, B_Z0, B_FEED, B_MODE, B_KTC, B_STICK, B_YOUNG, B_KR, B_BEND, B_NOMAT };

static void apply_bad(setup *s, const bad_case *b) {
  switch (b->field) {
    case B_DIA: s->t.diameter = b->value; break;
    case B_TEETH: s->t.teeth = (int)b->value; break;
    case B_HELIX: s->t.helix = b->value * DEG; break;
    case B_AE: s->e.ae = b->value; break;
    case B_AP: s->e.ap = b->value; break;
    case B_Z0: s->e.z0 = b->value; break;
    case B_FEED: s->e.feed_per_tooth = b->value; break;
    case B_MODE: s->e.mode = (sim_cut_mode)(int)b->value; break;
    case B_KTC: s->m.ktc = b->value; break;
    case B_STICK: s->t.stickout = b->value; break;
    case B_YOUNG: s->t.youngs = b->value; break;
    case B_KR: s->t.k_radial = b->value; break;
    case B_BEND: s->t.bend_factor = b->value; break;
    default: break;
  }
}

/* (d) bad inputs: the status and a message naming the field and the range. */
static void test_bad_inputs(void **state) {
  (void)state;
  const bad_case cases[] = {
      {"zero diameter", B_DIA, 0, DYN_ERANGE, "tool.diameter: 0 m is out of range (allowed 0.0001 .. 1 m)"},
      {"negative diameter", B_DIA, -20e-3, DYN_ERANGE, "tool.diameter"},
      {"no teeth", B_TEETH, 0, DYN_ERANGE, "tool.teeth: 0 is out of range (allowed 1 .. 100)"},
      {"helix 60 deg", B_HELIX, 60, DYN_ERANGE, "tool.helix"},
      {"helix -75 deg", B_HELIX, -75, DYN_ERANGE, "allowed |helix| < 60 deg"},
      {"ae 0", B_AE, 0, DYN_ERANGE, "engagement.ae (up to tool.diameter): 0 m is out of range (allowed > 0 .. 0.02 m)"},
      {"ae > D", B_AE, 21e-3, DYN_ERANGE, "engagement.ae"},
      {"ap 0", B_AP, 0, DYN_ERANGE, "engagement.ap"},
      {"band above the clamp", B_Z0, 30e-3, DYN_ERANGE, "engagement.z0 (up to tool.stickout - engagement.ap)"},
      {"negative feed", B_FEED, -1e-5, DYN_ERANGE, "engagement.feed_per_tooth"},
      {"unknown mode", B_MODE, 7, DYN_EINVAL, "engagement.mode: 7"},
      {"NaN ktc", B_KTC, NAN, DYN_ERANGE, "material.ktc"},
      {"zero stickout", B_STICK, 0, DYN_ERANGE, "tool.stickout"},
      {"zero Young's modulus", B_YOUNG, 0, DYN_ERANGE, "tool.youngs"},
      {"zero radial stiffness", B_KR, 0, DYN_ERANGE, "tool.k_radial"},
      {"bend factor above 1", B_BEND, 1.5, DYN_ERANGE, "tool.bend_factor"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
    setup s;
    make(&s, 30, SIM_CUT_DOWN, 0.5e-3, 30e-3, 0);
    apply_bad(&s, &cases[i]);
    dyn_err err;
    double f[3];
    int rc = sim_cut_force_mean(&s.m, &s.t, &s.e, f, &err);
    if (rc != cases[i].want || !strstr(err.msg, cases[i].msg))
      fail_msg("%s: status %d (want %d), message \"%s\" (want \"%s\")", cases[i].name, rc, cases[i].want, err.msg,
               cases[i].msg);
    if (cases[i].want == DYN_ERANGE) assert_non_null(strstr(err.msg, "allowed"));
    assert_int_equal(sim_cut_force_time(&s.m, &s.t, &s.e, 0.3, f, NULL), cases[i].want);
  }
  setup s;
  make(&s, 30, SIM_CUT_UP, 0.5e-3, 30e-3, 0);
  dyn_err err;
  double f[3], F[2] = {1, 2}, d[2];
  assert_int_equal(sim_cut_force_mean(NULL, &s.t, &s.e, f, &err), DYN_EINVAL);
  assert_int_equal(sim_cut_force_mean(&s.m, &s.t, &s.e, NULL, &err), DYN_EINVAL);
  assert_int_equal(sim_cut_load_mean(&s.m, &s.t, &s.e, NULL, &err), DYN_EINVAL);
  assert_int_equal(sim_cut_force_time(&s.m, &s.t, &s.e, NAN, f, &err), DYN_ERANGE);
  assert_int_equal(sim_cut_deflection(&s.t, F, 20e-3, 10e-3, 0, d, &err), DYN_ERANGE);
  assert_non_null(strstr(err.msg, "z_hi"));
  assert_int_equal(sim_cut_deflection(&s.t, F, 0, 10e-3, 60e-3, d, &err), DYN_ERANGE);
  assert_non_null(strstr(err.msg, "z_eval"));
  assert_int_equal(sim_cut_deflection(&s.t, F, -1e-3, 10e-3, 0, d, &err), DYN_ERANGE);
  F[0] = INFINITY;
  assert_int_equal(sim_cut_deflection(&s.t, F, 0, 10e-3, 0, d, &err), DYN_ERANGE);
  assert_int_equal(sim_cut_deflection(&s.t, NULL, 0, 10e-3, 0, d, &err), DYN_EINVAL);
  assert_int_equal(sim_cut_deflection(NULL, F, 0, 10e-3, 0, d, &err), DYN_EINVAL);
}

/* The defaults, and the worked example of docs/cutting-forces.md: finishing
 * an aluminium wall, ae 0.5 mm, ap 30 mm from the tip, 0.05 mm per tooth. */
static void test_defaults_and_worked_example(void **state) {
  (void)state;
  sim_cut_material m;
  sim_cut_tool t;
  sim_cut_material_init(&m);
  sim_cut_tool_init(&t);
  assert_int_equal(sim_cut_material_check(&m, NULL), DYN_OK);
  assert_int_equal(sim_cut_tool_check(&t, NULL), DYN_OK);
  assert_close(m.ktc, 796e6, 0, 1e-15, "default ktc");
  assert_close(m.kre, 30.8e3, 0, 1e-15, "default kre");
  assert_close(t.diameter, 20e-3, 0, 1e-15, "default diameter");
  assert_close(t.stickout + t.holder_length, 120e-3, 0, 1e-15, "gauge line to tip");
  /* the numbers docs/cutting-forces.md quotes (4 digits): force N, deflection
   * um at the tip and at the top of the band (z = 30 mm) */
  const double want[2][7] = {{-233.3, -157.1, 21.52, -8.973, -6.041, -5.527, -3.721},
                             {171.2, 225.9, 21.52, 6.582, 8.687, 4.054, 5.351}};
  for (int mode = 0; mode < 2; mode++) {
    sim_cut_engagement e = {.ae = 0.5e-3, .ap = 30e-3, .z0 = 0, .feed_per_tooth = 0.05e-3, .mode = (sim_cut_mode)mode};
    sim_cut_load load;
    double tip[2], top[2], st, ex;
    assert_int_equal(sim_cut_load_mean(&m, &t, &e, &load, NULL), DYN_OK);
    assert_int_equal(sim_cut_immersion(&t, &e, &st, &ex, NULL), DYN_OK);
    assert_int_equal(sim_cut_deflection(&t, load.f, load.z_lo, load.z_hi, 0, tip, NULL), DYN_OK);
    assert_int_equal(sim_cut_deflection(&t, load.f, load.z_lo, load.z_hi, load.z_hi, top, NULL), DYN_OK);
    fprintf(stderr,
            "worked example, %s milling: phi %.4f .. %.4f rad, F = (%.4g, %.4g, %.4g) N, line of action %.4g mm, "
            "tip (%.4g, %.4g) um, top of band (%.4g, %.4g) um\n",
            mode ? "down" : "up", st, ex, load.f[0], load.f[1], load.f[2], load.z_action * 1e3, tip[0] * 1e6,
            tip[1] * 1e6, top[0] * 1e6, top[1] * 1e6);
    const double got[7] = {load.f[0], load.f[1], load.f[2], tip[0] * 1e6, tip[1] * 1e6, top[0] * 1e6, top[1] * 1e6};
    for (int i = 0; i < 7; i++) assert_close(got[i], want[mode][i], 0, 5e-4, "worked example (as quoted)");
    assert_close(load.z_action, 15e-3, 1e-18, 0, "worked example line of action");
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_mean_closed_form_vs_time),
      cmocka_unit_test(test_textbook_slot_and_half),
      cmocka_unit_test(test_mean_distribution_uniform),
      cmocka_unit_test(test_instantaneous_helix_lag),
      cmocka_unit_test(test_deflection_cantilever),
      cmocka_unit_test(test_deflection_holder),
      cmocka_unit_test(test_bad_inputs),
      cmocka_unit_test(test_defaults_and_worked_example),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
