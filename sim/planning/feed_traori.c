/* G1 blocks under TRAORI (docs/continuous-path.md, "TRAORI programs"): the
 * control interpolates the tool tip on the straight line between the block
 * ends and the tool axis on the great circle between their orientations
 * (ORIVECT; under ORIAXES the rotary axes on their lines), in the workpiece
 * frame, and transforms every interpolation cycle's pose into machine axes. The axes then move on a curve, not a line:
 * the planner takes, per block, their derivatives along the tool-tip chord s
 * from the inverse kinematics at FEED_TRAORI_NSUB + 1 points (the start and
 * end tangents for the transitions, the largest |dq/ds| and |d2q/ds2| for the
 * block's speed, acceleration and jerk bounds), and the G642 rounding is
 * made in the workpiece frame: a parabola of the tool tip within CTOL and a
 * rounding of the orientation within OTOL, as the 840D rounds under a
 * transformation. */
#include <math.h>
#include <stdlib.h>

#include "feed_impl.h"

#define TG(k, which) (w->tg + ((size_t)(k)*FEED_TG_N + (size_t)(which)) * SIM_NAXES)

static int ik_at(const feed_ws *w, sim_vec3 tip, sim_vec3 axis, const double *q_prev, double *q, double s,
                 dyn_err *err) {
  int rc = sim_ik_cached(w->m, &w->kin, tip, axis, q_prev, q, err);
  if (rc)
    return dyn_err_prefix(err, "feed planning (TRAORI): %.4f mm along the pass (tip %.4f, %.4f, %.4f mm)", s * 1e3,
                          tip.x * 1e3, tip.y * 1e3, tip.z * 1e3);
  return DYN_OK;
}

/* The axes at the FEED_TRAORI_NSUB + 1 points of block k (q[j], j = 0 .. N):
 * the ends as the program has them, the points between by the inverse
 * kinematics, continuing from the block's start. The end continued so must
 * be the block's own end: a block that changes the branch of the
 * kinematics (the sign of cos A) or B's turn on the way is refused. */
static int block_points(const feed_ws *w, int k, double q[][SIM_NAXES], dyn_err *err) {
  const sim_block *b = w->blk->b;
  const int n = FEED_TRAORI_NSUB;
  for (int ax = 0; ax < SIM_NAXES; ax++) q[0][ax] = b[k - 1].q[ax], q[n][ax] = b[k].q[ax];
  double s0 = w->s_end[k - 1], len = w->s_end[k] - s0, qe[SIM_NAXES];
  for (int j = 1; j < n; j++) {
    sim_vec3 tip, axis;
    sim_blocks_pose(w->m, w->blk->opts.interp, &b[k - 1], &b[k], (double)j / n, &tip, &axis);
    int rc = ik_at(w, tip, axis, q[j - 1], q[j], s0 + len * j / n, err);
    if (rc) return rc;
  }
  int rc = ik_at(w, b[k].cl.tip, b[k].cl.axis, q[n - 1], qe, s0 + len, err);
  for (int ax = 0; !rc && ax < SIM_NAXES; ax++) {
    if (fabs(qe[ax] - b[k].q[ax]) <= 1e-9) continue;
    int rot = ax >= SIM_A;
    double edge = rot ? 180 / M_PI : 1e3; /* deg, mm */
    rc = dyn_err_set(err, DYN_EINVAL,
                     "feed planning (TRAORI): block %d (%.4f mm along the pass): axis %s reaches %.6g %s along the "
                     "block but its end is at %.6g %s: the block changes the branch of the kinematics or the turn of "
                     "B on the way (program it in shorter blocks)",
                     k, (s0 + len) * 1e3, sim_axis_names[ax], qe[ax] * edge, rot ? "deg" : "mm", b[k].q[ax] * edge,
                     rot ? "deg" : "mm");
  }
  return rc;
}

/* Derivatives of block k from its points: one-sided second-order
 * differences at the ends, the largest first and second differences. */
static void block_derivatives(feed_ws *w, int k, double q[][SIM_NAXES]) {
  const int n = FEED_TRAORI_NSUB;
  double h = (w->s_end[k] - w->s_end[k - 1]) / n;
  double *g0 = TG(k, FEED_TG_START), *g1 = TG(k, FEED_TG_END), *gm = TG(k, FEED_TG_MAX), *cm = TG(k, FEED_TG_CURV);
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    g0[ax] = (-3 * q[0][ax] + 4 * q[1][ax] - q[2][ax]) / (2 * h);
    g1[ax] = (3 * q[n][ax] - 4 * q[n - 1][ax] + q[n - 2][ax]) / (2 * h);
    gm[ax] = fmax(fabs(g0[ax]), fabs(g1[ax]));
    cm[ax] = 0;
    for (int j = 0; j < n; j++) gm[ax] = fmax(gm[ax], fabs(q[j + 1][ax] - q[j][ax]) / h);
    for (int j = 1; j < n; j++) cm[ax] = fmax(cm[ax], fabs(q[j + 1][ax] - 2 * q[j][ax] + q[j - 1][ax]) / (h * h));
  }
}

int feed_traori_blocks(feed_ws *w, dyn_err *err) {
  int nb = w->blk->n;
  w->tg = calloc((size_t)nb * FEED_TG_N * SIM_NAXES, sizeof *w->tg);
  if (!w->tg) return dyn_err_set(err, DYN_ENOMEM, "feed planning: out of memory for %d TRAORI blocks", nb);
  for (int k = 1; k < nb; k++) {
    double q[FEED_TRAORI_NSUB + 1][SIM_NAXES];
    int rc = block_points(w, k, q, err);
    if (rc) return rc;
    block_derivatives(w, k, q);
  }
  return DYN_OK;
}

/* d(axis)/ds of block k's great circle at fraction f = 0 (start) or 1 (end). */
static sim_vec3 orient_rate(const feed_ws *w, int k, int end) {
  const sim_block *a = &w->blk->b[k - 1], *b = &w->blk->b[k];
  double len = w->s_end[k] - w->s_end[k - 1];
  double c = fmax(-1.0, fmin(1.0, sim_v3_dot(a->cl.axis, b->cl.axis))), th = acos(c);
  if (th < 1e-12) return sim_v3_scale(sim_v3_sub(b->cl.axis, a->cl.axis), 1 / len);
  double f = th / (sin(th) * len);
  sim_vec3 r =
      end ? sim_v3_sub(sim_v3_scale(b->cl.axis, c), a->cl.axis) : sim_v3_sub(b->cl.axis, sim_v3_scale(a->cl.axis, c));
  return sim_v3_scale(r, f);
}

/* The pose in the rounding of transition j (half-length d) at chord position
 * s: the tool tip on the parabola tangent to both lines; the tool axis
 * between the two great circles, each corrected by the parabola's term so
 * that it leaves and joins them with their direction, blended by a
 * smoothstep (the two differ only by the circles' curvature over 2d). */
static void rounding_pose(const feed_ws *w, int j, double s, sim_vec3 *tip, sim_vec3 *axis) {
  const sim_block *b = w->blk->b;
  double d = w->blend[j], x = s - (w->s_end[j] - d), l0 = w->s_end[j] - w->s_end[j - 1],
         l1 = w->s_end[j + 1] - w->s_end[j];
  sim_vec3 t0 = sim_v3_scale(sim_v3_sub(b[j].cl.tip, b[j - 1].cl.tip), 1 / l0);
  sim_vec3 t1 = sim_v3_scale(sim_v3_sub(b[j + 1].cl.tip, b[j].cl.tip), 1 / l1);
  *tip =
      sim_v3_add(b[j].cl.tip, sim_v3_add(sim_v3_scale(t0, x - d), sim_v3_scale(sim_v3_sub(t1, t0), x * x / (4 * d))));
  if (w->blk->opts.interp == SIM_BLOCKS_TRAORI_AXES) {
    /* ORIAXES: the rotary axes on the parabola tangent to their two lines, the tool axis theirs */
    double q[SIM_NAXES];
    feed_blocks_rounding_q(w, j, s, q);
    sim_fk(&w->m->kin, q, NULL, axis);
    return;
  }
  sim_vec3 do_ = sim_v3_sub(orient_rate(w, j + 1, 0), orient_rate(w, j, 1)), a0, a1, tmp;
  sim_blocks_pose(w->m, SIM_BLOCKS_TRAORI, &b[j - 1], &b[j], (s - w->s_end[j - 1]) / l0, &tmp, &a0);
  sim_blocks_pose(w->m, SIM_BLOCKS_TRAORI, &b[j], &b[j + 1], (s - w->s_end[j]) / l1, &tmp, &a1);
  a0 = sim_v3_add(a0, sim_v3_scale(do_, x * x / (4 * d)));
  a1 = sim_v3_add(a1, sim_v3_scale(do_, (x - 2 * d) * (x - 2 * d) / (4 * d)));
  double t = x / (2 * d), wt = t * t * (3 - 2 * t);
  *axis = sim_v3_unit(sim_v3_add(sim_v3_scale(a0, 1 - wt), sim_v3_scale(a1, wt)));
}

int feed_traori_position(const feed_ws *w, double s, int k, const double *q_prev, double *q, dyn_err *err) {
  const sim_block *b = w->blk->b;
  sim_vec3 tip, axis;
  int j = feed_blocks_rounding_at(w, s, k);
  if (j > 0) {
    rounding_pose(w, j, s, &tip, &axis);
  } else {
    sim_blocks_pose(w->m, w->blk->opts.interp, &b[k - 1], &b[k], feed_blocks_fraction(w, s, k), &tip, &axis);
  }
  return ik_at(w, tip, axis, q_prev ? q_prev : b[k - 1].q, q, s, err);
}
