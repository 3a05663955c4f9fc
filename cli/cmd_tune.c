/* dynacc tune: identify the machine from a measured S piece, then propose
 * controller changes (840D machine data, SINAMICS speed controller) with
 * their safety checks and predicted effect (docs/tune.md). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "fit_output.h"
#include "kv_output.h"
#include "pipeline.h"

static const char usage[] =
    "usage: dynacc tune [CASE] MEASURED.csv [REPEAT.csv...] [--set AXIS.PARAM=VALUE]... [--md FILE] [--listing FILE]\n"
    "                   [--axis-map AX1=X,AX2=Y,...] [--param-set N] [--params X.kv,...] [--json]\n"
    "                   [--noise-um S] [--no-nuisance] [--solver ceres|ipopt] [--zones] [--allow-missing]\n"
    "                   [--no-ce-start] [--no-cache] [--threads N]\n"
    "                   [--max-iterations N] [--no-screen] [--time-limit S] [--from FILE]\n"
    "                   [--kv-reference AXIS] [--kv-level-prior-pct P] [--discrepancy-um D] [--force]\n"
    "\n"
    "Identifies the machine CASE (the design; default: the embedded default case) from a measured\n"
    "S piece as `dynacc identify` does, then proposes controller changes that restore the design:\n"
    "MD32200 POSCTRL_GAIN (equal effective Kv, from the Kv ratios), MD32450 BACKLASH, MD32300 / MD32431, p1460 / p1462,\n"
    "each checked by a margin rule and by simulating the identified machine with the proposal;\n"
    "prints the changes, the advice, the predicted contour error before/after and a listing.\n"
    "  --set A.P=V       the design machine (repeatable, left to right)\n"
    "  --md FILE         the controller's current machine data (840D listing): the 'old' values\n"
    "  --listing FILE    write the proposal as an 840D listing (atomically)\n"
    "  --axis-map MAP    machine-axis names, e.g. X1=X,Y1=Y,Z1=Z,A1=A,B1=B (default AX1..AX5 = X Y Z A B)\n"
    "  --param-set N     MD32200 parameter set of the proposal, 0..5 (default 0)\n"
    "  --params LIST     the unknowns, AXIS.MODE comma-separated (default: all 25)\n"
    "  --json            print the result as JSON\n"
    "  --noise-um S      measurement sigma in um (default: estimated from the misfit)\n"
    "  --no-nuisance     do not estimate set-up and axis locations\n"
    "  --solver S        ceres (default) or ipopt\n"
    "  --zones           fit the zone means instead of the points\n"
    "  --allow-missing   allow plan points that the file does not give\n"
    CLI_PIPE_HELP_FORCE
    "  --no-ce-start     start from the nominal machine only\n"
    "  --no-cache        recompute the sensitivity tables of the CE start\n"
    "  --threads N       threads of the finite-difference Jacobian (default: all)\n"
    CLI_PIPE_HELP_SOLVE CLI_PIPE_HELP_KV CLI_PIPE_HELP_FIT CLI_PIPE_HELP_FROM;

/* ---- output ------------------------------------------------------------------ */

static void print_change(const tune_change *c) {
  printf("  %-8s %-24s %s[%d]  %12.6g -> %-12.6g %-12s %s\n", c->code, c->name, sim_axis_names[c->axis], c->index,
         c->old_value, c->new_value, c->unit, c->reason);
}

static int listing_writer(FILE *out, const void *ctx, dyn_err *err) {
  const void *const *p = ctx;
  return tune_write_listing(out, p[0], p[1], p[2], err);
}

static void print_report(const sim_machine *m, const ident_set *s, const ident_result *r, const tune_result *t,
                         const tune_axis_map *map, const char *title) {
  printf("machine      %s (%s)\n", m->name, m->source);
  printf("identified   %s, RMS %.3f um, sigma %.3f um, %ld simulations\n", r->converged ? "converged" : "NOT converged",
         r->rms_um, r->sigma * 1e6, r->evals);
  for (int j = 0; j < s->nservo; j++) {
    char label[64];
    ident_unknown_label(&s->u[j], label, sizeof label);
    printf("  %-12s %12.6g -> %12.6g +- %-10.3g %-12s %s\n", label, s->u[j].nominal, r->est[j].value, r->est[j].std,
           s->u[j].unit, r->est[j].identifiable ? "identifiable" : "not identifiable");
  }
  printf("\nchanges (%d)\n", t->nchanges);
  for (int i = 0; i < t->nchanges; i++) print_change(&t->c[i]);
  if (t->nrefused) printf("\nrefused (%d)\n", t->nrefused);
  for (int i = 0; i < t->nrefused; i++) print_change(&t->refused[i]);
  if (t->nnotes) printf("\nnotes\n");
  for (int i = 0; i < t->nnotes; i++) printf("  %s\n", t->notes[i]);
  if (t->nadvice) printf("\nadvice\n");
  for (int i = 0; i < t->nadvice; i++) {
    const tune_advice *a = &t->a[i];
    printf("  %-8s %-24s %-3s", a->code, a->name, a->axis >= 0 ? sim_axis_names[a->axis] : "all");
    if (a->has_value) printf(" = %-10.6g %-10s", a->value, a->unit);
    printf(" %s\n", a->text);
  }
  const tune_prediction *p = &t->pred;
  printf("\npredicted contour error (identified machine, noise-free)\n");
  printf("  %-6s %14s %14s %14s %14s\n", "zone", "before |e| um", "after |e| um", "before max um", "after max um");
  for (int z = 0; z < p->nzones; z++)
    printf("  %-6s %14.3f %14.3f %14.3f %14.3f\n", p->zone_names[z], p->before_zone_mean_abs[z] * 1e6,
           p->after_zone_mean_abs[z] * 1e6, p->before_zone_max_abs[z] * 1e6, p->after_zone_max_abs[z] * 1e6);
  printf("  %-6s %14.3f %14.3f\n", "mean", p->before_mean_abs * 1e6, p->after_mean_abs * 1e6);
  printf("  %-6s %14.3f %14.3f\n", "max", p->before_max_abs * 1e6, p->after_max_abs * 1e6);
  printf("\nlisting\n");
  fflush(stdout);
  dyn_err err;
  tune_write_listing(stdout, t, map, title, &err);
}

static cJSON *change_json(const tune_change *c) {
  cJSON *o = cli_md_change_json(c, "old", "new");
  cJSON_AddNumberToObject(o, "identified", c->identified);
  cJSON_AddNumberToObject(o, "std", c->std);
  cJSON_AddNumberToObject(o, "design", c->nominal);
  cJSON_AddStringToObject(o, "reason", c->reason);
  return o;
}

static cJSON *advice_json(const tune_advice *a) {
  cJSON *o = cJSON_CreateObject();
  if (a->code[0]) cJSON_AddStringToObject(o, "md", a->code);
  else cJSON_AddNullToObject(o, "md");
  cJSON_AddStringToObject(o, "name", a->name);
  cJSON_AddStringToObject(o, "axis", a->axis >= 0 ? sim_axis_names[a->axis] : "all");
  if (a->index >= 0) cJSON_AddNumberToObject(o, "index", a->index);
  if (a->has_value) cJSON_AddNumberToObject(o, "value", a->value);
  else cJSON_AddNullToObject(o, "value");
  cJSON_AddStringToObject(o, "unit", a->unit);
  cJSON_AddStringToObject(o, "text", a->text);
  return o;
}

static cJSON *predicted_json(const tune_prediction *p) {
  cJSON *o = cJSON_CreateObject(), *zs;
  cJSON_AddNumberToObject(o, "before_mean_abs_um", p->before_mean_abs * 1e6);
  cJSON_AddNumberToObject(o, "after_mean_abs_um", p->after_mean_abs * 1e6);
  cJSON_AddNumberToObject(o, "before_max_abs_um", p->before_max_abs * 1e6);
  cJSON_AddNumberToObject(o, "after_max_abs_um", p->after_max_abs * 1e6);
  cJSON_AddNumberToObject(o, "simulations", p->simulations + 1);
  cJSON_AddItemToObject(o, "zones", zs = cJSON_CreateArray());
  for (int z = 0; z < p->nzones; z++) {
    cJSON *zo = cJSON_CreateObject();
    cJSON_AddStringToObject(zo, "zone", p->zone_names[z]);
    cJSON_AddNumberToObject(zo, "before_mean_abs_um", p->before_zone_mean_abs[z] * 1e6);
    cJSON_AddNumberToObject(zo, "after_mean_abs_um", p->after_zone_mean_abs[z] * 1e6);
    cJSON_AddNumberToObject(zo, "before_max_abs_um", p->before_zone_max_abs[z] * 1e6);
    cJSON_AddNumberToObject(zo, "after_max_abs_um", p->after_zone_max_abs[z] * 1e6);
    cJSON_AddItemToArray(zs, zo);
  }
  return o;
}

static void print_json(const sim_machine *m, const cli_pipe_args *c, const sim_meas *ms, const ident_set *s,
                       const ident_result *r, const tune_result *t) {
  cJSON *o = cJSON_CreateObject(), *a;
  cJSON_AddStringToObject(o, "case", m->source);
  cJSON_AddStringToObject(o, "measurement", c->meas);
  cli_pipe_meas_json(o, c, ms);
  if (c->md_path) cJSON_AddStringToObject(o, "md", c->md_path);
  cJSON *id = cJSON_AddObjectToObject(o, "identification");
  cJSON_AddBoolToObject(id, "converged", r->converged);
  cJSON_AddNumberToObject(id, "rms_um", r->rms_um);
  cJSON_AddNumberToObject(id, "sigma_um", r->sigma * 1e6);
  cJSON_AddItemToObject(id, "run", cli_run_json(r));
  cJSON_AddItemToObject(id, "parameters", a = cJSON_CreateArray());
  for (int j = 0; j < s->nservo; j++) cJSON_AddItemToArray(a, cli_unknown_json(&s->u[j], &r->est[j], 0));
  ident_kv_summary kv;
  dyn_err err;
  if (!ident_kv_summarise(s, r, c->kv_reference, &kv, &err)) cli_kv_json(id, &kv);
  cJSON_AddItemToObject(o, "changes", a = cJSON_CreateArray());
  for (int i = 0; i < t->nchanges; i++) cJSON_AddItemToArray(a, change_json(&t->c[i]));
  cJSON_AddItemToObject(o, "refused", a = cJSON_CreateArray());
  for (int i = 0; i < t->nrefused; i++) cJSON_AddItemToArray(a, change_json(&t->refused[i]));
  cJSON_AddItemToObject(o, "advice", a = cJSON_CreateArray());
  for (int i = 0; i < t->nadvice; i++) cJSON_AddItemToArray(a, advice_json(&t->a[i]));
  cJSON_AddItemToObject(o, "notes", a = cJSON_CreateArray());
  for (int i = 0; i < t->nnotes; i++) cJSON_AddItemToArray(a, cJSON_CreateString(t->notes[i]));
  cJSON_AddItemToObject(o, "predicted", predicted_json(&t->pred));
  char *txt = cJSON_Print(o);
  if (txt) puts(txt);
  free(txt);
  cJSON_Delete(o);
}

/* ---- command ---------------------------------------------------------------- */

static int run(const cli_pipe_args *c, const sim_machine *m, const tune_axis_map *map, const tune_md *md,
               sim_piece *pc, sim_meas *ms) {
  ident_set s;
  int rc;
  if ((rc = cli_pipe_unknowns(c, m, &s))) return rc;
  ident_result r;
  tune_result *t = NULL;
  memset(&r, 0, sizeof r);
  if (!(rc = cli_pipe_measurement(c, m, pc, ms)) && !(rc = cli_pipe_identify(c, "tune: identify", m, &s, pc, ms, NULL, md, &r)) &&
      !(rc = cli_pipe_unconverged("tune", &r)) && !(rc = cli_fit_refusal("tune", &r, c->force)))
    rc = cli_pipe_tune(c, "tune", m, &s, &r, md, &t);
  char title[1400];
  cli_pipe_listing_title(m, c, title, sizeof title);
  const void *ctx[3] = {t, map, title};
  if (!rc && c->listing) rc = cli_write_file(c->listing, listing_writer, ctx);
  if (!rc && c->json) print_json(m, c, ms, &s, &r, t);
  else if (!rc) print_report(m, &s, &r, t, map, title);
  free(t);
  ident_result_free(&r);
  return rc;
}

int cmd_tune(int argc, char **argv) {
  cli_pipe_args c;
  int rc = cli_pipe_parse("tune", usage,
                          CLI_PIPE_EVAL | CLI_PIPE_JSON | CLI_PIPE_IDENT | CLI_PIPE_TUNE | CLI_PIPE_KV | CLI_PIPE_LISTING, argc,
                          argv, &c);
  if (rc) return rc < 0 ? 0 : rc;
  tune_axis_map map;
  tune_md *md = NULL;
  if ((rc = cli_pipe_md(&c, &map, &md))) return rc;
  sim_machine m;
  if ((rc = cli_load_machine(&c.margs, &m))) {
    free(md);
    return rc;
  }
  sim_piece pc;
  sim_meas ms;
  memset(&pc, 0, sizeof pc);
  memset(&ms, 0, sizeof ms);
  rc = run(&c, &m, &map, md, &pc, &ms);
  sim_meas_free(&ms);
  sim_piece_free(&pc);
  free(md);
  return rc;
}
