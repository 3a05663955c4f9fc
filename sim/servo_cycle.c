/* Combined map of one position-control cycle (docs/servo-model.md,
 * "Combined cycle maps").
 *
 * While neither the mode nor the torque limit changes, one speed-loop
 * sub-step is linear in zeta = [x; S; wA; wB; 1]: the unsaturated PI gives
 * u = kvp e + (kvp/ti) (S + Ts e) with e = w - w_m, the plant step is the
 * cached exact map [x; u; 1] -> x. The kps sub-steps of a position cycle
 * multiply into one map per mode. Whether the cycle really stays linear is
 * checked on the same footing: the torque command of every sub-step and the
 * value of every switching element at the end of every sub-step are rows of
 * a precomputed matrix applied to zeta. These are exactly the quantities the
 * sub-step path tests (it switches only when an end-of-step state is outside
 * its region, and clamps only when |u| exceeds the limit), so the combined
 * map is taken exactly when the sub-step path would do plain linear steps. */
#include "servo_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Margin against the last-bit difference between the combined and the
 * sub-step evaluation near a boundary: within it the sub-step path decides. */
#define BOUND_MARGIN 1e-9

int srv_cycle_init(srv_cycle *cy, const srv_plant *p, const srv_ctrl *c, dyn_err *err) {
  memset(cy, 0, sizeof *cy);
  cy->n = p->n;
  cy->N = p->n + 4;
  cy->kps = c->kps;
  cy->d = c->delay % c->kps;
  cy->kvp = c->kvp;
  cy->ti = c->ti;
  cy->Ts = c->Ts;
  cy->umax = c->tmax * (1.0 - BOUND_MARGIN);
  for (int e = 0; e < p->nelem; e++)
    if (p->can_switch[e]) cy->sw[cy->nsw++] = e;
  cy->nchk = 1 + cy->nsw;
  if (c->kps > SRV_KPS_MAX) return DYN_OK; /* too long a cycle: sub-steps only */
  cy->per_mode = (size_t)(cy->n + 1) * cy->N + (size_t)cy->kps * cy->nchk * cy->N;
  cy->maps = calloc((size_t)p->nmodes * cy->per_mode, sizeof *cy->maps);
  cy->have = calloc((size_t)p->nmodes, 1);
  cy->work = malloc(sizeof(double) * cy->per_mode);
  if (!cy->maps || !cy->have || !cy->work) {
    srv_cycle_free(cy);
    return dyn_err_set(err, DYN_ENOMEM, "servo: out of memory for the cycle maps");
  }
  cy->enabled = 1;
  return DYN_OK;
}

void srv_cycle_free(srv_cycle *cy) {
  if (!cy) return;
  free(cy->maps);
  free(cy->have);
  free(cy->work);
  cy->maps = NULL;
  cy->have = NULL;
  cy->work = NULL;
  cy->enabled = 0;
}

/* out = row * P (row vector of length N times the N x N matrix P). */
static void row_times(const double *row, const double *P, int N, double *out) {
  for (int j = 0; j < N; j++) {
    double s = 0;
    for (int k = 0; k < N; k++) s += row[k] * P[k * N + j];
    out[j] = s;
  }
}

/* The map of one sub-step with setpoint column wi: G (N x N) and the row of
 * its torque command U (both acting on the cycle state before the step). */
static void substep_map(const srv_cycle *cy, const double *Phi, int wi, double *G, double *U) {
  int n = cy->n, N = cy->N;
  double E[SRV_CMAX] = {0}, S[SRV_CMAX] = {0};
  E[wi] = 1.0;
  E[1] = -1.0;
  S[n] = 1.0;
  for (int j = 0; j < N; j++) S[j] += cy->Ts * E[j];
  for (int j = 0; j < N; j++) U[j] = cy->kvp * E[j] + cy->kvp / cy->ti * S[j];
  memset(G, 0, sizeof(double) * N * N);
  for (int r = 0; r < n; r++) {
    const double *ph = Phi + r * (n + 2);
    for (int j = 0; j < n; j++) G[r * N + j] = ph[j];
    for (int j = 0; j < N; j++) G[r * N + j] += ph[n] * U[j];
    G[r * N + n + 3] += ph[n + 1];
  }
  memcpy(G + n * N, S, sizeof(double) * N);
  for (int r = n + 1; r < N; r++) G[r * N + r] = 1.0;
}

/* Fills the combined map and the check rows of mode `region` into out. */
static void build_mode(const srv_cycle *cy, srv_plant *p, const int *region, double *out) {
  int n = cy->n, N = cy->N;
  double P[SRV_CMAX * SRV_CMAX] = {0}, T[SRV_CMAX * SRV_CMAX], G[SRV_CMAX * SRV_CMAX], U[SRV_CMAX];
  double L[SRV_NELEM][SRV_CMAX] = {{0}}, unit[SRV_NMAX];
  /* The element values are linear in x: their coefficients from unit states. */
  for (int q = 0; q < cy->nsw; q++)
    for (int j = 0; j < n; j++) {
      memset(unit, 0, sizeof unit);
      unit[j] = 1.0;
      L[q][j] = srv_elem_value(p, cy->sw[q], unit);
    }
  const double *Phi = srv_step_map(p, region);
  double *chk = out + (size_t)(n + 1) * N;
  for (int r = 0; r < N; r++) P[r * N + r] = 1.0;
  for (int i = 0; i < cy->kps; i++) {
    substep_map(cy, Phi, i < cy->d ? n + 1 : n + 2, G, U);
    row_times(U, P, N, chk);
    chk += N;
    for (int r = 0; r < N; r++) row_times(G + r * N, P, N, T + r * N);
    memcpy(P, T, sizeof(double) * N * N);
    for (int q = 0; q < cy->nsw; q++) {
      row_times(L[q], P, N, chk);
      chk += N;
    }
  }
  memcpy(out, P, sizeof(double) * (n + 1) * N);
}

/* Stores the rows x N matrix A (row-major) column by column into At, so that
 * A z is a sum of scaled columns: independent accumulators per row (the
 * compiler vectorises it) and the same order of additions as a dot product. */
static void transpose(const double *A, int rows, int N, double *At) {
  for (int r = 0; r < rows; r++)
    for (int j = 0; j < N; j++) At[j * rows + r] = A[r * N + j];
}

/* y = A z for A stored column by column (At[j * rows + r] = A[r][j]).
 * Cloned for AVX2 (4 rows at a time): separate multiplies and adds in the
 * same order as the plain version (no FMA, ISO C contracts nothing), so the
 * result is bit-identical on every machine. */
__attribute__((target_clones("avx2", "default"))) static void mat_vec_t(const double *At, int rows, int N, const double *z, double *y) {
  for (int r = 0; r < rows; r++) y[r] = 0;
  for (int j = 0; j < N; j++) {
    const double *col = At + (size_t)j * rows;
    double zj = z[j];
    for (int r = 0; r < rows; r++) y[r] += col[r] * zj;
  }
}

/* Bounds of the closed region of element e shrunk by the margin. */
static void inner_bounds(const srv_plant *p, int e, int r, double *lo, double *hi) {
  double l, h;
  srv_elem_bounds(p, e, &l, &h);
  double m = BOUND_MARGIN * (h - l);
  *lo = r == 0 ? -INFINITY : (r == 1 ? l + m : h + m);
  *hi = r == 2 ? INFINITY : (r == 1 ? h - m : l - m);
}

int srv_cycle_try(srv_cycle *cy, srv_plant *p, srv_ctrl *c, long k, double *x, const int *region,
                  double *max_torque) {
  if (!cy->enabled) return 0;
  int n = cy->n, N = cy->N, nsw = cy->nsw;
  double lo[SRV_NELEM], hi[SRV_NELEM], z[SRV_CMAX];
  for (int q = 0; q < nsw; q++) {
    if (!srv_elem_inside(p, cy->sw[q], region[cy->sw[q]], x)) return 0;
    inner_bounds(p, cy->sw[q], region[cy->sw[q]], &lo[q], &hi[q]);
  }
  int idx = srv_mode_index(p, region);
  double *map = cy->maps + (size_t)idx * cy->per_mode;
  if (!cy->have[idx]) {
    build_mode(cy, p, region, cy->work);
    transpose(cy->work, n + 1, N, map);
    transpose(cy->work + (size_t)(n + 1) * N, cy->kps * cy->nchk, N, map + (size_t)(n + 1) * N);
    cy->have[idx] = 1;
  }
  memcpy(z, x, sizeof(double) * n);
  z[n] = c->S;
  z[n + 1] = srv_ctrl_speed_setpoint(c, k * cy->kps);
  z[n + 2] = srv_ctrl_speed_setpoint(c, k * cy->kps + cy->kps - 1);
  z[n + 3] = 1.0;
  int R = cy->kps * cy->nchk;
  double v[SRV_KPS_MAX * (1 + SRV_NELEM)], xn[SRV_NMAX + 1];
  mat_vec_t(map + (size_t)(n + 1) * N, R, N, z, v);
  /* Branch-free check of every sub-step; NaN fails every comparison. */
  int ok = 1;
  double um = 0;
  for (int i = 0; i < cy->kps; i++) {
    const double *vi = v + i * cy->nchk;
    double au = fabs(vi[0]);
    ok &= au <= cy->umax;
    um = au > um ? au : um;
    for (int q = 0; q < nsw; q++) ok &= (vi[1 + q] >= lo[q]) & (vi[1 + q] <= hi[q]);
  }
  if (!ok) return 0;
  mat_vec_t(map, n + 1, N, z, xn);
  memcpy(x, xn, sizeof(double) * n);
  c->S = xn[n];
  if (um > *max_torque) *max_torque = um;
  cy->used++;
  return 1;
}
