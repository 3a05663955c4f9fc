#include "sim/traj.h"

#include <stdlib.h>
#include <string.h>

int sim_traj_alloc(sim_traj *t, int n, double dt, dyn_err *err) {
  memset(t, 0, sizeof *t);
  if (n <= 0) return dyn_err_set(err, DYN_EINVAL, "trajectory: %d samples", n);
  t->u = calloc((size_t)n, sizeof *t->u);
  t->q = calloc((size_t)n * SIM_NAXES, sizeof *t->q);
  if (!t->u || !t->q) {
    sim_traj_free(t);
    return dyn_err_set(err, DYN_ENOMEM, "trajectory: out of memory for %d samples", n);
  }
  t->n = n;
  t->dt = dt;
  return DYN_OK;
}

void sim_traj_free(sim_traj *t) {
  if (!t) return;
  free(t->u);
  free(t->q);
  memset(t, 0, sizeof *t);
}
