/* The whole forward model in one call: test piece -> cutter locations ->
 * feed planning -> fine interpolation -> servo simulation of every axis ->
 * contour error at the measuring points, per zone (method.md sec. 3). */
#ifndef SIM_SIMULATE_H
#define SIM_SIMULATE_H

#include "dynacc/err.h"
#include "sim/contour.h"
#include "sim/machine.h"
#include "sim/piece.h"
#include "sim/toolpath.h"
#include "sim/traj.h"

/* Version of the forward model: part of every cache key, raised whenever a
 * change of the model changes its results. */
#define SIM_MODEL_VERSION "2"

typedef struct sim_run_opts {
  int piece;          /* SIM_PIECE_S (default), SIM_PIECE_CONE, SIM_PIECE_CIRCLE */
  int ideal;          /* 1: ideal axes (actual = setpoint); the total then equals geom */
  int keep_motion;    /* 1: keep setpoints and actual positions of every pass (for --trace) */
  double noise;       /* m, standard deviation of measurement noise added to dev (0: none) */
  unsigned long seed; /* seed of the noise generator (reproducible) */
} sim_run_opts;

/* Defaults: S piece, servo model on, no motion kept, no noise, seed 1. */
void sim_run_opts_init(sim_run_opts *o);

typedef struct sim_result {
  sim_piece piece;                  /* the piece and its measuring plan (owned) */
  double *dev;                      /* m, deviation of the cut per measuring point (+ noise) */
  double *geom;                     /* m, deviation with ideal axes (flank-milling principle error) */
  sim_zone_stat zone[SIM_MAX_ZONES];/* statistics of dev per zone */
  sim_zone_stat geom_zone[SIM_MAX_ZONES];
  double mean_abs, max_abs;         /* m, over all points, of dev */
  double geom_mean_abs, geom_max_abs;
  double feed;                      /* m/s, the programmed feed used */
  double cut_time;                  /* s, duration of all passes */
  int npass;
  sim_traj setpoint[SIM_MAX_SURF];  /* keep_motion: position-control setpoints per pass */
  sim_traj actual[SIM_MAX_SURF];    /* keep_motion: actual positions per pass */
} sim_result;

/* Runs the forward model of machine m. r is filled (free with
 * sim_result_free, also after a failure). Errors name the stage (e.g.
 * "pass 2: IK: ..." or "pass 1: axis X: diverging ..."). */
int sim_run(const sim_machine *m, const sim_run_opts *o, sim_result *r, dyn_err *err);
void sim_result_free(sim_result *r);

#endif
