/* Model fixtures shared by the tests (they need the model and its formats;
 * testutil.c does not, so that the tests of ce link ce alone). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/io/case.h"
#include "dynacc/sim/contour/contour.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/planning/blocks.h"
#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/process/cut_load.h"
#include "dynacc/sim/servo/servo.h"
#include "fixtures.h"
#include "testutil.h"

int tu_default_s_piece(sim_piece *pc) {
  sim_machine m;
  dyn_err err = {0};
  if (io_case_load(NULL, &m, &err) || sim_piece_build(&m, SIM_PIECE_S, pc, &err)) {
    fprintf(stderr, "setup: %s\n", err.msg);
    return -1;
  }
  return 0;
}

sim_machine tu_default_machine(void) {
  sim_machine m;
  dyn_err err;
  if (io_case_load_embedded("default.yaml", &m, &err)) fail_msg("default.yaml: %s", err.msg);
  return m;
}

sim_traj tu_plan_blocks(const sim_machine *m, const sim_blocks *b, int soft) {
  sim_traj t;
  dyn_err err;
  if (sim_feed_plan_blocks(m, b, m->proc.feed, soft, m->ctl.ipo_cycle, &t, &err)) fail_msg("plan: %s", err.msg);
  return t;
}

void tu_piece_load(int kind, sim_machine *m, sim_piece *pc, sim_toolpath *tp) {
  dyn_err err = {0};
  memset(pc, 0, sizeof *pc);
  memset(tp, 0, sizeof *tp);
  if (io_case_load(NULL, m, &err) || sim_piece_build(m, kind, pc, &err) || sim_toolpath_build(m, pc, tp, &err))
    fail_msg("set-up: %s", err.msg);
}

void tu_piece_free(sim_piece *pc, sim_toolpath *tp) {
  sim_toolpath_free(tp);
  sim_piece_free(pc);
}

void tu_cut_pass(const sim_machine *plan_m, const sim_machine *act, const sim_piece *pc, const sim_path *path,
                 const sim_traj *cmd, double *dev, sim_traj *set) {
  dyn_err err;
  sim_traj load = {0}, fine = {0}, mot = {0}, own = {0};
  sim_servo_opts so;
  sim_servo_opts_init(&so);
  if (sim_cut_active(plan_m, path)) {
    if (sim_cut_pass_loads(plan_m, pc, path, cmd, &load, &err) ||
        sim_cut_loads_fine(&load, act->ctl.posctrl_cycle, &fine, &err))
      fail_msg("cutting loads: %s", err.msg);
    so.load = &fine;
  }
  if (sim_servo_follow(act, cmd, &so, set ? set : &own, &mot, &err)) fail_msg("servo: %s", err.msg);
  int *gen = malloc((size_t)pc->npts * sizeof *gen);
  double *defl = calloc((size_t)pc->npts, sizeof *defl);
  sim_contour_opts co = {sim_v3(0, 0, 0), 0, gen, NULL};
  if (sim_contour_eval(act, pc, path, &mot, &co, dev, &err)) fail_msg("contour: %s", err.msg);
  if (path->surface >= 0 && sim_cut_pass_deflection(act, pc, path, &mot, gen, defl, &err))
    fail_msg("deflection: %s", err.msg);
  for (int k = 0; k < pc->npts; k++)
    if (path->surface >= 0 && pc->pts[k].surface == path->surface) dev[k] += defl[k];
  free(gen);
  free(defl);
  sim_traj_free(&load);
  sim_traj_free(&fine);
  sim_traj_free(&mot);
  sim_traj_free(&own);
}
