/* The commands of one pass, planned the way the machine's program settings
 * say (program.planning, docs/feed-planning.md): the part program's G1
 * blocks under continuous-path control, or the tool path as one curve. */
#ifndef DYNACC_SIM_PLANNING_PASS_H
#define DYNACC_SIM_PLANNING_PASS_H

#include "dynacc/util/err.h"
#include "dynacc/sim/geometry/path.h"
#include "dynacc/sim/machine.h"
#include "dynacc/sim/planning/blocks.h"
#include "dynacc/sim/planning/traj.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Plans pass `path` of machine m at the interpolation cycle into cmd
 * (allocated here; sim_traj_free):
 *   curve (the circle's circular interpolation) or program.planning smooth:
 *     sim_feed_plan along the path at the programmed feed;
 *   else the blocks `program` (NULL: cut from the path within
 *     program.chord_tol_mm / orient_tol_deg / max_block_mm, with G642 and
 *     CTOL / OTOL equal to those tolerances, as `post --format mpf` writes
 *     them) planned by sim_feed_plan_blocks, SOFT or BRISK as
 *     program.smoothing says.
 * Errors: those of sim_blocks_build, sim_feed_plan and sim_feed_plan_blocks. */
/* The blocks sim_pass_plan cuts from the path when it is given none: within
 * m's program tolerances, with G642 and CTOL / OTOL equal to them. out is
 * filled (sim_blocks_free, also after failure); errors of sim_blocks_build.
 * They depend on the path, m's kinematics and travel and the program
 * tolerances only (not on any servo or planning limit). */
int sim_pass_blocks(const sim_machine *m, const sim_path *path, sim_blocks *out, dyn_err *err);

int sim_pass_plan(const sim_machine *m, const sim_path *path, const sim_blocks *program, int curve, sim_traj *cmd,
                  dyn_err *err);

#ifdef __cplusplus
}
#endif

#endif
