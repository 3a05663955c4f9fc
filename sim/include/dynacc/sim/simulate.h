/* The whole forward model in one call: test piece -> cutter locations ->
 * feed planning -> fine interpolation -> servo simulation of every axis ->
 * contour error at the measuring points, per zone (docs/model.md). */
#ifndef SIM_SIMULATE_H
#define SIM_SIMULATE_H

#include "dynacc/util/err.h"
#include "dynacc/sim/contour/contour.h"
#include "dynacc/sim/machine.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/geometry/toolpath.h"
#include "dynacc/sim/planning/blocks.h"
#include "dynacc/sim/planning/traj.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Version of the forward model: part of every cache key, raised whenever a
 * change of the model changes its results (tests/test_model_digest.c fails
 * when the results of a shipped case change while it stays the same). */
#define SIM_MODEL_VERSION "5"

typedef struct sim_run_opts {
  int piece;          /* SIM_PIECE_S (default), SIM_PIECE_CONE, SIM_PIECE_CIRCLE */
  int ideal;          /* 1: ideal axes (actual = setpoint); the total then equals geom + defl */
  int keep_motion;    /* 1: keep setpoints and actual positions of every pass (for --trace) */
  double noise;       /* m, standard deviation of measurement noise added to dev (0: none) */
  unsigned long seed; /* seed of the noise generator (reproducible) */
  /* NULL (default): the piece's default measuring plan. Else plan_npts points
   * installed as the plan exactly as given (every field used; surface and
   * zone must be in range, ordered by surface), copied by sim_prepared_create and
   * sim_run; S piece and cone only. */
  const sim_mpoint *plan;
  int plan_npts;
  /* Kinematics of the post-processor (the controller's machine data).
   * NULL (default): the run machine's own, so that a kinematic parameter
   * enters the inverse kinematics (tool path, feed planning) and the forward
   * kinematics of the cut alike and cancels. Else the piece, the tool path
   * and the feed planning's inverse kinematics use *post_kin, while the
   * servo runs the run machine's axes and the cut goes through the run
   * machine's kinematics: a set-up or axis-location error of the actual
   * machine then shows as the geometric error it makes. Copied by
   * sim_prepared_create and sim_run. */
  const sim_kinematics *post_kin;
  /* NULL (default): with program.planning blocks, the S piece's and the
   * cone's passes are cut into G1 blocks from the tool path within the
   * program tolerances (what `post --format mpf` writes). Else the blocks of
   * a part program, one sim_blocks per pass (program_npass of them, equal to
   * the tool path's passes; their u located on the pass, sim_blocks_locate),
   * planned instead; copied by sim_prepared_create and sim_run. */
  const sim_blocks *program;
  int program_npass;
  /* 1: a prepared object keeps the actual motion (the servo's output) of
   * its last SIM_PREPARED_MAX_MOTIONS runs and reuses it for a run machine
   * whose plan and servo-stage fields are the same, so that a run that
   * changes only what the cut reads (with post_kin: the actual machine's
   * kinematics) skips the servo. Same bits as without. For callers that run
   * such machines, the identification's nuisance columns; 0 (default): each
   * run simulates the servo. Ignored with ideal or keep_motion. */
  int reuse_motion;
} sim_run_opts;

/* Defaults: S piece, servo model on, no motion kept, no noise, seed 1, default plan,
 * post-processed with the run machine's kinematics. */
void sim_run_opts_init(sim_run_opts *o);

typedef struct sim_result {
  sim_piece piece;                  /* the piece and its measuring plan (owned) */
  double *dev;                      /* m, deviation of the cut per measuring point (+ noise) */
  double *geom;                     /* m, deviation with ideal axes (flank-milling principle error and
                                       the program's chord error and rounding; with post_kin also the
                                       geometric error of the kinematics); no tool deflection */
  double *defl;                     /* m, the tool's deflection under the cutting force along the
                                       outward normal (positive = material left); part of dev */
  sim_zone_stat zone[SIM_MAX_ZONES];/* statistics of dev per zone */
  sim_zone_stat geom_zone[SIM_MAX_ZONES];
  double mean_abs, max_abs;         /* m, over all points, of dev */
  double geom_mean_abs, geom_max_abs;
  double defl_mean_abs, defl_max_abs;
  double feed;                      /* m/s, the programmed feed used */
  double cut_time;                  /* s, duration of all passes */
  int npass;
  sim_traj setpoint[SIM_MAX_SURF];  /* keep_motion: position-control setpoints per pass */
  sim_traj actual[SIM_MAX_SURF];    /* keep_motion: actual positions per pass */
} sim_result;

/* Runs the forward model of machine m (with o->post_kin: m as the actual
 * machine, post-processed with those kinematics). r is filled (free with
 * sim_result_free, also after a failure). Errors name the stage (e.g.
 * "pass 2: IK: ..." or "pass 1: axis X: diverging ..."). */
int sim_run(const sim_machine *m, const sim_run_opts *o, sim_result *r, dyn_err *err);
void sim_result_free(sim_result *r);

/* ---- prepared simulations: one piece, many servo parameter sets ----------
 *
 * A study that runs the same piece many times (sensitivity tables,
 * identification) prepares it once: sim_prepared_create builds the piece and its tool
 * path; sim_run_prepared then plans the commands (cached, see below) and runs
 * only the servo and contour stages. Results are bit-identical to sim_run
 * with the same machine and options (sim_run itself goes this way).
 *
 * What is reused, and keyed by what (every value compared bit for bit),
 * derived from the stage tags of the parameter table (SIM_STAGE_*,
 * machine.h; docs/model.md "Parameter stages"):
 *   piece + tool path: the machine's source, every parameter tagged
 *     SIM_STAGE_GEOMETRY (process cutter diameter and flute length, spiece /
 *     cone / circle settings, ...) and, without opts->post_kin, every
 *     SIM_STAGE_POST_KIN one (the kinematics); and opts->piece.
 *     sim_run_prepared with a machine that differs in any of these is
 *     refused (DYN_EINVAL naming the field, e.g. "process.cutter_diameter_mm"
 *     or "kinematics.wp_origin_x_mm"): prepare again; a stale tool path is
 *     never used. With opts->post_kin the piece and tool path are those of m
 *     with post_kin's kinematics, and the run machine's kinematics may
 *     differ (they are the actual machine's; the other fields must still
 *     match).
 *   the G1 blocks of the passes (program.planning blocks, no opts->program):
 *     built once for the first plan's machine and reused by every plan with
 *     the same program tolerances and travel (they do not depend on any
 *     limit); a plan with others cuts its own.
 *   planned commands (both passes) and the ideal-axes deviation (geom): the
 *     above plus every parameter tagged SIM_STAGE_PLAN that is neither
 *     GEOMETRY nor POST_KIN (today every axis' travel_min/max, vmax, amax,
 *     jmax, process.feed, ipo_cycle, posctrl_cycle) and, for the circle,
 *     the SIM_STAGE_PLAN_CIRCLE ones of X, Y, Z (kv, which sets its ramp). A
 *     plan is computed from the prepared machine with the run machine's
 *     values of exactly these; its inverse kinematics are the prepared ones.
 *     With post_kin and a run machine whose kinematics (the CONTOUR-tagged
 *     fields in neither list) differ, geom is cut per run through its
 *     kinematics (not cached). Up to SIM_PREPARED_MAX_PLANS distinct plans
 *     are kept; a further one takes the place of the least recently used
 *     plan that no run is using (when every one is in use, it is computed
 *     for the run and dropped). A failed plan is kept too (same error
 *     again).
 *   the actual motion (opts->reuse_motion only): the above plus every
 *     parameter tagged SIM_STAGE_SERVO; the last SIM_PREPARED_MAX_MOTIONS
 *     are kept (the least recently used one is replaced). A kept motion of
 *     the same plan whose servo-stage fields differ only in some axes' (no
 *     controller-wide one) gives the other axes' motion: only the axes that
 *     differ are simulated (a Jacobian column of one axis' servo parameter
 *     simulates one axis).
 *   never reused: the contour error of the actual motion (and the noise,
 *     from opts->seed); without reuse_motion the servo simulation. (The
 *     plan's generating samples of the ideal-axes cut, one per point, serve
 *     sim_run_prepared_near as where to look.)
 *
 * Threads: sim_run_prepared may be called from several threads at once on
 * the same object. The piece and tool path are read-only; a missing plan is
 * computed by the first thread that needs it while the others needing the
 * same plan wait (OpenMP locks); plans are deterministic, so results do not
 * depend on the order. */
#define SIM_PREPARED_MAX_PLANS 16
#define SIM_PREPARED_MAX_MOTIONS 2

typedef struct sim_prepared sim_prepared;

/* Builds the piece and tool path of m for options o (NULL: defaults; copied)
 * into a new object *out (output; free with sim_prepared_free). Returns
 * DYN_OK, or the piece or tool-path errors as from sim_run, or DYN_ENOMEM,
 * with *out NULL and err filled. */
int sim_prepared_create(const sim_machine *m, const sim_run_opts *o, sim_prepared **out, dyn_err *err);

/* Plans the commands for m's limits now, if not cached yet (e.g. before a
 * parallel region; optional: sim_run_prepared does it on demand). Returns
 * DYN_OK, the planning error, or DYN_EINVAL as sim_run_prepared. */
int sim_prepared_plan(sim_prepared *p, const sim_machine *m, dyn_err *err);

/* sim_run(m, opts of sim_prepared_create, r, err) on the prepared piece and tool
 * path. r is filled (free with sim_result_free, also after a failure; it
 * holds its own copy of the piece). Returns DYN_OK, DYN_EINVAL for a NULL
 * argument or a machine whose geometry differs from the prepared one (the
 * message names what differs), or the errors of sim_run. */
int sim_run_prepared(sim_prepared *p, const sim_machine *m, sim_result *r, dyn_err *err);

/* sim_run_prepared for a derivative's step (one parameter changed by a
 * little from a machine of the same plan): the cut of each measuring point
 * is sought near the sample of the plan's setpoints (ideal axes) that
 * generates it, downhill and then within a twentieth of the cutter radius
 * (sim_contour_opts.start), instead of over the point's whole window; so is
 * the ideal-axes cut of a run whose kinematics differ. The same bits as
 * sim_run_prepared wherever the entry along the samples has a single dip
 * within reach of that sample, which is the cutter sweeping past the point
 * once; where a second dip is lower, it keeps the one downhill of the
 * setpoints' contact. It depends only on the run's machine and the plan, not
 * on what ran before. Returns as sim_run_prepared. */
int sim_run_prepared_near(sim_prepared *p, const sim_machine *m, sim_result *r, dyn_err *err);

/* Runs that took a kept actual motion instead of the servo (reuse_motion). */
long sim_prepared_motion_hits(const sim_prepared *p);
/* Runs that took a kept motion for the axes whose servo-stage fields it
 * shares and simulated only the others (reuse_motion; the same bits as
 * simulating every axis: the axes' servo runs are independent). */
long sim_prepared_axis_reuses(const sim_prepared *p);

/* The prepared piece (read-only; owned by p). */
const sim_piece *sim_prepared_piece(const sim_prepared *p);

/* Frees p and everything cached, sets *p = NULL. NULL-safe. Not while other
 * threads use it. */
void sim_prepared_free(sim_prepared **p);

#ifdef __cplusplus
}
#endif

#endif
