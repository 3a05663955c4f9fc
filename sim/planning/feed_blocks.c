/* Continuous-path control over G1 blocks (docs/feed-planning.md, "Part-program
 * blocks"): the node table of a block sequence and its limit curves, as the
 * 840D's look-ahead sets them under G64 / G642:
 *   inside block k the axes move on a straight line, q = q_{k-1} + s g_k with
 *   g_k = (q_k - q_{k-1}) / L_k per unit of tool-tip chord s: the path speed
 *   is bounded by the programmed feed and vmax_i / |g_ki|, the path
 *   acceleration by amax_i / |g_ki|, under SOFT the path jerk by jmax_i / |g_ki|;
 *   at a transition passed as a kink the axis velocities jump by
 *   (g_{k+1,i} - g_{k,i}) v: the path speed there lets every jump stay within
 *   amax_i (MD32310 - 1) ipo_cycle;
 *   under G642 a transition that the kink rule would slow down is rounded:
 *   a parabolic blend over [s_k - d, s_k + d] within CTOL (tool tip) and OTOL
 *   (tool axis), at most half of either block; the axes then see the
 *   curvature (g_{k+1} - g_k) / 2d, and under SOFT the acceleration steps at
 *   the blend's ends within MD32432 x ipo_cycle;
 *   the look-ahead sees controller.lookahead_blocks blocks: the speed allows a
 *   stop at the end of the last block it sees;
 *   a block lasts at least one interpolation cycle (speed <= L_k / ipo_cycle).
 * Under TRAORI the axes move on the inverse kinematics of the tool tip's line
 * and the orientation's great circle instead: the same rules with the axes'
 * tangents and curvature from feed_traori.c (g_at, g_max, g_curv).
 * Every bound is non-decreasing in every axis limit, so is the plan. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "feed_impl.h"

#define G(k) (w->g + (size_t)(k) * SIM_NAXES)

static double trans_jerk(const sim_axis *a) { return a->trans_jerk > 0 ? a->trans_jerk : a->jmax; }

/* Chord lengths, axis directions g and programmed speeds of the blocks. */
static int block_geometry(feed_ws *w, double *rate, dyn_err *err) {
  const sim_block *b = w->blk->b;
  w->s_end[0] = 0;
  w->vcap = 0;
  for (int k = 1; k < w->blk->n; k++) {
    double len = sim_v3_norm(sim_v3_sub(b[k].cl.tip, b[k - 1].cl.tip));
    if (!(len > 1e-9) || !isfinite(len))
      return dyn_err_set(err, DYN_EINVAL,
                         "feed planning: block %d: the tool tip moves %.3g mm (blocks that only turn the tool are "
                         "not planned; at least 1e-6 mm)",
                         k, len * 1e3);
    w->s_end[k] = w->s_end[k - 1] + len;
    for (int ax = 0; ax < SIM_NAXES; ax++) G(k)[ax] = (b[k].q[ax] - b[k - 1].q[ax]) / len;
    rate[k] = b[k].feed > 0 ? b[k].feed : w->feed;
    w->vcap = dmax(w->vcap, rate[k]);
  }
  return w->blk->opts.interp != SIM_BLOCKS_AXES ? feed_traori_blocks(w, err) : DYN_OK;
}

/* dq/ds of axis ax at the start (end 0) or end (end 1) of block k; the
 * largest |dq/ds| and |d2q/ds2| in it: the line's g, and no curvature, for
 * machine-axis blocks. */
static double g_at(const feed_ws *w, int k, int end, int ax) {
  return w->tg ? feed_tg(w, k, end ? FEED_TG_END : FEED_TG_START)[ax] : G(k)[ax];
}
static double g_max(const feed_ws *w, int k, int ax) { return w->tg ? feed_tg(w, k, FEED_TG_MAX)[ax] : fabs(G(k)[ax]); }
static double g_curv(const feed_ws *w, int k, int ax) { return w->tg ? feed_tg(w, k, FEED_TG_CURV)[ax] : 0.0; }

/* Speed, acceleration and jerk limit of block k along s; the speed also
 * lets the interpolator spend at least one cycle in the block. Where the
 * axes move on a curve (TRAORI), amax keeps what the curvature term q'' v^2
 * needs at the block's programmed speed (at most FEED_SHARE_A of it, the
 * speed then bounded so that q'' v^2 stays within that share); under SOFT
 * the path acceleration keeps the cross term 3 q'' v a within a share of
 * jmax, and the jerk keeps the whole of it (the axes' curvature inside a
 * block is small: what the sum takes beyond jmax, the verification finds
 * and the re-plan removes). Every bound is non-decreasing in the limits. */
static void block_limits(const feed_ws *w, int k, double rate, double lim[3]) {
  lim[0] = dmin(rate, (w->s_end[k] - w->s_end[k - 1]) / w->dt);
  lim[1] = lim[2] = DBL_MAX;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &w->m->axis[ax];
    double d = g_max(w, k, ax), curv = g_curv(w, k, ax), amax = FEED_MARGIN_AJ * a->amax;
    if (!(d > 0)) continue;
    double ra = dmin(FEED_SHARE_A * amax, curv * rate * rate); /* the curvature's share of amax */
    lim[0] = dmin(lim[0], FEED_MARGIN_V * a->vmax / d);
    lim[1] = dmin(lim[1], (amax - ra) / d);
    if (w->soft) lim[2] = dmin(lim[2], FEED_MARGIN_AJ * a->jmax / d);
    if (!(curv > 0)) continue;
    lim[0] = dmin(lim[0], sqrt(ra / curv));
    if (w->soft) lim[1] = dmin(lim[1], FEED_SHARE_JC * FEED_MARGIN_AJ * a->jmax / (3 * curv * w->vcap));
  }
}

/* Path speed at a kink after block k: every axis' velocity jump within amax (accel_ovl - 1) ipo_cycle. */
static double kink_speed(const feed_ws *w, int k) {
  double v = DBL_MAX;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &w->m->axis[ax];
    double jump = fabs(g_at(w, k + 1, 0, ax) - g_at(w, k, 1, ax));
    if (jump > 0) v = dmin(v, FEED_MARGIN_AJ * a->amax * (a->accel_ovl - 1) * w->dt / jump);
  }
  return v;
}

/* Half-length of the G642 rounding after block k: tool-tip and tool-axis
 * deviation d |delta direction| / 4 of the parabolic blend within CTOL and
 * OTOL, at most half of either block. */
static double blend_length(const feed_ws *w, int k) {
  const sim_block *b = w->blk->b;
  double l0 = w->s_end[k] - w->s_end[k - 1], l1 = w->s_end[k + 1] - w->s_end[k], d = 0.5 * dmin(l0, l1);
  sim_vec3 t0 = sim_v3_scale(sim_v3_sub(b[k].cl.tip, b[k - 1].cl.tip), 1 / l0);
  sim_vec3 t1 = sim_v3_scale(sim_v3_sub(b[k + 1].cl.tip, b[k].cl.tip), 1 / l1);
  sim_vec3 o0 = sim_v3_scale(sim_v3_sub(b[k].cl.axis, b[k - 1].cl.axis), 1 / l0);
  sim_vec3 o1 = sim_v3_scale(sim_v3_sub(b[k + 1].cl.axis, b[k].cl.axis), 1 / l1);
  double dt = sim_v3_norm(sim_v3_sub(t1, t0)), dor = sim_v3_norm(sim_v3_sub(o1, o0));
  if (dt > 0) d = dmin(d, 4 * b[k].ctol / dt);
  if (dor > 0) d = dmin(d, 4 * b[k].otol / dor);
  return d;
}

/* Applies a limit to the nodes whose neighbourhood [s_i - h, s_i + h] meets [s0, s1]. */
static void apply_span(feed_ws *w, double *arr, double s0, double s1, double val) {
  int i0 = (int)ceil(s0 / w->h) - 1, i1 = (int)floor(s1 / w->h) + 1;
  i0 = i0 < 0 ? 0 : i0;
  i1 = i1 > w->n ? w->n : i1;
  for (int i = i0; i <= i1; i++) arr[i] = dmin(arr[i], val);
}

/* The limits inside the rounding after block k (half-length d): a share of
 * amax on the curvature term, the rest on the path acceleration; under SOFT
 * the cross term 3 q'' v a within a share of jmax (at the largest programmed
 * speed, so that the bound does not grow when a limit falls), and the
 * acceleration steps at both ends within MD32432 x ipo_cycle. */
static void blend_limits(feed_ws *w, int k, double d) {
  double s0 = w->s_end[k] - d, s1 = w->s_end[k] + d;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    const sim_axis *a = &w->m->axis[ax];
    double curv = fabs(g_at(w, k + 1, 0, ax) - g_at(w, k, 1, ax)) / (2 * d) +
                  dmax(g_curv(w, k, ax), g_curv(w, k + 1, ax));
    double gm = dmax(g_max(w, k, ax), g_max(w, k + 1, ax));
    if (gm > 0) apply_span(w, w->alim, s0, s1, (1 - FEED_SHARE_A) * FEED_MARGIN_AJ * a->amax / gm);
    if (w->soft && gm > 0) apply_span(w, w->jlim, s0, s1, (1 - FEED_SHARE_JC) * FEED_MARGIN_AJ * a->jmax / gm);
    if (!(curv > 0)) continue;
    apply_span(w, w->vlim, s0, s1, sqrt(FEED_SHARE_A * FEED_MARGIN_AJ * a->amax / curv));
    if (!w->soft) continue;
    apply_span(w, w->alim, s0, s1, FEED_SHARE_JC * FEED_MARGIN_AJ * a->jmax / (3 * curv * w->vcap));
    double v_end = sqrt(FEED_MARGIN_AJ * trans_jerk(a) * w->dt / curv);
    apply_span(w, w->vlim, s0, s0, v_end);
    apply_span(w, w->vlim, s1, s1, v_end);
  }
}

/* The look-ahead: from anywhere in block k a stop within the blocks k .. k + la - 1 (the
 * last one the control sees), at the smallest acceleration limit among them. */
static void lookahead(feed_ws *w, const double *alim_blk) {
  int nb = w->blk->n, la = w->m->ctl.lookahead_blocks;
  for (int k = 1; k < nb; k++) {
    int last = k + la - 1 >= nb - 1 ? nb - 1 : k + la - 1;
    if (last == nb - 1) continue; /* the end of the pass: the backward pass stops there */
    double a = DBL_MAX;
    for (int j = k; j <= last; j++) a = dmin(a, alim_blk[j]);
    int i0 = (int)floor(w->s_end[k - 1] / w->h), i1 = (int)ceil(w->s_end[k] / w->h);
    i1 = i1 > w->n ? w->n : i1;
    for (int i = i0; i <= i1; i++) {
      double dist = dmax(0.0, w->s_end[last] - i * w->h);
      w->vlim[i] = dmin(w->vlim[i], sqrt(2 * a * dist));
    }
  }
}

static void add_event(feed_ws *w, double s, int kind) {
  w->ev_s[w->n_ev] = s;
  w->ev_kind[w->n_ev++] = kind;
}

/* Every transition: a rounding where G642 asks for one and the kink would
 * slow the path below its programmed speed (the 840D inserts no rounding
 * where G64 passes without slowing down), else the kink rule. The choice
 * depends on the limits only through the kink's speed: a lower limit can
 * only turn a kink passed at the programmed speed into a rounding. */
static void transitions(feed_ws *w, const double *rate) {
  int nb = w->blk->n;
  for (int k = 1; k + 1 < nb; k++) {
    double vk = kink_speed(w, k), d = vk < dmin(rate[k], rate[k + 1]) ? w->blend[k] : 0;
    w->blend[k] = 0;
    if (d > 1e-3 * w->h) {
      w->blend[k] = d;
      blend_limits(w, k, d);
      add_event(w, w->s_end[k] - d, FEED_EV_CURV);
      add_event(w, w->s_end[k] + d, FEED_EV_CURV);
    } else {
      apply_span(w, w->vlim, w->s_end[k], w->s_end[k], vk);
      add_event(w, w->s_end[k], FEED_EV_KINK);
    }
  }
}

static void table_limits(feed_ws *w, const double *rate, double *ablk) {
  int nb = w->blk->n;
  for (int k = 1; k < nb; k++) {
    double lim[3];
    block_limits(w, k, rate[k], lim);
    ablk[k] = lim[1];
    apply_span(w, w->vlim, w->s_end[k - 1], w->s_end[k], lim[0]);
    apply_span(w, w->alim, w->s_end[k - 1], w->s_end[k], lim[1]);
    apply_span(w, w->jlim, w->s_end[k - 1], w->s_end[k], lim[2]);
  }
  transitions(w, rate);
  lookahead(w, ablk);
}

/* The rounding that fits each G642 transition (w->blend[k]; 0 for G64: the
 * kink rule then decides whether it is used, transitions) and the node
 * spacing: FEED_TABLE_DS, or finer so that a rounding spans at least four
 * intervals (from the geometry alone, never from the limits, so that the
 * discretisation does not change when a limit does). */
static double roundings_fit(feed_ws *w) {
  double h = FEED_TABLE_DS;
  for (int k = 1; k + 1 < w->blk->n; k++) {
    w->blend[k] = w->blk->b[k].ctol > 0 ? blend_length(w, k) : 0;
    if (w->blend[k] > 0) h = dmin(h, 0.5 * w->blend[k]);
  }
  return h;
}

static int alloc_table(feed_ws *w, dyn_err *err) {
  size_t nn = (size_t)w->n + 1;
  double **one[] = {&w->vlim, &w->alim, &w->jlim, &w->vscale, &w->ascale, &w->vl, &w->al, &w->v, &w->scr1, &w->scr2};
  int fail = 0;
  for (size_t i = 0; i < sizeof one / sizeof one[0]; i++) fail |= !(*one[i] = malloc(nn * sizeof(double)));
  if (fail) return dyn_err_set(err, DYN_ENOMEM, "feed planning: out of memory for a %d-node block table", w->n);
  for (size_t i = 0; i < nn; i++) {
    w->vlim[i] = w->alim[i] = w->jlim[i] = DBL_MAX;
    w->vscale[i] = w->ascale[i] = 1.0;
  }
  return DYN_OK;
}

static int alloc_blocks(feed_ws *w, dyn_err *err) {
  size_t nb = (size_t)w->blk->n;
  w->s_end = malloc(nb * sizeof *w->s_end);
  w->g = malloc(nb * SIM_NAXES * sizeof *w->g);
  w->blend = calloc(nb, sizeof *w->blend);
  w->ev_s = malloc(2 * nb * sizeof *w->ev_s);
  w->ev_kind = malloc(2 * nb * sizeof *w->ev_kind);
  if (!w->s_end || !w->g || !w->blend || !w->ev_s || !w->ev_kind)
    return dyn_err_set(err, DYN_ENOMEM, "feed planning: out of memory for %zu blocks", nb);
  return DYN_OK;
}

int feed_blocks_table(feed_ws *w, dyn_err *err) {
  int nb = w->blk->n;
  if (nb < 2) return dyn_err_set(err, DYN_EINVAL, "feed planning: a pass needs at least one block");
  double *rate = malloc((size_t)nb * 2 * sizeof *rate);
  int rc = rate ? alloc_blocks(w, err) : dyn_err_set(err, DYN_ENOMEM, "feed planning: out of memory for %d blocks", nb);
  if (!rc) rc = block_geometry(w, rate, err);
  if (!rc) {
    double len = w->s_end[nb - 1], n = fmin(fmax(ceil(len / roundings_fit(w)), FEED_TABLE_MIN), FEED_TABLE_MAX);
    w->n = (int)n;
    w->h = len / w->n;
    w->bpath = (sim_path){NULL, NULL, 0.0, len, -1, 0};
    w->path = &w->bpath;
    rc = alloc_table(w, err);
  }
  if (!rc) table_limits(w, rate, rate + nb);
  free(rate);
  return rc;
}

/* The fraction of block k at chord position s, 0 .. 1. */
double feed_blocks_fraction(const feed_ws *w, double s, int k) {
  double f = (s - w->s_end[k - 1]) / (w->s_end[k] - w->s_end[k - 1]);
  return f < 0 ? 0 : (f > 1 ? 1 : f);
}

int feed_blocks_block_of(const feed_ws *w, double s, int k) {
  int nb = w->blk->n;
  while (k < nb - 1 && s > w->s_end[k]) k++;
  while (k > 1 && s < w->s_end[k - 1]) k--;
  return k;
}

int feed_blocks_rounding_at(const feed_ws *w, double s, int k) {
  if (k + 1 < w->blk->n && w->blend[k] > 0 && s > w->s_end[k] - w->blend[k]) return k;
  if (k > 1 && w->blend[k - 1] > 0 && s < w->s_end[k - 1] + w->blend[k - 1]) return k - 1;
  return 0;
}

/* Axis positions at chord position s in block k: on its line, or on the
 * parabolic rounding of the transition before or after it. */
void feed_blocks_rounding_q(const feed_ws *w, int j, double s, double *q) {
  const sim_block *b = w->blk->b;
  double d = w->blend[j], x = s - (w->s_end[j] - d); /* 0 .. 2d */
  for (int ax = 0; ax < SIM_NAXES; ax++)
    q[ax] = b[j].q[ax] + (x - d) * G(j)[ax] + x * x * (G(j + 1)[ax] - G(j)[ax]) / (4 * d);
}

static void position(const feed_ws *w, double s, int k, double *q) {
  const sim_block *b = w->blk->b;
  int j = feed_blocks_rounding_at(w, s, k);
  if (j > 0) {
    feed_blocks_rounding_q(w, j, s, q);
    return;
  }
  double f = feed_blocks_fraction(w, s, k);
  for (int ax = 0; ax < SIM_NAXES; ax++) q[ax] = b[k - 1].q[ax] + f * (b[k].q[ax] - b[k - 1].q[ax]);
}

int feed_blocks_samples(feed_ws *w, dyn_err *err) {
  int k = 1;
  for (int i = w->ik_from; i < w->n_out; i++) {
    double *q = w->q_out + (size_t)i * SIM_NAXES;
    k = feed_blocks_block_of(w, w->u_out[i], k);
    if (!w->tg) {
      position(w, w->u_out[i], k, q);
      continue;
    }
    int rc = feed_traori_position(w, w->u_out[i], k, i ? q - SIM_NAXES : NULL, q, err);
    if (rc) return rc;
  }
  return DYN_OK;
}

int feed_blocks_events_in(const feed_ws *w, int k) {
  int k0 = k - 3 < 0 ? 0 : k - 3, k1 = k >= w->n_out ? w->n_out - 1 : k;
  double lo = w->u_out[k0], hi = w->u_out[k1];
  /* first event at or after lo (binary search), then those up to hi */
  int a = 0, b = w->n_ev, kinds = 0;
  while (a < b) {
    int mid = (a + b) / 2;
    if (w->ev_s[mid] < lo) a = mid + 1;
    else b = mid;
  }
  for (int i = a; i < w->n_ev && w->ev_s[i] <= hi; i++) kinds |= w->ev_kind[i];
  return kinds;
}

void feed_blocks_path_u(feed_ws *w) {
  const sim_block *b = w->blk->b;
  int k = 1;
  for (int i = 0; i < w->n_out; i++) {
    double s = w->u_out[i];
    k = feed_blocks_block_of(w, s, k);
    double f = feed_blocks_fraction(w, s, k);
    w->u_out[i] = b[k - 1].u + f * (b[k].u - b[k - 1].u);
  }
}

int feed_blocks_exact_stop(const sim_machine *m, const sim_blocks *b, int k) {
  if (b->b[k].ctol > 0 || k < 1 || k + 1 >= b->n) return 0;
  double l0 = sim_v3_norm(sim_v3_sub(b->b[k].cl.tip, b->b[k - 1].cl.tip));
  double l1 = sim_v3_norm(sim_v3_sub(b->b[k + 1].cl.tip, b->b[k].cl.tip));
  if (!(l0 > 0) || !(l1 > 0)) return 0;
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    double g0 = (b->b[k].q[ax] - b->b[k - 1].q[ax]) / l0, g1 = (b->b[k + 1].q[ax] - b->b[k].q[ax]) / l1;
    if (g1 != g0 && !(m->axis[ax].accel_ovl > 1)) return 1;
  }
  return 0;
}
