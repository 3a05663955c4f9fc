/* dynacc identify: servo parameters (and the set-up and axis-location
 * nuisance) from a measured S piece (docs/identify.md). */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "cli.h"
#include "ident/identify.h"
#include "sim/meas.h"
#include "sim/sensitivity.h"

static const char usage[] =
    "usage: dynacc identify [CASE] MEASURED.csv [--set AXIS.PARAM=VALUE]... [--solver ceres|ipopt]\n"
    "                       [--params X.kv,A.backlash,...] [--json] [--noise-um S] [--zones]\n"
    "                       [--allow-missing] [--no-nuisance] [--no-ce-start] [--no-cache] [--threads N]\n"
    "\n"
    "Identifies the servo parameters of the machine CASE (default: the embedded default case)\n"
    "from a measured S piece: Kv, velocity loop (Kvp/Ti), acceleration and jerk limits and\n"
    "backlash per axis, with the workpiece set-up and rotary-axis locations as nuisance.\n"
    "  --set A.P=V       the nominal machine (repeatable, left to right)\n"
    "  --solver S        ceres (least squares, default) or ipopt (MAP objective)\n"
    "  --params LIST     the unknowns, AXIS.MODE comma-separated (default: all 25)\n"
    "  --json            print the result as JSON\n"
    "  --noise-um S      measurement sigma in um (default: estimated from the misfit)\n"
    "  --zones           fit the zone means instead of the points\n"
    "  --allow-missing   allow plan points that the file does not give\n"
    "  --no-nuisance     do not estimate set-up and axis locations\n"
    "  --no-ce-start     start from the nominal machine only (no CE ranking start)\n"
    "  --no-cache        recompute the sensitivity tables of the CE start\n"
    "  --threads N       threads of the finite-difference Jacobian (default: all)\n";

typedef struct id_cli {
  cli_machine_args margs;
  const char *meas, *params;
  double noise_um, threads;
  int solver, json, zones, allow_missing, no_nuisance, no_ce, no_cache;
} id_cli;

static int parse(int argc, char **argv, id_cli *c) {
  enum { O_SET = 256, O_SOLVER, O_PARAMS, O_JSON, O_NOISE, O_ZONES, O_MISSING, O_NONUIS, O_NOCE, O_NOCACHE,
         O_THREADS, O_HELP };
  static const struct option lo[] = {
      {"set", 1, 0, O_SET},           {"solver", 1, 0, O_SOLVER},         {"params", 1, 0, O_PARAMS},
      {"json", 0, 0, O_JSON},         {"noise-um", 1, 0, O_NOISE},        {"zones", 0, 0, O_ZONES},
      {"allow-missing", 0, 0, O_MISSING}, {"no-nuisance", 0, 0, O_NONUIS}, {"no-ce-start", 0, 0, O_NOCE},
      {"no-cache", 0, 0, O_NOCACHE},  {"threads", 1, 0, O_THREADS},       {"help", 0, 0, O_HELP},
      {0, 0, 0, 0}};
  int o, rc = 0;
  opterr = 0;
  optind = 1;
  while (!rc && (o = getopt_long(argc, argv, "", lo, NULL)) != -1) {
    switch (o) {
      case O_SET: rc = cli_add_set(&c->margs, optarg); break;
      case O_SOLVER:
        if (strcmp(optarg, "ceres") == 0) c->solver = IDENT_SOLVER_CERES;
        else if (strcmp(optarg, "ipopt") == 0) c->solver = IDENT_SOLVER_IPOPT;
        else rc = cli_usage_error("identify", "--solver '%s' (allowed ceres, ipopt)", optarg);
        break;
      case O_PARAMS: c->params = optarg; break;
      case O_JSON: c->json = 1; break;
      case O_NOISE: rc = cli_parse_double("identify", "--noise-um", optarg, 0.001, 1000, &c->noise_um); break;
      case O_ZONES: c->zones = 1; break;
      case O_MISSING: c->allow_missing = 1; break;
      case O_NONUIS: c->no_nuisance = 1; break;
      case O_NOCE: c->no_ce = 1; break;
      case O_NOCACHE: c->no_cache = 1; break;
      case O_THREADS: rc = cli_parse_double("identify", "--threads", optarg, 1, 256, &c->threads); break;
      case O_HELP: fputs(usage, stdout); return -1;
      default: return cli_usage_error("identify", "unknown or incomplete option '%s'", argv[optind - 1]);
    }
  }
  if (rc) return rc;
  int npos = argc - optind;
  if (npos < 1) return cli_usage_error("identify", "missing the measurement MEASURED.csv");
  if (npos > 2) return cli_usage_error("identify", "unexpected argument '%s'", argv[optind + 2]);
  if (npos == 2) c->margs.case_spec = argv[optind++];
  c->meas = argv[optind];
  return 0;
}

static void progress(void *ctx, const char *stage, int evals) {
  (void)ctx;
  fprintf(stderr, "\ridentify: %d simulations (%s)   ", evals, stage);
  fflush(stderr);
}

/* ---- output ------------------------------------------------------------------ */

static void print_report(const sim_machine *m, const ident_set *s, const ident_result *r, int solver) {
  printf("machine      %s (%s)\n", m->name, m->source);
  printf("solver       %s: %s\n", solver ? "ipopt" : "ceres", r->status_text);
  printf("converged    %s, %d iterations, %ld simulations, %.1f s (start kept: %s of %d)\n",
         r->converged ? "yes" : "no", r->iterations, r->evals, r->wall_time_s, r->start_kept ? "CE" : "nominal",
         r->nstarts);
  printf("residual     RMS %.3f um; sigma %.3f um (%s)\n\n", r->rms_um, r->sigma * 1e6,
         r->sigma_estimated ? "estimated" : "given");
  printf("%-28s %12s %12s %11s  %-12s %s\n", "unknown", "nominal", "value", "std", "unit", "identifiable");
  for (int j = 0; j < s->n; j++) {
    char label[64];
    ident_unknown_label(&s->u[j], label, sizeof label);
    const ident_estimate *e = &r->est[j];
    printf("%-28s %12.6g %12.6g %11.3g  %-12s %s%s\n", label, s->u[j].nominal, e->value, e->std, s->u[j].unit,
           e->identifiable ? "yes" : e->undetermined ? "no (undetermined)" : "no (prior)",
           e->at_bound ? (e->at_bound < 0 ? ", at lower bound" : ", at upper bound") : "");
  }
}

static cJSON *unknown_json(const ident_unknown *u, const ident_estimate *e) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "axis", u->kind == IDENT_U_SERVO ? sim_axis_names[u->axis] : "kinematics");
  cJSON_AddStringToObject(o, "name", u->name);
  cJSON_AddNumberToObject(o, "nominal", u->nominal);
  cJSON_AddNumberToObject(o, "value", e->value);
  cJSON_AddNumberToObject(o, "std", e->std);
  cJSON_AddStringToObject(o, "unit", u->unit);
  cJSON_AddBoolToObject(o, "identifiable", e->identifiable);
  cJSON_AddBoolToObject(o, "undetermined", e->undetermined);
  cJSON_AddNumberToObject(o, "at_bound", e->at_bound);
  return o;
}

static void print_json(const sim_machine *m, const char *meas, const ident_set *s, const ident_result *r,
                       int solver) {
  cJSON *o = cJSON_CreateObject(), *ps, *ns, *cr;
  cJSON_AddStringToObject(o, "case", m->source);
  cJSON_AddStringToObject(o, "measurement", meas);
  cJSON_AddStringToObject(o, "solver", solver ? "ipopt" : "ceres");
  cJSON_AddBoolToObject(o, "converged", r->converged);
  cJSON_AddStringToObject(o, "status", r->status_text);
  cJSON_AddNumberToObject(o, "rms_um", r->rms_um);
  cJSON_AddNumberToObject(o, "sigma_um", r->sigma * 1e6);
  cJSON_AddBoolToObject(o, "sigma_estimated", r->sigma_estimated);
  cJSON_AddNumberToObject(o, "iterations", r->iterations);
  cJSON_AddNumberToObject(o, "simulations", (double)r->evals);
  cJSON_AddItemToObject(o, "parameters", ps = cJSON_CreateArray());
  cJSON_AddItemToObject(o, "nuisance", ns = cJSON_CreateArray());
  for (int j = 0; j < s->n; j++)
    cJSON_AddItemToArray(s->u[j].kind == IDENT_U_SERVO ? ps : ns, unknown_json(&s->u[j], &r->est[j]));
  cJSON_AddItemToObject(o, "correlation", cr = cJSON_CreateArray());
  for (int i = 0; i < s->n; i++) cJSON_AddItemToArray(cr, cJSON_CreateDoubleArray(r->corr + (size_t)i * s->n, s->n));
  char *txt = cJSON_Print(o);
  if (txt) puts(txt);
  free(txt);
  cJSON_Delete(o);
}

/* ---- command ---------------------------------------------------------------- */

static int ce_start(const id_cli *c, const sim_machine *m, const ident_set *s, const sim_piece *pc,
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

static int run(const id_cli *c, const sim_machine *m, sim_piece *pc, sim_meas *ms) {
  dyn_err err;
  dyn_err_clear(&err);
  sim_meas_read_opts ro;
  sim_meas_read_opts_init(&ro);
  ro.allow_missing = c->allow_missing;
  ident_set s;
  if (ident_set_build(m, c->params, !c->no_nuisance, &s, &err)) return cli_fail(&err);
  if (sim_piece_build(m, SIM_PIECE_S, pc, &err) || sim_meas_read_csv_opts(c->meas, pc, &ro, ms, &err))
    return cli_fail(&err);
  double p0[IDENT_MAX_UNKNOWNS];
  int found = 0, rc;
  if (!c->no_ce && (rc = ce_start(c, m, &s, pc, ms, p0, &found))) return rc;
  ident_model_opts mo;
  ident_model_opts_init(&mo);
  mo.zones = c->zones;
  mo.threads = (int)c->threads;
  if (isatty(fileno(stderr))) mo.progress = progress;
  ident_model *mod = NULL;
  if (ident_model_create(m, &s, pc, ms, &mo, &mod, &err)) return cli_fail(&err);
  ident_opts o;
  ident_opts_init(&o);
  o.solver = c->solver;
  o.noise = c->noise_um * 1e-6;
  o.start = found ? p0 : NULL;
  ident_result r;
  rc = ident_solve(mod, &o, &r, &err);
  if (mo.progress) fprintf(stderr, "\n");
  if (rc) rc = cli_fail(&err);
  else if (c->json) print_json(m, c->meas, &s, &r, c->solver);
  else print_report(m, &s, &r, c->solver);
  ident_result_free(&r);
  ident_model_free(&mod);
  return rc;
}

int cmd_identify(int argc, char **argv) {
  id_cli c;
  memset(&c, 0, sizeof c);
  int rc = parse(argc, argv, &c);
  if (rc) return rc < 0 ? 0 : rc;
  sim_machine m;
  if ((rc = cli_load_machine(&c.margs, &m))) return rc;
  sim_piece pc;
  sim_meas ms;
  memset(&pc, 0, sizeof pc);
  memset(&ms, 0, sizeof ms);
  rc = run(&c, &m, &pc, &ms);
  sim_meas_free(&ms);
  sim_piece_free(&pc);
  return rc;
}
