/* Mechanistic cutting forces of flank milling: the linear edge-force model
 * integrated over the engaged flutes (docs/cutting-forces.md). */
#include <math.h>
#include <stddef.h>

#include "dynacc/sim/process/cutting.h"

#define TWO_PI (2.0 * M_PI)
/* Gauss-Legendre, 8 points on [-1, 1]: nodes (+-) and weights. */
static const double gl_x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
static const double gl_w[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
/* Largest span of immersion angle one Gauss-Legendre panel covers, rad. */
#define PANEL_RAD 0.25

void sim_cut_material_init(sim_cut_material *m) {
  if (!m) return;
  m->ktc = 796e6;
  m->krc = 168e6;
  m->kac = 222e6;
  m->kte = 27.7e3;
  m->kre = 30.8e3;
  m->kae = 1.8e3;
}

/* lo < v <= hi (lo_open) or lo <= v <= hi; NaN is out of range. */
static int range(dyn_err *err, const char *field, double v, double lo, int lo_open, double hi, const char *unit) {
  if ((lo_open ? v > lo : v >= lo) && v <= hi) return DYN_OK;
  return dyn_err_set(err, DYN_ERANGE, "%s: %g%s%s is out of range (allowed %s%g .. %g%s%s)", field, v,
                     *unit ? " " : "", unit, lo_open ? "> " : "", lo, hi, *unit ? " " : "", unit);
}

int sim_cut_material_check(const sim_cut_material *m, dyn_err *err) {
  if (!m) return dyn_err_set(err, DYN_EINVAL, "cutting forces: no material");
  int rc;
  if ((rc = range(err, "material.ktc", m->ktc, 0, 0, 1e11, "N/m^2")) ||
      (rc = range(err, "material.krc", m->krc, -1e11, 0, 1e11, "N/m^2")) ||
      (rc = range(err, "material.kac", m->kac, -1e11, 0, 1e11, "N/m^2")) ||
      (rc = range(err, "material.kte", m->kte, 0, 0, 1e6, "N/m")) ||
      (rc = range(err, "material.kre", m->kre, -1e6, 0, 1e6, "N/m")) ||
      (rc = range(err, "material.kae", m->kae, -1e6, 0, 1e6, "N/m")))
    return rc;
  return DYN_OK;
}

int sim_cut_engagement_check(const sim_cut_engagement *e, const sim_cut_tool *t, dyn_err *err) {
  if (!e || !t) return dyn_err_set(err, DYN_EINVAL, "cutting forces: no engagement or no tool");
  if (e->mode != SIM_CUT_UP && e->mode != SIM_CUT_DOWN)
    return dyn_err_set(err, DYN_EINVAL, "engagement.mode: %d is neither SIM_CUT_UP (0) nor SIM_CUT_DOWN (1)",
                       (int)e->mode);
  int rc;
  if ((rc = range(err, "engagement.ae (up to tool.diameter)", e->ae, 0, 1, t->diameter, "m")) ||
      (rc = range(err, "engagement.ap (up to tool.stickout)", e->ap, 0, 1, t->stickout, "m")) ||
      (rc = range(err, "engagement.z0 (up to tool.stickout - engagement.ap)", e->z0, 0, 0, t->stickout - e->ap,
                  "m")) ||
      (rc = range(err, "engagement.feed_per_tooth", e->feed_per_tooth, 0, 0, 0.01, "m")))
    return rc;
  return DYN_OK;
}

static int check_all(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                     const void *out, dyn_err *err) {
  if (!out) return dyn_err_set(err, DYN_EINVAL, "cutting forces: no output");
  int rc;
  if ((rc = sim_cut_material_check(m, err)) || (rc = sim_cut_tool_check(t, err)) ||
      (rc = sim_cut_engagement_check(e, t, err)))
    return rc;
  return DYN_OK;
}

/* Entry and exit angles of valid inputs. */
static void immersion(const sim_cut_tool *t, const sim_cut_engagement *e, double *st, double *ex) {
  double w = acos(fmax(-1.0, 1.0 - 2.0 * e->ae / t->diameter));
  *st = e->mode == SIM_CUT_UP ? 0.0 : M_PI - w;
  *ex = e->mode == SIM_CUT_UP ? w : M_PI;
}

int sim_cut_immersion(const sim_cut_tool *t, const sim_cut_engagement *e, double *phi_st, double *phi_ex,
                      dyn_err *err) {
  if (!phi_st || !phi_ex) return dyn_err_set(err, DYN_EINVAL, "cutting forces: no output");
  int rc;
  if ((rc = sim_cut_tool_check(t, err)) || (rc = sim_cut_engagement_check(e, t, err))) return rc;
  immersion(t, e, phi_st, phi_ex);
  return DYN_OK;
}

/* Force per unit length of one flute element at immersion phi (inside the cut). */
static void element(const sim_cut_material *m, double c, double phi, double f[3]) {
  double s = sin(phi), co = cos(phi), h = c * s;
  double ft = m->ktc * h + m->kte, fr = m->krc * h + m->kre;
  f[0] = -ft * co - fr * s;
  f[1] = ft * s - fr * co;
  f[2] = m->kac * h + m->kae;
}

/* A primitive over phi of element(): the closed form of the mean. */
static void primitive(const sim_cut_material *m, double c, double phi, double p[3]) {
  double s = sin(phi), co = cos(phi), s2 = sin(2 * phi), c2 = cos(2 * phi);
  p[0] = 0.25 * c * (m->ktc * c2 - m->krc * (2 * phi - s2)) - m->kte * s + m->kre * co;
  p[1] = 0.25 * c * (m->ktc * (2 * phi - s2) + m->krc * c2) - m->kte * co - m->kre * s;
  p[2] = -m->kac * c * co + m->kae * phi;
}

/* Mean over a tooth period of the force per unit length inside the band. */
static void line_mean(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                      double out[3]) {
  double st, ex, p0[3], p1[3];
  immersion(t, e, &st, &ex);
  primitive(m, e->feed_per_tooth, st, p0);
  primitive(m, e->feed_per_tooth, ex, p1);
  for (int i = 0; i < 3; i++) out[i] = t->teeth / TWO_PI * (p1[i] - p0[i]);
}

int sim_cut_force_line_mean(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                            double z, double out[3], dyn_err *err) {
  int rc = check_all(m, t, e, out, err);
  if (rc) return rc;
  out[0] = out[1] = out[2] = 0;
  if (z >= e->z0 && z <= e->z0 + e->ap) line_mean(m, t, e, out);
  return DYN_OK;
}

int sim_cut_force_mean(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                       double out[3], dyn_err *err) {
  int rc = check_all(m, t, e, out, err);
  if (rc) return rc;
  line_mean(m, t, e, out);
  for (int i = 0; i < 3; i++) out[i] *= e->ap;
  return DYN_OK;
}

int sim_cut_load_mean(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                      sim_cut_load *out, dyn_err *err) {
  int rc = sim_cut_force_mean(m, t, e, out ? out->f : NULL, err);
  if (rc) return rc;
  out->z_lo = e->z0;
  out->z_hi = e->z0 + e->ap;
  out->z_action = e->z0 + 0.5 * e->ap;
  return DYN_OK;
}

static double wrap(double phi) { return phi - TWO_PI * floor(phi / TWO_PI); }

int sim_cut_force_line(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                       double phi_rotation, double z, double out[3], dyn_err *err) {
  int rc = check_all(m, t, e, out, err);
  if (rc) return rc;
  if (!isfinite(phi_rotation)) return dyn_err_set(err, DYN_ERANGE, "cutting forces: spindle angle %g is not finite", phi_rotation);
  out[0] = out[1] = out[2] = 0;
  if (!(z >= e->z0 && z <= e->z0 + e->ap)) return DYN_OK;
  double st, ex, f[3], lag = z * tan(t->helix) / (0.5 * t->diameter);
  immersion(t, e, &st, &ex);
  for (int j = 0; j < t->teeth; j++) {
    double phi = wrap(phi_rotation + j * TWO_PI / t->teeth - lag);
    if (phi < st || phi >= ex) continue;
    element(m, e->feed_per_tooth, phi, f);
    for (int i = 0; i < 3; i++) out[i] += f[i];
  }
  return DYN_OK;
}

/* Adds the integral over z in [za, zb] of element(a - k z - shift) (Gauss-
 * Legendre panels, each spanning at most PANEL_RAD of immersion). */
static void integrate_z(const sim_cut_material *m, double c, double a, double k, double shift, double za,
                        double zb, double acc[3]) {
  int n = (int)ceil(fabs(k) * (zb - za) / PANEL_RAD);
  if (n < 1) n = 1;
  double hw = 0.5 * (zb - za) / n, f[3];
  for (int p = 0; p < n; p++) {
    double mid = za + (2 * p + 1) * hw;
    for (int q = 0; q < 8; q++) {
      double z = mid + (q < 4 ? -gl_x[q] : gl_x[q - 4]) * hw;
      element(m, c, a - k * z - shift, f);
      for (int i = 0; i < 3; i++) acc[i] += gl_w[q % 4] * hw * f[i];
    }
  }
}

/* Adds the force of the flute whose immersion at height z is a - k z over
 * the band [z_lo, z_hi], split where it enters and leaves the cut [st, ex]
 * (each turn of the flute, modulo 2 pi). */
static void flute(const sim_cut_material *m, double c, double a, double k, double z_lo, double z_hi, double st,
                  double ex, double acc[3]) {
  if (fabs(k) * (z_hi - z_lo) < 1e-12) { /* straight flute: one immersion along the band */
    double phi = wrap(a - k * z_lo), f[3];
    if (phi < st || phi >= ex) return;
    element(m, c, phi, f);
    for (int i = 0; i < 3; i++) acc[i] += (z_hi - z_lo) * f[i];
    return;
  }
  double lo = fmin(a - k * z_lo, a - k * z_hi), hi = fmax(a - k * z_lo, a - k * z_hi);
  for (double turn = floor((lo - ex) / TWO_PI); st + TWO_PI * turn < hi; turn += 1) {
    double p0 = fmax(lo, st + TWO_PI * turn), p1 = fmin(hi, ex + TWO_PI * turn);
    if (p1 <= p0) continue;
    double za = fmin((a - p0) / k, (a - p1) / k), zb = fmax((a - p0) / k, (a - p1) / k);
    za = fmax(za, z_lo);
    zb = fmin(zb, z_hi);
    if (zb > za) integrate_z(m, c, a, k, TWO_PI * turn, za, zb, acc);
  }
}

int sim_cut_force_time(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                       double phi_rotation, double out[3], dyn_err *err) {
  int rc = check_all(m, t, e, out, err);
  if (rc) return rc;
  if (!isfinite(phi_rotation)) return dyn_err_set(err, DYN_ERANGE, "cutting forces: spindle angle %g is not finite", phi_rotation);
  double st, ex, k = tan(t->helix) / (0.5 * t->diameter);
  immersion(t, e, &st, &ex);
  out[0] = out[1] = out[2] = 0;
  for (int j = 0; j < t->teeth; j++)
    flute(m, e->feed_per_tooth, phi_rotation + j * TWO_PI / t->teeth, k, e->z0, e->z0 + e->ap, st, ex, out);
  return DYN_OK;
}
