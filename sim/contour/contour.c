/* The contour-error engine: the cut of the cutter swept along the actual
 * motion, compared with the nominal surface along the normal at each
 * measuring point; the circle's radial deviation; zone statistics.
 * Definitions, windowing and limits: docs/contour-error.md. */
#include "dynacc/sim/contour/contour.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>

#include "dynacc/sim/geometry/kin.h"
#include "dynacc/sim/geometry/toolpath.h"

/* Poses whose axis line passes within this many cutter radii of a point are
 * searched for its cut: the cutter touches the line through the point only
 * within about one radius of travel, the rest is room for following error. */
#define REACH_RADII 3.0
/* Golden-section steps of the continuous refinement over two sample
 * intervals: 0.618^60 ~ 3e-13 of the interval. */
#define REFINE_STEPS 60
/* Relative margin (of R + flute length) by which a pose's lower bound must
 * exceed the best entry so far to be skipped without the exact test. */
#define BOUND_MARGIN 1e-9
/* Poses within this many cutter radii of where the descent from a given
 * start ends are searched (sim_contour_opts.start, near_best). */
#define NEAR_RADII 0.05

typedef struct cutter {
  double radius, flute;
  sim_vec3 offset;
  sim_kin_cache kin;  /* the machine's per-call FK constants, computed once per evaluation */
} cutter;

typedef struct pose {
  sim_vec3 tip, axis;
} pose;

static pose pose_at(const cutter *c, const double *q) {
  pose p;
  sim_fk_cached(&c->kin, q, &p.tip, &p.axis);
  p.tip = sim_v3_add(p.tip, c->offset);
  return p;
}

/* Distance from x to the axis line of pose p. */
static double line_dist(const pose *p, sim_vec3 x) {
  sim_vec3 w = sim_v3_sub(x, p->tip);
  return sim_v3_norm(sim_v3_axpy(-sim_v3_dot(w, p->axis), p->axis, w));
}

/* A lower bound of entry(c, p, x, n), given d = line_dist(p, x). Every
 * point x + s n inside the cutter has |s| >= D = d - R (the distance to a
 * line changes by at most |s|) and s >= L, the least height of the cutter
 * along n above x: (tip - x).n + min(0, flute a.n) - R sqrt(1 - (a.n)^2).
 * When D > 0 and L > -D, s <= -D is ruled out, so s >= max(L, D); else
 * s >= L. Only ever compared with a margin far above the rounding of
 * either computation (point_dev). */
static double entry_bound(const cutter *c, const pose *p, sim_vec3 x, sim_vec3 n, double d) {
  double na = sim_v3_dot(n, p->axis), D = d - c->radius, fna = c->flute * na, t = 1.0 - na * na;
  double L = sim_v3_dot(sim_v3_sub(p->tip, x), n) + (fna < 0 ? fna : 0.0) - c->radius * sqrt(t > 0 ? t : 0.0);
  return (D > 0 && L > -D) ? (L > D ? L : D) : L;
}

/* entry_bound(c, p, x, n, d) > limit. Far from the contact the distance
 * settles it without the root: L >= Lo = (tip - x).n + min(0, flute a.n) - R
 * (the root is at most 1, and R s <= R after rounding too), so D > limit,
 * D > 0 and Lo > -D imply L > -D and a bound of at least D. */
static int cannot_beat(const cutter *c, const pose *p, sim_vec3 x, sim_vec3 n, double d, double limit) {
  double D = d - c->radius;
  if (D > 0 && D > limit) {
    double fna = c->flute * sim_v3_dot(n, p->axis);
    if (sim_v3_dot(sim_v3_sub(p->tip, x), n) + (fna < 0 ? fna : 0.0) - c->radius > -D) return 1;
  }
  return entry_bound(c, p, x, n, d) > limit;
}

/* Where the line x + s n enters the solid cutter of pose p (flank radius
 * c->radius, from the tip to c->flute along the axis, end face included):
 * the smallest s inside, +inf when the line misses the cutter. */
static double entry(const cutter *c, const pose *p, sim_vec3 x, sim_vec3 n) {
  sim_vec3 w = sim_v3_sub(x, p->tip);
  double wa = sim_v3_dot(w, p->axis), na = sim_v3_dot(n, p->axis);
  sim_vec3 wp = sim_v3_axpy(-wa, p->axis, w), np = sim_v3_axpy(-na, p->axis, n);
  double A = sim_v3_dot(np, np), B = sim_v3_dot(wp, np), C = sim_v3_dot(wp, wp) - c->radius * c->radius;
  double lo = -INFINITY, hi = INFINITY;
  if (A > 1e-300) {
    double disc = B * B - A * C;
    if (disc < 0) return INFINITY;
    /* the stable pair of roots (no cancellation when |B| >> |A C|) */
    double q = -(B + copysign(sqrt(disc), B));
    double r1 = q / A, r2 = (q != 0) ? C / q : r1;
    lo = fmin(r1, r2), hi = fmax(r1, r2);
  } else if (C > 0) {
    return INFINITY;
  }
  if (fabs(na) > 1e-300) {
    double s0 = -wa / na, s1 = (c->flute - wa) / na;
    lo = fmax(lo, fmin(s0, s1)), hi = fmin(hi, fmax(s0, s1));
  } else if (wa < 0 || wa > c->flute) {
    return INFINITY;
  }
  return lo <= hi ? lo : INFINITY;
}

/* Entry at time i + f (0 <= f <= 1) of the samples, axes linear in between. */
static double entry_at(const cutter *c, const sim_traj *act, int i, double f, sim_vec3 x,
                       sim_vec3 n) {
  double q[SIM_NAXES];
  const double *q0 = act->q + (size_t)i * SIM_NAXES;
  const double *q1 = (i + 1 < act->n) ? q0 + SIM_NAXES : q0;
  for (int k = 0; k < SIM_NAXES; k++) q[k] = q0[k] + f * (q1[k] - q0[k]);
  pose p = pose_at(c, q);
  return entry(c, &p, x, n);
}

/* Minimum of the entry over continuous time in [ia, ib] (sample indices) by
 * golden section; the cut between samples is the envelope of the cutter. */
static double refine(const cutter *c, const sim_traj *act, int ia, int ib, sim_vec3 x,
                     sim_vec3 n, double best) {
  const double g = 0.5 * (sqrt(5.0) - 1);
  double a = ia, b = ib;
#define EVAL(t) entry_at(c, act, (int)fmin(floor(t), act->n - 1), (t)-fmin(floor(t), act->n - 1), x, n)
  double t1 = b - g * (b - a), t2 = a + g * (b - a);
  double f1 = EVAL(t1), f2 = EVAL(t2);
  for (int k = 0; k < REFINE_STEPS; k++) {
    if (f1 <= f2) {
      b = t2, t2 = t1, f2 = f1;
      t1 = b - g * (b - a);
      f1 = EVAL(t1);
    } else {
      a = t1, t1 = t2, f1 = f2;
      t2 = a + g * (b - a);
      f2 = EVAL(t2);
    }
  }
#undef EVAL
  return fmin(best, fmin(f1, f2));
}

/* First sample whose commanded path parameter is >= u (n if none). */
static int first_at_or_after(const sim_traj *act, double u) {
  int lo = 0, hi = act->n;
  while (lo < hi) {
    int mid = lo + (hi - lo) / 2;
    if (act->u[mid] < u) lo = mid + 1;
    else hi = mid;
  }
  return lo;
}

static int check_traj(const sim_traj *act, dyn_err *err) {
  if (!act || act->n < 2 || !act->u || !act->q)
    return dyn_err_set(err, DYN_EINVAL, "contour: the actual motion needs at least 2 samples");
  for (int i = 1; i < act->n; i++)
    if (!(act->u[i] >= act->u[i - 1]))
      return dyn_err_set(err, DYN_EINVAL,
                         "contour: the path parameter of the actual motion decreases at sample %d (%.9g -> %.9g)", i,
                         act->u[i - 1], act->u[i]);
  return DYN_OK;
}

/* The poses of the samples, computed on first use: a direct-mapped cache
 * (sample i in slot i mod POSE_SLOTS) big enough for the windows of a few
 * neighbouring points, so each pose is computed about once per call while
 * the memory stays a fixed, small block instead of one pose per sample. */
#define POSE_SLOTS 16384 /* a power of 2; a window is ~6 R of travel, ~5 000 samples here */
typedef struct pose_cache {
  const cutter *c;
  const sim_traj *act;
  int *tag;    /* sample held by each slot, -1 empty */
  pose *pose;
} pose_cache;

static const pose *pose_of(pose_cache *pc, int i) {
  int k = i & (POSE_SLOTS - 1);
  if (pc->tag[k] != i) {
    pc->pose[k] = pose_at(pc->c, pc->act->q + (size_t)i * SIM_NAXES);
    pc->tag[k] = i;
  }
  return &pc->pose[k];
}

/* The deviation at pt from the best sample ibest: the entry refined over
 * continuous time in the two sample intervals around it. */
static int point_refine(const cutter *c, const sim_traj *act, int ibest, double best, const sim_mpoint *pt,
                        double *dev, int *gen) {
  int n = act->n, ia = ibest > 0 ? ibest - 1 : 0, ib = ibest < n - 1 ? ibest + 1 : n - 1;
  *dev = refine(c, act, ia, ib, pt->p, pt->n, best);
  if (gen) *gen = ibest;
  return DYN_OK;
}

/* The entry of sample i's pose (the pose cache's) at point pt. */
static double sample_entry(const cutter *c, pose_cache *poses, int i, const sim_mpoint *pt) {
  return entry(c, pose_of(poses, i), pt->p, pt->n);
}

/* How far pose b is from pose a: the largest displacement of a point of
 * the cutter's axis between the tip and the flute's end. */
static double pose_travel(const cutter *c, const pose *a, const pose *b) {
  sim_vec3 dt = sim_v3_sub(b->tip, a->tip), de = sim_v3_axpy(c->flute, sim_v3_sub(b->axis, a->axis), dt);
  return fmax(sim_v3_norm(dt), sim_v3_norm(de));
}

/* The sample of least entry at pt near sample i0, its entry in *best:
 * downhill from i0 (only a strictly lower neighbour is taken), then over
 * the samples on either side of where that ends up to the first whose pose
 * is more than NEAR_RADII cutter radii away, since the entry along the
 * samples is one dip (the cutter sweeping past the point) with ripples on
 * it (the cusps of the fine-interpolated polyline, ~0.1 um some 10 samples
 * apart; flat where the axes start or stop), and a change of the motion
 * can move the least entry to a neighbouring ripple. That range is scanned
 * in the window search's order from ic (down from ic, then up from ic + 1),
 * so that equal entries (a motion standing still) resolve alike. -1 when
 * i0 is not a sample or its entry is infinite (the cutter's axis has moved
 * away from the point: search the window). */
static int near_best(const cutter *c, pose_cache *poses, int n, int i0, int ic, const sim_mpoint *pt, double *best) {
  if (i0 < 0 || i0 >= n) return -1;
  double s = sample_entry(c, poses, i0, pt);
  if (!isfinite(s)) return -1;
  int i = i0;
  for (int dir = -1; dir <= 1; dir += 2)
    for (int j = i + dir; j >= 0 && j < n; j += dir) {
      double t = sample_entry(c, poses, j, pt);
      if (!(t < s)) break;
      s = t, i = j;
    }
  const pose centre = *pose_of(poses, i);
  double reach = NEAR_RADII * c->radius, b = INFINITY;
  int lo = i, hi = i, ib = -1;
  while (lo > 0 && pose_travel(c, &centre, pose_of(poses, lo - 1)) <= reach) lo--;
  while (hi < n - 1 && pose_travel(c, &centre, pose_of(poses, hi + 1)) <= reach) hi++;
  int down = ic < lo ? lo - 1 : ic > hi ? hi : ic; /* the window meets [lo, hi] going down from here, */
  for (int j = down; j >= lo; j--) {
    double t = sample_entry(c, poses, j, pt);
    if (t < b) b = t, ib = j;
  }
  for (int j = down + 1 > lo ? down + 1 : lo; j <= hi; j++) { /* then going up */
    double t = sample_entry(c, poses, j, pt);
    if (t < b) b = t, ib = j;
  }
  *best = b;
  return ib;
}

/* The deviation at one measuring point: the least entry over the samples
 * of the point's window (or near sample start >= 0), refined over the
 * two sample intervals around it. */
static int point_dev(const cutter *c, const sim_path *path, const sim_traj *act, pose_cache *poses,
                     const sim_mpoint *pt, int start, double *dev, int *gen, dyn_err *err) {
  int n = act->n;
  double best = INFINITY;
  int ic = first_at_or_after(act, sim_path_param_of(path, pt->u));
  if (ic >= n) ic = n - 1;
  int ibest = start >= 0 ? near_best(c, poses, n, start, ic, pt, &best) : -1;
  if (ibest >= 0) return point_refine(c, act, ibest, best, pt, dev, gen);
  double reach = REACH_RADII * c->radius;
  /* far above the rounding of entry and entry_bound (~1e-16 of R + flute) */
  double margin = BOUND_MARGIN * (c->radius + c->flute);
  for (int dir = -1; dir <= 1; dir += 2) {
    for (int i = (dir < 0) ? ic : ic + 1; i >= 0 && i < n; i += dir) {
      const pose *ps = pose_of(poses, i);
      double d = line_dist(ps, pt->p);
      if (d > reach) break;
      if (cannot_beat(c, ps, pt->p, pt->n, d, best + margin)) continue;
      double s = entry(c, ps, pt->p, pt->n);
      if (s < best) best = s, ibest = i;
    }
  }
  if (ibest < 0)
    return dyn_err_set(err, DYN_EINVAL,
                       "contour: measuring point %d of surface %d (u=%.6g, v=%.6g, at %.3f %.3f %.3f mm) is never "
                       "reached by the cutter",
                       pt->index, pt->surface + 1, pt->u, pt->v, pt->p.x * 1e3, pt->p.y * 1e3, pt->p.z * 1e3);
  return point_refine(c, act, ibest, best, pt, dev, gen);
}

static int surface_eval(const sim_piece *pc, const sim_path *path, const sim_traj *act, const cutter *c,
                        const int *start, double *dev, int *gen, dyn_err *err) {
  int surface = path->surface;
  pose_cache cache = {c, act, malloc(POSE_SLOTS * sizeof(int)), malloc(POSE_SLOTS * sizeof(pose))};
  if (!cache.tag || !cache.pose) {
    free(cache.tag);
    free(cache.pose);
    return dyn_err_set(err, DYN_ENOMEM, "contour: out of memory for %d poses", POSE_SLOTS);
  }
  for (int k = 0; k < POSE_SLOTS; k++) cache.tag[k] = -1;
  int rc = DYN_OK;
  for (int j = 0; j < pc->npts && rc == DYN_OK; j++)
    if (pc->pts[j].surface == surface)
      rc = point_dev(c, path, act, &cache, &pc->pts[j], start ? start[j] : -1, &dev[j], gen ? &gen[j] : NULL, err);
  free(cache.tag);
  free(cache.pose);
  return rc;
}

/* ---- the circle ------------------------------------------------------------ */

typedef struct polar {
  double phi, r;  /* unwrapped angle from e1 towards e2, in-plane radius */
} polar;

/* Mean in-plane radius of the actual tip where its angle passes theta
 * (modulo 2 pi) on the samples tr[0..n-1]; the number of passes in *count. */
static double radius_at(const polar *tr, int n, double theta, int *count) {
  double sum = 0;
  int cnt = 0;
  double t = theta + 2 * M_PI * ceil((tr[0].phi - theta) / (2 * M_PI));
  for (; t <= tr[n - 1].phi; t += 2 * M_PI) {
    int lo = 0, hi = n - 1;  /* tr[lo].phi <= t <= tr[hi].phi */
    while (hi - lo > 1) {
      int mid = lo + (hi - lo) / 2;
      if (tr[mid].phi <= t) lo = mid;
      else hi = mid;
    }
    double d = tr[hi].phi - tr[lo].phi;
    double f = d > 0 ? (t - tr[lo].phi) / d : 0;
    sum += tr[lo].r + f * (tr[hi].r - tr[lo].r);
    cnt++;
  }
  *count = cnt;
  return cnt ? sum / cnt : 0;
}

/* The actual tip's polar samples from sample i0 on (at most n_max), until
 * its unwrapped angle has turned span past the first: the steady revolution
 * as the actual motion runs it (it lags the command, so the command's
 * steady window alone can leave a sliver of the circle unpassed). Returns
 * the samples taken. */
static int actual_revolution(const sim_piece *pc, const sim_traj *act, const cutter *c, int i0, int n_max, double span,
                             polar *tr) {
  sim_vec3 e1 = sim_v3_unit(pc->e1), e2 = sim_v3_unit(pc->e2);
  int n = 0;
  for (int k = 0; k < n_max; k++) {
    pose p = pose_at(c, act->q + (size_t)(i0 + k) * SIM_NAXES);
    sim_vec3 w = sim_v3_sub(p.tip, pc->centre);
    double x = sim_v3_dot(w, e1), y = sim_v3_dot(w, e2), phi = atan2(y, x);
    if (k > 0) phi += 2 * M_PI * round((tr[k - 1].phi - phi) / (2 * M_PI));
    tr[n++] = (polar){phi, hypot(x, y)};
    if (k > 0 && fabs(phi - tr[0].phi) >= span) break;
  }
  return n;
}

static int circle_eval(const sim_piece *pc, const sim_path *path, const sim_traj *act,
                       const cutter *c, double *dev, dyn_err *err) {
  double su0, su1;
  if (sim_toolpath_circle_steady(path, &su0, &su1))
    return dyn_err_set(err, DYN_EINVAL, "contour: the circle path was not built by sim_toolpath_build "
                                        "(its steady revolution is unknown)");
  /* from where the command is steady, until the actual tip has turned as far as the command's steady
   * window (it may run into the first half of the lead-out, still steady) */
  double lead_out = path->u1 - su1;
  int i0 = first_at_or_after(act, su0), i_end = first_at_or_after(act, su1 + 0.5 * lead_out);
  int n_max = i_end - i0;
  if (n_max < 2)
    return dyn_err_set(err, DYN_EINVAL, "contour: the actual motion has %d samples on the steady revolution "
                                        "(path parameter %.6g .. %.6g rad)", n_max, su0, su1);
  polar *tr = malloc((size_t)n_max * sizeof *tr);
  if (!tr) return dyn_err_set(err, DYN_ENOMEM, "contour: out of memory for %d circle samples", n_max);
  int n = actual_revolution(pc, act, c, i0, n_max, su1 - su0, tr);
  sim_vec3 e1 = sim_v3_unit(pc->e1), e2 = sim_v3_unit(pc->e2);
  int rc = DYN_OK;
  for (int j = 0; j < pc->npts; j++) {
    sim_vec3 w = sim_v3_sub(pc->pts[j].p, pc->centre);
    int cnt;
    double r = radius_at(tr, n, atan2(sim_v3_dot(w, e2), sim_v3_dot(w, e1)), &cnt);
    if (!cnt) {
      rc = dyn_err_set(err, DYN_EINVAL, "contour: evaluation point %d of the circle is not passed on the steady "
                                        "revolution nor in the first half of the lead-out", pc->pts[j].index);
      break;
    }
    dev[j] = r - pc->radius;
  }
  free(tr);
  return rc;
}

/* ---- entry points ------------------------------------------------------------ */

int sim_contour_eval(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *act,
                     const sim_contour_opts *opt, double *dev, dyn_err *err) {
  if (!m || !pc || !path || !dev) return dyn_err_set(err, DYN_EINVAL, "contour: missing machine, piece, path or output");
  int rc = check_traj(act, err);
  if (rc) return rc;
  cutter c;
  c.radius = 0.5 * m->proc.cutter_diameter;
  c.flute = m->proc.flute_length;
  c.offset = sim_v3(0, 0, 0);
  sim_kinematics actual; /* the cut goes through the actual machine: the controller's model and its errors */
  sim_machine_actual_kin(m, &actual);
  sim_kin_prepare(&actual, &c.kin);
  if (opt) {
    c.radius += opt->radius_offset;
    c.offset = opt->tool_offset;
  }
  if (!(c.radius > 0))
    return dyn_err_set(err, DYN_ERANGE, "contour: cutter radius %.6g mm (with offset) is not positive", c.radius * 1e3);
  if (path->surface < 0) {
    if (opt && opt->gen)
      for (int j = 0; j < pc->npts; j++) opt->gen[j] = -1;
    return circle_eval(pc, path, act, &c, dev, err);
  }
  if (path->surface >= pc->nsurf)
    return dyn_err_set(err, DYN_EINVAL, "contour: path surface %d is not a surface of the piece (1 .. %d)",
                       path->surface + 1, pc->nsurf);
  return surface_eval(pc, path, act, &c, opt ? opt->start : NULL, dev, opt ? opt->gen : NULL, err);
}

void sim_zone_stats(const sim_piece *pc, const double *dev, sim_zone_stat *zs, double *mean_abs, double *max_abs) {
  double sum[SIM_MAX_ZONES] = {0}, sabs[SIM_MAX_ZONES] = {0}, ssq[SIM_MAX_ZONES] = {0};
  int cnt[SIM_MAX_ZONES] = {0};
  double mx[SIM_MAX_ZONES] = {0}, tabs = 0, tmax = 0;
  int nz = pc->nzones < SIM_MAX_ZONES ? pc->nzones : SIM_MAX_ZONES;
  for (int j = 0; j < pc->npts; j++) {
    double d = dev[j], a = fabs(d);
    tabs += a;
    tmax = fmax(tmax, a);
    int z = pc->pts[j].zone;
    if (z < 0 || z >= nz) continue;
    cnt[z]++;
    sum[z] += d, sabs[z] += a, ssq[z] += d * d;
    mx[z] = fmax(mx[z], a);
  }
  if (zs)
    for (int z = 0; z < nz; z++) {
      int k = cnt[z];
      zs[z] = (sim_zone_stat){k, k ? sum[z] / k : 0, k ? sabs[z] / k : 0, mx[z], k ? sqrt(ssq[z] / k) : 0};
    }
  if (mean_abs) *mean_abs = pc->npts > 0 ? tabs / pc->npts : 0;
  if (max_abs) *max_abs = tmax;
}
