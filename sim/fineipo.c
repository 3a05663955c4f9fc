#include "sim/fineipo.h"

#include <math.h>

/* Hermite slope of one axis at sample i (units per sample). */
static double slope(const sim_traj *c, int i, int ax) {
  const double *q = c->q;
  if (c->n < 2) return 0.0;
  if (i == 0) return q[SIM_NAXES + ax] - q[ax];
  if (i == c->n - 1) return q[i * SIM_NAXES + ax] - q[(i - 1) * SIM_NAXES + ax];
  return 0.5 * (q[(i + 1) * SIM_NAXES + ax] - q[(i - 1) * SIM_NAXES + ax]);
}

static double hermite(double p0, double p1, double m0, double m1, double s) {
  double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1;
}

int sim_fine_interp(const sim_traj *cmd, double dt, sim_traj *fine, dyn_err *err) {
  double r = cmd->dt / dt;
  int k = (int)floor(r + 0.5);
  if (k < 1 || fabs(r - k) > 1e-9)
    return dyn_err_set(err, DYN_EINVAL, "fine interpolation: %g s is not a whole multiple of %g s", cmd->dt, dt);
  int n = (cmd->n - 1) * k + 1;
  int rc = sim_traj_alloc(fine, n, dt, err);
  if (rc) return rc;
  for (int i = 0; i < n; i++) {
    int seg = i / k;
    if (seg >= cmd->n - 1) seg = cmd->n - 2 < 0 ? 0 : cmd->n - 2;
    double s = (double)(i - seg * k) / k;
    int j = cmd->n > 1 ? seg + 1 : seg;
    fine->u[i] = cmd->u[seg] + s * (cmd->u[j] - cmd->u[seg]);
    for (int ax = 0; ax < SIM_NAXES; ax++)
      fine->q[i * SIM_NAXES + ax] = hermite(cmd->q[seg * SIM_NAXES + ax], cmd->q[j * SIM_NAXES + ax],
                                            slope(cmd, seg, ax), slope(cmd, j, ax), s);
  }
  return DYN_OK;
}
