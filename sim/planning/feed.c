/* Jerk-limited feed planning (docs/feed-planning.md): plan on a table of the
 * path, sample, smooth, then verify every axis' discrete velocity,
 * acceleration and jerk and re-plan locally where a limit is exceeded. */
#include <math.h>
#include <string.h>

#include "feed_impl.h"

static int check_limits(const sim_machine *m, double feed, double dt, dyn_err *err);

static int check_args(const sim_machine *m, const sim_path *path, double feed, double dt, const sim_traj *out,
                      dyn_err *err) {
  if (!m || !path || !path->eval || !out)
    return dyn_err_set(err, DYN_EINVAL, "feed planning: machine, path, path evaluator and output are required");
  if (!(path->u1 > path->u0) || !isfinite(path->u0) || !isfinite(path->u1))
    return dyn_err_set(err, DYN_EINVAL, "feed planning: path parameter range %g .. %g is empty", path->u0, path->u1);
  return check_limits(m, feed, dt, err);
}

/* The feed, the cycle and every axis' limits. */
static int check_limits(const sim_machine *m, double feed, double dt, dyn_err *err) {
  if (!(feed > 0) || !isfinite(feed))
    return dyn_err_set(err, DYN_EINVAL, "feed planning: feed %g mm/min must be positive", feed * 6e4);
  if (!(dt > 0) || !isfinite(dt))
    return dyn_err_set(err, DYN_EINVAL, "feed planning: interpolation cycle %g ms must be positive", dt * 1e3);
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &m->axis[ax];
    if (!(a->vmax > 0) || !(a->amax > 0) || !(a->jmax > 0) || !isfinite(a->vmax) || !isfinite(a->amax) ||
        !isfinite(a->jmax))
      return dyn_err_set(err, DYN_EINVAL, "feed planning: axis %s: vmax %g, amax %g, jmax %g (SI) must be positive",
                         sim_axis_names[ax], a->vmax, a->amax, a->jmax);
  }
  return DYN_OK;
}

/* Axis positions of every smoothed sample, continuing the branch. A re-plan
 * starts at the first sample whose u changed (ik_from): the ones before it
 * have the same u and predecessors, hence bitwise the same positions. */
static int samples_ik(feed_ws *w, dyn_err *err) {
  if (w->blk) return feed_blocks_samples(w, err);
  for (int k = w->ik_from; k < w->n_out; k++) {
    double *q = w->q_out + (size_t)k * SIM_NAXES;
    int rc = feed_point(w, w->u_out[k], k ? q - SIM_NAXES : NULL, q, NULL, NULL, err);
    if (rc) return rc;
  }
  return DYN_OK;
}

/* Sample k with rest before the first and after the last sample. */
static double qs(const feed_ws *w, int k, int ax) {
  k = k < 0 ? 0 : (k >= w->n_out ? w->n_out - 1 : k);
  return w->q_out[(size_t)k * SIM_NAXES + ax];
}

typedef struct violation {
  int count;    /* samples x axes x kinds over a limit */
  double ratio; /* worst |value| / limit */
  int axis, kind, k;
  double value, limit;
} violation;

/* Lowers the speed and acceleration factors (scr1, scr2) on the nodes whose
 * limits shaped sample k: the samples k-3..k, widened by twice the filter
 * reach (the window itself and the erosion). */
static void mark(feed_ws *w, int k, int kind, double r) {
  static const double pw_v[3] = {1.0, 0.5, 1.0 / 3.0};
  double f = FEED_REPLAN_MARGIN * r, fv = pow(f, pw_v[kind]), fa = kind == 0 ? 1.0 : f;
  int k0 = k - 3 < 0 ? 0 : k - 3, k1 = k >= w->n_out ? w->n_out - 1 : k;
  double lo = w->u_out[k0] - 2 * w->reach - w->path->u0, hi = w->u_out[k1] + 2 * w->reach - w->path->u0;
  int i0 = (int)floor(lo / w->h), i1 = (int)ceil(hi / w->h);
  i0 = i0 < 0 ? 0 : i0;
  i1 = i1 > w->n ? w->n : i1;
  for (int i = i0; i <= i1; i++) {
    w->scr1[i] = fmin(w->scr1[i], fv);
    w->scr2[i] = fmin(w->scr2[i], fa);
  }
}

/* The limits of axis ax at sample k: vmax, amax, jmax; where the backward
 * differences span a block transition, the velocity jump the overload
 * factor allows (acceleration amax MD32310, jerk jmax + 2 amax (MD32310 - 1)
 * / dt); under BRISK no jerk limit. */
static void feed_sample_limits(const feed_ws *w, int k, int ax, double lim[3]) {
  const sim_axis *a = &w->m->axis[ax];
  lim[0] = a->vmax;
  lim[1] = a->amax;
  lim[2] = a->jmax;
  if (!w->blk) return;
  if (!w->soft) lim[2] = INFINITY;
  int ev = feed_blocks_events_in(w, k);
  if (ev & FEED_EV_KINK) {
    lim[1] = a->amax * a->accel_ovl;
    lim[2] += 2 * a->amax * (a->accel_ovl - 1) / w->dt;
  }
  if ((ev & FEED_EV_CURV) && w->soft) lim[2] += a->trans_jerk > 0 ? a->trans_jerk : a->jmax;
}

/* The exact check of sample k, axis ax (values as backward differences
 * over dt): counts and marks every limit exceeded. */
static void check_sample(feed_ws *w, int k, int ax, violation *vi) {
  double dt = w->dt;
  double q0 = qs(w, k, ax), q1 = qs(w, k - 1, ax), q2 = qs(w, k - 2, ax), q3 = qs(w, k - 3, ax);
  double val[3] = {(q0 - q1) / dt, (q0 - 2 * q1 + q2) / (dt * dt), (q0 - 3 * q1 + 3 * q2 - q3) / (dt * dt * dt)};
  double lim[3];
  feed_sample_limits(w, k, ax, lim);
  for (int kind = 0; kind < 3; kind++) {
    if (!(fabs(val[kind]) > lim[kind])) continue;
    double ratio = fabs(val[kind]) / lim[kind];
    vi->count++;
    if (ratio > vi->ratio) *vi = (violation){vi->count, ratio, ax, kind, k, val[kind], lim[kind]};
    mark(w, k, kind, 1.0 / ratio);
  }
}

/* Checks the backward differences of every axis at every sample (and three
 * rest samples after the end); marks the nodes to slow down. Most samples
 * are far inside the limits: a screen on the undivided differences against
 * the limits times dt^p, less 1e-9 relative (far more than the rounding of
 * either form), passes them; the rest get the exact check (check_sample),
 * so the decisions and values are those of the exact test alone. */
static void verify(feed_ws *w, violation *vi) {
  memset(vi, 0, sizeof *vi);
  for (int i = 0; i <= w->n; i++) w->scr1[i] = w->scr2[i] = 1.0;
  double dt = w->dt, sv[SIM_NAXES], sa[SIM_NAXES], sj[SIM_NAXES];
  const double screen = 1 - 1e-9;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &w->m->axis[ax];
    sv[ax] = screen * a->vmax * dt;
    sa[ax] = screen * a->amax * dt * dt;
    sj[ax] = screen * a->jmax * dt * dt * dt;
  }
  /* the samples whose differences reach the rest before or after: exact test */
  for (int k = 1; k < w->n_out + 3; k++) {
    if (k == 3 && w->n_out > 3) k = w->n_out;
    for (int ax = 0; ax < SIM_NAXES; ax++) check_sample(w, k, ax, vi);
  }
  for (int k = 3; k < w->n_out; k++) {
    const double *q = w->q_out + (size_t)k * SIM_NAXES;
    int bad = 0;
    for (int ax = 0; ax < SIM_NAXES; ax++) {
      double q0 = q[ax], q1 = q[ax - SIM_NAXES], q2 = q[ax - 2 * SIM_NAXES], q3 = q[ax - 3 * SIM_NAXES];
      /* not short-circuited (one branch per sample); NaN fails the screen */
      bad |= !(fabs(q0 - q1) <= sv[ax]) | !(fabs(q0 - 2 * q1 + q2) <= sa[ax]) |
             !(fabs(q0 - 3 * q1 + 3 * q2 - q3) <= sj[ax]);
    }
    if (bad)
      for (int ax = 0; ax < SIM_NAXES; ax++) check_sample(w, k, ax, vi);
  }
}

static void apply_marks(feed_ws *w) {
  for (int i = 0; i <= w->n; i++) {
    w->vscale[i] *= w->scr1[i];
    w->ascale[i] *= w->scr2[i];
  }
}

static int limits_error(const feed_ws *w, const violation *vi, dyn_err *err) {
  static const char *kinds[3] = {"velocity", "acceleration", "jerk"};
  static const char *units_lin[3] = {"m/s", "m/s^2", "m/s^3"}, *units_rot[3] = {"rad/s", "rad/s^2", "rad/s^3"};
  const char *unit = sim_axis_is_rotary(vi->axis) ? units_rot[vi->kind] : units_lin[vi->kind];
  int k = vi->k >= w->n_out ? w->n_out - 1 : vi->k;
  return dyn_err_set(err, DYN_ESOLVER,
                     "feed planning: axis %s %s %.6g %s exceeds its limit %g %s at u = %.9g (t = %.4f s) after %d "
                     "re-plans (%d samples over a limit)",
                     sim_axis_names[vi->axis], kinds[vi->kind], vi->value, unit, vi->limit, unit, w->u_out[k],
                     vi->k * w->dt, FEED_REPLAN_MAX, vi->count);
}

static int plan(feed_ws *w, dyn_err *err) {
  int rc;
  if (w->blk) {
    rc = feed_blocks_table(w, err);
    if (rc) return rc;
    feed_profile_window_grid(w);
  } else {
    rc = feed_table_build(w, err);
    if (rc) return rc;
    feed_table_limits(w);
    feed_profile_window(w);
  }
  for (int it = 0;; it++) {
    feed_profile_nodes(w);
    rc = feed_profile_sample(w, err);
    if (!rc) rc = samples_ik(w, err);
    if (rc) return rc;
    violation vi;
    verify(w, &vi);
    if (vi.count == 0) return DYN_OK;
    if (it == FEED_REPLAN_MAX) return limits_error(w, &vi, err);
    apply_marks(w);
  }
}

/* Plans w and hands its samples to out. */
static int plan_out(feed_ws *w, sim_traj *out, dyn_err *err) {
  int rc = plan(w, err);
  if (!rc && w->blk) feed_blocks_path_u(w);
  if (!rc) {
    /* the samples become the output as they are (no copy) */
    out->n = w->n_out;
    out->dt = w->dt;
    out->u = w->u_out;
    out->q = w->q_out;
    w->u_out = w->q_out = NULL;
  }
  feed_ws_free(w);
  return rc;
}

int sim_feed_plan(const sim_machine *m, const sim_path *path, double feed, double dt, sim_traj *out,
                  dyn_err *err) {
  if (out) memset(out, 0, sizeof *out);
  int rc = check_args(m, path, feed, dt, out, err);
  if (rc) return rc;
  feed_ws w;
  memset(&w, 0, sizeof w);
  w.m = m;
  w.path = path;
  w.feed = feed;
  w.dt = dt;
  sim_kin_prepare(&m->kin, &w.kin);
  return plan_out(&w, out, err);
}

/* Plans the blocks up to the exact stop at the end of block k and the rest
 * (which may stop again), and joins the two motions at the stop. */
static int plan_split(const sim_machine *m, const sim_blocks *b, int k, double feed, int soft, double dt,
                      sim_traj *out, dyn_err *err) {
  sim_blocks first = *b, rest = *b;
  first.n = k + 1;
  rest.b = b->b + k;
  rest.n = b->n - k;
  sim_traj t1, t2;
  int rc = sim_feed_plan_blocks(m, &first, feed, soft, dt, &t1, err);
  if (rc) return rc;
  rc = sim_feed_plan_blocks(m, &rest, feed, soft, dt, &t2, err);
  if (!rc) rc = sim_traj_alloc(out, t1.n + t2.n - 1, dt, err);
  if (!rc) {
    memcpy(out->u, t1.u, (size_t)t1.n * sizeof *out->u);
    memcpy(out->u + t1.n, t2.u + 1, (size_t)(t2.n - 1) * sizeof *out->u);
    memcpy(out->q, t1.q, (size_t)t1.n * SIM_NAXES * sizeof *out->q);
    memcpy(out->q + (size_t)t1.n * SIM_NAXES, t2.q + SIM_NAXES, (size_t)(t2.n - 1) * SIM_NAXES * sizeof *out->q);
  }
  sim_traj_free(&t1);
  sim_traj_free(&t2);
  return rc;
}

int sim_feed_plan_blocks(const sim_machine *m, const sim_blocks *b, double feed, int soft, double dt,
                         sim_traj *out, dyn_err *err) {
  if (out) memset(out, 0, sizeof *out);
  if (!m || !b || !b->b || !out)
    return dyn_err_set(err, DYN_EINVAL, "feed planning: machine, blocks and output are required");
  int rc = check_limits(m, feed, dt, err);
  if (rc) return rc;
  for (int ax = 0; ax < SIM_NAXES; ax++)
    if (!(m->axis[ax].accel_ovl >= 1) || !isfinite(m->axis[ax].accel_ovl))
      return dyn_err_set(err, DYN_EINVAL, "feed planning: axis %s: accel_ovl_factor %g must be at least 1",
                         sim_axis_names[ax], m->axis[ax].accel_ovl);
  if (m->ctl.lookahead_blocks < 1)
    return dyn_err_set(err, DYN_EINVAL, "feed planning: controller.lookahead_blocks %d must be at least 1",
                       m->ctl.lookahead_blocks);
  /* exact stops split the blocks into motions from rest to rest */
  for (int k = 1; k + 1 < b->n; k++)
    if (feed_blocks_exact_stop(m, b, k)) return plan_split(m, b, k, feed, soft, dt, out, err);
  feed_ws w;
  memset(&w, 0, sizeof w);
  w.m = m;
  w.blk = b; /* w.path: the blocks' chord range, set with their table */
  sim_kin_prepare(&m->kin, &w.kin);
  w.soft = soft;
  w.feed = feed;
  w.dt = dt;
  return plan_out(&w, out, err);
}
