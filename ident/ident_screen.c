/* Screening of the unknowns at the start point (docs/identify.md, "Screening"):
 * the posterior of the linearised problem at the start, and the unknowns
 * whose posterior std stays close to the prior held at their nominal
 * values, one at a time, the least informed first. */
#include "dynacc/ident/identify.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ident_chol_impl.h"

/* The scaled posterior covariance inv = (D J^T J D + I)^-1 over the k kept
 * unknowns idx (D = diag(prior)), from J (m x n). S: k x k scratch, w: k. */
static int scaled_cov(int n, int m, const double *J, const double *prior, const int *idx, int k, double *S,
                      double *inv, double *w) {
  for (int a = 0; a < k; a++)
    for (int b = 0; b <= a; b++) {
      double s = 0;
      for (int i = 0; i < m; i++) s += J[(size_t)i * n + idx[a]] * J[(size_t)i * n + idx[b]];
      s *= prior[idx[a]] * prior[idx[b]];
      S[a * k + b] = S[b * k + a] = s + (a == b);
    }
  if (ident_chol(S, k, NULL)) return -1;
  ident_chol_inverse(S, k, inv, w);
  return 0;
}

/* 1 / sqrt(1 + |J_j prior_j|^2): the std ratio of unknown j were every
 * other unknown known. */
static double best_ratio(int n, int m, const double *J, const double *prior, int j) {
  double s = 0;
  for (int i = 0; i < m; i++) s += J[(size_t)i * n + j] * J[(size_t)i * n + j];
  return 1 / sqrt(1 + s * prior[j] * prior[j]);
}

/* Records why kept unknown a (of idx, k) is held. */
static void hold(int n, int m, const double *J, const double *prior, const int *idx, int k, int a,
                 const double *inv, double ratio, ident_hold *why) {
  int j = idx[a];
  ident_hold *h = &why[j];
  h->std_ratio = sqrt(inv[a * k + a]);
  h->best_ratio = best_ratio(n, m, J, prior, j);
  h->partner = -1;
  h->corr = 0;
  h->reason = h->best_ratio > ratio ? IDENT_HELD_NO_EFFECT : IDENT_HELD_COLLINEAR;
  for (int b = 0; b < k && h->reason == IDENT_HELD_COLLINEAR; b++) {
    if (b == a) continue;
    double c = inv[a * k + b] / sqrt(inv[a * k + a] * inv[b * k + b]);
    if (h->partner < 0 || fabs(c) > fabs(h->corr)) h->partner = idx[b], h->corr = c;
  }
}

int ident_screen(int n, int m, const double *J, const double *prior, double ratio, unsigned char *keep,
                 ident_hold *why, dyn_err *err) {
  if (n < 1 || n > IDENT_MAX_UNKNOWNS || m < 0 || !J || !prior || !keep || !why)
    return dyn_err_set(err, DYN_EINVAL, "identify: screening: bad arguments (n = %d, m = %d)", n, m);
  if (!(ratio > 0 && ratio <= 1))
    return dyn_err_set(err, DYN_EINVAL, "identify: screening ratio %g is out of range (allowed (0, 1])", ratio);
  for (int j = 0; j < n; j++) {
    keep[j] = 1;
    memset(&why[j], 0, sizeof why[j]);
    why[j].partner = -1;
  }
  double *S = malloc((size_t)n * n * sizeof *S), *inv = malloc((size_t)n * n * sizeof *inv), w[IDENT_MAX_UNKNOWNS];
  if (!S || !inv) {
    free(S), free(inv);
    return dyn_err_set(err, DYN_ENOMEM, "identify: screening: out of memory");
  }
  int rc = DYN_OK;
  for (;;) {
    int idx[IDENT_MAX_UNKNOWNS], k = 0;
    for (int j = 0; j < n; j++)
      if (keep[j]) idx[k++] = j;
    if (!k) break;
    if (scaled_cov(n, m, J, prior, idx, k, S, inv, w)) {
      rc = dyn_err_set(err, DYN_EINTERNAL, "identify: screening: the start's precision lost definiteness (rounding)");
      break;
    }
    int worst = -1;
    for (int a = 0; a < k; a++)
      if (inv[a * k + a] > ratio * ratio && (worst < 0 || inv[a * k + a] > inv[worst * k + worst])) worst = a;
    if (worst < 0) break;
    hold(n, m, J, prior, idx, k, worst, inv, ratio, why);
    keep[idx[worst]] = 0;
  }
  free(S);
  free(inv);
  return rc;
}
