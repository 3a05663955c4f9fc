/* Jerk-limited ("S-shaped") feed planning along a tool path. */
#ifndef SIM_FEED_H
#define SIM_FEED_H

#include "dynacc/util/err.h"
#include "dynacc/sim/machine.h"
#include "dynacc/sim/geometry/path.h"
#include "dynacc/sim/planning/blocks.h"
#include "dynacc/sim/planning/traj.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Plans the motion along path from rest to rest at the programmed feed
 * (feed, m/s, of the tool tip relative to the workpiece), as fast as the
 * feed and every axis' vmax, amax and jmax of m allow, and samples it at the
 * interpolation cycle dt: out->u[i] the path parameter, out->q the axis
 * positions (inverse kinematics, continuous branch). Every axis' velocity,
 * acceleration and jerk, by first, second and third backward differences of
 * the samples, stay within the limits. out is allocated here; free it with
 * sim_traj_free. Errors: inverse-kinematics failures (singularity, travel)
 * with the path position, DYN_EINVAL for a non-positive feed. */
int sim_feed_plan(const sim_machine *m, const sim_path *path, double feed, double dt, sim_traj *out,
                  dyn_err *err);

/* Plans the G1 blocks b (b->b[0] the start at rest, block k from b[k-1] to
 * b[k] with the machine axes moving linearly: SIM_BLOCKS_AXES) under the
 * 840D's continuous-path control G64 (docs/feed-planning.md, "Part-program
 * blocks"): along the tool-tip chord length s, at each block's programmed
 * speed (b[k].feed, m/s of chord; 0: feed), within every axis' vmax, amax
 * and, with soft (SOFT), jmax; at each transition the path speed lets every
 * axis' velocity jump at most amax (accel_ovl - 1) dt (MD32310); the speed
 * allows a stop within the controller's lookahead_blocks blocks. Samples at
 * dt: out->q the linearly interpolated axes, out->u the tool path's
 * parameter interpolated linearly between the blocks' u. Every axis' first,
 * second and third backward differences stay within vmax, amax and (SOFT)
 * jmax, except where they span a transition: there within amax accel_ovl
 * and jmax + 2 amax (accel_ovl - 1) / dt. The plan is non-decreasing in
 * duration when any limit decreases. Errors: DYN_EINVAL (no blocks, a block
 * whose tool tip does not move, bad limits), DYN_ESOLVER (limits not met
 * after the re-plans), DYN_ERANGE, DYN_ENOMEM. */
int sim_feed_plan_blocks(const sim_machine *m, const sim_blocks *b, double feed, int soft, double dt,
                         sim_traj *out, dyn_err *err);

#ifdef __cplusplus
}
#endif

#endif
