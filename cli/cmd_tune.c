/* dynacc tune: identify the machine from a measured S piece, then propose
 * controller changes (840D machine data, SINAMICS speed controller) with
 * their safety checks and predicted effect (docs/tune.md). */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "cli.h"
#include "ident/identify.h"
#include "ident/tune.h"
#include "sim/meas.h"
#include "sim/sensitivity.h"

static const char usage[] =
    "usage: dynacc tune [CASE] MEASURED.csv [--set AXIS.PARAM=VALUE]... [--md FILE] [--listing FILE]\n"
    "                   [--axis-map AX1=X,AX2=Y,...] [--param-set N] [--params X.kv,...] [--json]\n"
    "                   [--noise-um S] [--no-nuisance] [--solver ceres|ipopt] [--zones] [--allow-missing]\n"
    "                   [--no-ce-start] [--no-cache] [--threads N]\n"
    "\n"
    "Identifies the machine CASE (the design; default: the embedded default case) from a measured\n"
    "S piece as `dynacc identify` does, then proposes controller changes that restore the design:\n"
    "MD32200 POSCTRL_GAIN (equal effective Kv), MD32450 BACKLASH, MD32300 / MD32431, p1460 / p1462,\n"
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
    "  --no-ce-start     start from the nominal machine only\n"
    "  --no-cache        recompute the sensitivity tables of the CE start\n"
    "  --threads N       threads of the finite-difference Jacobian (default: all)\n";

typedef struct tune_cli {
  cli_machine_args margs;
  const char *meas, *params, *md_path, *listing, *axis_map;
  double noise_um, threads, param_set;
  int solver, json, zones, allow_missing, no_nuisance, no_ce, no_cache;
} tune_cli;

static int parse(int argc, char **argv, tune_cli *c) {
  enum { O_SET = 256, O_SOLVER, O_PARAMS, O_JSON, O_NOISE, O_ZONES, O_MISSING, O_NONUIS, O_NOCE, O_NOCACHE,
         O_THREADS, O_MD, O_LISTING, O_AXMAP, O_PSET, O_HELP };
  static const struct option lo[] = {
      {"set", 1, 0, O_SET},           {"solver", 1, 0, O_SOLVER},         {"params", 1, 0, O_PARAMS},
      {"json", 0, 0, O_JSON},         {"noise-um", 1, 0, O_NOISE},        {"zones", 0, 0, O_ZONES},
      {"allow-missing", 0, 0, O_MISSING}, {"no-nuisance", 0, 0, O_NONUIS}, {"no-ce-start", 0, 0, O_NOCE},
      {"no-cache", 0, 0, O_NOCACHE},  {"threads", 1, 0, O_THREADS},       {"md", 1, 0, O_MD},
      {"listing", 1, 0, O_LISTING},   {"axis-map", 1, 0, O_AXMAP},        {"param-set", 1, 0, O_PSET},
      {"help", 0, 0, O_HELP},         {0, 0, 0, 0}};
  int o, rc = 0;
  opterr = 0;
  optind = 1;
  while (!rc && (o = getopt_long(argc, argv, "", lo, NULL)) != -1) {
    switch (o) {
      case O_SET: rc = cli_add_set(&c->margs, optarg); break;
      case O_SOLVER:
        if (strcmp(optarg, "ceres") == 0) c->solver = IDENT_SOLVER_CERES;
        else if (strcmp(optarg, "ipopt") == 0) c->solver = IDENT_SOLVER_IPOPT;
        else rc = cli_usage_error("tune", "--solver '%s' (allowed ceres, ipopt)", optarg);
        break;
      case O_PARAMS: c->params = optarg; break;
      case O_JSON: c->json = 1; break;
      case O_NOISE: rc = cli_parse_double("tune", "--noise-um", optarg, 0.001, 1000, &c->noise_um); break;
      case O_ZONES: c->zones = 1; break;
      case O_MISSING: c->allow_missing = 1; break;
      case O_NONUIS: c->no_nuisance = 1; break;
      case O_NOCE: c->no_ce = 1; break;
      case O_NOCACHE: c->no_cache = 1; break;
      case O_THREADS: rc = cli_parse_double("tune", "--threads", optarg, 1, 256, &c->threads); break;
      case O_MD: c->md_path = optarg; break;
      case O_LISTING: c->listing = optarg; break;
      case O_AXMAP: c->axis_map = optarg; break;
      case O_PSET:
        rc = cli_parse_double("tune", "--param-set", optarg, 0, TUNE_MD_MAX_INDEX - 1, &c->param_set);
        if (!rc && c->param_set != floor(c->param_set))
          rc = cli_usage_error("tune", "--param-set: '%s' is not a whole number (allowed 0 .. 5)", optarg);
        break;
      case O_HELP: fputs(usage, stdout); return -1;
      default: return cli_usage_error("tune", "unknown or incomplete option '%s'", argv[optind - 1]);
    }
  }
  if (rc) return rc;
  int npos = argc - optind;
  if (npos < 1) return cli_usage_error("tune", "missing the measurement MEASURED.csv");
  if (npos > 2) return cli_usage_error("tune", "unexpected argument '%s'", argv[optind + 2]);
  if (npos == 2) c->margs.case_spec = argv[optind++];
  c->meas = argv[optind];
  return 0;
}

static void progress(void *ctx, const char *stage, int evals) {
  (void)ctx;
  fprintf(stderr, "\rtune: identify: %d simulations (%s)   ", evals, stage);
  fflush(stderr);
}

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
  printf("  %-6s %14s %14s\n", "zone", "before |e| um", "after |e| um");
  for (int z = 0; z < p->nzones; z++)
    printf("  %-6s %14.3f %14.3f\n", p->zone_names[z], p->before_zone_mean_abs[z] * 1e6,
           p->after_zone_mean_abs[z] * 1e6);
  printf("  %-6s %14.3f %14.3f\n", "mean", p->before_mean_abs * 1e6, p->after_mean_abs * 1e6);
  printf("  %-6s %14.3f %14.3f\n", "max", p->before_max_abs * 1e6, p->after_max_abs * 1e6);
  printf("\nlisting\n");
  fflush(stdout);
  dyn_err err;
  tune_write_listing(stdout, t, map, title, &err);
}

static cJSON *change_json(const tune_change *c) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "md", c->code);
  cJSON_AddStringToObject(o, "name", c->name);
  cJSON_AddStringToObject(o, "axis", sim_axis_names[c->axis]);
  cJSON_AddNumberToObject(o, "index", c->index);
  cJSON_AddNumberToObject(o, "old", c->old_value);
  cJSON_AddNumberToObject(o, "new", c->new_value);
  cJSON_AddStringToObject(o, "unit", c->unit);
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
    cJSON_AddItemToArray(zs, zo);
  }
  return o;
}

static void print_json(const sim_machine *m, const tune_cli *c, const ident_set *s, const ident_result *r,
                       const tune_result *t) {
  cJSON *o = cJSON_CreateObject(), *a;
  cJSON_AddStringToObject(o, "case", m->source);
  cJSON_AddStringToObject(o, "measurement", c->meas);
  if (c->md_path) cJSON_AddStringToObject(o, "md", c->md_path);
  cJSON *id = cJSON_AddObjectToObject(o, "identification");
  cJSON_AddBoolToObject(id, "converged", r->converged);
  cJSON_AddNumberToObject(id, "rms_um", r->rms_um);
  cJSON_AddNumberToObject(id, "sigma_um", r->sigma * 1e6);
  cJSON_AddItemToObject(id, "parameters", a = cJSON_CreateArray());
  for (int j = 0; j < s->nservo; j++) {
    cJSON *p = cJSON_CreateObject();
    cJSON_AddStringToObject(p, "axis", sim_axis_names[s->u[j].axis]);
    cJSON_AddStringToObject(p, "name", s->u[j].name);
    cJSON_AddNumberToObject(p, "nominal", s->u[j].nominal);
    cJSON_AddNumberToObject(p, "value", r->est[j].value);
    cJSON_AddNumberToObject(p, "std", r->est[j].std);
    cJSON_AddStringToObject(p, "unit", s->u[j].unit);
    cJSON_AddBoolToObject(p, "identifiable", r->est[j].identifiable);
    cJSON_AddItemToArray(a, p);
  }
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

static int ce_start(const tune_cli *c, const sim_machine *m, const ident_set *s, const sim_piece *pc,
                    const sim_meas *ms, double *p0, int *found) {
  sim_sens_opts so;
  sim_sens_opts_init(&so);
  sim_sens_table t;
  memset(&t, 0, sizeof t);
  int rc = cli_sensitivity_tables(m, &so, !c->no_cache, &t);
  dyn_err err;
  dyn_err_clear(&err);
  if (!rc && ident_ce_start(s, pc, &t, ms, p0, found, &err)) rc = cli_fail(&err);
  sim_sens_table_free(&t);
  return rc;
}

/* The identification, as `dynacc identify` runs it. */
static int identify(const tune_cli *c, const sim_machine *m, const ident_set *s, sim_piece *pc, sim_meas *ms,
                    ident_result *r) {
  dyn_err err;
  dyn_err_clear(&err);
  sim_meas_read_opts ro;
  sim_meas_read_opts_init(&ro);
  ro.allow_missing = c->allow_missing;
  memset(r, 0, sizeof *r);
  if (sim_piece_build(m, SIM_PIECE_S, pc, &err) || sim_meas_read_csv_opts(c->meas, pc, &ro, ms, &err))
    return cli_fail(&err);
  double p0[IDENT_MAX_UNKNOWNS];
  int found = 0, rc;
  if (!c->no_ce && (rc = ce_start(c, m, s, pc, ms, p0, &found))) return rc;
  ident_model_opts mo;
  ident_model_opts_init(&mo);
  mo.zones = c->zones;
  mo.threads = (int)c->threads;
  if (isatty(fileno(stderr))) mo.progress = progress;
  ident_model *mod = NULL;
  if (ident_model_create(m, s, pc, ms, &mo, &mod, &err)) return cli_fail(&err);
  ident_opts o;
  ident_opts_init(&o);
  o.solver = c->solver;
  o.noise = c->noise_um * 1e-6;
  o.start = found ? p0 : NULL;
  rc = ident_solve(mod, &o, r, &err);
  if (mo.progress) fprintf(stderr, "\n");
  ident_model_free(&mod);
  return rc ? cli_fail(&err) : 0;
}

static int run(const tune_cli *c, const sim_machine *m, const tune_axis_map *map, const tune_md *md, sim_piece *pc,
               sim_meas *ms) {
  dyn_err err;
  dyn_err_clear(&err);
  ident_set s;
  if (ident_set_build(m, c->params, !c->no_nuisance, &s, &err)) return cli_fail(&err);
  ident_result r;
  int rc = identify(c, m, &s, pc, ms, &r);
  tune_opts o;
  tune_opts_init(&o);
  o.param_set = (int)c->param_set;
  tune_result *t = calloc(1, sizeof *t);
  if (!rc && !t) rc = cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  if (!rc && isatty(fileno(stderr))) fprintf(stderr, "tune: checking the proposal by simulation\n");
  if (!rc && tune_propose(m, &s, &r, md, &o, t, &err)) rc = cli_fail(&err);
  char title[1400];
  snprintf(title, sizeof title, "%s, measured %s", m->name, c->meas);
  const void *ctx[3] = {t, map, title};
  if (!rc && c->listing) rc = cli_write_file(c->listing, listing_writer, ctx);
  if (!rc && c->json) print_json(m, c, &s, &r, t);
  else if (!rc) print_report(m, &s, &r, t, map, title);
  free(t);
  ident_result_free(&r);
  return rc;
}

int cmd_tune(int argc, char **argv) {
  tune_cli c;
  memset(&c, 0, sizeof c);
  int rc = parse(argc, argv, &c);
  if (rc) return rc < 0 ? 0 : rc;
  dyn_err err;
  dyn_err_clear(&err);
  tune_axis_map map;
  tune_axis_map_default(&map);
  if (c.axis_map && tune_axis_map_parse(c.axis_map, &map, &err)) return cli_fail(&err);
  tune_md *md = NULL;
  if (c.md_path) {
    if (!(md = calloc(1, sizeof *md))) return cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
    if (tune_md_read_file(c.md_path, &map, md, &err)) {
      free(md);
      return cli_fail(&err);
    }
  }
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
