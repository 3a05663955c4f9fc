/* Feed planner, part 2: the speed profile along the table, its sampling and
 * the moving-average smoothing (docs/feed-planning.md). */
#include <float.h>
#include <math.h>
#include <stdlib.h>

#include "feed_impl.h"

#define SMOOTH_BLOCK 8

/* Sliding minimum over [i - r, i + r] (clipped to the array), in place, in
 * O(n) by van Herk / Gil-Werman: block-wise prefix and suffix minima. */
static void erode(double *a, int len, int r, double *pre, double *suf) {
  if (r <= 0) return;
  int blk = 2 * r + 1;
  for (int i = 0, b = 0; i < len; i++, b = b + 1 == blk ? 0 : b + 1) pre[i] = b == 0 ? a[i] : dmin(pre[i - 1], a[i]);
  int last = len - 1 - (len - 1) % blk; /* first index of the last block */
  for (int i = len - 1; i >= 0; i--) {
    suf[i] = (i == len - 1 || i + 1 == last) ? a[i] : dmin(suf[i + 1], a[i]);
    if (i + 1 == last) last -= blk;
  }
  for (int i = 0; i < len; i++) {
    int lo = i - r < 0 ? 0 : i - r, hi = i + r > len - 1 ? len - 1 : i + r;
    a[i] = dmin(suf[lo], pre[hi]);
  }
}

/* Acceleration-limited profile from rest to rest under vl: on each interval
 * v_{i+1}^2 <= v_i^2 + 2 a h with a the smaller limit of its two nodes. */
static void forward_backward(const double *vl, const double *al, int n, double h, double *v) {
  v[0] = 0;
  for (int i = 0; i < n; i++) v[i + 1] = dmin(vl[i + 1], sqrt(v[i] * v[i] + 2 * dmin(al[i], al[i + 1]) * h));
  v[n] = 0;
  for (int i = n - 1; i >= 0; i--) v[i] = dmin(v[i], sqrt(v[i + 1] * v[i + 1] + 2 * dmin(al[i], al[i + 1]) * h));
}

static int axis_moves(const feed_ws *w, int ax) {
  double mx = 0;
  for (int i = 0; i <= w->n; i++) mx = dmax(mx, w->d[0][(size_t)i * SIM_NAXES + ax]);
  return mx * (w->path->u1 - w->path->u0) > 1e-9;
}

void feed_profile_window(feed_ws *w) {
  int n = w->n;
  forward_backward(w->vlim, w->alim, n, w->h, w->v);
  double v_peak = 0, j_min = DBL_MAX, t_a = DBL_MAX;
  for (int i = 0; i <= n; i++) {
    v_peak = dmax(v_peak, w->v[i]);
    j_min = dmin(j_min, w->jlim[i]);
  }
  for (int ax = 0; ax < SIM_NAXES; ax++)
    if (axis_moves(w, ax)) t_a = fmin(t_a, w->m->axis[ax].amax / w->m->axis[ax].jmax);
  /* A window a/j uses the full acceleration; sqrt(v/j) is the time-optimal
   * one when the speed change v is too small to reach it. */
  double t = fmin(t_a, sqrt(v_peak / j_min));
  w->mf = (int)fmax(1.0, round(t / w->dt));
  t = w->mf * w->dt;
  for (int i = 0; i <= n; i++) w->alim[i] = dmin(w->alim[i], w->jlim[i] * t);
  w->reach = (w->mf + 3) * w->dt * v_peak;
  double r = ceil(w->reach / w->h);
  w->r_erode = r > n ? n : (int)r;
}

/* The motion time of the node profile under limits vl, al eroded by r nodes
 * (into w->vl, w->al, w->v), plus the window's own delay. */
static double candidate_time(feed_ws *w, int mf) {
  int len = w->n + 1;
  double t = mf * w->dt, share = FEED_BLOCK_JSHARE;
  for (int i = 0; i < len; i++) {
    w->vl[i] = w->vlim[i];
    w->al[i] = w->soft ? dmin(w->alim[i], share * w->jlim[i] * t) : w->alim[i];
  }
  double r = ceil((mf + 3) * w->dt * w->vcap / w->h);
  int re = r > w->n ? w->n : (int)r;
  erode(w->vl, len, re, w->scr1, w->scr2);
  erode(w->al, len, re, w->scr1, w->scr2);
  forward_backward(w->vl, w->al, w->n, w->h, w->v);
  double total = 0;
  for (int i = 0; i < w->n; i++) total += 2 * w->h / (w->v[i] + w->v[i + 1]);
  return total + (mf - 1) * w->dt;
}

void feed_profile_window_grid(feed_ws *w) {
  int best = 1, mf_max = (int)ceil(FEED_WINDOW_MAX_S / w->dt);
  double best_t = candidate_time(w, 1);
  for (int mf = 2; w->soft && mf <= mf_max; mf = (int)ceil(mf * FEED_WINDOW_GROWTH)) {
    double t = candidate_time(w, mf);
    if (t < best_t) best_t = t, best = mf;
  }
  w->mf = best;
  double t = best * w->dt;
  if (w->soft)
    for (int i = 0; i <= w->n; i++) w->alim[i] = dmin(w->alim[i], FEED_BLOCK_JSHARE * w->jlim[i] * t);
  w->reach = (best + 3) * w->dt * w->vcap;
  double r = ceil(w->reach / w->h);
  w->r_erode = r > w->n ? w->n : (int)r;
}

void feed_profile_nodes(feed_ws *w) {
  int len = w->n + 1;
  for (int i = 0; i < len; i++) {
    w->vl[i] = w->vlim[i] * w->vscale[i];
    w->al[i] = w->alim[i] * w->ascale[i];
  }
  erode(w->vl, len, w->r_erode, w->scr1, w->scr2);
  erode(w->al, len, w->r_erode, w->scr1, w->scr2);
  forward_backward(w->vl, w->al, w->n, w->h, w->v);
}

/* Grows *p to at least need samples of width doubles, with room for the
 * few more samples a re-plan usually adds (no second allocation and copy). */
static int reserve(double **p, int *cap, size_t need, size_t width, dyn_err *err) {
  if (need <= (size_t)*cap) return DYN_OK;
  need += need / 32 + 64;
  double *np = realloc(*p, need * width * sizeof(double));
  if (!np) return dyn_err_set(err, DYN_ENOMEM, "feed planning: out of memory for %zu samples", need);
  *p = np;
  *cap = (int)need;
  return DYN_OK;
}

/* Samples the node profile (constant acceleration on each interval) at
 * k dt until it is at rest at u1, as offsets from u0 (the value
 * (u0 + s) - u0 the smoothing needs), into d[0 .. count-1]. tn[i]: the time
 * at node i (feed_profile_sample). */
static void sample_trapezoid(const feed_ws *w, const double *tn, int count, double *d) {
  const double *v = w->v;
  double u0 = w->path->u0, h = w->h;
  int i = 0, n = w->n;
  for (int k = 0; k < count; k++) {
    double t = k * w->dt;
    while (i < n && t >= tn[i + 1]) i++;
    if (i >= n) {
      d[k] = w->path->u1 - u0;
      continue;
    }
    double tau = t - tn[i], acc = (v[i + 1] * v[i + 1] - v[i] * v[i]) / (2 * h);
    double s = i * h + v[i] * tau + 0.5 * acc * tau * tau;
    s = dmin(dmax(s, i * h), (i + 1) * h);
    d[k] = (u0 + s) - u0;
  }
  d[count - 1] = w->path->u1 - u0;
}

/* Moving average of mf trapezoid samples (at rest before and after): keeps
 * rest at both ends and the end position, bounds the jerk by the
 * acceleration change over the window divided by its length. The rest
 * samples are stored around the profile (s_trap), so the sum runs without
 * branches, in the same order. Also finds the first sample that differs from
 * the previous plan's u_out (ik_from): a re-plan keeps the axis positions
 * of the samples before it. */
static void smooth(feed_ws *w, int n_prev) {
  double u0 = w->path->u0, u1 = w->path->u1;
  int mf = w->mf, n_out = w->n_out, from = -1;
  const double *d = w->s_trap + (mf - 1);
  double sums[SMOOTH_BLOCK];
  for (int k = 0; k < n_out; k++) {
    /* the window sums of SMOOTH_BLOCK samples at once, each in its own
     * order l = 0..mf-1 (the same bits as one at a time) */
    int j = k % SMOOTH_BLOCK;
    if (j == 0) {
      int nb = n_out - k < SMOOTH_BLOCK ? n_out - k : SMOOTH_BLOCK;
      for (int b = 0; b < SMOOTH_BLOCK; b++) sums[b] = 0;
      for (int l = 0; l < mf; l++) {
        const double *dl = d + k - l;
        for (int b = 0; b < nb; b++) sums[b] += dl[b];
      }
    }
    double u = u0 + sums[j] / mf;
    if (k > 0 && u < w->u_out[k - 1]) u = w->u_out[k - 1];
    u = dmin(u, u1);
    if (k == 0) u = u0;
    if (k == n_out - 1) u = u1;
    if (from < 0 && !(k < n_prev && u == w->u_out[k])) from = k;
    w->u_out[k] = u;
  }
  w->ik_from = from < 0 ? n_out : from;
}

int feed_profile_sample(feed_ws *w, dyn_err *err) {
  /* node times (the same sums the sampling compares with), in scr1: free
   * between the erosion and the verification */
  double *tn = w->scr1, total = 0;
  tn[0] = 0;
  for (int i = 0; i < w->n; i++) tn[i + 1] = total += 2 * w->h / (w->v[i] + w->v[i + 1]);
  double k = ceil(total / w->dt);
  if (!(k + w->mf < FEED_SAMPLES_MAX))
    return dyn_err_set(err, DYN_ERANGE,
                       "feed planning: the motion would last %.6g s, more than %d samples of %g ms", total,
                       FEED_SAMPLES_MAX, w->dt * 1e3);
  int n_prev = w->n_out, pad = w->mf - 1;
  w->n_trap = (int)k + 1;
  w->n_out = w->n_trap + w->mf - 1;
  int rc = reserve(&w->s_trap, &w->cap_trap, (size_t)w->n_trap + 2 * (size_t)pad, 1, err);
  if (!rc && w->n_out > w->cap_out) {
    int cap_u = w->cap_out, cap_q = w->cap_out;
    rc = reserve(&w->u_out, &cap_u, (size_t)w->n_out, 1, err);
    if (!rc) rc = reserve(&w->q_out, &cap_q, (size_t)w->n_out, SIM_NAXES, err);
    if (!rc) w->cap_out = cap_u;
  }
  if (rc) return rc;
  double *d = w->s_trap, rest1 = w->path->u1 - w->path->u0;
  for (int i = 0; i < pad; i++) d[i] = 0.0;
  sample_trapezoid(w, tn, w->n_trap, d + pad);
  for (int i = 0; i < pad; i++) d[pad + w->n_trap + i] = rest1;
  smooth(w, n_prev);
  return DYN_OK;
}
