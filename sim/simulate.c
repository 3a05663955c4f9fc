/* The forward-model pipeline (method.md sec. 3, the paper's Fig. 8). */
#include "sim/simulate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim/feed.h"
#include "sim/fineipo.h"
#include "sim/noise.h"
#include "sim/servo.h"

void sim_run_opts_init(sim_run_opts *o) {
  memset(o, 0, sizeof *o);
  o->piece = SIM_PIECE_S;
  o->seed = 1;
}

void sim_result_free(sim_result *r) {
  if (!r) return;
  sim_piece_free(&r->piece);
  free(r->dev);
  free(r->geom);
  for (int i = 0; i < SIM_MAX_SURF; i++) {
    sim_traj_free(&r->setpoint[i]);
    sim_traj_free(&r->actual[i]);
  }
  memset(r, 0, sizeof *r);
}

/* Plans one pass and runs it through the servo model (or ideal axes). */
static int run_pass(const sim_machine *m, const sim_run_opts *o, const sim_path *path, sim_traj *set,
                    sim_traj *act, dyn_err *err) {
  sim_traj cmd;
  int rc = sim_feed_plan(m, path, m->proc.feed, m->ctl.ipo_cycle, &cmd, err);
  if (rc) return rc;
  if (o->ideal) {
    rc = sim_fine_interp(&cmd, m->ctl.posctrl_cycle, set, err);
    if (!rc) rc = sim_traj_copy(act, set, err);
  } else {
    rc = sim_servo_follow(m, &cmd, NULL, set, act, err);
  }
  sim_traj_free(&cmd);
  return rc;
}

static int alloc_result(sim_result *r, dyn_err *err) {
  r->dev = calloc((size_t)r->piece.npts, sizeof *r->dev);
  r->geom = calloc((size_t)r->piece.npts, sizeof *r->geom);
  if (!r->dev || !r->geom) return dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory");
  return DYN_OK;
}

/* Cuts every pass: the deviation with ideal axes (the setpoints themselves)
 * and with the actual motion. */
static int cut_passes(const sim_machine *m, const sim_run_opts *o, const sim_toolpath *tp, sim_result *r,
                      dyn_err *err) {
  for (int p = 0; p < tp->npass; p++) {
    sim_traj set = {0}, act = {0};
    const sim_path *path = &tp->pass[p];
    int rc = run_pass(m, o, path, &set, &act, err);
    if (!rc) rc = sim_contour_eval(m, &r->piece, path, &set, NULL, r->geom, err);
    if (!rc) rc = sim_contour_eval(m, &r->piece, path, &act, NULL, r->dev, err);
    if (!rc) r->cut_time += (set.n - 1) * set.dt;
    if (!rc && o->keep_motion) {
      r->setpoint[p] = set;
      r->actual[p] = act;
    } else {
      sim_traj_free(&set);
      sim_traj_free(&act);
    }
    if (rc) return dyn_err_prefix(err, "pass %d", p + 1);
  }
  r->npass = tp->npass;
  return DYN_OK;
}

static void add_noise(const sim_run_opts *o, sim_result *r) {
  if (o->noise <= 0) return;
  sim_noise gen;
  sim_noise_seed(&gen, o->seed);
  for (int i = 0; i < r->piece.npts; i++) r->dev[i] += o->noise * sim_noise_gauss(&gen);
}

int sim_run(const sim_machine *m, const sim_run_opts *o, sim_result *r, dyn_err *err) {
  sim_run_opts def;
  if (!o) {
    sim_run_opts_init(&def);
    o = &def;
  }
  memset(r, 0, sizeof *r);
  r->feed = m->proc.feed;
  int rc = sim_piece_build(m, o->piece, &r->piece, err);
  if (rc) return rc;
  rc = alloc_result(r, err);
  if (rc) return rc;
  sim_toolpath tp;
  rc = sim_toolpath_build(m, &r->piece, &tp, err);
  if (rc) return rc;
  rc = cut_passes(m, o, &tp, r, err);
  sim_toolpath_free(&tp);
  if (rc) return rc;
  add_noise(o, r);
  sim_zone_stats(&r->piece, r->dev, r->zone, &r->mean_abs, &r->max_abs);
  sim_zone_stats(&r->piece, r->geom, r->geom_zone, &r->geom_mean_abs, &r->geom_max_abs);
  return DYN_OK;
}
