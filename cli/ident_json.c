/* The identification result as JSON, both ways (cli/ident_json.h). */
#include "ident_json.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/sim/simulate.h"
#include "dynacc/sim/studies/sensitivity.h"
#include "dynacc/util/fnv.h"
#include "dynacc/util/readfile.h"
#include "pipeline.h"
#include "fit_output.h"
#include "kv_output.h"

/* ---- the stamp ------------------------------------------------------------------ */

/* The sensitivity key of m's S piece: it changes with every simulation
 * parameter and with the model version. */
static void case_key(const sim_machine *m, char key[17]) {
  sim_sens_opts so;
  sim_sens_opts_init(&so);
  so.piece = SIM_PIECE_S;
  sim_sens_key(m, &so, key);
}

/* FNV-1a over the plan size, the present mask and the measured deviations'
 * bits: equal for the same points read from the same values. */
static void meas_digest(const sim_meas *ms, char out[17]) {
  unsigned long long h = DYN_FNV1A_OFFSET;
  dyn_fnv1a(&h, &ms->npts, sizeof ms->npts);
  for (int i = 0; i < ms->npts; i++) {
    dyn_fnv1a(&h, &ms->present[i], sizeof ms->present[i]);
    if (ms->present[i]) dyn_fnv1a(&h, &ms->dev[i], sizeof ms->dev[i]);
  }
  snprintf(out, 17, "%016llx", h);
}

static const char *held_name(int reason) {
  return reason == IDENT_HELD_NO_EFFECT ? "no_effect" : reason == IDENT_HELD_COLLINEAR ? "collinear" : "";
}

/* ---- writing ---------------------------------------------------------------------- */

static cJSON *held_json(const ident_set *s, const ident_result *r) {
  cJSON *held = cJSON_CreateArray();
  for (int j = 0; j < s->n; j++) {
    if (!r->est[j].held.reason) continue;
    cJSON *h = cJSON_CreateObject();
    char why[320];
    cli_held_reason(s, &r->est[j], why, sizeof why);
    cJSON_AddStringToObject(h, "axis", s->u[j].kind == IDENT_U_SERVO ? sim_axis_names[s->u[j].axis] : "kinematics");
    cJSON_AddStringToObject(h, "name", s->u[j].name);
    cJSON_AddStringToObject(h, "reason", why);
    cJSON_AddItemToArray(held, h);
  }
  return held;
}

cJSON *cli_ident_json(const sim_machine *m, const char *meas_path, const sim_meas *ms, const ident_set *s,
                      const ident_result *r, const ident_kv_summary *kv, int solver) {
  cJSON *o = cJSON_CreateObject(), *ps, *ns, *cr;
  char key[17], dig[17];
  case_key(m, key);
  meas_digest(ms, dig);
  cJSON_AddStringToObject(o, "case", m->source);
  cJSON_AddStringToObject(o, "measurement", meas_path);
  cJSON_AddStringToObject(o, "model_version", SIM_MODEL_VERSION);
  cJSON_AddStringToObject(o, "case_key", key);
  cJSON_AddStringToObject(o, "measurement_digest", dig);
  cJSON_AddStringToObject(o, "solver", solver ? "ipopt" : "ceres");
  cJSON_AddBoolToObject(o, "converged", r->converged);
  cJSON_AddStringToObject(o, "status", r->status_text);
  cJSON_AddStringToObject(o, "solver_status", r->solver_status);
  cJSON_AddStringToObject(o, "hint", r->hint);
  cJSON_AddNumberToObject(o, "rms_um", r->rms_um);
  cJSON_AddNumberToObject(o, "sigma_um", r->sigma * 1e6);
  cJSON_AddBoolToObject(o, "sigma_estimated", r->sigma_estimated);
  cJSON_AddNumberToObject(o, "effective_unknowns", r->effective_unknowns);
  cJSON_AddNumberToObject(o, "iterations", r->iterations);
  cJSON_AddNumberToObject(o, "simulations", (double)r->evals);
  cJSON_AddItemToObject(o, "run", cli_run_json(r));
  cJSON_AddItemToObject(o, "parameters", ps = cJSON_CreateArray());
  cJSON_AddItemToObject(o, "nuisance", ns = cJSON_CreateArray());
  for (int j = 0; j < s->n; j++) {
    cJSON *u = cli_unknown_json(&s->u[j], &r->est[j], 1);
    if (r->est[j].held.reason) cJSON_AddStringToObject(u, "held_reason", held_name(r->est[j].held.reason));
    cJSON_AddItemToArray(s->u[j].kind == IDENT_U_SERVO ? ps : ns, u);
  }
  cJSON_AddItemToObject(o, "held", held_json(s, r));
  cli_kv_json(o, kv);
  cli_confounded_json(o, s, r);
  cli_fit_json(o, r);
  cJSON_AddItemToObject(o, "correlation", cr = cJSON_CreateArray());
  for (int i = 0; i < s->n; i++) cJSON_AddItemToArray(cr, cJSON_CreateDoubleArray(r->corr + (size_t)i * s->n, s->n));
  return o;
}

/* ---- reading ----------------------------------------------------------------------- */

static int from_fail(const char *path, const char *what) {
  fprintf(stderr, "dynacc: %s: %s\n", path, what);
  return dyn_status_exit_code(DYN_EINVAL);
}

/* The string member name of o, or NULL. */
static const char *str_of(const cJSON *o, const char *name) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
  return cJSON_IsString(v) ? v->valuestring : NULL;
}

static int num_of(const cJSON *o, const char *name, double *out) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
  if (!cJSON_IsNumber(v)) return 0;
  *out = v->valuedouble;
  return 1;
}

static int bool_of(const cJSON *o, const char *name) { return cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(o, name)); }

/* The stamp against m and ms; a message into msg when it does not match. */
static int stamp_matches(const cJSON *o, const sim_machine *m, const sim_meas *ms, char *msg, size_t n) {
  char key[17], dig[17];
  case_key(m, key);
  meas_digest(ms, dig);
  const char *v = str_of(o, "model_version"), *k = str_of(o, "case_key"), *d = str_of(o, "measurement_digest");
  if (!v || !k || !d)
    snprintf(msg, n, "has no model_version, case_key or measurement_digest: not written by identify --json of "
                     "this version; run identify --json again");
  else if (strcmp(v, SIM_MODEL_VERSION) != 0)
    snprintf(msg, n, "model_version %s: this program's model is version %s; run identify --json again", v,
             SIM_MODEL_VERSION);
  else if (strcmp(k, key) != 0)
    snprintf(msg, n, "case_key %s: the case and --set given here give %s (another machine or parameter); "
                     "give the same case and --set as to identify, or run it again", k, key);
  else if (strcmp(d, dig) != 0)
    snprintf(msg, n, "measurement_digest %s: the measurement given here gives %s (other points or values); "
                     "give the same measurement, or run identify again", d, dig);
  else return 1;
  return 0;
}

/* "X.kv,A.backlash,..." of the parameters array into buf. */
static int params_list(const cJSON *ps, char *buf, size_t n) {
  size_t k = 0;
  buf[0] = 0;
  const cJSON *u;
  cJSON_ArrayForEach(u, ps) {
    const char *ax = str_of(u, "axis"), *nm = str_of(u, "name");
    if (!ax || !nm) return 0;
    int w = snprintf(buf + k, n - k, "%s%s.%s", k ? "," : "", ax, nm);
    if (w < 0 || (size_t)w >= n - k) return 0;
    k += (size_t)w;
  }
  return 1;
}

/* Unknown j's estimate from its JSON entry u (checked against s). */
static int estimate_of(const cJSON *u, const ident_unknown *iu, ident_estimate *e, char *msg, size_t n) {
  double value, std, at_bound = 0;
  const char *nm = str_of(u, "name");
  if (!nm || strcmp(nm, iu->name) != 0 || !num_of(u, "value", &value) || !num_of(u, "std", &std)) {
    snprintf(msg, n, "unknown '%s': missing name, value or std, or another unknown than the case's '%s'",
             nm ? nm : "?", iu->name);
    return 0;
  }
  num_of(u, "at_bound", &at_bound);
  memset(e, 0, sizeof *e);
  e->p = (value - iu->nominal) / iu->unit_edge;
  e->value = value;
  e->std = std;
  e->p_std = std / ident_unknown_edge_scale(iu);
  e->identifiable = bool_of(u, "identifiable");
  e->undetermined = bool_of(u, "undetermined");
  e->at_bound = (int)at_bound;
  e->std_profile = bool_of(u, "std_profile");
  e->in_kv_level = bool_of(u, "in_kv_level");
  const char *hr = str_of(u, "held_reason");
  e->held.partner = -1;
  if (bool_of(u, "held")) e->held.reason = hr && strcmp(hr, "collinear") == 0 ? IDENT_HELD_COLLINEAR : IDENT_HELD_NO_EFFECT;
  if (!(e->p >= iu->lo - 1e-9 && e->p <= iu->hi + 1e-9 && std >= 0)) {
    snprintf(msg, n, "unknown '%s': value %.17g %s is outside its bounds or its std %.17g is negative", iu->name,
             value, iu->unit, std);
    return 0;
  }
  return 1;
}

/* The status, the estimates and the correlation of o into r, for the set s. */
static int result_of(const cJSON *o, const ident_set *s, ident_result *r, char *msg, size_t n) {
  const cJSON *arr[2] = {cJSON_GetObjectItemCaseSensitive(o, "parameters"),
                         cJSON_GetObjectItemCaseSensitive(o, "nuisance")};
  int j = 0;
  for (int a = 0; a < 2; a++) {
    const cJSON *u;
    cJSON_ArrayForEach(u, arr[a]) {
      if (j >= s->n || !estimate_of(u, &s->u[j], &r->est[j], msg, n)) {
        if (j >= s->n) snprintf(msg, n, "more unknowns than the case has (%d)", s->n);
        return 0;
      }
      r->nheld += r->est[j].held.reason != IDENT_HELD_NO;
      j++;
    }
  }
  const cJSON *cr = cJSON_GetObjectItemCaseSensitive(o, "correlation");
  if (j != s->n || cJSON_GetArraySize(cr) != s->n) {
    snprintf(msg, n, "%d unknowns and a correlation of %d rows; the case has %d", j, cJSON_GetArraySize(cr), s->n);
    return 0;
  }
  for (int i = 0; i < s->n; i++) {
    const cJSON *row = cJSON_GetArrayItem(cr, i);
    for (int k = 0; k < s->n; k++) {
      const cJSON *c = cJSON_GetArrayItem(row, k);
      if (!cJSON_IsNumber(c)) {
        snprintf(msg, n, "correlation row %d, column %d is not a number", i + 1, k + 1);
        return 0;
      }
      r->corr[(size_t)i * s->n + k] = c->valuedouble;
      r->cov[(size_t)i * s->n + k] = c->valuedouble * r->est[i].p_std * r->est[k].p_std;
    }
  }
  const cJSON *lv = cJSON_GetObjectItemCaseSensitive(o, "kv_level");
  double prior_pct = 0, center_pct = 0;
  if (!num_of(lv, "prior_pct", &prior_pct) || !num_of(lv, "center_pct", &center_pct) ||
      (bool_of(lv, "has_prior") && !(prior_pct > 0))) {
    snprintf(msg, n, "kv_level: no prior_pct and center_pct (written by an older identify); run identify --json again");
    return 0;
  }
  if (!cli_fit_from_json(o, r, msg, n)) return 0;
  r->kv_level_prior = prior_pct / 100;
  r->kv_level_center = center_pct / 100;
  ident_result_shares(s, r);
  double sigma_um = 0, rms = 0, it = 0, sims = 0;
  num_of(o, "sigma_um", &sigma_um);
  num_of(o, "rms_um", &rms);
  num_of(o, "iterations", &it);
  num_of(o, "simulations", &sims);
  num_of(o, "effective_unknowns", &r->effective_unknowns);
  r->converged = bool_of(o, "converged");
  r->solver_code = r->converged ? DYN_OK : DYN_ENOCONV;
  r->sigma = sigma_um * 1e-6;
  r->sigma_estimated = bool_of(o, "sigma_estimated");
  r->rms_um = rms;
  r->iterations = (int)it;
  r->evals = (long)sims;
  snprintf(r->status_text, sizeof r->status_text, "%s", str_of(o, "status") ? str_of(o, "status") : "");
  snprintf(r->solver_status, sizeof r->solver_status, "%s",
           str_of(o, "solver_status") ? str_of(o, "solver_status") : "");
  snprintf(r->hint, sizeof r->hint, "%s", str_of(o, "hint") ? str_of(o, "hint") : "");
  return 1;
}

int cli_ident_from(const char *path, const sim_machine *m, const sim_meas *ms, ident_set *s, ident_result *r) {
  memset(r, 0, sizeof *r);
  char *text = NULL, msg[600], params[1200];
  size_t len;
  dyn_err err;
  dyn_err_clear(&err);
  if (dyn_read_text_file(path, DYN_DATA_FILE_MAX, "identification result", &text, &len, &err)) return cli_fail(&err);
  cJSON *o = cJSON_ParseWithLength(text, len);
  free(text);
  if (!o) return from_fail(path, "is not JSON (write it with identify --json)");
  int rc = 0;
  if (!stamp_matches(o, m, ms, msg, sizeof msg)) rc = from_fail(path, msg);
  else if (!params_list(cJSON_GetObjectItemCaseSensitive(o, "parameters"), params, sizeof params))
    rc = from_fail(path, "parameters: an entry without axis and name");
  else if ((rc = cli_unknowns(m, params, cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(o, "nuisance")) > 0, s)))
    ;
  else {
    r->n = s->n;
    r->cov = calloc((size_t)s->n * s->n, sizeof *r->cov);
    r->corr = calloc((size_t)s->n * s->n, sizeof *r->corr);
    if (!r->cov || !r->corr) rc = cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
    else if (!result_of(o, s, r, msg, sizeof msg)) rc = from_fail(path, msg);
  }
  cJSON_Delete(o);
  if (rc) ident_result_free(r);
  return rc;
}
