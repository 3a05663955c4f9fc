/* The fit of an identification (docs/identify.md sec. 3, 8a): the number
 * of unknowns the data fit, the lack-of-fit test of the residual against
 * the noise and a model discrepancy, the inflation of the stds when it
 * fails, and the unknowns outside the set that would best explain it. */
#include "ident_fit_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ident_chol_impl.h"

/* The effective number of unknowns the data fit at x, tr((J'J + P)^-1 J'J)
 * with J the whitened data Jacobian and P the prior information (the
 * coupled and diagonal prior rows): n without priors, less where the priors
 * hold an unknown. From the cached Jacobian at x (no simulation). */
int ident_effective_unknowns(ident_model *mod, const double *x, double *peff) {
  int n = ident_model_n(mod), m = ident_model_m(mod), mr = m + ident_model_ncoupled(mod) + n;
  double *J = malloc((size_t)mr * n * sizeof *J), H[IDENT_MAX_UNKNOWNS * IDENT_MAX_UNKNOWNS], y[IDENT_MAX_UNKNOWNS];
  int rc = J ? ident_model_jacobian_prior(mod, x, J) : DYN_ENOMEM;
  if (!rc) ident_normal_matrix(J, mr, n, NULL, n, H);
  if (!rc && ident_chol(H, n, NULL)) rc = DYN_EINTERNAL;
  *peff = 0;
  for (int i = 0; !rc && i < m; i++) {
    ident_chol_lsolve(H, n, J + (size_t)i * n, y);
    for (int a = 0; a < n; a++) *peff += y[a] * y[a];
  }
  free(J);
  return rc;
}

int ident_std_identifiable(const ident_estimate *e, const ident_unknown *u, const ident_opts *o) {
  return !e->undetermined && e->p_std < o->identifiable_ratio * u->prior;
}

/* The stds of the kept estimates times f (their covariance f^2), and the
 * identifiable flags again with them. */
static void inflate(const ident_set *s, const ident_opts *o, double f, ident_result *r) {
  int n = s->n;
  for (size_t k = 0; k < (size_t)n * n; k++) r->cov[k] *= f * f;
  for (int j = 0; j < n; j++) {
    ident_estimate *e = &r->est[j];
    e->p_std *= f;
    e->std *= f;
    e->identifiable = ident_std_identifiable(e, &s->u[j], o);
  }
  r->std_inflation = f;
}

/* The unknowns of the machine that full does not hold (servo and nuisance). */
static int candidates(const ident_model *mod, const ident_set *full, ident_set *cand, dyn_err *err) {
  ident_set all;
  int rc = ident_set_build(ident_model_nominal(mod), NULL, 1, &all, err);
  memset(cand, 0, sizeof *cand);
  for (int j = 0; !rc && j < all.n; j++) {
    char a[64], b[64];
    int found = 0;
    ident_unknown_label(&all.u[j], a, sizeof a);
    for (int k = 0; k < full->n && !found; k++) found = !strcmp(a, (ident_unknown_label(&full->u[k], b, sizeof b), b));
    if (found) continue;
    cand->u[cand->n++] = all.u[j];
    cand->nservo += all.u[j].kind == IDENT_U_SERVO;
  }
  return rc;
}

/* Share of |r|^2 that column c (m, stride nc) removes once made orthogonal to
 * the columns of J (m x n), with A the Cholesky factor of J'J + eps I. */
static double explained(int m, int n, const double *J, const double *A, const double *C, int nc, int c,
                        const double *r, double rr) {
  double b[IDENT_MAX_UNKNOWNS], y[IDENT_MAX_UNKNOWNS], z[IDENT_MAX_UNKNOWNS], jr = 0, jj = 0;
  for (int a = 0; a < n; a++) {
    b[a] = 0;
    for (int i = 0; i < m; i++) b[a] += J[(size_t)i * n + a] * C[(size_t)i * nc + c];
  }
  ident_chol_lsolve(A, n, b, y);
  ident_chol_ltsolve(A, n, y, z);
  for (int i = 0; i < m; i++) {
    double h = C[(size_t)i * nc + c];
    for (int a = 0; a < n; a++) h -= J[(size_t)i * n + a] * z[a];
    jr += h * r[i];
    jj += h * h;
  }
  return jj > 0 && rr > 0 ? jr * jr / (jj * rr) : 0;
}

/* The suspects: the candidates' columns at the nominal against the residual at x. */
static int suspects(ident_model *mod, const ident_set *full, const double *x, ident_result *r, dyn_err *err) {
  ident_set cand;
  int rc = candidates(mod, full, &cand, err), n = ident_model_n(mod), m = ident_model_m(mod);
  if (rc || !cand.n) return rc;
  double *C = malloc((size_t)m * cand.n * sizeof *C), *J = malloc((size_t)m * n * sizeof *J);
  double *res = malloc((size_t)m * sizeof *res), A[IDENT_MAX_UNKNOWNS * IDENT_MAX_UNKNOWNS], ex[IDENT_MAX_UNKNOWNS];
  if (!C || !J || !res) rc = dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  if (!rc) rc = ident_model_other_columns(mod, &cand, C, err);
  if (!rc && (ident_model_jacobian(mod, x, J) || ident_model_residual(mod, x, res)))
    rc = dyn_err_set(err, DYN_ESOLVER, "identify: the residual at the solution: %s", ident_model_last_error(mod)->msg);
  double rr = 0, tr = 0;
  for (int i = 0; !rc && i < m; i++) rr += res[i] * res[i];
  if (!rc) ident_normal_matrix(J, m, n, NULL, n, A);
  for (int a = 0; !rc && a < n; a++) tr += A[a * n + a];
  for (int a = 0; !rc && a < n; a++) A[a * n + a] += 1e-9 * tr / n + 1e-300;
  if (!rc && ident_chol(A, n, NULL)) rc = dyn_err_set(err, DYN_EINTERNAL, "identify: suspects: J'J not definite");
  for (int c = 0; !rc && c < cand.n; c++) ex[c] = explained(m, n, J, A, C, cand.n, c, res, rr);
  for (int k = 0; !rc && k < IDENT_MAX_SUSPECTS; k++) { /* the largest shares, in order */
    int best = -1;
    for (int c = 0; c < cand.n; c++)
      if (ex[c] > 0.05 && (best < 0 || ex[c] > ex[best])) best = c;
    if (best < 0) break;
    ident_unknown_label(&cand.u[best], r->suspect[k].label, sizeof r->suspect[k].label);
    r->suspect[k].explains = ex[best];
    r->nsuspects = k + 1;
    ex[best] = -1;
  }
  free(C);
  free(J);
  free(res);
  return rc;
}

int ident_fit_check(ident_model *mod, const ident_opts *o, const ident_set *full, const double *x, ident_result *r,
                    dyn_err *err) {
  const ident_set *s = ident_model_set(mod);
  int m = ident_model_m(mod);
  double peff = 0;
  r->std_inflation = 1;
  int rc = ident_effective_unknowns(mod, x, &peff);
  if (rc) return dyn_err_set(err, rc, "identify: the unknowns the data fit at the solution");
  r->effective_unknowns = peff;
  double noise = o->noise > 0 ? o->noise : o->fit_noise > 0 ? o->fit_noise : CE_FIT_NOISE_DEFAULT;
  double alpha = o->fit_alpha > 0 ? o->fit_alpha : CE_FIT_ALPHA;
  memset(&r->fit, 0, sizeof r->fit);
  if (m - peff < 1) { /* no degree of freedom left: untested (p_value -1) */
    r->fit = (ce_fit_test){.dof = m - peff, .p_value = -1, .noise = noise, .discrepancy = o->fit_discrepancy,
                           .alpha = alpha};
    return DYN_OK;
  }
  if ((rc = ident_model_fit_test(mod, x, noise, o->fit_discrepancy, peff, alpha, &r->fit, err))) return rc;
  if (!r->fit.flagged) return DYN_OK;
  /* the misfit's own sigma over the one the stds were computed with */
  double rms = 0, *res = malloc((size_t)m * sizeof *res);
  if (!res) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  if (!ident_model_residual(mod, x, res))
    for (int i = 0; i < m; i++) rms += res[i] * res[i];
  free(res);
  double f = sqrt(rms / r->fit.dof);
  if (f > 1) inflate(s, o, f, r);
  return o->no_suspects ? DYN_OK : suspects(mod, full, x, r, err);
}
