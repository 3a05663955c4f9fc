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
 * map is taken exactly when the sub-step path would do plain linear steps.
 *
 * Most cycles are far from every limit, and then the row-by-row check is
 * replaced by a conservative bound: each checked quantity is linear in
 * zeta, so between the reference state zeta_r (the last cycle checked row by
 * row) and the present zeta it moves by at most the bound row times
 * |zeta - zeta_r| (positions taken relative to a rigid motion, along which
 * nothing changes), plus the rounding of both evaluations. When that is
 * below each quantity's distance to its limit at the reference, the row-by-row
 * check would pass too; otherwise it is made (and becomes the reference). */
#include "servo_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Margin against the last-bit difference between the combined and the
 * sub-step evaluation near a boundary: within it the sub-step path decides. */
#define BOUND_MARGIN 1e-9

/* Rigid motion of the positions in zeta: motor angle 1, every other body
 * moved so that no transmission twists. */
static void rigid_motion(const srv_plant *p, double *t) {
  memset(t, 0, sizeof(double) * SRV_CMAX);
  t[0] = 1.0;
  for (int i = 0; i < p->ntrans; i++) t[2 * p->trans[i].b2] = p->trans[i].a1 * t[2 * p->trans[i].b1];
}

/* Bounds of the closed region r of element e shrunk by the margin. */
static void inner_bounds(const srv_plant *p, int e, int r, double *lo, double *hi) {
  double l, h;
  srv_elem_bounds(p, e, &l, &h);
  double m = BOUND_MARGIN * (h - l);
  *lo = r == 0 ? -INFINITY : (r == 1 ? l + m : h + m);
  *hi = r == 2 ? INFINITY : (r == 1 ? h - m : l - m);
}

/* Rows padded to a multiple of 4 in the column-by-column storage (the
 * padding rows are zero), so that a product works on whole blocks of 4. */
static int pad4(int rows) { return (rows + 3) & ~3; }

/* Element q's value as srv_elem_value computes it, and its closed regions
 * as srv_elem_inside tests them (for the start-of-cycle test). */
static void elem_setup(srv_cycle *cy, const srv_plant *p, int q) {
  int e = cy->sw[q];
  double lo, hi;
  if (e < p->nfric) {
    cy->vb1[q] = 2 * p->fric[e].body + 1;
    cy->vb2[q] = -1;
    cy->va1[q] = 1.0;
  } else {
    const srv_trans *t = &p->trans[e - p->nfric];
    cy->vb1[q] = 2 * t->b1;
    cy->vb2[q] = 2 * t->b2;
    cy->va1[q] = t->a1;
  }
  srv_elem_bounds(p, e, &lo, &hi);
  cy->clo[q][0] = -INFINITY;
  cy->chi[q][0] = lo;
  cy->clo[q][1] = lo;
  cy->chi[q][1] = hi;
  cy->clo[q][2] = hi;
  cy->chi[q][2] = INFINITY;
}

/* Offsets of the parts of one mode's block. */
static void layout(srv_cycle *cy) {
  size_t N = (size_t)cy->N;
  cy->off_e = (size_t)pad4(cy->n + 1 + cy->kps) * N;
  cy->off_b = cy->off_e + (size_t)pad4(cy->kps * cy->nsw) * N;
  cy->off_a = cy->off_b + (size_t)pad4(cy->nsw) * N;
  cy->off_ref = cy->off_a + (size_t)cy->nsw * N;
  cy->per_mode = cy->off_ref + N + (size_t)cy->nsw + 1;
}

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
  cy->dq = c->delay / c->kps;
  for (int q = 0; q < cy->nsw; q++) {
    elem_setup(cy, p, q);
    for (int r = 0; r < 3; r++) inner_bounds(p, cy->sw[q], r, &cy->lo[q][r], &cy->hi[q][r]);
  }
  rigid_motion(p, cy->t);
  if (c->kps > SRV_KPS_MAX) return DYN_OK; /* too long a cycle: sub-steps only */
  layout(cy);
  size_t build = (size_t)(cy->n + 1) * cy->N + (size_t)cy->kps * cy->nchk * cy->N;
  /* Only the modes the motion visits are built (a handful): a pool of
   * slots, not a block per mode, keeps the memory (and its first touch)
   * small. Replacing a block only drops its reference, and the reference
   * decides only whether the row-by-row check runs, never its outcome. */
  cy->nslots = p->nmodes < SRV_CYCLE_SLOTS ? p->nmodes : SRV_CYCLE_SLOTS;
  cy->maps = malloc(sizeof *cy->maps * (size_t)cy->nslots * cy->per_mode);
  cy->slot_of = malloc(sizeof *cy->slot_of * (size_t)p->nmodes);
  cy->mode_in = malloc(sizeof *cy->mode_in * (size_t)cy->nslots);
  cy->work = malloc(sizeof(double) * build);
  if (!cy->maps || !cy->slot_of || !cy->mode_in || !cy->work) {
    srv_cycle_free(cy);
    return dyn_err_set(err, DYN_ENOMEM, "servo: out of memory for the cycle maps");
  }
  for (int i = 0; i < p->nmodes; i++) cy->slot_of[i] = -1;
  for (int i = 0; i < cy->nslots; i++) cy->mode_in[i] = -1;
  cy->enabled = 1;
  return DYN_OK;
}

void srv_cycle_free(srv_cycle *cy) {
  if (!cy) return;
  free(cy->maps);
  free(cy->slot_of);
  free(cy->mode_in);
  free(cy->work);
  cy->maps = NULL;
  cy->slot_of = NULL;
  cy->mode_in = NULL;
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

/* Stores `rows` rows of the row-major build w column by column into At
 * (column stride pad4(rows), the padding stays zero); stored row r is built
 * row src0 + (r / per) * step + r % per. A z is then a sum of scaled
 * columns: independent accumulators per row, added in the order of a dot
 * product. */
static void store_t(const double *w, int src0, int step, int per, int rows, int N, double *At) {
  int R4 = pad4(rows);
  for (int r = 0; r < rows; r++) {
    const double *src = w + (size_t)(src0 + (r / per) * step + r % per) * N;
    for (int j = 0; j < N; j++) At[(size_t)j * R4 + r] = src[j];
  }
}

typedef double v4d __attribute__((vector_size(32)));

/* y = A z for the R4 (multiple of 4) rows of A stored column by column
 * (At[j * R4 + r] = A[r][j]), 4 rows at a time. Cloned for AVX2: lane-wise
 * multiplies and adds in the same order as the plain version (no FMA, ISO C
 * contracts nothing), so the result is bit-identical on every machine. */
__attribute__((target_clones("avx2", "default"))) static void mat_vec_t(const double *At, int R4, int N, const double *z,
                                                                        double *y) {
  int b = 0;
  for (; b + 8 <= R4; b += 8) { /* two independent chains hide the add latency */
    v4d a0 = {0, 0, 0, 0}, a1 = a0, c0, c1;
    for (int j = 0; j < N; j++) {
      memcpy(&c0, At + (size_t)j * R4 + b, sizeof c0);
      memcpy(&c1, At + (size_t)j * R4 + b + 4, sizeof c1);
      a0 += c0 * z[j];
      a1 += c1 * z[j];
    }
    memcpy(y + b, &a0, sizeof a0);
    memcpy(y + b + 4, &a1, sizeof a1);
  }
  if (b < R4) {
    v4d acc = {0, 0, 0, 0}, col;
    for (int j = 0; j < N; j++) {
      memcpy(&col, At + (size_t)j * R4 + b, sizeof col);
      acc += col * z[j];
    }
    memcpy(y + b, &acc, sizeof acc);
  }
}

/* Rounding allowance of one dot product of at most SRV_CMAX terms (far above
 * gamma_N = N u), and the relative safety of the bound comparisons. */
#define ROUND_G 1e-13
#define SAFETY 1e-12

/* Bound row of switching element q (its built rows chk + (i nchk + 1 + q) N,
 * i = 0..kps-1): a[j] = max_i |c_ij|; b[j] = a[j] (1 + G) for j > 0 (the
 * change along |dzeta| and the rounding on it) and b[0] bounds |c_i . t|
 * (the change along the rigid motion, computed with its rounding) plus the
 * rounding on the rigid part. */
static void bound_row(const srv_cycle *cy, const double *chk, int q, double *a, double *b) {
  int N = cy->N;
  double tmax = 0, at = 0;
  for (int j = 0; j < N; j++) a[j] = 0;
  for (int i = 0; i < cy->kps; i++) {
    const double *c = chk + (size_t)(i * cy->nchk + 1 + q) * N;
    double ct = 0, act = 0;
    for (int j = 0; j < N; j++) {
      a[j] = fmax(a[j], fabs(c[j]));
      ct += c[j] * cy->t[j];
      act += fabs(c[j] * cy->t[j]);
    }
    tmax = fmax(tmax, fabs(ct) + ROUND_G * act);
  }
  for (int j = 0; j < N; j++) {
    b[j] = a[j] * (1.0 + ROUND_G);
    at += a[j] * fabs(cy->t[j]);
  }
  b[0] = tmax + ROUND_G * at;
}

/* Splits the built rows w of a mode (map, then per sub-step torque and
 * element rows) into its block: map and torque rows together, element rows,
 * bound rows (all column by column), raw |coefficient| rows; no reference. */
static void store_mode(const srv_cycle *cy, const double *w, double *blk) {
  int n = cy->n, N = cy->N, kps = cy->kps, nsw = cy->nsw, m = n + 1;
  const double *chk = w + (size_t)m * N;
  double b[SRV_NELEM * SRV_CMAX], mu[(SRV_NMAX + 1 + SRV_KPS_MAX) * SRV_CMAX];
  memcpy(mu, w, sizeof(double) * m * N);
  for (int i = 0; i < kps; i++) memcpy(mu + (size_t)(m + i) * N, chk + (size_t)i * cy->nchk * N, sizeof(double) * N);
  store_t(mu, 0, 1, 1, m + kps, N, blk);
  store_t(chk, 1, cy->nchk, nsw, kps * nsw, N, blk + cy->off_e);
  for (int q = 0; q < nsw; q++) bound_row(cy, chk, q, blk + cy->off_a + (size_t)q * N, b + q * N);
  store_t(b, 0, 1, 1, nsw, N, blk + cy->off_b);
  blk[cy->off_ref + N + nsw] = 0.0;
}

/* The block of mode idx, built on first use (into a free slot, or the
 * oldest one's when all are taken). */
static double *mode_block(srv_cycle *cy, srv_plant *p, const int *region, int idx) {
  int slot = cy->slot_of[idx];
  if (slot < 0) {
    slot = cy->next_slot;
    cy->next_slot = (slot + 1) % cy->nslots;
    if (cy->mode_in[slot] >= 0) cy->slot_of[cy->mode_in[slot]] = -1;
    cy->mode_in[slot] = idx;
    cy->slot_of[idx] = slot;
    double *blk = cy->maps + (size_t)slot * cy->per_mode;
    memset(blk, 0, sizeof(double) * cy->per_mode); /* the padding rows must be zero */
    build_mode(cy, p, region, cy->work);
    store_mode(cy, cy->work, blk);
  }
  return cy->maps + (size_t)slot * cy->per_mode;
}

/* Torque commands u[0..kps-1]: 1 if every |u_i| <= umax (NaN fails); *um
 * the largest |u_i|. */
static int torque_ok(const srv_cycle *cy, const double *u, double *um) {
  int ok = 1;
  *um = 0;
  for (int i = 0; i < cy->kps; i++) {
    double au = fabs(u[i]);
    ok &= au <= cy->umax;
    *um = au > *um ? au : *um;
  }
  return ok;
}

/* Element rows at z, branch-free (NaN fails every comparison): 1 if every
 * element stays inside its shrunk region at the end of every sub-step;
 * dist[q] the smallest distance of element q to its limits. */
static int elems_exact(const srv_cycle *cy, const double *blk, const double *z, const int *region, double *dist) {
  int nsw = cy->nsw, R = cy->kps * nsw, ok = 1;
  double v[SRV_KPS_MAX * SRV_NELEM], lo[SRV_NELEM], hi[SRV_NELEM];
  for (int q = 0; q < nsw; q++) {
    lo[q] = cy->lo[q][region[cy->sw[q]]];
    hi[q] = cy->hi[q][region[cy->sw[q]]];
    dist[q] = INFINITY;
  }
  mat_vec_t(blk + cy->off_e, pad4(R), cy->N, z, v);
  for (int r = 0; r < R; r++) {
    int q = r % nsw;
    double a = v[r] - lo[q], b = hi[q] - v[r], m = a < b ? a : b;
    ok &= (v[r] >= lo[q]) & (v[r] <= hi[q]);
    dist[q] = m < dist[q] ? m : dist[q];
  }
  return ok;
}

/* Makes z (elements just checked row by row) the reference of its mode:
 * each element's distance to its limits less the rounding of this and of a
 * later evaluation on the reference part (2 G sum_j a_qj |z_j|). */
static void set_reference(const srv_cycle *cy, double *blk, const double *z, const double *dist) {
  int N = cy->N;
  double *ref = blk + cy->off_ref;
  for (int q = 0; q < cy->nsw; q++) {
    const double *a = blk + cy->off_a + (size_t)q * N;
    double az = 0;
    for (int j = 0; j < N; j++) az += a[j] * fabs(z[j]);
    ref[N + q] = (dist[q] - 2.0 * ROUND_G * az) * (1.0 - SAFETY);
  }
  memcpy(ref, z, sizeof(double) * N);
  ref[N + cy->nsw] = 1.0;
}

/* Bound check of the elements at z against the mode's reference r: the
 * change of every element row is at most b_q . |z - r| (positions relative
 * to the rigid motion t, the rigid part |z_0 - r_0| in slot 0). 1 if every
 * element is then certainly inside its shrunk region at the end of every
 * sub-step (the row-by-row check would pass); 0 when that is not certain or
 * there is no reference. */
static int elems_bounded(const srv_cycle *cy, const double *blk, const double *z) {
  int N = cy->N, ok = 1;
  const double *ref = blk + cy->off_ref;
  double a[SRV_CMAX], bq[SRV_NELEM + 3];
  if (ref[N + cy->nsw] == 0) return 0;
  double d0 = z[0] - ref[0];
  a[0] = fabs(d0);
  for (int j = 1; j < N; j++) a[j] = fabs((z[j] - ref[j]) - d0 * cy->t[j]);
  mat_vec_t(blk + cy->off_b, pad4(cy->nsw), N, a, bq);
  for (int q = 0; q < cy->nsw; q++) ok &= bq[q] * (1.0 + SAFETY) < ref[N + q];
  return ok;
}

/* Is x inside the closed region of every switching element (as
 * srv_elem_inside decides; NaN is outside)? */
static int start_inside(const srv_cycle *cy, const double *x, const int *region) {
  int ok = 1;
  for (int q = 0; q < cy->nsw; q++) {
    int r = region[cy->sw[q]];
    double v = cy->vb2[q] < 0 ? x[cy->vb1[q]] : cy->va1[q] * x[cy->vb1[q]] - x[cy->vb2[q]];
    ok &= (v >= cy->clo[q][r]) & (v <= cy->chi[q][r]);
  }
  return ok;
}

/* Cycle state zeta of position cycle k from x and the controller. The
 * setpoints are srv_ctrl_speed_setpoint at samples k kps (wA) and k kps +
 * kps - 1 (wB) with one division: with delay = dq kps + d, wB is the
 * setpoint of position cycle k - dq, wA (d > 0) the one before (0 before
 * the first). */
static void cycle_state(const srv_cycle *cy, const srv_ctrl *c, long k, const double *x, double *z) {
  int n = cy->n;
  long m = k - cy->dq;
  double wA = 0, wB = 0;
  if (m >= 0) {
    int r = (int)(m % c->ring_n);
    wB = c->ring[r];
    wA = cy->d == 0 ? wB : (m >= 1 ? c->ring[r == 0 ? c->ring_n - 1 : r - 1] : 0.0);
  }
  memcpy(z, x, sizeof(double) * n);
  z[n] = c->S;
  z[n + 1] = wA;
  z[n + 2] = wB;
  z[n + 3] = 1.0;
}

/* One product gives the new state, the new integral and every torque
 * command; the elements are checked by the bound when it is conclusive,
 * else row by row (and z becomes the mode's reference). */
int srv_cycle_try(srv_cycle *cy, srv_plant *p, srv_ctrl *c, long k, double *x, const int *region,
                  double *max_torque) {
  if (!cy->enabled) return 0;
  int n = cy->n;
  double z[SRV_CMAX], y[SRV_NMAX + 4 + SRV_KPS_MAX], dist[SRV_NELEM], um;
  if (!start_inside(cy, x, region)) return 0;
  double *blk = mode_block(cy, p, region, srv_mode_index(p, region));
  cycle_state(cy, c, k, x, z);
  mat_vec_t(blk, pad4(n + 1 + cy->kps), cy->N, z, y);
  if (!torque_ok(cy, y + n + 1, &um)) return 0;
  if (!elems_bounded(cy, blk, z)) {
    if (!elems_exact(cy, blk, z, region, dist)) return 0;
    set_reference(cy, blk, z, dist);
    cy->exact++;
  }
  memcpy(x, y, sizeof(double) * n);
  c->S = y[n];
  if (um > *max_torque) *max_torque = um;
  cy->used++;
  return 1;
}
