/* Combined map of one position-control cycle (docs/servo-model.md,
 * "Combined cycle maps").
 *
 * While neither the mode nor the torque limit changes, one speed-loop
 * sub-step is linear in zeta = [x; S; wA; wB; 1] (with the load disturbance
 * [x; S; wA; wB; 1; d]: d is held over the position cycle): the unsaturated
 * PI gives u = kvp e + (kvp/ti) (S + Ts e) with e = w - w_m, the plant step
 * is the cached exact map [x; u; 1 (; d)] -> x. The kps sub-steps of a position cycle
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
 * check would pass too; otherwise it is made (and becomes the reference).
 * The elements and the torque have references of their own: the torque's
 * limit is the lower of the torque limit and the largest |u| so far (below
 * it the rows would change nothing), which is close to the command during
 * accelerations, so its reference is refreshed far more often. */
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
    cy->vb2[q] = cy->cpad - 1; /* the zero padding of the cycle state */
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

/* The rows of a mode's block, in this order in its slot of the pool: map,
 * torque, elem (sizes rows_* N), elem_bound (4 N), torque_bound (cpad),
 * elem_abs and torque_abs ((nsw + 1) N, padded to 4). Every part is a
 * multiple of 4 doubles long, a slot a multiple of 8: each part starts on a
 * 32-byte boundary of the 64-byte aligned pool. */
static void slot_layout(srv_cycle *cy) {
  size_t N = (size_t)cy->N;
  cy->rows_map = pad4(cy->n + 1);
  cy->rows_torque = pad4(cy->kps);
  cy->rows_elem = pad4(cy->kps * cy->nsw);
  size_t rows = (size_t)cy->rows_map * N + (size_t)cy->rows_torque * N + (size_t)cy->rows_elem * N + 4 * N +
                (size_t)cy->cpad + (size_t)pad4((cy->nsw + 1) * cy->N);
  cy->slot_doubles = (rows + 7) & ~(size_t)7;
}

/* Points the rows of block mb at slot `slot` of the pool. */
static void slot_attach(const srv_cycle *cy, srv_cycle_mode *mb, int slot) {
  size_t N = (size_t)cy->N;
  double *r = cy->pool + (size_t)slot * cy->slot_doubles;
  mb->map = r;
  mb->torque = mb->map + (size_t)cy->rows_map * N;
  mb->elem = mb->torque + (size_t)cy->rows_torque * N;
  mb->elem_bound = mb->elem + (size_t)cy->rows_elem * N;
  mb->torque_bound = mb->elem_bound + 4 * N;
  mb->elem_abs = mb->torque_bound + cy->cpad;
  mb->torque_abs = mb->elem_abs + (size_t)cy->nsw * N;
}

int srv_cycle_init(srv_cycle *cy, const srv_plant *p, const srv_ctrl *c, dyn_err *err) {
  memset(cy, 0, sizeof *cy);
  cy->n = p->n;
  cy->nd = p->nd;
  cy->N = p->n + 4 + p->nd;
  cy->cpad = (cy->N + 4) & ~3; /* 12 (N = 9, 10, 11) or 16 (N = 12): room for a zero beyond N */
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
  memcpy(cy->tr, cy->t, sizeof cy->t);
  cy->tr[0] = 0.0; /* |dzeta - dzeta_0 t| with the rigid part |dzeta_0| itself in slot 0 */
  /* too long a cycle, or more switching elements than the bound's block of 4: sub-steps only */
  if (c->kps > SRV_KPS_MAX || cy->nsw > 4) return DYN_OK;
  slot_layout(cy);
  size_t build = (size_t)(cy->n + 1) * cy->N + (size_t)cy->kps * cy->nchk * cy->N;
  /* Only the modes the motion visits are built (a handful): a pool of
   * slots, not a block per mode, keeps the memory (and its first touch)
   * small. Replacing a block only drops its reference, and the reference
   * decides only whether the row-by-row check runs, never its outcome. */
  cy->nslots = p->nmodes < SRV_CYCLE_SLOTS ? p->nmodes : SRV_CYCLE_SLOTS;
  cy->pool = aligned_alloc(64, sizeof *cy->pool * (size_t)cy->nslots * cy->slot_doubles);
  cy->slots = malloc(sizeof *cy->slots * (size_t)cy->nslots);
  cy->by_mode = calloc((size_t)p->nmodes, sizeof *cy->by_mode);
  cy->work = malloc(sizeof(double) * build);
  if (!cy->pool || !cy->slots || !cy->by_mode || !cy->work) {
    srv_cycle_free(cy);
    return dyn_err_set(err, DYN_ENOMEM, "servo: out of memory for the cycle maps");
  }
  cy->enabled = 1;
  return DYN_OK;
}

void srv_cycle_free(srv_cycle *cy) {
  if (!cy) return;
  free(cy->pool);
  free(cy->slots);
  free(cy->by_mode);
  free(cy->work);
  cy->pool = NULL;
  cy->slots = NULL;
  cy->by_mode = NULL;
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
  int n = cy->n, N = cy->N, w = n + 2 + cy->nd;
  double E[SRV_CMAX] = {0}, S[SRV_CMAX] = {0};
  E[wi] = 1.0;
  E[1] = -1.0;
  S[n] = 1.0;
  for (int j = 0; j < N; j++) S[j] += cy->Ts * E[j];
  for (int j = 0; j < N; j++) U[j] = cy->kvp * E[j] + cy->kvp / cy->ti * S[j];
  memset(G, 0, sizeof(double) * N * N);
  for (int r = 0; r < n; r++) {
    const double *ph = Phi + r * w;
    for (int j = 0; j < n; j++) G[r * N + j] = ph[j];
    for (int j = 0; j < N; j++) G[r * N + j] += ph[n] * U[j];
    G[r * N + n + 3] += ph[n + 1];
    if (cy->nd) G[r * N + n + 4] += ph[n + 2]; /* the load disturbance, held over the cycle */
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
 * (column stride R4 >= rows, the padding stays zero); stored row r is built
 * row src0 + (r / per) * step + r % per. A z is then a sum of scaled
 * columns: independent accumulators per row, added in the order of a dot
 * product. */
static void store_t(const double *w, int src0, int step, int per, int rows, int N, int R4, double *At) {
  for (int r = 0; r < rows; r++) {
    const double *src = w + (size_t)(src0 + (r / per) * step + r % per) * N;
    for (int j = 0; j < N; j++) At[(size_t)j * R4 + r] = src[j];
  }
}

/* The two vector loops below (the products with stored rows and the bound
 * sums) come in two forms with the same arithmetic: GCC vectors of 4
 * doubles, cloned for AVX2 (the default build), and, with DYNACC_PORTABLE
 * (CMake option), plain C loops over the 4 (or 8) lanes, without vector
 * extensions or target_clones. Every lane is its own chain of multiplies
 * and adds in the same order, and the one horizontal sum is written out the
 * same way, so both forms give the same bits (no FMA: ISO C and
 * -ffp-contract=off contract nothing). */
#ifdef DYNACC_PORTABLE
#define SRV_CLONED
#else
#define SRV_CLONED __attribute__((target_clones("avx2", "default")))
typedef double v4d __attribute__((vector_size(32)));
typedef unsigned long long v4u __attribute__((vector_size(32)));
/* An unaligned load of 4 doubles (a macro: a function returning a 32-byte
 * vector would change the ABI of the non-AVX clone). */
#define LOAD4(v, p) memcpy(&(v), (p), sizeof(v))
#endif

/* y = A z for the R4 (multiple of 4) rows of A stored column by column
 * (At[j * R4 + r] = A[r][j]), 4 rows at a time: row r is the sum over j =
 * 0..N-1 of At[j R4 + r] z[j], started at 0 and added in the order of j. */
static inline __attribute__((always_inline)) void mat_vec_body(const double *At, int R4, int N, const double *z,
                                                               double *y) {
  int b = 0;
#ifdef DYNACC_PORTABLE
  for (; b + 8 <= R4; b += 8) {
    double a[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int j = 0; j < N; j++) {
      const double *c = At + (size_t)j * R4 + b;
      for (int l = 0; l < 8; l++) a[l] += c[l] * z[j];
    }
    memcpy(y + b, a, sizeof a);
  }
  if (b < R4) {
    double a[4] = {0, 0, 0, 0};
    for (int j = 0; j < N; j++) {
      const double *c = At + (size_t)j * R4 + b;
      for (int l = 0; l < 4; l++) a[l] += c[l] * z[j];
    }
    memcpy(y + b, a, sizeof a);
  }
#else
  for (; b + 8 <= R4; b += 8) { /* two independent chains hide the add latency */
    v4d a0 = {0, 0, 0, 0}, a1 = a0, c0, c1;
    for (int j = 0; j < N; j++) {
      LOAD4(c0, At + (size_t)j * R4 + b);
      LOAD4(c1, At + (size_t)j * R4 + b + 4);
      a0 += c0 * z[j];
      a1 += c1 * z[j];
    }
    memcpy(y + b, &a0, sizeof a0);
    memcpy(y + b + 4, &a1, sizeof a1);
  }
  if (b < R4) {
    v4d acc = {0, 0, 0, 0}, col;
    for (int j = 0; j < N; j++) {
      LOAD4(col, At + (size_t)j * R4 + b);
      acc += col * z[j];
    }
    memcpy(y + b, &acc, sizeof acc);
  }
#endif
}

/* The cycle states of the linear (N = 9) and the rotary axes (N = 11), and
 * with the load disturbance (10, 12), get their own copies with the column
 * loop unrolled (the same operations). */
SRV_CLONED static void mat_vec_t(const double *At, int R4, int N, const double *z, double *y) {
  if (N == 9)
    mat_vec_body(At, R4, 9, z, y);
  else if (N == 11)
    mat_vec_body(At, R4, 11, z, y);
  else if (N == 10)
    mat_vec_body(At, R4, 10, z, y);
  else if (N == 12)
    mat_vec_body(At, R4, 12, z, y);
  else
    mat_vec_body(At, R4, N, z, y);
}

/* Rounding allowance of one dot product of at most SRV_CMAX terms (far above
 * gamma_N = N u), and the relative safety of the bound comparisons. */
#define ROUND_G 1e-13
#define SAFETY 1e-12

/* Bound row of the checked quantity in row o of each sub-step's check rows
 * (o = 0 the torque, 1 + q element q; rows chk + (i nchk + o) N, i =
 * 0..kps-1): a[j] = max_i |c_ij|; b[j] = a[j] (1 + G) for j > 0 (the change
 * along |dzeta| and the rounding on it) and b[0] bounds |c_i . t| (the
 * change along the rigid motion, computed with its rounding) plus the
 * rounding on the rigid part. */
static void bound_row(const srv_cycle *cy, const double *chk, int o, double *a, double *b) {
  int N = cy->N;
  double tmax = 0, at = 0;
  for (int j = 0; j < N; j++) a[j] = 0;
  for (int i = 0; i < cy->kps; i++) {
    const double *c = chk + (size_t)(i * cy->nchk + o) * N;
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
 * element rows) into its block mb (rows zeroed): map, torque and element
 * rows, bound rows (all column by column), raw |coefficient| rows; no
 * reference. */
static void store_mode(const srv_cycle *cy, const double *w, srv_cycle_mode *mb) {
  int n = cy->n, N = cy->N, kps = cy->kps, nsw = cy->nsw, m = n + 1;
  const double *chk = w + (size_t)m * N;
  double b[(SRV_NELEM + 1) * SRV_CMAX];
  store_t(w, 0, 1, 1, m, N, cy->rows_map, mb->map);
  store_t(chk, 0, cy->nchk, 1, kps, N, cy->rows_torque, mb->torque);
  store_t(chk, 1, cy->nchk, nsw, kps * nsw, N, cy->rows_elem, mb->elem);
  for (int q = 0; q < nsw; q++) bound_row(cy, chk, 1 + q, mb->elem_abs + (size_t)q * N, b + q * N);
  bound_row(cy, chk, 0, mb->torque_abs, b + nsw * N);
  store_t(b, 0, 1, 1, nsw, N, 4, mb->elem_bound);
  memcpy(mb->torque_bound, b + nsw * N, sizeof(double) * N);
  mb->have_elem_ref = mb->have_torque_ref = 0;
  memset(mb->elem_ref, 0, sizeof mb->elem_ref);
  memset(mb->torque_ref, 0, sizeof mb->torque_ref);
  for (int q = 0; q < 4; q++) mb->elem_margin[q] = q < nsw ? 0.0 : INFINITY; /* lanes without an element */
  mb->torque_ref_max = 0.0;
}

/* The block of mode idx, built on first use (into a free slot, or the
 * oldest one's when all are taken). */
static srv_cycle_mode *mode_block(srv_cycle *cy, srv_plant *p, const int *region, int idx) {
  srv_cycle_mode *mb = cy->by_mode[idx];
  if (mb) return mb;
  int slot;
  if (cy->nfilled < cy->nslots) {
    slot = cy->nfilled++;
  } else {
    slot = cy->next_slot;
    cy->next_slot = (slot + 1) % cy->nslots;
    cy->by_mode[cy->slots[slot].mode] = NULL;
  }
  mb = &cy->slots[slot];
  mb->mode = idx;
  slot_attach(cy, mb, slot);
  memset(mb->map, 0, sizeof(double) * cy->slot_doubles); /* the padding rows must be zero */
  build_mode(cy, p, region, cy->work);
  store_mode(cy, cy->work, mb);
  cy->by_mode[idx] = mb;
  return mb;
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

/* Rounding on the reference part of a checked row: 2 G sum_j a_j |z_j|
 * (this evaluation and a later one). */
static double ref_rounding(const double *a, const double *z, int N) {
  double az = 0;
  for (int j = 0; j < N; j++) az += a[j] * fabs(z[j]);
  return 2.0 * ROUND_G * az;
}

/* Torque rows at z: 1 if no command saturates; *um the largest |u_i|. When
 * none does, z becomes the mode's torque reference with the bound um (plus
 * the rounding) on every |u_i| there. */
static int torque_exact(srv_cycle *cy, srv_cycle_mode *mb, const double *z, double *um) {
  int N = cy->N;
  double u[SRV_KPS_MAX];
  mat_vec_t(mb->torque, cy->rows_torque, N, z, u);
  cy->exact_u++;
  if (!torque_ok(cy, u, um)) return 0;
  mb->torque_ref_max = (*um + ref_rounding(mb->torque_abs, z, N)) * (1.0 + SAFETY);
  memcpy(mb->torque_ref, z, sizeof(double) * N);
  mb->have_torque_ref = 1;
  return 1;
}

/* Element rows at z, branch-free (NaN fails every comparison): 1 if every
 * element stays inside its shrunk region at the end of every sub-step;
 * dist[q] the smallest distance of element q to its limits. */
static int elems_exact(const srv_cycle *cy, const srv_cycle_mode *mb, const double *z, const int *region,
                       double *dist) {
  int nsw = cy->nsw, R = cy->kps * nsw, ok = 1;
  double v[SRV_KPS_MAX * SRV_NELEM], lo[SRV_NELEM], hi[SRV_NELEM];
  for (int q = 0; q < nsw; q++) {
    lo[q] = cy->lo[q][region[cy->sw[q]]];
    hi[q] = cy->hi[q][region[cy->sw[q]]];
    dist[q] = INFINITY;
  }
  mat_vec_t(mb->elem, cy->rows_elem, cy->N, z, v);
  for (int r = 0; r < R; r++) {
    int q = r % nsw;
    double a = v[r] - lo[q], b = hi[q] - v[r], m = a < b ? a : b;
    ok &= (v[r] >= lo[q]) & (v[r] <= hi[q]);
    dist[q] = m < dist[q] ? m : dist[q];
  }
  return ok;
}

/* Makes z (elements just checked row by row) the reference of its mode:
 * each element's distance to its limits less the rounding. */
static void set_reference(const srv_cycle *cy, srv_cycle_mode *mb, const double *z, const double *dist) {
  int N = cy->N;
  for (int q = 0; q < cy->nsw; q++)
    mb->elem_margin[q] = (dist[q] - ref_rounding(mb->elem_abs + (size_t)q * N, z, N)) * (1.0 - SAFETY);
  memcpy(mb->elem_ref, z, sizeof(double) * N);
  mb->have_elem_ref = 1;
}

/* The sums of both bound checks: be[0..3] = b_q . |z - z_r| (the element
 * bound rows Bt, 4 stored column by column; padding rows zero) and *bu =
 * b_u . |z - z_u| (the torque bound row), with |z - r| taken relative to
 * the rigid motion (tr: t with the rigid part |z_0 - r_0| in slot 0). All
 * vectors hold CP = cpad values, zero beyond N. The bounds carry their own
 * rounding allowance, but both forms keep one order: *bu lane-wise over
 * the blocks of 4 (lane l sums the entries l, l + 4, ...), then (l0 + l1)
 * + (l2 + l3); be[q] over j = 0..N-1. Returns 1 when every be[q] (1 +
 * SAFETY) < dlim[q] (lanes beyond nsw: limit +inf, 0 < inf; NaN fails). */
static inline __attribute__((always_inline)) int bound_body(const double *Bt, const double *dlim, const double *b_u,
                                                            const double *zr, const double *zu, const double *z,
                                                            const double *tr, int N, int CP, double *bu) {
  double ar[SRV_CPAD];
  double d0r = z[0] - zr[0], d0u = z[0] - zu[0];
#ifdef DYNACC_PORTABLE
  double su[4] = {0, 0, 0, 0}, se[4] = {0, 0, 0, 0};
  for (int c = 0; c < CP; c += 4)
    for (int l = 0; l < 4; l++) {
      int i = c + l;
      double dr = (z[i] - zr[i]) - d0r * tr[i], du = (z[i] - zu[i]) - d0u * tr[i];
      ar[i] = fabs(dr);
      su[l] += b_u[i] * fabs(du);
    }
  *bu = (su[0] + su[1]) + (su[2] + su[3]);
  for (int j = 0; j < N; j++)
    for (int l = 0; l < 4; l++) se[l] += Bt[(size_t)j * 4 + l] * ar[j];
  int in = 1;
  for (int l = 0; l < 4; l++) in &= se[l] * (1.0 + SAFETY) < dlim[l];
  return in;
#else
  const v4u mag = {~0ULL >> 1, ~0ULL >> 1, ~0ULL >> 1, ~0ULL >> 1}; /* |v|: the sign bit cleared, as fabs */
  v4d su = {0, 0, 0, 0};
  for (int c = 0; c < CP; c += 4) {
    v4d zc, tc, rc, uc, bc;
    LOAD4(zc, z + c);
    LOAD4(tc, tr + c);
    LOAD4(rc, zr + c);
    LOAD4(uc, zu + c);
    LOAD4(bc, b_u + c);
    v4d dr = (zc - rc) - d0r * tc, du = (zc - uc) - d0u * tc;
    dr = (v4d)((v4u)dr & mag);
    du = (v4d)((v4u)du & mag);
    memcpy(ar + c, &dr, sizeof dr);
    su += bc * du;
  }
  *bu = (su[0] + su[1]) + (su[2] + su[3]);
  v4d se = {0, 0, 0, 0}, col, lim;
  for (int j = 0; j < N; j++) {
    LOAD4(col, Bt + (size_t)j * 4);
    se += col * ar[j];
  }
  LOAD4(lim, dlim);
  v4u in = (v4u)(se * (1.0 + SAFETY) < lim);
  return (in[0] & in[1] & in[2] & in[3]) != 0;
#endif
}

SRV_CLONED static int bound_sums(const double *Bt, const double *dlim, const double *b_u, const double *zr,
                                 const double *zu, const double *z, const double *tr, int N, double *bu) {
  /* N is 9 or 11 (linear, rotary), 10 or 12 with the load disturbance: the padding
   * (N + 4) & ~3 a constant in each copy, so that every one is unrolled */
  if (N == 9) return bound_body(Bt, dlim, b_u, zr, zu, z, tr, 9, 12, bu);
  if (N == 11) return bound_body(Bt, dlim, b_u, zr, zu, z, tr, 11, 12, bu);
  if (N == 10) return bound_body(Bt, dlim, b_u, zr, zu, z, tr, 10, 12, bu);
  return bound_body(Bt, dlim, b_u, zr, zu, z, tr, 12, 16, bu);
}

/* Bound checks against the mode's references: the change of every checked
 * row is at most its bound row times |z - reference| (positions relative to
 * the rigid motion). Bit 1: every element is then certainly inside its
 * shrunk region at the end of every sub-step (the row-by-row check would
 * pass); bit 2: every |u_i| is certainly below ulim. A part without a
 * reference is not certain. */
static int bounded(const srv_cycle *cy, const srv_cycle_mode *mb, const double *z, double ulim) {
  double bu;
  int ok = bound_sums(mb->elem_bound, mb->elem_margin, mb->torque_bound, mb->elem_ref, mb->torque_ref, z, cy->tr,
                      cy->N, &bu);
  ok &= mb->have_elem_ref != 0;
  return ok | (mb->have_torque_ref && mb->torque_ref_max + bu * (1.0 + SAFETY) < ulim) << 1;
}

/* Is the state in the cycle state z inside the closed region of every
 * switching element (as srv_elem_inside decides; NaN is outside)? A
 * friction element reads z[cpad - 1], which is zero, as its second
 * term (x - 0 = x, the same value). */
static int start_inside(const srv_cycle *cy, const double *z, const int *region) {
  int ok = 1;
  for (int q = 0; q < cy->nsw; q++) {
    int r = region[cy->sw[q]];
    double v = cy->va1[q] * z[cy->vb1[q]] - z[cy->vb2[q]];
    ok &= (v >= cy->clo[q][r]) & (v <= cy->chi[q][r]);
  }
  return ok;
}

/* dst = src, n states: the plant sizes (linear 5, rotary 7) as constant-size
 * copies the compiler inlines (a call per cycle otherwise). */
static inline void copy_state(double *dst, const double *src, int n) {
  if (n == 5)
    memcpy(dst, src, sizeof(double) * 5);
  else if (n == 7)
    memcpy(dst, src, sizeof(double) * 7);
  else
    memcpy(dst, src, sizeof(double) * n);
}

/* Cycle state zeta of position cycle k from x, the controller and the load
 * disturbance dist (with nd). The
 * setpoints are srv_ctrl_speed_setpoint at samples k kps (wA) and k kps +
 * kps - 1 (wB) with one division: with delay = dq kps + d, wB is the
 * setpoint of position cycle k - dq, wA (d > 0) the one before (0 before
 * the first). Zero from N to cpad. */
static void cycle_state(const srv_cycle *cy, const srv_ctrl *c, long k, const double *x, double dist, double *z) {
  int n = cy->n;
  long m = k - cy->dq;
  double wA = 0, wB = 0;
  if (m >= 0) {
    int r = (int)(m % c->ring_n);
    wB = c->ring[r];
    wA = cy->d == 0 ? wB : (m >= 1 ? c->ring[r == 0 ? c->ring_n - 1 : r - 1] : 0.0);
  }
  copy_state(z, x, n);
  z[n] = c->S;
  z[n + 1] = wA;
  z[n + 2] = wB;
  z[n + 3] = 1.0;
  z[n + 4] = dist; /* without the disturbance (N = n + 4) the zeros below overwrite it */
  int N = cy->N; /* zeros from N to cpad (at most 4, within SRV_CPAD) */
  z[N] = z[N + 1] = z[N + 2] = z[N + 3] = 0.0;
}

/* One product gives the new state and the new integral. The elements and
 * the torque commands are checked by the bound when it is conclusive, else
 * row by row (and z becomes the reference of what was evaluated). The
 * torque bound is tested against the lower of the limit and *max_torque:
 * below both, no command clamps and the largest |u_i| would not raise
 * *max_torque, so the rows are not needed. */
int srv_cycle_try(srv_cycle *cy, srv_plant *p, srv_ctrl *c, long k, double *x, double d, const int *region,
                  double *max_torque) {
  if (!cy->enabled) return 0;
  int n = cy->n;
  double z[SRV_CPAD], y[SRV_NMAX + 4], dist[SRV_NELEM], um = -1;
  cycle_state(cy, c, k, x, d, z);
  if (!start_inside(cy, z, region)) return 0;
  srv_cycle_mode *mb = mode_block(cy, p, region, srv_mode_index(p, region));
  double ulim = *max_torque < cy->umax ? *max_torque : cy->umax;
  int b = bounded(cy, mb, z, ulim);
  if (!(b & 2) && !torque_exact(cy, mb, z, &um)) return 0;
  if (!(b & 1)) {
    if (!elems_exact(cy, mb, z, region, dist)) return 0;
    set_reference(cy, mb, z, dist);
    cy->exact++;
  }
  mat_vec_t(mb->map, cy->rows_map, cy->N, z, y);
  copy_state(x, y, n);
  c->S = y[n];
  if (um > *max_torque) *max_torque = um;
  cy->used++;
  return 1;
}
