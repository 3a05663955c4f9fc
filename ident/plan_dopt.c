/* D-optimal choice of measuring points (docs/plan-design.md sec. 3): the
 * criterion log det(P^-1 + X_S^T X_S), greedy forward selection and
 * Fedorov exchange under per-group quotas and a per-zone minimum. Dense
 * Cholesky on the small information matrix (nunk <= IDENT_MAX_UNKNOWNS). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/ident/plan_design.h"
#include "ident_chol_impl.h"

void ident_dopt_problem_init(ident_dopt_problem *pb) {
  memset(pb, 0, sizeof *pb);
  pb->max_swaps = IDENT_DOPT_MAX_SWAPS;
  pb->rel_gain = IDENT_DOPT_REL_GAIN;
}

int ident_dopt_nsel(const ident_dopt_problem *pb) {
  int n = 0;
  for (int g = 0; g < pb->ngroups; g++) n += pb->quota[g];
  return n;
}

static const double *row(const ident_dopt_problem *pb, int i) { return pb->X + (size_t)i * (size_t)pb->nunk; }

int ident_dopt_check(const ident_dopt_problem *pb, dyn_err *err) {
  if (!pb || !pb->X || !pb->prior_inv || !pb->group || !pb->zone || !pb->quota)
    return dyn_err_set(err, DYN_EINVAL, "plan design: missing problem data");
  if (pb->nunk < 1 || pb->nunk > IDENT_MAX_UNKNOWNS)
    return dyn_err_set(err, DYN_EINVAL, "plan design: %d unknowns (allowed 1 .. %d)", pb->nunk, IDENT_MAX_UNKNOWNS);
  if (pb->ngroups < 1 || pb->ngroups > SIM_MAX_SURF || pb->nzones < 1 || pb->nzones > SIM_MAX_ZONES ||
      pb->min_per_zone < 0)
    return dyn_err_set(err, DYN_EINVAL, "plan design: %d groups, %d zones, minimum %d per zone (allowed 1 .. %d, "
                       "1 .. %d, >= 0)", pb->ngroups, pb->nzones, pb->min_per_zone, SIM_MAX_SURF, SIM_MAX_ZONES);
  for (int k = 0; k < pb->nunk; k++)
    if (!(pb->prior_inv[k] > 0) || !isfinite(pb->prior_inv[k]))
      return dyn_err_set(err, DYN_EINVAL, "plan design: unknown %d: inverse prior variance %g (allowed > 0)", k + 1,
                         pb->prior_inv[k]);
  int have[SIM_MAX_SURF][SIM_MAX_ZONES] = {{0}}, tot[SIM_MAX_SURF] = {0};
  for (int i = 0; i < pb->ncand; i++) {
    if (pb->group[i] < 0 || pb->group[i] >= pb->ngroups || pb->zone[i] < 0 || pb->zone[i] >= pb->nzones)
      return dyn_err_set(err, DYN_EINVAL, "plan design: candidate %d: group %d, zone %d (allowed 0 .. %d, 0 .. %d)",
                         i + 1, pb->group[i], pb->zone[i], pb->ngroups - 1, pb->nzones - 1);
    for (int k = 0; k < pb->nunk; k++)
      if (!isfinite(row(pb, i)[k]))
        return dyn_err_set(err, DYN_EINVAL, "plan design: candidate %d: Jacobian entry %d is not finite", i + 1, k + 1);
    have[pb->group[i]][pb->zone[i]]++;
    tot[pb->group[i]]++;
  }
  for (int g = 0; g < pb->ngroups; g++) {
    if (pb->quota[g] < pb->min_per_zone * pb->nzones || pb->quota[g] > tot[g])
      return dyn_err_set(err, DYN_EINVAL, "plan design: surface %d: %d points to choose (allowed %d .. %d: %d per "
                         "zone, at most the %d candidates)", g + 1, pb->quota[g], pb->min_per_zone * pb->nzones,
                         tot[g], pb->min_per_zone, tot[g]);
    for (int z = 0; z < pb->nzones; z++)
      if (have[g][z] < pb->min_per_zone)
        return dyn_err_set(err, DYN_EINVAL, "plan design: surface %d, zone %d has %d candidates (at least %d needed)",
                           g + 1, z + 1, have[g][z], pb->min_per_zone);
  }
  return DYN_OK;
}

/* ---- counts of a selection ------------------------------------------------ */

typedef struct counts {
  int g[SIM_MAX_SURF];
  int gz[SIM_MAX_SURF][SIM_MAX_ZONES];
} counts;

static void count_add(counts *c, const ident_dopt_problem *pb, int i, int d) {
  c->g[pb->group[i]] += d;
  c->gz[pb->group[i]][pb->zone[i]] += d;
}

/* Points still owed to the zone minimum in group g. */
static int deficit(const counts *c, const ident_dopt_problem *pb, int g) {
  int d = 0;
  for (int z = 0; z < pb->nzones; z++) d += c->gz[g][z] < pb->min_per_zone ? pb->min_per_zone - c->gz[g][z] : 0;
  return d;
}

/* Adding candidate i keeps the quota and the zone minimum of its group
 * reachable: the slots left afterwards cover what is still owed. */
static int can_add(const counts *c, const ident_dopt_problem *pb, int i) {
  int g = pb->group[i];
  if (c->g[g] >= pb->quota[g]) return 0;
  int owed = deficit(c, pb, g) - (c->gz[g][pb->zone[i]] < pb->min_per_zone ? 1 : 0);
  return pb->quota[g] - c->g[g] - 1 >= owed;
}

int ident_dopt_feasible(const ident_dopt_problem *pb, const int *sel, int nsel) {
  if (nsel != ident_dopt_nsel(pb)) return 0;
  unsigned char *seen = calloc((size_t)pb->ncand + 1, 1);
  if (!seen) return 0;
  counts c;
  memset(&c, 0, sizeof c);
  int ok = 1;
  for (int k = 0; k < nsel && ok; k++) {
    if (sel[k] < 0 || sel[k] >= pb->ncand || seen[sel[k]]) ok = 0;
    else seen[sel[k]] = 1, count_add(&c, pb, sel[k], 1);
  }
  for (int g = 0; g < pb->ngroups && ok; g++) ok = c.g[g] == pb->quota[g] && deficit(&c, pb, g) == 0;
  free(seen);
  return ok;
}

/* ---- small dense linear algebra ------------------------------------------- */

/* The information matrix of sel (n x n, full). */
static void info_matrix(const ident_dopt_problem *pb, const int *sel, int nsel, double *M) {
  int n = pb->nunk;
  memset(M, 0, (size_t)n * (size_t)n * sizeof *M);
  for (int k = 0; k < n; k++) M[k * n + k] = pb->prior_inv[k];
  for (int s = 0; s < nsel; s++) {
    const double *x = row(pb, sel[s]);
    for (int a = 0; a < n; a++)
      for (int b = 0; b < n; b++) M[a * n + b] += x[a] * x[b];
  }
}

static int not_pd(dyn_err *err) {
  return dyn_err_set(err, DYN_EINTERNAL, "plan design: the information matrix lost positive definiteness (rounding)");
}

int ident_dopt_eval(const ident_dopt_problem *pb, const int *sel, int nsel, double *logdet, double *cov,
                  dyn_err *err) {
  for (int s = 0; s < nsel; s++)
    if (sel[s] < 0 || sel[s] >= pb->ncand)
      return dyn_err_set(err, DYN_EINVAL, "plan design: chosen row %d is %d (allowed 0 .. %d)", s + 1, sel[s],
                         pb->ncand - 1);
  int n = pb->nunk;
  double *M = malloc((size_t)n * (size_t)(n + 1) * sizeof *M);
  if (!M) return dyn_err_set(err, DYN_ENOMEM, "plan design: out of memory");
  info_matrix(pb, sel, nsel, M);
  int rc = ident_chol(M, n, logdet) ? not_pd(err) : DYN_OK;
  if (!rc && cov) ident_chol_inverse(M, n, cov, M + (size_t)n * (size_t)n);
  free(M);
  return rc;
}

/* ---- greedy forward selection --------------------------------------------- */

/* Index of the addable candidate of largest x^T M^-1 x = |L^-1 x|^2 (L the
 * factor of the current M), -1 if none; ties to the lower index. */
static int best_addition(const ident_dopt_problem *pb, const counts *c, const unsigned char *chosen,
                         const double *L, double *y) {
  int best = -1, n = pb->nunk;
  double bestd = -1;
  for (int i = 0; i < pb->ncand; i++) {
    if (chosen[i] || !can_add(c, pb, i)) continue;
    ident_chol_lsolve(L, n, row(pb, i), y);
    double d = 0;
    for (int k = 0; k < n; k++) d += y[k] * y[k];
    if (d > bestd) bestd = d, best = i;
  }
  return best;
}

int ident_dopt_greedy(const ident_dopt_problem *pb, int *sel, dyn_err *err) {
  int rc = ident_dopt_check(pb, err);
  if (rc) return rc;
  int n = pb->nunk, nsel = ident_dopt_nsel(pb);
  double *M = malloc((size_t)n * (size_t)(n + 1) * sizeof *M);
  unsigned char *chosen = calloc((size_t)pb->ncand + 1, 1);
  if (!M || !chosen) {
    free(M), free(chosen);
    return dyn_err_set(err, DYN_ENOMEM, "plan design: out of memory");
  }
  counts c;
  memset(&c, 0, sizeof c);
  double ld;
  for (int k = 0; k < nsel && !rc; k++) {
    info_matrix(pb, sel, k, M);
    if (ident_chol(M, n, &ld)) rc = not_pd(err);
    int b = rc ? -1 : best_addition(pb, &c, chosen, M, M + (size_t)n * (size_t)n);
    if (!rc && b < 0) rc = dyn_err_set(err, DYN_EINTERNAL, "plan design: greedy step %d found no candidate", k + 1);
    if (rc) break;
    sel[k] = b;
    chosen[b] = 1;
    count_add(&c, pb, b, 1);
  }
  free(M), free(chosen);
  return rc;
}

/* ---- Fedorov exchange ------------------------------------------------------ */

typedef struct xwork {
  double *M, *Minv, *w;  /* n x n, n x n, n */
  double *A, *d;         /* ncand x n: M^-1 x_j; ncand: x_j^T M^-1 x_j */
  unsigned char *chosen;
} xwork;

static void xwork_free(xwork *w) {
  free(w->M), free(w->Minv), free(w->w), free(w->A), free(w->d), free(w->chosen);
}

static int xwork_alloc(xwork *w, const ident_dopt_problem *pb) {
  size_t n = (size_t)pb->nunk, m = (size_t)pb->ncand;
  w->M = malloc(n * n * sizeof *w->M);
  w->Minv = malloc(n * n * sizeof *w->Minv);
  w->w = malloc(n * sizeof *w->w);
  w->A = malloc(m * n * sizeof *w->A);
  w->d = malloc((m + 1) * sizeof *w->d);
  w->chosen = calloc(m + 1, 1);
  return w->M && w->Minv && w->w && w->A && w->d && w->chosen ? 0 : -1;
}

/* A_j = M^-1 x_j and d_j for every candidate, from the factor in w->M. */
static void leverages(const ident_dopt_problem *pb, xwork *w) {
  int n = pb->nunk;
  ident_chol_inverse(w->M, n, w->Minv, w->w);
  for (int j = 0; j < pb->ncand; j++) {
    const double *x = row(pb, j);
    double *a = w->A + (size_t)j * (size_t)n, d = 0;
    for (int r = 0; r < n; r++) {
      double s = 0;
      for (int k = 0; k < n; k++) s += w->Minv[r * n + k] * x[k];
      a[r] = s;
      d += s * x[r];
    }
    w->d[j] = d;
  }
}

typedef struct swap {
  int pos, in;      /* position in sel to replace, candidate to bring in */
  double ratio;     /* det(after) / det(before) */
} swap;

/* The best zone-keeping swap by the determinant ratio
 * (1 - d_i)(1 + d_j) + (x_i^T M^-1 x_j)^2; ties to the earlier pair. */
static swap best_swap(const ident_dopt_problem *pb, const int *sel, int nsel, const counts *c, const xwork *w) {
  swap b = {-1, -1, 0};
  int n = pb->nunk;
  for (int p = 0; p < nsel; p++) {
    int i = sel[p], g = pb->group[i], zi = pb->zone[i];
    int zone_free = c->gz[g][zi] > pb->min_per_zone;
    const double *xi = row(pb, i);
    for (int j = 0; j < pb->ncand; j++) {
      if (w->chosen[j] || pb->group[j] != g || (!zone_free && pb->zone[j] != zi)) continue;
      const double *a = w->A + (size_t)j * (size_t)n;
      double dij = 0;
      for (int k = 0; k < n; k++) dij += xi[k] * a[k];
      double ratio = (1 - w->d[i]) * (1 + w->d[j]) + dij * dij;
      if (ratio > b.ratio) b.pos = p, b.in = j, b.ratio = ratio;
    }
  }
  return b;
}

static int exchange_loop(const ident_dopt_problem *pb, int *sel, int nsel, xwork *w, int *nswaps, dyn_err *err) {
  counts c;
  memset(&c, 0, sizeof c);
  for (int p = 0; p < nsel; p++) w->chosen[sel[p]] = 1, count_add(&c, pb, sel[p], 1);
  double ld;
  info_matrix(pb, sel, nsel, w->M);
  if (ident_chol(w->M, pb->nunk, &ld)) return not_pd(err);
  while (*nswaps < pb->max_swaps) {
    leverages(pb, w);
    swap s = best_swap(pb, sel, nsel, &c, w);
    if (s.pos < 0 || !(s.ratio > 1 + pb->rel_gain)) break;
    int out = sel[s.pos];
    sel[s.pos] = s.in;
    double ld_new;
    info_matrix(pb, sel, nsel, w->M);
    /* recomputed, not updated: the criterion of the new set itself decides */
    if (ident_chol(w->M, pb->nunk, &ld_new) || !(ld_new > ld)) {
      sel[s.pos] = out;
      info_matrix(pb, sel, nsel, w->M);
      if (ident_chol(w->M, pb->nunk, &ld)) return not_pd(err);
      break;
    }
    ld = ld_new;
    w->chosen[out] = 0, w->chosen[s.in] = 1;
    count_add(&c, pb, out, -1), count_add(&c, pb, s.in, 1);
    (*nswaps)++;
  }
  return DYN_OK;
}

int ident_dopt_exchange(const ident_dopt_problem *pb, int *sel, int *nswaps, dyn_err *err) {
  int swaps = 0, rc = ident_dopt_check(pb, err);
  if (nswaps) *nswaps = 0;
  if (rc) return rc;
  int nsel = ident_dopt_nsel(pb);
  if (!ident_dopt_feasible(pb, sel, nsel))
    return dyn_err_set(err, DYN_EINVAL, "plan design: the start plan is not feasible (quota per surface, %d per "
                       "zone, distinct candidates)", pb->min_per_zone);
  xwork w;
  memset(&w, 0, sizeof w);
  if (xwork_alloc(&w, pb)) rc = dyn_err_set(err, DYN_ENOMEM, "plan design: out of memory");
  if (!rc) rc = exchange_loop(pb, sel, nsel, &w, &swaps, err);
  xwork_free(&w);
  if (nswaps) *nswaps = swaps;
  return rc;
}
