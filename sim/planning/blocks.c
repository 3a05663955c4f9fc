/* A tool path cut into G1 blocks within a chord tolerance (blocks.h). */
#include "dynacc/sim/planning/blocks.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/sim/geometry/kin.h"

enum { NCHK = 16, NREF = 24, NREF_MAX = 1024, BISECT = 14, MAX_BLOCKS = 10000000 };
/* The builder's check samples 15 points of a block against 25 of the path;
 * a denser check finds up to 0.5 % more on the S piece, so blocks are cut
 * to 98 % of the tolerances. */
#define MARGIN 0.98

void sim_blocks_opts_init(sim_blocks_opts *o) {
  memset(o, 0, sizeof *o); /* padding too: io_mpf_write compares the options of the passes byte for byte */
  o->interp = SIM_BLOCKS_AXES;
  o->tol = SIM_BLOCKS_TOL_DEFAULT;
  o->otol = SIM_BLOCKS_OTOL_DEFAULT;
  o->max_len = SIM_BLOCKS_MAX_LEN_DEFAULT;
}

void sim_blocks_free(sim_blocks *b) {
  if (!b) return;
  free(b->b);
  b->b = NULL;
  b->n = 0;
}

/* The pose at fraction s of the block from a to b, as the control interpolates it (blocks.h). */
void sim_blocks_pose(const sim_machine *m, int interp, const sim_block *a, const sim_block *b, double s,
                     sim_vec3 *tip, sim_vec3 *axis) {
  if (interp != SIM_BLOCKS_TRAORI) {
    /* the axes on their lines: the pose theirs (machine axes), or under ORIAXES the tool axis theirs and the
     * tool tip on its own line */
    double q[SIM_NAXES];
    for (int i = 0; i < SIM_NAXES; i++) q[i] = a->q[i] + s * (b->q[i] - a->q[i]);
    sim_fk(&m->kin, q, interp == SIM_BLOCKS_AXES ? tip : NULL, axis);
    if (interp == SIM_BLOCKS_TRAORI_AXES) *tip = sim_v3_lerp(a->cl.tip, b->cl.tip, s);
    return;
  }
  *tip = sim_v3_lerp(a->cl.tip, b->cl.tip, s);
  /* great circle (ORIVECT): slerp of the unit axes */
  double c = fmax(-1.0, fmin(1.0, sim_v3_dot(a->cl.axis, b->cl.axis)));
  double th = acos(c);
  if (th < 1e-12) {
    *axis = sim_v3_unit(sim_v3_lerp(a->cl.axis, b->cl.axis, s));
    return;
  }
  double wa = sin((1 - s) * th) / sin(th), wb = sin(s * th) / sin(th);
  *axis = sim_v3_add(sim_v3_scale(a->cl.axis, wa), sim_v3_scale(b->cl.axis, wb));
}

/* Squared distance from x to segment p0-p1, and the fraction of the nearest point. */
static double seg_dist2(sim_vec3 x, sim_vec3 p0, sim_vec3 p1, double *t) {
  sim_vec3 d = sim_v3_sub(p1, p0);
  double dd = sim_v3_dot(d, d);
  double f = dd > 0 ? sim_v3_dot(sim_v3_sub(x, p0), d) / dd : 0;
  f = f < 0 ? 0 : f > 1 ? 1 : f;
  *t = f;
  sim_vec3 r = sim_v3_sub(x, sim_v3_axpy(f, d, p0));
  return sim_v3_dot(r, r);
}

static double seg_dist(sim_vec3 x, sim_vec3 p0, sim_vec3 p1, double *t) { return sqrt(seg_dist2(x, p0, p1, t)); }

static double angle(sim_vec3 a, sim_vec3 b) {
  return atan2(sim_v3_norm(sim_v3_cross(a, b)), sim_v3_dot(a, b));
}

/* The deviation of the block's check point k/nchk from the reference
 * polyline ref[0..nref]: the tool tip's distance and the tool axis' angle. */
static void check_point(const sim_machine *m, int interp, const sim_block *a, const sim_block *b, const sim_cl *ref,
                        int nref, double f, double *dev, double *odev) {
  sim_vec3 tip, axis;
  sim_blocks_pose(m, interp, a, b, f, &tip, &axis);
  double best = INFINITY, t = 0;
  int seg = 0;
  for (int i = 0; i < nref; i++) {
    double ti, d = seg_dist2(tip, ref[i].tip, ref[i + 1].tip, &ti);
    if (d < best) best = d, t = ti, seg = i;
  }
  sim_vec3 ax = sim_v3_unit(sim_v3_lerp(ref[seg].axis, ref[seg + 1].axis, t));
  *dev = sqrt(best);
  *odev = angle(sim_v3_unit(axis), ax);
}

/* The largest deviations over the check points, the middle one first; with
 * limits (dev_max, odev_max; INFINITY for none) it stops at the first point
 * beyond either, and the values then only say that the block does not fit. */
static void deviation(const sim_machine *m, const sim_path *p, int interp, const sim_block *a, const sim_block *b,
                      int nchk, int nref, double dev_max, double odev_max, double *dev, double *odev) {
  if (nref > NREF_MAX) nref = NREF_MAX;
  if (nref < 1) nref = 1;
  sim_cl ref[NREF_MAX + 1];
  for (int i = 0; i <= nref; i++) {
    double u = a->u + (b->u - a->u) * i / nref;
    if (i == 0) ref[i] = a->cl;
    else if (i == nref) ref[i] = b->cl;
    else if (p->eval(p->ctx, u, &ref[i])) ref[i] = b->cl; /* cannot happen inside a pass that evaluated */
  }
  *dev = *odev = 0;
  for (int j = 1; j < nchk; j++) {
    int k = (nchk / 2 + j - 1) % (nchk - 1) + 1; /* nchk/2, ..., nchk-1, 1, ..., nchk/2 - 1 */
    double d, od;
    check_point(m, interp, a, b, ref, nref, (double)k / nchk, &d, &od);
    if (d > *dev) *dev = d;
    if (od > *odev) *odev = od;
    if (*dev > dev_max || *odev > odev_max) return;
  }
}

void sim_blocks_deviation(const sim_machine *m, const sim_path *p, int interp, const sim_block *a,
                          const sim_block *b, int nchk, int nref, double *dev, double *odev) {
  deviation(m, p, interp, a, b, nchk, nref, INFINITY, INFINITY, dev, odev);
}

/* The block end at u: CL and axes (continuous from prev). */
static int block_at(const sim_machine *m, const sim_kin_cache *kc, const sim_path *p, double u,
                    const sim_block *prev, sim_block *b, dyn_err *err) {
  memset(b, 0, sizeof *b);
  b->u = u;
  int rc = p->eval(p->ctx, u, &b->cl);
  if (rc) return dyn_err_set(err, rc, "blocks: cannot evaluate the path at u = %.9g", u);
  rc = sim_ik_cached(m, kc, b->cl.tip, b->cl.axis, prev ? prev->q : NULL, b->q, err);
  if (rc)
    return dyn_err_prefix(err, "blocks: tool tip (%.4f, %.4f, %.4f) mm", b->cl.tip.x * 1e3, b->cl.tip.y * 1e3,
                          b->cl.tip.z * 1e3);
  return DYN_OK;
}

/* Does the block from a to candidate end b meet the tolerances? */
static int fits(const sim_machine *m, const sim_path *p, const sim_blocks_opts *o, const sim_block *a,
                sim_block *b) {
  if (sim_v3_norm(sim_v3_sub(b->cl.tip, a->cl.tip)) > o->max_len) return 0;
  deviation(m, p, o->interp, a, b, NCHK, NREF, MARGIN * o->tol, MARGIN * o->otol, &b->dev, &b->odev);
  return b->dev <= MARGIN * o->tol && b->odev <= MARGIN * o->otol;
}

/* The longest block from a: doubling the parameter step while it fits,
 * then bisection between the last fit and the first miss. */
static int next_block(const sim_machine *m, const sim_kin_cache *kc, const sim_path *p, const sim_blocks_opts *o,
                      const sim_block *a, double *h, sim_block *out, dyn_err *err) {
  double span = p->u1 - a->u, lo = 0, hi = -1;
  sim_block c;
  double step = fmin(*h, span);
  for (;;) {
    int rc = block_at(m, kc, p, a->u + step, a, &c, err);
    if (rc) return rc;
    if (!fits(m, p, o, a, &c)) {
      hi = step;
      break;
    }
    lo = step;
    *out = c;
    if (step >= span) return *h = step, DYN_OK;
    step = fmin(2 * step, span);
  }
  for (int i = 0; i < BISECT || lo == 0; i++) {
    if (i > 60) return dyn_err_set(err, DYN_ESOLVER, "blocks: no block from u = %.9g meets the tolerances", a->u);
    double mid = lo > 0 ? 0.5 * (lo + hi) : 0.25 * hi;
    int rc = block_at(m, kc, p, a->u + mid, a, &c, err);
    if (rc) return rc;
    if (fits(m, p, o, a, &c)) lo = mid, *out = c;
    else hi = mid;
  }
  *h = lo;
  return DYN_OK;
}

static int check_opts(const sim_blocks_opts *o, dyn_err *err) {
  if (o->interp != SIM_BLOCKS_AXES && o->interp != SIM_BLOCKS_TRAORI && o->interp != SIM_BLOCKS_TRAORI_AXES)
    return dyn_err_set(err, DYN_EINVAL, "blocks: interpolation %d (allowed axes 0, traori 1, traori with oriaxes 2)",
                       o->interp);
  if (!(o->tol > 0 && o->tol < 1e-2) || !(o->otol > 0 && o->otol < 0.2) || !(o->max_len > 0 && o->max_len <= 1))
    return dyn_err_set(err, DYN_EINVAL,
                       "blocks: tolerance %g mm, orientation %g deg, block length %g mm (allowed 0 < tol < 10 mm, "
                       "0 < orientation < 11 deg, 0 < length <= 1000 mm)",
                       o->tol * 1e3, o->otol * 180 / M_PI, o->max_len * 1e3);
  return DYN_OK;
}

static int append(sim_blocks *out, int *cap, const sim_block *b, dyn_err *err) {
  if (out->n == *cap) {
    if (*cap >= MAX_BLOCKS) return dyn_err_set(err, DYN_ERANGE, "blocks: more than %d blocks", MAX_BLOCKS);
    int nc = *cap ? 2 * *cap : 1024;
    sim_block *nb = realloc(out->b, (size_t)nc * sizeof *nb);
    if (!nb) return dyn_err_set(err, DYN_ENOMEM, "blocks: out of memory");
    out->b = nb, *cap = nc;
  }
  out->b[out->n++] = *b;
  return DYN_OK;
}

int sim_blocks_build(const sim_machine *m, const sim_path *p, const sim_blocks_opts *o, sim_blocks *out,
                     dyn_err *err) {
  memset(out, 0, sizeof *out);
  sim_blocks_opts def;
  if (!o) sim_blocks_opts_init(&def), o = &def;
  if (!m || !p || !p->eval || !(p->u1 > p->u0)) return dyn_err_set(err, DYN_EINVAL, "blocks: empty path");
  int rc = check_opts(o, err), cap = 0;
  if (rc) return rc;
  out->opts = *o;
  sim_kin_cache kc;
  sim_kin_prepare(&m->kin, &kc);
  sim_block b;
  if ((rc = block_at(m, &kc, p, p->u0, NULL, &b, err)) || (rc = append(out, &cap, &b, err))) return rc;
  double h = (p->u1 - p->u0) / 64;
  while (!rc && out->b[out->n - 1].u < p->u1) {
    sim_block a = out->b[out->n - 1];
    rc = next_block(m, &kc, p, o, &a, &h, &b, err);
    if (!rc && !(b.u > a.u))
      rc = dyn_err_set(err, DYN_ESOLVER, "blocks: no progress at u = %.9g", a.u);
    if (!rc) rc = append(out, &cap, &b, err);
  }
  if (!rc) out->b[out->n - 1].u = p->u1;
  return rc;
}

/* ---- locating a program's blocks on the path ---------------------------- */

enum { LOC_N = 4096, LOC_ITER = 200 };

typedef struct tip_line {
  const sim_path *p;
  double h;        /* u step of the polyline */
  sim_vec3 *x;     /* LOC_N + 1 tips at u0 + i h (the last at u1) */
  double sag;      /* m, the largest distance of a segment's midpoint tip from its chord */
} tip_line;

static int tip_at(const sim_path *p, double u, sim_vec3 *x, dyn_err *err) {
  sim_cl cl;
  int rc = p->eval(p->ctx, u, &cl);
  if (rc) return dyn_err_set(err, rc, "blocks: cannot evaluate the path at u = %.9g", u);
  *x = cl.tip;
  return DYN_OK;
}

/* |tip(u) - x|^2 */
static int dist2(const sim_path *p, sim_vec3 x, double u, double *f, dyn_err *err) {
  sim_vec3 y = x;
  int rc = tip_at(p, u, &y, err);
  sim_vec3 d = sim_v3_sub(y, x);
  *f = rc ? INFINITY : sim_v3_dot(d, d);
  return rc;
}

static double line_u(const tip_line *t, int i) { return i >= LOC_N ? t->p->u1 : t->p->u0 + i * t->h; }

static int line_build(const sim_path *p, tip_line *t, dyn_err *err) {
  t->p = p;
  t->h = (p->u1 - p->u0) / LOC_N;
  t->sag = 0;
  t->x = malloc((LOC_N + 1) * sizeof *t->x);
  if (!t->x) return dyn_err_set(err, DYN_ENOMEM, "blocks: out of memory");
  int rc = DYN_OK;
  for (int i = 0; !rc && i <= LOC_N; i++) rc = tip_at(p, line_u(t, i), &t->x[i], err);
  for (int i = 0; !rc && i < LOC_N; i++) {
    sim_vec3 mid = t->x[i];
    double f;
    rc = tip_at(p, 0.5 * (line_u(t, i) + line_u(t, i + 1)), &mid, err);
    if (!rc) t->sag = fmax(t->sag, seg_dist(mid, t->x[i], t->x[i + 1], &f));
  }
  return rc;
}

static int line_segment(const tip_line *t, double u) {
  double f = (u - t->p->u0) / t->h;
  int i = f > 0 ? (int)f : 0;
  return i > LOC_N - 1 ? LOC_N - 1 : i;
}

/* The nearest point to x on the curve at or after u_from: *u, *d (m). */
static int locate_one(const tip_line *t, sim_vec3 x, double u_from, double max_dist, double *u, double *d,
                      dyn_err *err) {
  double thr = max_dist + t->sag, best = INFINITY, f;
  int ib = -1, gib = -1, in_stretch = 0;
  double gbest = INFINITY;
  for (int i = line_segment(t, u_from); i < LOC_N; i++) {
    double di = seg_dist(x, t->x[i], t->x[i + 1], &f);
    if (di < gbest) gbest = di, gib = i;
    if (di <= thr) {
      in_stretch = 1;
      if (di < best) best = di, ib = i;
    } else if (in_stretch) {
      break;
    }
  }
  if (ib < 0) ib = gib;
  /* golden-section search of |tip(u) - x|^2 on the segment and its neighbours, from u_from on */
  double a = line_u(t, ib > 0 ? ib - 1 : 0), b = line_u(t, ib + 2 > LOC_N ? LOC_N : ib + 2);
  if (a < u_from) a = u_from;
  if (b < a) b = a;
  const double g = 0.5 * (sqrt(5.0) - 1);
  double t1 = b - g * (b - a), t2 = a + g * (b - a), fa, fb, f1, f2;
  int rc;
  if ((rc = dist2(t->p, x, a, &fa, err)) || (rc = dist2(t->p, x, b, &fb, err)) ||
      (rc = dist2(t->p, x, t1, &f1, err)) || (rc = dist2(t->p, x, t2, &f2, err)))
    return rc;
  double ubest = fa <= fb ? a : b, fbest = fa <= fb ? fa : fb;
  for (int k = 0; k < LOC_ITER && t1 < t2; k++) {
    if (f1 < fbest) fbest = f1, ubest = t1;
    if (f2 < fbest) fbest = f2, ubest = t2;
    if (f1 <= f2) {
      b = t2, t2 = t1, f2 = f1;
      t1 = b - g * (b - a);
      rc = dist2(t->p, x, t1, &f1, err);
    } else {
      a = t1, t1 = t2, f1 = f2;
      t2 = a + g * (b - a);
      rc = dist2(t->p, x, t2, &f2, err);
    }
    if (rc) return rc;
  }
  if (f1 < fbest) fbest = f1, ubest = t1;
  if (f2 < fbest) fbest = f2, ubest = t2;
  *u = ubest;
  *d = sqrt(fbest);
  return DYN_OK;
}

int sim_blocks_locate(const sim_path *p, sim_blocks *b, double max_dist, int *bad, double *dist, dyn_err *err) {
  if (bad) *bad = -1;
  if (dist) *dist = 0;
  if (!p || !p->eval || !(p->u1 > p->u0) || !b || b->n < 1 || !b->b || !(max_dist > 0))
    return dyn_err_set(err, DYN_EINVAL, "blocks: locate needs a path, blocks and a positive distance");
  tip_line t;
  int rc = line_build(p, &t, err), first_bad = -1;
  double u_from = p->u0, worst = 0, bad_d = 0;
  for (int k = 0; !rc && k < b->n; k++) {
    double u, d;
    rc = locate_one(&t, b->b[k].cl.tip, u_from, max_dist, &u, &d, err);
    if (rc) break;
    b->b[k].u = u;
    worst = fmax(worst, d);
    if (d <= max_dist) u_from = u;
    else if (first_bad < 0) first_bad = k, bad_d = d;
  }
  free(t.x);
  if (rc) return rc;
  if (bad) *bad = first_bad;
  if (dist) *dist = first_bad >= 0 ? bad_d : worst;
  return DYN_OK;
}
