/* The commands of one pass from the machine's program settings (pass.h). */
#include "dynacc/sim/planning/pass.h"

#include "dynacc/sim/planning/feed.h"

/* The blocks `post --format mpf` writes for the pass: within the program
 * tolerances, in the program's interpolation (machine axes or TRAORI), G642
 * with CTOL / OTOL equal to the tolerances. */
int sim_pass_blocks(const sim_machine *m, const sim_path *path, sim_blocks *out, dyn_err *err) {
  sim_blocks_opts bo;
  sim_blocks_opts_init(&bo);
  bo.tol = m->prog.chord_tol;
  bo.otol = m->prog.orient_tol;
  bo.max_len = m->prog.max_block;
  bo.interp = m->prog.traori ? SIM_BLOCKS_TRAORI : SIM_BLOCKS_AXES;
  int rc = sim_blocks_build(m, path, &bo, out, err);
  for (int k = 0; !rc && k < out->n; k++) out->b[k].ctol = bo.tol, out->b[k].otol = bo.otol;
  return rc;
}

int sim_pass_plan(const sim_machine *m, const sim_path *path, const sim_blocks *program, int curve, sim_traj *cmd,
                  dyn_err *err) {
  if (curve || m->prog.planning == SIM_PLAN_SMOOTH)
    return sim_feed_plan(m, path, m->proc.feed, m->ctl.ipo_cycle, cmd, err);
  sim_blocks own = {0};
  int rc = DYN_OK;
  if (!program) {
    rc = sim_pass_blocks(m, path, &own, err);
    program = &own;
  }
  if (!rc) rc = sim_feed_plan_blocks(m, program, m->proc.feed, !m->prog.brisk, m->ctl.ipo_cycle, cmd, err);
  sim_blocks_free(&own);
  return rc;
}
