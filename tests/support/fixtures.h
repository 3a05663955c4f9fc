/* Model fixtures shared by the tests (tests/support/fixtures.c; the tests of
 * ce do not link them). */
#ifndef DYNACC_TEST_FIXTURES_H
#define DYNACC_TEST_FIXTURES_H

#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/geometry/toolpath.h"

/* The embedded default case; fails the running test with the message on an
 * error. */
sim_machine tu_default_machine(void);

/* The plan of the G1 blocks b for machine m at its feed and IPO cycle,
 * SOFT or BRISK (sim_feed_plan_blocks); fails the running test on an error.
 * Free with sim_traj_free. */
struct sim_blocks;
struct sim_traj tu_plan_blocks(const sim_machine *m, const struct sim_blocks *b, int soft);

/* The embedded default case, its piece of the given kind and the tool path;
 * fails the running test with the message on any error. Free with
 * tu_piece_free. */
void tu_piece_load(int kind, sim_machine *m, sim_piece *pc, sim_toolpath *tp);
void tu_piece_free(sim_piece *pc, sim_toolpath *tp);

/* The servo and cut stages of one planned pass, by the stage functions: the
 * cutting loads of the commands cmd (computed with machine plan_m, as the
 * plan is) on the servo of act, the contour error of the actual motion plus
 * the tool deflection into dev (this pass's points), the setpoints into
 * *set (may be NULL). Fails the running test on any error. */
struct sim_traj;
void tu_cut_pass(const sim_machine *plan_m, const sim_machine *act, const sim_piece *pc, const sim_path *path,
                 const struct sim_traj *cmd, double *dev, struct sim_traj *set);

#endif
