/* Static deflection of an end mill under a radial load spread over its
 * engaged band: Euler-Bernoulli cantilever clamped in a rigid holder that
 * sits on a radial and a rotational spring at the gauge line
 * (docs/cutting-forces.md). */
#include <math.h>

#include "dynacc/sim/process/cutting.h"

#define DEG (M_PI / 180.0)

void sim_cut_tool_init(sim_cut_tool *t) {
  if (!t) return;
  t->diameter = 20e-3;
  t->teeth = 4;
  t->helix = 30 * DEG;
  t->stickout = 50e-3;
  t->holder_length = 70e-3;
  t->bend_factor = 0.8;
  t->youngs = 600e9;
  t->k_radial = 2e8;
  t->k_rot = 6e5;
}

/* lo < v <= hi (lo_open) or lo <= v <= hi; NaN is out of range. */
static int range(dyn_err *err, const char *field, double v, double lo, int lo_open, double hi, const char *unit) {
  if ((lo_open ? v > lo : v >= lo) && v <= hi) return DYN_OK;
  return dyn_err_set(err, DYN_ERANGE, "%s: %g%s%s is out of range (allowed %s%g .. %g%s%s)", field, v,
                     *unit ? " " : "", unit, lo_open ? "> " : "", lo, hi, *unit ? " " : "", unit);
}

int sim_cut_tool_check(const sim_cut_tool *t, dyn_err *err) {
  if (!t) return dyn_err_set(err, DYN_EINVAL, "cutting tool: no tool");
  if (t->teeth < 1 || t->teeth > 100)
    return dyn_err_set(err, DYN_ERANGE, "tool.teeth: %d is out of range (allowed 1 .. 100)", t->teeth);
  if (!(fabs(t->helix) < 60 * DEG))
    return dyn_err_set(err, DYN_ERANGE,
                       "tool.helix: %g rad (%g deg) is out of range (allowed |helix| < 60 deg = %.6g rad)", t->helix,
                       t->helix / DEG, 60 * DEG);
  int rc;
  if ((rc = range(err, "tool.diameter", t->diameter, 1e-4, 0, 1, "m")) ||
      (rc = range(err, "tool.stickout", t->stickout, 0, 1, 2, "m")) ||
      (rc = range(err, "tool.holder_length", t->holder_length, 0, 0, 2, "m")) ||
      (rc = range(err, "tool.bend_factor", t->bend_factor, 0, 1, 1, "")) ||
      (rc = range(err, "tool.youngs", t->youngs, 0, 1, 2e12, "Pa")) ||
      (rc = range(err, "tool.k_radial", t->k_radial, 0, 1, INFINITY, "N/m")) ||
      (rc = range(err, "tool.k_rot", t->k_rot, 0, 1, INFINITY, "N m/rad")))
    return rc;
  return DYN_OK;
}

/* 6 EI times the deflection at x of a cantilever (clamped at x = 0) under a
 * unit load spread uniformly over x in [s1, s2] (s1 == s2: a point load).
 * Point load at a: x^2 (3a - x) for x <= a, a^2 (3x - a) for x >= a; the
 * band integrals are factored so that a narrow band loses no digits. */
static double beam_kernel(double x, double s1, double s2) {
  if (!(s2 > s1)) return x <= s1 ? x * x * (3 * s1 - x) : s1 * s1 * (3 * x - s1);
  double sum = 0, lo = s1, hi = fmin(x, s2);
  if (hi > lo) /* loads at a <= x: integral of a^2 (3x - a) da */
    sum += (hi - lo) * (x * (hi * hi + hi * lo + lo * lo) - 0.25 * (hi + lo) * (hi * hi + lo * lo));
  lo = fmax(x, s1);
  hi = s2;
  if (hi > lo) /* loads at a >= x: integral of x^2 (3a - x) da */
    sum += (hi - lo) * x * x * (1.5 * (hi + lo) - x);
  return sum / (s2 - s1);
}

int sim_cut_deflection(const sim_cut_tool *t, const double force_xy[2], double z_lo, double z_hi, double z_eval,
                       double out[2], dyn_err *err) {
  if (!force_xy || !out) return dyn_err_set(err, DYN_EINVAL, "tool deflection: no force or no output");
  int rc = sim_cut_tool_check(t, err);
  if (rc) return rc;
  double L = t->stickout;
  if (!isfinite(force_xy[0]) || !isfinite(force_xy[1]))
    return dyn_err_set(err, DYN_ERANGE, "tool deflection: force (%g, %g) N is not finite", force_xy[0], force_xy[1]);
  if ((rc = range(err, "deflection z_lo (height from the tip, up to tool.stickout)", z_lo, 0, 0, L, "m")) ||
      (rc = range(err, "deflection z_hi (from z_lo up to tool.stickout)", z_hi, z_lo, 0, L, "m")) ||
      (rc = range(err, "deflection z_eval (height from the tip, up to tool.stickout)", z_eval, 0, 0, L, "m")))
    return rc;
  double d = t->bend_factor * t->diameter;
  double ei = t->youngs * M_PI * d * d * d * d / 64.0;
  double s_c = L - 0.5 * (z_lo + z_hi), s_e = L - z_eval; /* distances from the clamp */
  double h = t->holder_length;
  double compliance = beam_kernel(s_e, L - z_hi, L - z_lo) / (6.0 * ei) + 1.0 / t->k_radial +
                      (h + s_c) * (h + s_e) / t->k_rot;
  out[0] = compliance * force_xy[0];
  out[1] = compliance * force_xy[1];
  return DYN_OK;
}
