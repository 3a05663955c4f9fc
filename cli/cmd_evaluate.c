/* dynacc evaluate: comprehensive evaluation of a measured S piece
 * (docs/evaluate.md): evaluation vector, zone figures, axis and parameter
 * levels, error causes ranked by probability. */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "ce/evaluate.h"
#include "cli.h"
#include "eval/input.h"
#include "sim/meas.h"
#include "sim/sensitivity.h"

static const char usage[] =
    "usage: dynacc evaluate [CASE] MEASURED.csv [--set AXIS.PARAM=VALUE]... [--json]\n"
    "                       [--noise-um S] [--allow-missing] [--no-cache]\n"
    "\n"
    "Comprehensive evaluation of a measured S piece cut on the machine CASE (default:\n"
    "the embedded default case): the measurement (docs/formats.md) is checked against\n"
    "the measuring plan, compared with the simulated nominal machine, graded through\n"
    "the zone -> parameter -> axis -> machine tree, and the error causes are ranked.\n"
    "  --set A.P=V       the machine the piece was cut on (repeatable, left to right)\n"
    "  --json            print the result as JSON instead of the report\n"
    "  --noise-um S      measurement noise sigma in um (default: estimated, floor 0.1 um)\n"
    "  --allow-missing   allow plan points that the file does not give\n"
    "  --no-cache        recompute the sensitivity tables even if they are cached\n";

typedef struct eval_cli {
  cli_machine_args margs;
  const char *meas;
  double noise_um;
  int json, allow_missing, no_cache;
} eval_cli;

static int parse(int argc, char **argv, eval_cli *c) {
  enum { O_SET = 256, O_JSON, O_NOISE, O_MISSING, O_NOCACHE, O_HELP };
  static const struct option lo[] = {{"set", 1, 0, O_SET},           {"json", 0, 0, O_JSON},
                                     {"noise-um", 1, 0, O_NOISE},    {"allow-missing", 0, 0, O_MISSING},
                                     {"no-cache", 0, 0, O_NOCACHE},  {"help", 0, 0, O_HELP},
                                     {0, 0, 0, 0}};
  int o, rc = 0;
  opterr = 0;
  optind = 1;
  while (!rc && (o = getopt_long(argc, argv, "", lo, NULL)) != -1) {
    switch (o) {
      case O_SET: rc = cli_add_set(&c->margs, optarg); break;
      case O_JSON: c->json = 1; break;
      case O_NOISE: rc = cli_parse_double("evaluate", "--noise-um", optarg, 0.001, 1000, &c->noise_um); break;
      case O_MISSING: c->allow_missing = 1; break;
      case O_NOCACHE: c->no_cache = 1; break;
      case O_HELP: fputs(usage, stdout); return -1;
      default: return cli_usage_error("evaluate", "unknown or incomplete option '%s'", argv[optind - 1]);
    }
  }
  if (rc) return rc;
  int npos = argc - optind;
  if (npos < 1) return cli_usage_error("evaluate", "missing the measurement MEASURED.csv");
  if (npos > 2) return cli_usage_error("evaluate", "unexpected argument '%s'", argv[optind + 2]);
  if (npos == 2) c->margs.case_spec = argv[optind++];
  c->meas = argv[optind];
  return 0;
}

/* ---- text of causes and changes ------------------------------------------------ */

static const char *param_label[SIM_SENS_NMODES] = {"kv", "vel_loop (Kvp, Ti)", "accel", "jerk", "backlash"};

/* The parameter change alpha * step in edge terms: percent, or mm / deg. */
static double change_value(int row, double alpha, const eval_input *c, const char **unit) {
  int axis = row / SIM_SENS_NMODES, mode = row % SIM_SENS_NMODES;
  if (mode == SIM_SENS_BACKLASH) {
    *unit = sim_param_unit(sim_param_find("axis", "backlash"), axis);
    return alpha * c->step[row];
  }
  *unit = "%";
  return 100 * alpha * c->step[row];
}

static void change_text(int row, double alpha, const eval_input *c, char *buf, size_t n) {
  const char *unit;
  double v = change_value(row, alpha, c, &unit);
  double step = row % SIM_SENS_NMODES == SIM_SENS_BACKLASH ? c->step[row] : 100 * c->step[row];
  snprintf(buf, n, "%s %s: alpha %.2f x (%+.4g %s) = %+.4g %s", sim_axis_names[row / SIM_SENS_NMODES],
           param_label[row % SIM_SENS_NMODES], alpha, step, unit, v, unit);
}

/* ---- report ------------------------------------------------------------------------ */

static void print_vec(const double *v) {
  printf("[");
  for (int j = 0; j < CE_NGRADES; j++) printf("%s%.4f", j ? ", " : "", v[j]);
  printf("]");
}

static void print_zones(const sim_piece *pc, const ce_eval_result *r) {
  printf("\nzone    n  mean_um  nominal_um  change_um  indicator_um  grades 1..5\n");
  for (int z = 0; z < r->nzones; z++) {
    const ce_eval_zone *s = &r->zone[z];
    printf("%-5s %3d  %7.2f  %10.2f  %9.2f  %12.2f  ", pc->zone_names[z], s->n, s->mean * 1e6, s->nominal_mean * 1e6,
           s->change * 1e6, s->indicator * 1e6);
    print_vec(s->mu);
    printf("\n");
  }
}

static void print_levels(const ce_eval_result *r) {
  char cell[32];
  printf("\nlevels (1 best .. 5 worst), weight in the parent node in parentheses\n%-17s", "axis");
  for (int k = 0; k < SIM_SENS_NMODES; k++) printf("%-15s", sim_sens_mode_names[k]);
  printf("\n");
  for (int a = 0; a < r->naxes; a++) {
    snprintf(cell, sizeof cell, "%s %.2f (%.3f)", sim_axis_names[a], r->axis_level[a], r->axis_weight[a]);
    printf("%-17s", cell);
    for (int k = 0; k < SIM_SENS_NMODES; k++) {
      int i = a * SIM_SENS_NMODES + k;
      snprintf(cell, sizeof cell, "%.2f (%.3f)", r->param_level[i], r->param_weight[i]);
      printf("%-15s", cell);
    }
    printf("\n");
  }
}

static void print_causes(const ce_eval_result *r, const eval_input *c) {
  char buf[160];
  printf("\nmost probable causes (inclusion probabilities over all one- and two-cause models;\n"
         "they need not sum to 1)\n");
  for (int i = 0; i < r->ncauses && i < 10; i++) {
    const ce_eval_cause *k = &r->cause[i];
    change_text(k->row, k->alpha, c, buf, sizeof buf);
    printf("%2d. %-3s %-20s p = %.4f   alone: %s, chi2 %.1f\n", i + 1, sim_axis_names[k->axis],
           param_label[k->mode], k->prob, buf, k->chi2);
  }
  const ce_eval_model *b = &r->model[0];
  printf("\nbest model (weight %.4f, chi2 %.1f over %d points):\n", b->weight, b->chi2, r->npresent);
  for (int j = 0; j < b->ncause; j++) {
    change_text(b->row[j], b->alpha[j], c, buf, sizeof buf);
    printf("  %s\n", buf);
  }
}

static void print_report(const sim_machine *m, const char *meas, const sim_meas *ms, const ce_eval_result *r,
                         const sim_piece *pc, const eval_input *c) {
  printf("machine      %s (%s)\n", m->name, m->source);
  printf("measurement  %s: %d of %d plan points (%s)\n", meas, ms->npresent, ms->npts,
         ms->from_xyz ? "from x_meas,y_meas,z_meas" : "dev_um");
  printf("\nevaluation vector ");
  print_vec(r->vector);
  printf(", level %.3f\n", r->level);
  printf("mean |error| %.2f um, max |error| %.2f um; noise sigma %.2f um (%s)\n", r->mean_abs * 1e6,
         r->max_abs * 1e6, r->sigma * 1e6, r->sigma_estimated ? "estimated" : "given");
  print_zones(pc, r);
  print_levels(r);
  print_causes(r, c);
}

/* ---- JSON ------------------------------------------------------------------------- */

static cJSON *vec_json(const double *v) { return cJSON_CreateDoubleArray(v, CE_NGRADES); }

static cJSON *zones_json(const sim_piece *pc, const ce_eval_result *r) {
  cJSON *a = cJSON_CreateArray();
  for (int z = 0; z < r->nzones; z++) {
    const ce_eval_zone *s = &r->zone[z];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "zone", pc->zone_names[z]);
    cJSON_AddNumberToObject(o, "n", s->n);
    cJSON_AddNumberToObject(o, "mean_um", s->mean * 1e6);
    cJSON_AddNumberToObject(o, "mean_abs_um", s->mean_abs * 1e6);
    cJSON_AddNumberToObject(o, "max_abs_um", s->max_abs * 1e6);
    cJSON_AddNumberToObject(o, "nominal_mean_um", s->nominal_mean * 1e6);
    cJSON_AddNumberToObject(o, "change_um", s->change * 1e6);
    cJSON_AddNumberToObject(o, "indicator_um", s->indicator * 1e6);
    cJSON_AddItemToObject(o, "membership", vec_json(s->mu));
    cJSON_AddItemToArray(a, o);
  }
  return a;
}

static cJSON *axes_json(const ce_eval_result *r) {
  cJSON *a = cJSON_CreateArray();
  for (int x = 0; x < r->naxes; x++) {
    cJSON *o = cJSON_CreateObject(), *ps;
    cJSON_AddStringToObject(o, "axis", sim_axis_names[x]);
    cJSON_AddNumberToObject(o, "level", r->axis_level[x]);
    cJSON_AddNumberToObject(o, "weight", r->axis_weight[x]);
    cJSON_AddItemToObject(o, "vector", vec_json(r->axis_vec[x]));
    cJSON_AddItemToObject(o, "parameters", ps = cJSON_CreateArray());
    for (int k = 0; k < SIM_SENS_NMODES; k++) {
      int i = x * SIM_SENS_NMODES + k;
      cJSON *p = cJSON_CreateObject();
      cJSON_AddStringToObject(p, "parameter", sim_sens_mode_names[k]);
      cJSON_AddNumberToObject(p, "level", r->param_level[i]);
      cJSON_AddNumberToObject(p, "weight", r->param_weight[i]);
      cJSON_AddItemToObject(p, "vector", vec_json(r->param_vec[i]));
      cJSON_AddItemToArray(ps, p);
    }
    cJSON_AddItemToArray(a, o);
  }
  return a;
}

static cJSON *cause_json(int row, double alpha, const eval_input *c) {
  const char *unit;
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "axis", sim_axis_names[row / SIM_SENS_NMODES]);
  cJSON_AddStringToObject(o, "parameter", sim_sens_mode_names[row % SIM_SENS_NMODES]);
  cJSON_AddNumberToObject(o, "alpha", alpha);
  cJSON_AddNumberToObject(o, "change", change_value(row, alpha, c, &unit));
  cJSON_AddStringToObject(o, "unit", unit);
  return o;
}

static cJSON *causes_json(const ce_eval_result *r, const eval_input *c) {
  cJSON *a = cJSON_CreateArray();
  for (int i = 0; i < r->ncauses; i++) {
    const ce_eval_cause *k = &r->cause[i];
    cJSON *o = cause_json(k->row, k->alpha, c);
    cJSON_AddNumberToObject(o, "probability", k->prob);
    cJSON_AddNumberToObject(o, "prior", k->prior);
    cJSON_AddNumberToObject(o, "chi2", k->chi2);
    cJSON_AddItemToArray(a, o);
  }
  return a;
}

static cJSON *best_json(const ce_eval_result *r, const eval_input *c) {
  const ce_eval_model *b = &r->model[0];
  cJSON *o = cJSON_CreateObject(), *a;
  cJSON_AddItemToObject(o, "causes", a = cJSON_CreateArray());
  for (int j = 0; j < b->ncause; j++) cJSON_AddItemToArray(a, cause_json(b->row[j], b->alpha[j], c));
  cJSON_AddNumberToObject(o, "weight", b->weight);
  cJSON_AddNumberToObject(o, "chi2", b->chi2);
  return o;
}

static void print_json(const sim_machine *m, const char *meas, const sim_meas *ms, const ce_eval_result *r,
                       const sim_piece *pc, const eval_input *c) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "case", m->source);
  cJSON_AddStringToObject(o, "machine", m->name);
  cJSON_AddStringToObject(o, "measurement", meas);
  cJSON_AddNumberToObject(o, "points", ms->npts);
  cJSON_AddNumberToObject(o, "points_measured", ms->npresent);
  cJSON_AddItemToObject(o, "evaluation_vector", vec_json(r->vector));
  cJSON_AddNumberToObject(o, "level", r->level);
  cJSON_AddNumberToObject(o, "mean_abs_um", r->mean_abs * 1e6);
  cJSON_AddNumberToObject(o, "max_abs_um", r->max_abs * 1e6);
  cJSON_AddNumberToObject(o, "noise_sigma_um", r->sigma * 1e6);
  cJSON_AddBoolToObject(o, "noise_estimated", r->sigma_estimated);
  cJSON_AddItemToObject(o, "zones", zones_json(pc, r));
  cJSON_AddItemToObject(o, "axes", axes_json(r));
  cJSON_AddItemToObject(o, "causes", causes_json(r, c));
  cJSON_AddItemToObject(o, "best_model", best_json(r, c));
  char *s = cJSON_Print(o);
  if (s) puts(s);
  free(s);
  cJSON_Delete(o);
}

/* ---- command --------------------------------------------------------------------------- */

static int run(const eval_cli *c, const sim_machine *m, sim_piece *pc, sim_meas *ms, sim_sens_table *t) {
  dyn_err err;
  dyn_err_clear(&err);
  sim_meas_read_opts ro;
  sim_meas_read_opts_init(&ro);
  ro.allow_missing = c->allow_missing;
  if (sim_piece_build(m, SIM_PIECE_S, pc, &err) || sim_meas_read_csv_opts(c->meas, pc, &ro, ms, &err))
    return cli_fail(&err);
  sim_sens_opts so;
  sim_sens_opts_init(&so);
  so.piece = SIM_PIECE_S;
  int rc = cli_sensitivity_tables(m, &so, !c->no_cache, t);
  if (rc) return rc;
  eval_input ce;
  ce_eval_result r;
  ce_eval_opts eo;
  ce_eval_opts_init(&eo);
  eo.noise_sigma = c->noise_um * 1e-6;
  memset(&r, 0, sizeof r);
  if (eval_input_init(&ce, pc, t, ms, &err) || ce_evaluate(&ce.in, &eo, &r, &err)) rc = cli_fail(&err);
  else if (c->json) print_json(m, c->meas, ms, &r, pc, &ce);
  else print_report(m, c->meas, ms, &r, pc, &ce);
  ce_eval_result_free(&r);
  eval_input_free(&ce);
  return rc;
}

int cmd_evaluate(int argc, char **argv) {
  eval_cli c;
  memset(&c, 0, sizeof c);
  int rc = parse(argc, argv, &c);
  if (rc) return rc < 0 ? 0 : rc;
  sim_machine m;
  if ((rc = cli_load_machine(&c.margs, &m))) return rc;
  sim_piece pc;
  sim_meas ms;
  sim_sens_table t;
  memset(&pc, 0, sizeof pc);
  memset(&ms, 0, sizeof ms);
  memset(&t, 0, sizeof t);
  rc = run(&c, &m, &pc, &ms, &t);
  sim_sens_table_free(&t);
  sim_meas_free(&ms);
  sim_piece_free(&pc);
  return rc;
}
