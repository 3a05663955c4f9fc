/* Internal to the feed planner (sim/feed*.c); see docs/feed-planning.md.
 *
 * The planner works in the path parameter u: a table of n + 1 nodes
 * u_i = u0 + i h holds the axis positions and their u-derivatives, from which
 * limit curves for the path speed du/dt and acceleration d2u/dt2 follow. An
 * acceleration-limited profile (forward-backward pass) is sampled at dt and
 * smoothed by a moving average of m samples, which bounds the jerk. */
#ifndef SIM_FEED_IMPL_H
#define SIM_FEED_IMPL_H

#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/planning/blocks.h"
#include "dynacc/sim/geometry/kin.h"

/* Table spacing: tip travel and tool-axis rotation per interval. */
#define FEED_TABLE_DS 1e-4         /* m */
#define FEED_TABLE_DTHETA 1e-3     /* rad */
#define FEED_TABLE_MIN 512
#define FEED_TABLE_MAX 262144
/* Design margins: the limit curves aim at these fractions of the axis limits,
 * leaving room for the discretisation; the verification enforces 100 %. */
#define FEED_MARGIN_V 0.999
#define FEED_MARGIN_AJ 0.99
/* Shares of amax (curvature term q'' v^2) and of jmax (q''' v^3 and the
 * cross term 3 q'' v a) reserved in the speed and acceleration limits. */
#define FEED_SHARE_A 0.75
#define FEED_SHARE_J 0.25
#define FEED_SHARE_JC 0.25
/* Re-planning after a failed verification. */
#define FEED_REPLAN_MAX 60
#define FEED_REPLAN_MARGIN 0.97
/* Longest motion planned, in samples. */
#define FEED_SAMPLES_MAX 50000000

/* The larger of a and b (b if either is NaN): inline, unlike fmax. */
static inline double dmax(double a, double b) { return a > b ? a : b; }
static inline double dmin(double a, double b) { return a < b ? a : b; }

typedef struct feed_ws {
  const sim_machine *m;
  const sim_path *path;
  double feed, dt;
  sim_kin_cache kin;  /* m->kin prepared once for the ~10^5 inverse kinematics of a plan */

  /* table */
  int n;            /* intervals; nodes 0..n */
  double h;         /* node spacing in u */
  double *q;        /* (n+1) x SIM_NAXES axis positions (IK, continuous branch) */
  double *tip;      /* (n+1) x 3 tool tip in the workpiece frame */
  double *d[3];     /* (n+1) x SIM_NAXES: |dq/du|, |d2q/du2|, |d3q/du3|, max over node and neighbours */
  double *speed;    /* (n+1): |d tip/du|, max over node and neighbours */
  double tiny;      /* floor of the u-derivatives (avoids 0 divisors) */

  /* limit curves at the nodes, in u units */
  double *vlim, *alim, *jlim; /* raw */
  double *vscale, *ascale;    /* re-plan factors, start at 1 */
  double *vl, *al;            /* effective: raw x factor, eroded by the filter reach */
  double *v;                  /* planned du/dt at the nodes */
  double *scr1, *scr2;        /* scratch for the erosion */

  /* smoothing filter */
  int mf;           /* moving-average length in samples; window T = mf dt */
  double reach;     /* u distance the window can span (T + 3 dt at the peak speed) */
  int r_erode;      /* reach in nodes */

  /* samples */
  double *s_trap;   /* acceleration-limited profile as offsets u(k dt) - u0, k = 0..n_trap-1, with
                       mf - 1 rest samples (0) before and mf - 1 (u1 - u0) after: s_trap[mf - 1 + k] */
  int n_trap, cap_trap;
  double *u_out;    /* smoothed u, n_out samples */
  double *q_out;    /* n_out x SIM_NAXES */
  int n_out, cap_out;
  int ik_from;      /* first sample whose u differs from the previous plan's (its IK is stale);
                       the samples before it have the same u and the same branch, so their q stand */

  /* G1 blocks (sim_feed_plan_blocks; NULL for a smooth path): u is the tool-tip chord length from
   * the start, block k (1..nb-1) runs from s_end[k-1] to s_end[k] */
  const sim_blocks *blk;
  sim_path bpath;   /* the range [0, s_end[nb-1]] as a path (no evaluator) */
  double *s_end;    /* nb */
  double *g;        /* nb x SIM_NAXES: axis motion per unit chord of block k (row 0 unused) */
  double *blend;    /* nb: half-length of the G642 rounding at the end of block k, 0: a kink */
  double *ev_s;     /* n_ev positions (ascending) where the differences may exceed the limits: */
  int *ev_kind;     /*   FEED_EV_KINK (velocity jump) or FEED_EV_CURV (acceleration jump, MD32432) */
  int n_ev;
  double *tg;       /* TRAORI blocks (NULL for machine-axis ones): nb x FEED_TG_N x SIM_NAXES, per unit chord
                       of block k: dq/ds at its start and end, the largest |dq/ds| and |d2q/ds2| inside it */
  int soft;         /* 1: SOFT (jerk limited, smoothed), 0: BRISK */
  double vcap;      /* the largest programmed speed along u: bounds the filter reach */
} feed_ws;

/* Block planning: the blocks' share of the jerk limit given to the moving
 * average (its jerk is at most 2 a / T where the acceleration turns over
 * within the window, so a <= share j T keeps it within j). */
#define FEED_BLOCK_JSHARE 0.5
/* Smoothing windows tried, in samples: 1, then x FEED_WINDOW_GROWTH, up to FEED_WINDOW_MAX_S. */
#define FEED_WINDOW_GROWTH 1.15
#define FEED_WINDOW_MAX_S 2.0

/* sim/planning/feed_table.c: tabulates the path (CL, IK, derivatives) and computes the
 * raw limit curves. Allocates the node arrays of w. */
int feed_table_build(feed_ws *w, dyn_err *err);
void feed_table_limits(feed_ws *w);

/* sim/planning/feed_profile.c */
/* Chooses the filter window from the limits and clamps alim by jlim T. */
void feed_profile_window(feed_ws *w);
/* Effective limits (raw x factors, eroded) and the forward-backward pass. */
void feed_profile_nodes(feed_ws *w);
/* Samples the node profile at dt and smooths it into u_out (n_out). */
int feed_profile_sample(feed_ws *w, dyn_err *err);

/* sim/planning/feed_blocks.c: the node table and limit curves of the blocks
 * (speed, acceleration, jerk per block, the velocity jump at every block
 * transition, the look-ahead), and the axis positions of the samples. */
int feed_blocks_table(feed_ws *w, dyn_err *err);
int feed_blocks_samples(feed_ws *w, dyn_err *err);
/* The block in which chord position s lies, searching on from block k. */
int feed_blocks_block_of(const feed_ws *w, double s, int k);
/* The transition j (k - 1 or k) whose rounding holds chord position s of block k, 0 for none. */
int feed_blocks_rounding_at(const feed_ws *w, double s, int k);
/* The fraction of block k at chord position s, 0 .. 1. */
double feed_blocks_fraction(const feed_ws *w, double s, int k);
/* The axes on the parabola tangent to their lines in the rounding of transition j, at chord position s. */
void feed_blocks_rounding_q(const feed_ws *w, int j, double s, double *q);
enum { FEED_EV_KINK = 1, FEED_EV_CURV = 2 };
/* The kinds of transition events in the samples k-3..k (their backward differences span them), 0 none. */
int feed_blocks_events_in(const feed_ws *w, int k);
/* The samples' u from chord length to the tool path's parameter (after verification). */
void feed_blocks_path_u(feed_ws *w);
/* Does the path stop at the end of block k (a G64 kink of an axis with MD32310 = 1: no velocity jump allowed)? */
int feed_blocks_exact_stop(const sim_machine *m, const sim_blocks *b, int k);

/* sim/planning/feed_traori.c: blocks under TRAORI, whose axes follow the
 * inverse kinematics of the tool tip's line and the orientation's great
 * circle (docs/continuous-path.md, "TRAORI programs"). */
enum { FEED_TG_START = 0, FEED_TG_END = 1, FEED_TG_MAX = 2, FEED_TG_CURV = 3, FEED_TG_N = 4 };
#define FEED_TRAORI_NSUB 8 /* intervals per block on which the axes' derivatives are taken */
static inline const double *feed_tg(const feed_ws *w, int k, int which) {
  return w->tg + ((size_t)k * FEED_TG_N + (size_t)which) * SIM_NAXES;
}
/* Fills w->tg (allocates it) from the inverse kinematics of every block at FEED_TRAORI_NSUB + 1 points. */
int feed_traori_blocks(feed_ws *w, dyn_err *err);
/* The axes at chord position s of block k, or of the rounding of the transition before or after it: the tool
 * tip on its line or parabola, the tool axis on its great circle or the rounding between two; then the inverse
 * kinematics, continuing from q_prev (NULL: from the block's start). */
int feed_traori_position(const feed_ws *w, double s, int k, const double *q_prev, double *q, dyn_err *err);

/* sim/planning/feed_profile.c: the window of the block planning, chosen from
 * a fixed grid as the one that gives the shortest motion (each candidate's
 * motion is monotone in the limits, so their minimum is too). */
void feed_profile_window_grid(feed_ws *w);

/* Evaluates CL(u) and the IK (continuing from q_prev, may be NULL); IK and
 * path failures get the path position in front of the message. */
int feed_point(const feed_ws *w, double u, const double *q_prev, double q[SIM_NAXES], sim_vec3 *tip,
               sim_vec3 *axis, dyn_err *err);

void feed_ws_free(feed_ws *w);

#endif
