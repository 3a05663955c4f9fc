/* Feed planner, part 1: the path table and the limit curves (docs/feed-planning.md). */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "feed_impl.h"
#include "dynacc/sim/geometry/kin.h"

/* The path callback has no error report of its own: name the position. */
static int path_error(double u, int rc, dyn_err *err) {
  return dyn_err_set(err, rc, "feed planning: path evaluation failed at u = %.9g (%s)", u, dyn_strstatus(rc));
}

int feed_point(const feed_ws *w, double u, const double *q_prev, double q[SIM_NAXES], sim_vec3 *tip,
               sim_vec3 *axis, dyn_err *err) {
  sim_cl cl;
  int rc = w->path->eval(w->path->ctx, u, &cl);
  if (rc) return path_error(u, rc, err);
  rc = sim_ik_cached(w->m, &w->kin, cl.tip, cl.axis, q_prev, q, err);
  if (rc)
    return dyn_err_prefix(err, "feed planning: path at u = %.9g (tip %.4f, %.4f, %.4f mm)", u, cl.tip.x * 1e3,
                          cl.tip.y * 1e3, cl.tip.z * 1e3);
  if (tip) *tip = cl.tip;
  if (axis) *axis = cl.axis;
  return DYN_OK;
}

/* Tip length and tool-axis rotation of the path on a coarse grid: sets the
 * table size. */
static int table_size(feed_ws *w, double *length, dyn_err *err) {
  const int m0 = 256;
  double du = (w->path->u1 - w->path->u0) / m0, len = 0, rot = 0;
  sim_cl prev = {{0, 0, 0}, {0, 0, 1}}, cl;
  for (int i = 0; i <= m0; i++) {
    double u = i == m0 ? w->path->u1 : w->path->u0 + i * du;
    int rc = w->path->eval(w->path->ctx, u, &cl);
    if (rc) return path_error(u, rc, err);
    if (i) {
      len += sim_v3_norm(sim_v3_sub(cl.tip, prev.tip));
      double c = sim_v3_dot(sim_v3_unit(cl.axis), sim_v3_unit(prev.axis));
      rot += acos(c > 1 ? 1 : (c < -1 ? -1 : c));
    }
    prev = cl;
  }
  if (!(len > 0))
    return dyn_err_set(err, DYN_EINVAL, "feed planning: the tool tip does not move along the path (u %g .. %g)",
                       w->path->u0, w->path->u1);
  double n = fmax(len / FEED_TABLE_DS, rot / FEED_TABLE_DTHETA);
  n = fmin(fmax(ceil(n), FEED_TABLE_MIN), FEED_TABLE_MAX);
  w->n = (int)n;
  *length = len;
  return DYN_OK;
}

static int alloc_nodes(feed_ws *w, dyn_err *err) {
  size_t nn = (size_t)w->n + 1;
  double **one[] = {&w->speed, &w->vlim, &w->alim, &w->jlim, &w->vscale, &w->ascale,
                    &w->vl,    &w->al,   &w->v,    &w->scr1, &w->scr2};
  int fail = 0;
  /* not zeroed: every array is written before it is read */
  for (size_t i = 0; i < sizeof one / sizeof one[0]; i++) fail |= !(*one[i] = malloc(nn * sizeof(double)));
  fail |= !(w->q = malloc(nn * SIM_NAXES * sizeof(double)));
  fail |= !(w->tip = malloc(nn * 3 * sizeof(double)));
  for (int k = 0; k < 3; k++) fail |= !(w->d[k] = malloc(nn * SIM_NAXES * sizeof(double)));
  if (fail) return dyn_err_set(err, DYN_ENOMEM, "feed planning: out of memory for a %d-node path table", w->n);
  return DYN_OK;
}

/* Raw finite-difference derivatives of column c of an (n+1) x stride array
 * at node i (one-sided or copied at the ends). */
static void raw_derivs(const double *a, int stride, int c, int n, int i, double h, double out[3]) {
#define A(j) a[(size_t)(j) * stride + c]
  if (i == 0)
    out[0] = (-3 * A(0) + 4 * A(1) - A(2)) / (2 * h);
  else if (i == n)
    out[0] = (3 * A(n) - 4 * A(n - 1) + A(n - 2)) / (2 * h);
  else
    out[0] = (A(i + 1) - A(i - 1)) / (2 * h);
  int j = i < 1 ? 1 : (i > n - 1 ? n - 1 : i);
  out[1] = (A(j + 1) - 2 * A(j) + A(j - 1)) / (h * h);
  j = i < 2 ? 2 : (i > n - 2 ? n - 2 : i);
  out[2] = (A(j + 2) - 2 * A(j + 1) + 2 * A(j - 1) - A(j - 2)) / (2 * h * h * h);
#undef A
}

/* In place: a[i s] = max(a[(i-1) s], a[i s], a[(i+1) s]), i = 0..n. */
static void nbr_max(double *a, int n, int stride) {
  double prev = a[0];
  for (int i = 0; i <= n; i++) {
    double cur = a[(size_t)i * stride], mx = dmax(prev, cur);
    if (i < n) mx = dmax(mx, a[(size_t)(i + 1) * stride]);
    prev = cur;
    a[(size_t)i * stride] = mx;
  }
}

/* |derivatives| of every axis, and |tip'|, each the max over the node and its
 * two neighbours so that the limits also cover the space between nodes. The
 * interior nodes take the central differences directly; the two nodes at
 * each end go through raw_derivs. */
static void derivatives(feed_ws *w) {
  int n = w->n;
  double h = w->h, h1 = 2 * h, h2 = h * h, h3 = 2 * h * h * h, r[3];
  for (int i = 0; i <= n; i++) {
    int edge = i < 2 || i > n - 2;
    const double *q = w->q + (size_t)i * SIM_NAXES;
    for (int ax = 0; ax < SIM_NAXES; ax++) {
      size_t k = (size_t)i * SIM_NAXES + ax;
      if (edge) {
        raw_derivs(w->q, SIM_NAXES, ax, n, i, h, r);
      } else {
        const int s = SIM_NAXES;
        r[0] = (q[ax + s] - q[ax - s]) / h1;
        r[1] = (q[ax + s] - 2 * q[ax] + q[ax - s]) / h2;
        r[2] = (q[ax + 2 * s] - 2 * q[ax + s] + 2 * q[ax - s] - q[ax - 2 * s]) / h3;
      }
      for (int d = 0; d < 3; d++) w->d[d][k] = fabs(r[d]);
    }
    double t[3];
    for (int c = 0; c < 3; c++) {
      if (i == 0 || i == n) {
        raw_derivs(w->tip, 3, c, n, i, h, r);
        t[c] = r[0];
      } else {
        t[c] = (w->tip[3 * (size_t)(i + 1) + c] - w->tip[3 * (size_t)(i - 1) + c]) / h1;
      }
    }
    w->speed[i] = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
  }
  for (int d = 0; d < 3; d++)
    for (int ax = 0; ax < SIM_NAXES; ax++) nbr_max(w->d[d] + ax, n, SIM_NAXES);
  nbr_max(w->speed, n, 1);
}

/* The table nodes: CL and IK with continuity (q and tip). */
static int table_scan(feed_ws *w, dyn_err *err) {
  for (int i = 0; i <= w->n; i++) {
    double u = i == w->n ? w->path->u1 : w->path->u0 + i * w->h;
    sim_vec3 tip;
    double *q = w->q + (size_t)i * SIM_NAXES;
    int rc = feed_point(w, u, i ? q - SIM_NAXES : NULL, q, &tip, NULL, err);
    if (rc) return rc;
    w->tip[3 * (size_t)i] = tip.x;
    w->tip[3 * (size_t)i + 1] = tip.y;
    w->tip[3 * (size_t)i + 2] = tip.z;
  }
  return DYN_OK;
}

int feed_table_build(feed_ws *w, dyn_err *err) {
  double length = 0;
  int rc = table_size(w, &length, err);
  if (rc) return rc;
  rc = alloc_nodes(w, err);
  if (rc) return rc;
  double u0 = w->path->u0, u1 = w->path->u1;
  w->h = (u1 - u0) / w->n;
  w->tiny = 1e-12 * length / (u1 - u0);
  rc = table_scan(w, err);
  if (rc) return rc;
  derivatives(w);
  return DYN_OK;
}

/* Speed limit at node i: the feed, and per axis vmax on q' v, a share of
 * amax on q'' v^2 and a share of jmax on q''' v^3. */
static double speed_limit(const feed_ws *w, int i) {
  double v = w->feed / dmax(w->speed[i], w->tiny);
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &w->m->axis[ax];
    size_t k = (size_t)i * SIM_NAXES + ax;
    double d1 = dmax(w->d[0][k], w->tiny), d2 = w->d[1][k], d3 = w->d[2][k];
    v = dmin(v, FEED_MARGIN_V * a->vmax / d1);
    if (d2 > 0) v = dmin(v, sqrt(FEED_SHARE_A * FEED_MARGIN_AJ * a->amax / d2));
    /* the cube root (the costly one) only where it can bind: with x 1e-9
     * above v^3, cbrt(x) (within an ulp) is above v and the min is v */
    double x = d3 > 0 ? FEED_SHARE_J * FEED_MARGIN_AJ * a->jmax / d3 : DBL_MAX;
    if (d3 > 0 && x < v * v * v * (1 + 1e-9)) v = dmin(v, cbrt(x));
  }
  return v;
}

/* Path acceleration limit at node i for speed v: the rest of amax after the
 * curvature term, and the cross term 3 q'' v a within its jerk share. */
static double accel_limit(const feed_ws *w, int i, double v) {
  double acc = DBL_MAX;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &w->m->axis[ax];
    size_t k = (size_t)i * SIM_NAXES + ax;
    double d1 = dmax(w->d[0][k], w->tiny), d2 = w->d[1][k];
    acc = dmin(acc, (FEED_MARGIN_AJ * a->amax - d2 * v * v) / d1);
    if (d2 > 0 && v > 0) acc = dmin(acc, FEED_SHARE_JC * FEED_MARGIN_AJ * a->jmax / (3 * d2 * v));
  }
  return acc;
}

/* Path jerk limit at node i: what jmax leaves after q''' v^3 and 3 q'' v a. */
static double jerk_limit(const feed_ws *w, int i, double v, double acc) {
  double jrk = DBL_MAX;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &w->m->axis[ax];
    size_t k = (size_t)i * SIM_NAXES + ax;
    double d1 = dmax(w->d[0][k], w->tiny), d2 = w->d[1][k], d3 = w->d[2][k];
    jrk = dmin(jrk, (FEED_MARGIN_AJ * a->jmax - d3 * v * v * v - 3 * d2 * v * acc) / d1);
  }
  return jrk;
}

void feed_table_limits(feed_ws *w) {
  for (int i = 0; i <= w->n; i++) {
    w->vlim[i] = speed_limit(w, i);
    w->alim[i] = accel_limit(w, i, w->vlim[i]);
    w->jlim[i] = jerk_limit(w, i, w->vlim[i], w->alim[i]);
    w->vscale[i] = 1.0;
    w->ascale[i] = 1.0;
  }
}

void feed_ws_free(feed_ws *w) {
  double **all[] = {&w->q,  &w->tip, &w->d[0], &w->d[1], &w->d[2], &w->speed, &w->vlim, &w->alim,
                    &w->jlim, &w->vscale, &w->ascale, &w->vl, &w->al, &w->v, &w->scr1, &w->scr2,
                    &w->s_trap, &w->u_out, &w->q_out, &w->s_end, &w->g, &w->blend, &w->ev_s, &w->tg};
  for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
    free(*all[i]);
    *all[i] = NULL;
  }
  free(w->ev_kind);
  w->ev_kind = NULL;
}
