/* The identification model: forward simulation with the controller's tool
 * path, whitened residuals (per point or per zone mean), priors, and the
 * finite-difference Jacobian with one simulation per column in parallel
 * (ident_fd_run of ident/ident_jacobian.c; docs/identify.md sec. 3, 6). */
#include "dynacc/ident/identify.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "dynacc/sim/simulate.h"
#include "ident_jacobian_impl.h"

/* ---- the forward simulation -------------------------------------------- */

/* The piece and tool path of the controller machine, prepared once
 * (sim_prepared_create with post_kin = its kinematics); sim_run_prepared is
 * thread-safe on it and caches the feed plans per set of axis limits. */
struct ident_sim_ctx {
  sim_prepared *prep;
};

int ident_sim_ctx_create(const sim_machine *ctl, ident_sim_ctx **out, dyn_err *err) {
  *out = NULL;
  ident_sim_ctx *c = calloc(1, sizeof *c);
  if (!c) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  sim_run_opts ro;
  sim_run_opts_init(&ro);
  ro.post_kin = &ctl->kin;
  ro.reuse_motion = 1; /* a nuisance column changes only the kinematics: the base point's motion serves */
  if (sim_prepared_create(ctl, &ro, &c->prep, err)) {
    ident_sim_ctx_free(&c);
    return dyn_err_prefix(err, "identify: tool path of the nominal machine");
  }
  *out = c;
  return DYN_OK;
}

const sim_piece *ident_sim_ctx_piece(const ident_sim_ctx *c) { return sim_prepared_piece(c->prep); }

void ident_sim_ctx_free(ident_sim_ctx **c) {
  if (!c || !*c) return;
  sim_prepared_free(&(*c)->prep);
  free(*c);
  *c = NULL;
}

/* run (sim_run_prepared or its near variant) of act on the prepared piece of ctx, its deviations into dev. */
static int forward_run(int (*run)(sim_prepared *, const sim_machine *, sim_result *, dyn_err *), void *ctx,
                       const sim_machine *act, double *dev, dyn_err *err) {
  const ident_sim_ctx *c = ctx;
  sim_result r;
  int rc = run(c->prep, act, &r, err);
  if (!rc) memcpy(dev, r.dev, (size_t)r.piece.npts * sizeof *dev);
  sim_result_free(&r);
  return rc;
}

/* sim_run_prepared of act on the controller's prepared piece: tool path and
 * feed planning's inverse kinematics of the controller, axes and the cut's
 * forward kinematics of act. */
int ident_forward_sim(void *ctx, const sim_machine *ctl, const sim_machine *act, double *dev, dyn_err *err) {
  (void)ctl; /* its piece, tool path and kinematics are in ctx */
  return forward_run(sim_run_prepared, ctx, act, dev, err);
}

int ident_forward_sim_near(void *ctx, const sim_machine *ctl, const sim_machine *act, double *dev, dyn_err *err) {
  (void)ctl;
  return forward_run(sim_run_prepared_near, ctx, act, dev, err);
}

/* ---- the model ----------------------------------------------------------- */

struct ident_model {
  sim_machine nominal;
  ident_set set;
  int common_fixed;    /* 1: common_in chosen (ident_model_fix_common) */
  unsigned char common_in[IDENT_MAX_UNKNOWNS]; /* kv unknowns in the common-Kv prior */
  double level_prior;  /* 1 sigma of the mean relative Kv change (IDENT_PRIOR_KV_COMMON by default) */
  double kv_cmd[SIM_NAXES]; /* commanded relative Kv change per axis: the level prior's centre */
  int n, m, npts;
  int zones;
  int *idx;            /* points mode: m present point indices */
  int *pt_zone;        /* zones mode: npts zone of each point, -1 when absent */
  int *zone_n;         /* zones mode: m present points per zone */
  double *target;      /* m measured values (point deviation or zone mean), m */
  double sigma;
  ident_forward_fn fwd;
  ident_forward_fn fwd_step; /* a derivative's step from a simulated point: fwd, or ident_forward_sim_near */
  void *fctx;
  ident_sim_ctx *own;
  int threads;
  ident_progress_fn progress;
  void *progress_ctx;
  double *devs;        /* (n + 1) x npts simulated deviations, one row per Jacobian column */
  double *rcol;        /* (n + 1) x m misfits of the columns (not whitened) */
  dyn_err *col_err;    /* n + 1 */
  int *col_rc;
  double *rx, *rr;     /* cache of the last residual: x (n), its misfits before whitening (m) */
  int r_valid;
  double *jx, *jJ;     /* cache of the last data Jacobian: x (n), the misfits' derivatives (m x n) */
  int j_valid;
  long evals;
  dyn_err last;
};

void ident_model_opts_init(ident_model_opts *o) { memset(o, 0, sizeof *o); }

static int setup_data(ident_model *mod, const sim_piece *pc, const sim_meas *meas, dyn_err *err) {
  int np = meas->npresent;
  if (np < 1) return dyn_err_set(err, DYN_EINVAL, "identify: the measurement has no points");
  if (!mod->zones) {
    mod->m = np;
    mod->idx = malloc((size_t)np * sizeof *mod->idx);
    mod->target = malloc((size_t)np * sizeof *mod->target);
    if (!mod->idx || !mod->target) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
    for (int i = 0, k = 0; i < pc->npts; i++)
      if (meas->present[i]) mod->idx[k] = i, mod->target[k++] = meas->dev[i];
    return DYN_OK;
  }
  mod->m = pc->nzones;
  mod->pt_zone = malloc((size_t)pc->npts * sizeof *mod->pt_zone);
  mod->zone_n = calloc((size_t)pc->nzones, sizeof *mod->zone_n);
  mod->target = calloc((size_t)pc->nzones, sizeof *mod->target);
  if (!mod->pt_zone || !mod->zone_n || !mod->target) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  for (int i = 0; i < pc->npts; i++) {
    mod->pt_zone[i] = meas->present[i] ? pc->pts[i].zone : -1;
    if (mod->pt_zone[i] < 0) continue;
    mod->zone_n[mod->pt_zone[i]]++;
    mod->target[mod->pt_zone[i]] += meas->dev[i];
  }
  for (int z = 0; z < pc->nzones; z++) {
    if (!mod->zone_n[z])
      return dyn_err_set(err, DYN_EINVAL, "identify: zone-mean residuals (zones = 1): zone %s has no measured point", pc->zone_names[z]);
    mod->target[z] /= mod->zone_n[z];
  }
  return DYN_OK;
}

static int alloc_work(ident_model *mod, dyn_err *err) {
  size_t n1 = (size_t)mod->n + 1;
  mod->devs = malloc(n1 * mod->npts * sizeof *mod->devs);
  mod->rcol = malloc(n1 * mod->m * sizeof *mod->rcol);
  mod->col_err = calloc(n1, sizeof *mod->col_err);
  mod->col_rc = calloc(n1, sizeof *mod->col_rc);
  mod->rx = malloc((size_t)mod->n * sizeof *mod->rx);
  mod->rr = malloc((size_t)mod->m * sizeof *mod->rr);
  mod->jx = malloc((size_t)mod->n * sizeof *mod->jx);
  mod->jJ = malloc((size_t)mod->m * mod->n * sizeof *mod->jJ);
  if (!mod->devs || !mod->rcol || !mod->col_err || !mod->col_rc || !mod->rx || !mod->rr || !mod->jx || !mod->jJ)
    return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  return DYN_OK;
}

int ident_model_create(const sim_machine *m, const ident_set *s, const sim_piece *pc, const sim_meas *meas,
                       const ident_model_opts *o, ident_model **out, dyn_err *err) {
  if (!m || !s || !pc || !meas || !out) return dyn_err_set(err, DYN_EINVAL, "identify: NULL argument");
  *out = NULL;
  if (s->n < 1) return dyn_err_set(err, DYN_EINVAL, "identify: no unknowns");
  if (meas->npts != pc->npts)
    return dyn_err_set(err, DYN_EINVAL, "identify: measurement of %d points, plan of %d", meas->npts, pc->npts);
  ident_model_opts def;
  if (!o) ident_model_opts_init(&def), o = &def;
  ident_model *mod = calloc(1, sizeof *mod);
  if (!mod) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  mod->nominal = *m;
  mod->set = *s;
  mod->n = s->n;
  mod->npts = pc->npts;
  mod->zones = o->zones;
  mod->sigma = 1e-6;
  mod->threads = o->threads > 0 ? o->threads : omp_get_max_threads();
  mod->progress = o->progress;
  mod->progress_ctx = o->progress_ctx;
  mod->fwd = o->forward;
  mod->fctx = o->forward_ctx;
  mod->level_prior = o->kv_level_prior > 0 ? o->kv_level_prior : IDENT_PRIOR_KV_COMMON;
  for (int a = 0; a < SIM_NAXES; a++) mod->kv_cmd[a] = o->kv_commanded[a];
  int rc = setup_data(mod, pc, meas, err);
  if (!rc && !mod->fwd) {
    rc = ident_sim_ctx_create(m, &mod->own, err);
    mod->fwd = ident_forward_sim;
    mod->fwd_step = ident_forward_sim_near;
    mod->fctx = mod->own;
    if (!rc && ident_sim_ctx_piece(mod->own)->npts != pc->npts)
      rc = dyn_err_set(err, DYN_EINVAL, "identify: plan of %d points, machine's piece has %d", pc->npts,
                       ident_sim_ctx_piece(mod->own)->npts);
  }
  if (!rc) rc = alloc_work(mod, err);
  if (rc) {
    ident_model_free(&mod);
    return rc;
  }
  *out = mod;
  return DYN_OK;
}

void ident_model_free(ident_model **pm) {
  if (!pm || !*pm) return;
  ident_model *mod = *pm;
  ident_sim_ctx_free(&mod->own);
  free(mod->idx);
  free(mod->pt_zone);
  free(mod->zone_n);
  free(mod->target);
  free(mod->devs);
  free(mod->rcol);
  free(mod->col_err);
  free(mod->col_rc);
  free(mod->rx);
  free(mod->rr);
  free(mod->jx);
  free(mod->jJ);
  free(mod);
  *pm = NULL;
}

int ident_model_n(const ident_model *mod) { return mod->n; }
const sim_machine *ident_model_nominal(const ident_model *mod) { return &mod->nominal; }
const ident_set *ident_model_set(const ident_model *mod) { return &mod->set; }
int ident_model_m(const ident_model *mod) { return mod->m; }
/* The caches hold misfits and their derivatives before whitening: they stay
 * valid for another sigma. */
void ident_model_set_sigma(ident_model *mod, double sigma) { mod->sigma = sigma; }
double ident_model_sigma(const ident_model *mod) { return mod->sigma; }
long ident_model_evals(const ident_model *mod) { return mod->evals; }
const dyn_err *ident_model_last_error(const ident_model *mod) { return &mod->last; }

/* The misfits of simulated deviations dev (npts) into d (m), not whitened:
 * dev - measured per present point, or zone mean - measured zone mean. */
static void dev_to_raw(const ident_model *mod, const double *dev, double *d) {
  if (!mod->zones) {
    for (int k = 0; k < mod->m; k++) d[k] = dev[mod->idx[k]] - mod->target[k];
    return;
  }
  for (int z = 0; z < mod->m; z++) d[z] = 0;
  for (int i = 0; i < mod->npts; i++)
    if (mod->pt_zone[i] >= 0) d[mod->pt_zone[i]] += dev[i];
  for (int z = 0; z < mod->m; z++) d[z] = d[z] / mod->zone_n[z] - mod->target[z];
}

/* The sigma of residual k: sigma per point, sigma / sqrt(n_z) per zone mean. */
static double res_sigma(const ident_model *mod, int k) {
  return mod->zones ? mod->sigma / sqrt((double)mod->zone_n[k]) : mod->sigma;
}

/* Whitened residuals r (m) of the misfits d. */
static void whiten(const ident_model *mod, const double *d, double *r) {
  for (int k = 0; k < mod->m; k++) r[k] = d[k] / res_sigma(mod, k);
}

/* One simulation of the unknowns s at p into dev; thread-safe (own machine
 * copy); step: p is a derivative's step (each point's cut sought near the
 * plan's setpoint contact, ident_forward_sim_near). */
static int simulate_set(const ident_model *mod, const ident_set *s, const double *p, int step, double *dev,
                        dyn_err *err) {
  sim_machine act;
  ident_forward_fn f = step && mod->fwd_step ? mod->fwd_step : mod->fwd;
  int rc = ident_set_apply(s, &mod->nominal, p, &act, err);
  if (!rc) rc = f(mod->fctx, &mod->nominal, &act, dev, err);
  return rc;
}

static int simulate(const ident_model *mod, const double *p, double *dev, dyn_err *err) {
  return simulate_set(mod, &mod->set, p, 0, dev, err);
}

static void report(ident_model *mod, const char *stage) {
  if (mod->progress) mod->progress(mod->progress_ctx, stage, (int)mod->evals);
}

int ident_model_residual(void *vm, const double *p, double *r) {
  ident_model *mod = vm;
  if (mod->r_valid && memcmp(p, mod->rx, (size_t)mod->n * sizeof *p) == 0) {
    whiten(mod, mod->rr, r);
    return 0;
  }
  int rc = simulate(mod, p, mod->devs, &mod->last);
  mod->evals++;
  if (rc) return rc;
  dev_to_raw(mod, mod->devs, mod->rr);
  memcpy(mod->rx, p, (size_t)mod->n * sizeof *p);
  mod->r_valid = 1;
  whiten(mod, mod->rr, r);
  report(mod, "residual");
  return 0;
}

/* Column k of the Jacobian (ident_fd_eval_fn): the simulation at p into the
 * column's own deviation row, its misfits (not whitened) into out. */
static int jac_column(void *ctx, int k, const double *p, double *out, dyn_err *err) {
  const ident_model *mod = ctx;
  double *dev = mod->devs + (size_t)k * mod->npts;
  int rc = simulate_set(mod, &mod->set, p, k < mod->n, dev, err);
  if (!rc) dev_to_raw(mod, dev, out);
  return rc;
}

/* The whitened Jacobian J (m x n) of the misfits' derivatives D. */
static void whiten_jacobian(const ident_model *mod, const double *D, double *J) {
  for (int k = 0; k < mod->m; k++) {
    double s = res_sigma(mod, k);
    for (int j = 0; j < mod->n; j++) J[(size_t)k * mod->n + j] = D[(size_t)k * mod->n + j] / s;
  }
}

int ident_model_jacobian(void *vm, const double *p, double *J) {
  ident_model *mod = vm;
  int n = mod->n, m = mod->m;
  if (mod->j_valid && memcmp(p, mod->jx, (size_t)n * sizeof *p) == 0) {
    whiten_jacobian(mod, mod->jJ, J);
    return 0;
  }
  int need_base = !(mod->r_valid && memcmp(p, mod->rx, (size_t)n * sizeof *p) == 0);
  int ncols = n + need_base; /* column n: the base point */
  ident_fd_cols fc = {.s = &mod->set, .p = p, .m = m, .base = need_base, .threads = mod->threads,
                      .eval = jac_column, .ctx = mod, .out = mod->rcol, .rc = mod->col_rc, .err = mod->col_err};
  ident_fd_run(&fc);
  mod->evals += ncols;
  for (int k = 0; k < ncols; k++)
    if (mod->col_rc[k]) {
      mod->last = mod->col_err[k];
      if (k < n) dyn_err_prefix(&mod->last, "Jacobian column %d (%s)", k, mod->set.u[k].name);
      return mod->col_rc[k];
    }
  if (need_base) {
    memcpy(mod->rx, p, (size_t)n * sizeof *p);
    memcpy(mod->rr, mod->rcol + (size_t)n * m, (size_t)m * sizeof *mod->rr);
    mod->r_valid = 1;
  }
  ident_fd_difference(&mod->set, p, m, mod->rcol, mod->rr, mod->jJ);
  memcpy(mod->jx, p, (size_t)n * sizeof *p);
  mod->j_valid = 1;
  whiten_jacobian(mod, mod->jJ, J);
  report(mod, "jacobian");
  return 0;
}

/* ---- the lack-of-fit test and the columns of other unknowns ------------------ */

int ident_model_fit_test(ident_model *mod, const double *p, double noise, double discrepancy, double fitted,
                         double alpha, ce_fit_test *t, dyn_err *err) {
  int m = mod->m;
  double *r = malloc((size_t)m * sizeof *r), *sk = malloc((size_t)m * sizeof *sk);
  int rc = r && sk ? ident_model_residual(mod, p, r) : DYN_ENOMEM;
  if (rc == DYN_ENOMEM) dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  else if (rc) *err = mod->last;
  for (int k = 0; !rc && k < m; k++) sk[k] = mod->zones ? noise / sqrt((double)mod->zone_n[k]) : noise;
  if (!rc) rc = ce_fit_test_run(mod->rr, m, sk, noise, discrepancy, fitted, alpha, t, err);
  free(r);
  free(sk);
  return rc;
}

typedef struct other_ctx {
  ident_model *mod;
  const ident_set *cand;
  double *devs; /* (cand->n + 1) x npts */
} other_ctx;

/* Column k of the other unknowns at their p (ident_fd_eval_fn). */
static int other_column(void *vc, int k, const double *p, double *out, dyn_err *err) {
  other_ctx *c = vc;
  double *dev = c->devs + (size_t)k * c->mod->npts;
  int rc = simulate_set(c->mod, c->cand, p, k < c->cand->n, dev, err);
  if (!rc) dev_to_raw(c->mod, dev, out);
  return rc;
}

int ident_model_other_columns(ident_model *mod, const ident_set *cand, double *J, dyn_err *err) {
  int nc = cand->n, m = mod->m;
  double p0[IDENT_MAX_UNKNOWNS] = {0};
  other_ctx c = {.mod = mod, .cand = cand, .devs = malloc((size_t)(nc + 1) * mod->npts * sizeof(double))};
  double *rows = malloc((size_t)(nc + 1) * m * sizeof *rows), *D = malloc((size_t)m * nc * sizeof *D);
  int *rcs = calloc((size_t)nc + 1, sizeof *rcs);
  dyn_err *errs = calloc((size_t)nc + 1, sizeof *errs);
  int rc = c.devs && rows && D && rcs && errs ? DYN_OK : dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  if (!rc) {
    ident_fd_cols fc = {.s = cand, .p = p0, .m = m, .base = 1, .threads = mod->threads, .eval = other_column,
                        .ctx = &c, .out = rows, .rc = rcs, .err = errs};
    ident_fd_run(&fc);
    mod->evals += nc + 1;
    for (int k = 0; !rc && k <= nc; k++)
      if (rcs[k]) *err = errs[k], rc = rcs[k];
  }
  if (!rc) {
    ident_fd_difference(cand, p0, m, rows, rows + (size_t)nc * m, D);
    for (int k = 0; k < m; k++)
      for (int j = 0; j < nc; j++) J[(size_t)k * nc + j] = D[(size_t)k * nc + j] / res_sigma(mod, k);
  }
  free(c.devs);
  free(rows);
  free(D);
  free(rcs);
  free(errs);
  return rc;
}

/* ---- priors ---------------------------------------------------------------- */

static int is_kv(const ident_unknown *u) { return u->kind == IDENT_U_SERVO && u->mode == SIM_SENS_KV; }

/* The unknowns whose mean carries the common-Kv prior: the kv of two or more
 * axes that the piece sees (ident_model_fix_common); all kv until then. */
static int common_kv(const ident_model *mod, int *idx) {
  int k = 0;
  for (int j = 0; j < mod->n; j++)
    if (is_kv(&mod->set.u[j]) && (!mod->common_fixed || mod->common_in[j])) idx[k++] = j;
  return k >= 2 ? k : 0;
}

int ident_model_fix_common(ident_model *mod, const double *p0, dyn_err *err) {
  int n = mod->n, m = mod->m;
  double *J = malloc((size_t)m * n * sizeof *J);
  if (!J) return dyn_err_set(err, DYN_ENOMEM, "identify: out of memory");
  mod->common_fixed = 0;
  int rc = ident_model_jacobian(mod, p0, J);
  if (rc) {
    *err = mod->last;
    free(J);
    return rc;
  }
  double norm[IDENT_MAX_UNKNOWNS] = {0}, mx = 0;
  for (int j = 0; j < n; j++) {
    if (!is_kv(&mod->set.u[j])) continue;
    for (int i = 0; i < m; i++) norm[j] += J[(size_t)i * n + j] * J[(size_t)i * n + j];
    norm[j] = sqrt(norm[j]);
    mx = fmax(mx, norm[j]);
  }
  for (int j = 0; j < n; j++) mod->common_in[j] = is_kv(&mod->set.u[j]) && mx > 0 && norm[j] >= IDENT_COMMON_SEEN * mx;
  mod->common_fixed = 1;
  free(J);
  return DYN_OK;
}

int ident_model_ncoupled(const ident_model *mod) {
  int idx[IDENT_MAX_UNKNOWNS];
  return common_kv(mod, idx) ? 1 : 0;
}

double ident_model_prior_center(const ident_model *mod, int j) {
  return is_kv(&mod->set.u[j]) ? mod->kv_cmd[mod->set.u[j].axis] : 0;
}

double ident_model_kv_level(const ident_model *mod, unsigned char *in, double *center) {
  int idx[IDENT_MAX_UNKNOWNS], k = common_kv(mod, idx);
  double c = 0;
  if (in) memset(in, 0, (size_t)mod->n);
  for (int i = 0; i < k; i++) {
    if (in) in[idx[i]] = 1;
    c += mod->kv_cmd[mod->set.u[idx[i]].axis] / k;
  }
  if (center) *center = c;
  return mod->level_prior;
}

/* The coupled prior row: the mean relative Kv change of the identified axes
 * less its commanded value, over the level prior (docs/identify.md, "The
 * common Kv level"). */
static void coupled_row(const ident_model *mod, const double *p, double *r, double *jrow) {
  int idx[IDENT_MAX_UNKNOWNS], k = common_kv(mod, idx);
  if (!k) return;
  double mean = 0, center;
  for (int i = 0; i < k; i++) mean += p[idx[i]] / k;
  double w = ident_model_kv_level(mod, NULL, &center);
  if (r) *r = (mean - center) / w;
  if (jrow) {
    memset(jrow, 0, (size_t)mod->n * sizeof *jrow);
    for (int i = 0; i < k; i++) jrow[idx[i]] = 1.0 / (k * w);
  }
}

int ident_model_residual_coupled(void *vm, const double *p, double *r) {
  ident_model *mod = vm;
  int rc = ident_model_residual(vm, p, r);
  if (!rc) coupled_row(mod, p, r + mod->m, NULL);
  return rc;
}

int ident_model_jacobian_coupled(void *vm, const double *p, double *J) {
  ident_model *mod = vm;
  int rc = ident_model_jacobian(vm, p, J);
  if (!rc) coupled_row(mod, p, NULL, J + (size_t)mod->m * mod->n);
  return rc;
}

int ident_model_residual_prior(void *vm, const double *p, double *r) {
  ident_model *mod = vm;
  int rc = ident_model_residual_coupled(vm, p, r);
  if (rc) return rc;
  double *rp = r + mod->m + ident_model_ncoupled(mod);
  for (int j = 0; j < mod->n; j++) rp[j] = (p[j] - ident_model_prior_center(mod, j)) / mod->set.u[j].prior;
  return 0;
}

int ident_model_jacobian_prior(void *vm, const double *p, double *J) {
  ident_model *mod = vm;
  int rc = ident_model_jacobian_coupled(vm, p, J);
  if (rc) return rc;
  int n = mod->n;
  double *Jp = J + (size_t)(mod->m + ident_model_ncoupled(mod)) * n;
  memset(Jp, 0, (size_t)n * n * sizeof *Jp);
  for (int j = 0; j < n; j++) Jp[(size_t)j * n + j] = 1 / mod->set.u[j].prior;
  return 0;
}

/* ---- restriction to the screened unknowns ---------------------------------- */

/* 1 when every held entry of the point x (n) is 0, then x compacted. */
static int compact_point(double *x, int n, const unsigned char *keep) {
  for (int j = 0; j < n; j++)
    if (!keep[j] && x[j] != 0) return 0;
  for (int j = 0, k = 0; j < n; j++)
    if (keep[j]) x[k++] = x[j];
  return 1;
}

int ident_model_restrict(ident_model *mod, const unsigned char *keep, dyn_err *err) {
  int n = mod->n, k = 0;
  for (int j = 0; j < n; j++) k += keep[j] != 0;
  if (!k) return dyn_err_set(err, DYN_EINVAL, "identify: every unknown would be held");
  if (mod->r_valid) mod->r_valid = compact_point(mod->rx, n, keep);
  if (mod->j_valid && (mod->j_valid = compact_point(mod->jx, n, keep)))
    for (int i = 0; i < mod->m; i++)
      for (int j = 0, c = 0; j < n; j++)
        if (keep[j]) mod->jJ[(size_t)i * k + c++] = mod->jJ[(size_t)i * n + j];
  ident_set s = {0};
  for (int j = 0; j < n; j++) {
    if (!keep[j]) continue;
    mod->common_in[s.n] = mod->common_in[j];
    s.u[s.n++] = mod->set.u[j];
    s.nservo += mod->set.u[j].kind == IDENT_U_SERVO;
  }
  mod->set = s;
  mod->n = k;
  return DYN_OK;
}
