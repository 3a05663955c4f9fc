/* dynacc compare: measured pieces of one machine before and after a change,
 * zone by zone, with the uncertainty of the repeats and, given the change
 * that was made, the model's prediction of it (docs/compare.md). */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "dynacc/ce/compare.h"
#include "dynacc/io/case.h"
#include "ident_json.h"
#include "pipeline.h"

static const char usage[] =
    "usage: dynacc compare [CASE] BEFORE.csv... -- AFTER.csv... [--set AXIS.PARAM=VALUE]...\n"
    "                      [--before-set AXIS.PARAM=VALUE]... [--before-from IDENTIFY.json]\n"
    "                      [--md-before FILE --md-after FILE] [--axis-map AX1=X,...] [--param-set N]\n"
    "                      [--noise-um S] [--allow-missing] [--strict] [--force] [--json]\n"
    "\n"
    "Compares pieces of one machine cut before and after a change (several of each allowed):\n"
    "per zone the change of the mean deviation, its uncertainty from the repeats, whether it is\n"
    "significant, and, given the change that was made, whether it matches the model's prediction.\n"
    "A first argument ending in .yaml, .yml or .json is the case (default: the embedded default).\n"
    "  --set A.P=V       the change that was made (repeatable): the pieces after it were cut on\n"
    "                    the machine before it with these assignments applied\n"
    "  --before-set A.P=V  the machine the pieces before were cut on, as a change of the case\n"
    "                    (repeatable)\n"
    "  --before-from F   the machine the pieces before were cut on as identify found it: a saved\n"
    "                    `identify --json` of the same pieces (checked against them and the case)\n"
    "  --md-before F, --md-after F   the control's machine data before and after (840D listings):\n"
    "                    the change of MD32200, MD32300, MD32431 and MD32450 between them\n"
    "  --axis-map MAP    machine-axis names of the listings (default AX1..AX5 = X Y Z A B)\n"
    "  --param-set N     the MD32200 parameter set in use, 0..5 (default 0)\n"
    "  --noise-um S      sigma of one measured deviation in um (default: the case's\n"
    "                    measurement.repeatability_um): the floor of the uncertainty\n"
    "  --allow-missing   allow plan points that a file does not give\n"
    CLI_PIPE_HELP_STRICT
    "  --force           take a deviation column of implausible size in um as it is\n"
    "  --json            print the result as JSON\n";

#define COMPARE_MAX_BEFORE_SETS 64

typedef struct compare_args {
  cli_pipe_args pipe;          /* the reading options (--allow-missing, --strict, --force, --noise-um) */
  cli_machine_args base;       /* the case with the --before-set list: the machine before the change */
  const char *change_sets[CLI_MAX_SETS];
  int nchange_sets;
  char labels[COMPARE_MAX_BEFORE_SETS][200];
  const char *md_before, *md_after, *axis_map;
  const char *before_from;     /* --before-from: a saved identify --json of the pieces before */
  int param_set, json;
  int nbefore, nafter;
  const char *before[CE_COMPARE_MAX_PIECES], *after_files[CE_COMPARE_MAX_PIECES];
} compare_args;

/* ---- arguments ------------------------------------------------------------------ */

enum { O_SET = 256, O_BSET, O_BFROM, O_MDB, O_MDA, O_AXMAP, O_PSET, O_NOISE, O_MISSING, O_STRICT, O_FORCE, O_JSON, O_HELP };

static const struct option options[] = {
    {"set", 1, 0, O_SET},         {"before-set", 1, 0, O_BSET}, {"before-from", 1, 0, O_BFROM}, {"md-before", 1, 0, O_MDB},   {"md-after", 1, 0, O_MDA},
    {"axis-map", 1, 0, O_AXMAP},  {"param-set", 1, 0, O_PSET},  {"noise-um", 1, 0, O_NOISE},
    {"allow-missing", 0, 0, O_MISSING}, {"strict", 0, 0, O_STRICT}, {"force", 0, 0, O_FORCE},
    {"json", 0, 0, O_JSON},       {"help", 0, 0, O_HELP},       {0, 0, 0, 0},
};

static int positional(compare_args *c, int side, const char *s) {
  int *n = side ? &c->nafter : &c->nbefore;
  if (!side && c->nbefore == 0 && !c->base.case_spec && cli_is_case_name(s)) return c->base.case_spec = s, 0;
  if (*n >= CE_COMPARE_MAX_PIECES)
    return cli_usage_error("compare", "more than %d pieces %s", CE_COMPARE_MAX_PIECES, side ? "after" : "before");
  (side ? c->after_files : c->before)[(*n)++] = s;
  return 0;
}

/* --before-set: the machine before the change (both machines), under its own name in messages. */
static int add_before_set(compare_args *c, const char *v) {
  int k = c->base.nsets;
  if (k >= COMPARE_MAX_BEFORE_SETS)
    return cli_usage_error("compare", "more than %d --before-set assignments", COMPARE_MAX_BEFORE_SETS);
  snprintf(c->labels[k], sizeof c->labels[k], "--before-set %s", v);
  return cli_add_set_as(&c->base, v, c->labels[k]);
}

/* --set: the change that was made (the machine after it only). */
static int add_change_set(compare_args *c, const char *v) {
  if (c->nchange_sets >= CLI_MAX_SETS) return cli_usage_error("compare", "more than %d --set assignments", CLI_MAX_SETS);
  c->change_sets[c->nchange_sets++] = v;
  return 0;
}

static int option(compare_args *c, int o) {
  switch (o) {
    case O_SET: return add_change_set(c, optarg);
    case O_BSET: return add_before_set(c, optarg);
    case O_BFROM: c->before_from = optarg; return 0;
    case O_MDB: c->md_before = optarg; return 0;
    case O_MDA: c->md_after = optarg; return 0;
    case O_AXMAP: c->axis_map = optarg; return 0;
    case O_PSET: return cli_parse_count("compare", "--param-set", optarg, 0, TUNE_MD_MAX_INDEX - 1, &c->param_set);
    case O_NOISE: return cli_parse_double("compare", "--noise-um", optarg, 0.001, 1000, &c->pipe.noise_um);
    case O_MISSING: c->pipe.allow_missing = 1; return 0;
    case O_STRICT: c->pipe.strict = 1; return 0;
    case O_FORCE: c->pipe.force = 1; return 0;
    case O_JSON: c->json = 1; return 0;
    default: return -1;
  }
}

/* One getopt pass over argv in order ("-": positionals come as code 1); it
 * stops at "--", and *rest is then the index after it (argc when absent). */
static int pass(compare_args *c, int side, int argc, char **argv, int *rest) {
  int o, rc = 0;
  opterr = 0;
  optind = 0; /* a new argv: GNU getopt's full reinitialisation */
  while (!rc && (o = getopt_long(argc, argv, "-:", options, NULL)) != -1) {
    if (o == 1) rc = positional(c, side, optarg);
    else if (o == O_HELP) return fputs(usage, stdout), -1;
    else if (o == ':') return cli_usage_error("compare", "option '%s' needs a value", argv[optind - 1]);
    else if (o < O_SET) return cli_usage_error("compare", "unknown option '%s'", argv[optind - 1]);
    else rc = option(c, o);
  }
  *rest = optind;
  return rc;
}

static int check_args(const compare_args *c) {
  if (c->nbefore < 1) return cli_usage_error("compare", "no piece before the change (BEFORE.csv... -- AFTER.csv...)");
  if (c->nafter < 1)
    return cli_usage_error("compare", "no piece after the change: put the pieces after '--' (BEFORE.csv... -- "
                                      "AFTER.csv...)");
  if (!c->md_before != !c->md_after)
    return cli_usage_error("compare", "%s without %s: the change is the difference of the two listings",
                           c->md_before ? "--md-before" : "--md-after", c->md_before ? "--md-after" : "--md-before");
  return 0;
}

static int parse(int argc, char **argv, compare_args *c) {
  memset(c, 0, sizeof *c);
  c->pipe.cmd = "compare";
  int rest, rc = pass(c, 0, argc, argv, &rest);
  if (rc) return rc;
  if (rest < argc && !strcmp(argv[rest - 1], "--")) {
    char **tail = argv + rest - 1; /* argv[rest - 1] stands in for the command's name */
    int n = argc - rest + 1, end;
    rc = pass(c, 1, n, tail, &end);
    if (rc) return rc;
    if (end < n || !strcmp(tail[end - 1], "--"))
      return cli_usage_error("compare", "a second '--' (BEFORE.csv... -- AFTER.csv...: one '--' between the sides)");
  }
  return check_args(c);
}

/* ---- the change and its prediction ---------------------------------------------------- */

typedef struct change {
  tune_result *md;             /* the listings' change (NULL: no listings) */
  char unsupported[900];
  int nunsupported;
  int predicted;               /* 1: a prediction was made */
  char why_not[1000];          /* why not */
  double zone[CE_COMPARE_MAX_ZONES];
} change;

/* The two listings (read as tune --md reads one, cli_pipe_md) and their difference. */
static int read_md(const compare_args *c, change *ch) {
  cli_pipe_args pb = c->pipe, pa = c->pipe;
  pb.axis_map = pa.axis_map = c->axis_map;
  pb.md_path = c->md_before;
  pa.md_path = c->md_after;
  tune_axis_map map;
  tune_md *b = NULL, *a = NULL;
  int rc = cli_pipe_md(&pb, &map, &b);
  if (!rc) rc = cli_pipe_md(&pa, &map, &a);
  if (!rc && !(ch->md = calloc(1, sizeof *ch->md))) rc = cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  dyn_err err;
  dyn_err_clear(&err);
  if (!rc && tune_md_diff(b, a, c->param_set, ch->md, ch->unsupported, sizeof ch->unsupported, &ch->nunsupported,
                          &err))
    rc = cli_fail(&err);
  free(b);
  free(a);
  return rc;
}

/* The after machine: the machine before, the --set list, then the listings' change. */
static int after_machine(const compare_args *c, const sim_machine *before, sim_machine *after, change *ch) {
  dyn_err err;
  dyn_err_clear(&err);
  *after = *before;
  for (int i = 0; i < c->nchange_sets; i++) {
    char label[300];
    snprintf(label, sizeof label, "--set %s", c->change_sets[i]);
    if (io_case_apply_set_as(after, c->change_sets[i], label, &err)) return cli_fail(&err);
  }
  if (ch->md && tune_apply(after, ch->md, after, &err)) return dyn_err_prefix(&err, "--md-before/--md-after"), cli_fail(&err);
  return 0;
}

static int predict(const compare_args *c, const sim_machine *before, const sim_piece *pc, const double *nominal,
                   change *ch) {
  int given = c->nchange_sets > 0 || ch->md;
  if (!given) {
    snprintf(ch->why_not, sizeof ch->why_not, "no change given (--set, or --md-before with --md-after)");
    return 0;
  }
  if (ch->nunsupported) {
    snprintf(ch->why_not, sizeof ch->why_not, "the listings differ in what the model does not simulate: %s",
             ch->unsupported);
    return 0;
  }
  if (!c->nchange_sets && ch->md->nchanges == 0) {
    snprintf(ch->why_not, sizeof ch->why_not, "the two listings hold the same values");
    return 0;
  }
  sim_machine *after = malloc(sizeof *after);
  if (!after) return cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  sim_result r;
  int rc = after_machine(c, before, after, ch);
  if (!rc) rc = cli_pipe_nominal(after, &r);
  if (!rc) {
    if (r.piece.npts != pc->npts) {
      snprintf(ch->why_not, sizeof ch->why_not, "the change alters the measuring plan (%d points, not %d): the "
               "pieces cannot be compared point by point", r.piece.npts, pc->npts);
    } else {
      cli_zone_mean_change(pc, nominal, r.dev, ch->zone);
      ch->predicted = 1;
    }
    sim_result_free(&r);
  }
  free(after);
  return rc;
}

/* ---- the pieces ------------------------------------------------------------------------- */

typedef struct pieces {
  sim_meas before[CE_COMPARE_MAX_PIECES], after[CE_COMPARE_MAX_PIECES];
} pieces;

static int read_pieces(const compare_args *c, const sim_piece *pc, const double *nominal, pieces *p) {
  int rc = 0;
  for (int j = 0; !rc && j < c->nbefore; j++) rc = cli_pipe_read_meas(&c->pipe, c->before[j], pc, nominal, &p->before[j]);
  for (int j = 0; !rc && j < c->nafter; j++) rc = cli_pipe_read_meas(&c->pipe, c->after_files[j], pc, nominal, &p->after[j]);
  return rc;
}

static void pieces_free(pieces *p) {
  for (int j = 0; j < CE_COMPARE_MAX_PIECES; j++) {
    sim_meas_free(&p->before[j]);
    sim_meas_free(&p->after[j]);
  }
}

static int run_compare(const compare_args *c, const sim_machine *m, const sim_piece *pc, const pieces *p,
                       const change *ch, ce_compare_result *r) {
  return cli_pipe_compare(pc, p->before, c->nbefore, p->after, c->nafter, cli_pipe_point_sigma(&c->pipe, m, &p->before[0]),
                          ch->predicted ? ch->zone : NULL, r);
}

/* ---- text ------------------------------------------------------------------------------- */

static void file_list(const char *what, const char *const *files, int n, const pieces *p, int after) {
  printf("%-12s", what);
  for (int j = 0; j < n; j++) {
    const sim_meas *ms = after ? &p->after[j] : &p->before[j];
    printf("%s%s (%d of %d points)", j ? ", " : "", files[j], ms->npresent, ms->npts);
  }
  printf("\n");
}

static void change_text(const compare_args *c, const change *ch) {
  printf("change made ");
  int k = 0;
  for (int i = 0; i < c->nchange_sets; i++) printf("%s--set %s", k++ ? ", " : "", c->change_sets[i]);
  for (int i = 0; ch->md && i < ch->md->nchanges; i++) {
    const tune_change *x = &ch->md->c[i];
    printf("%s%s[%d] %s %.6g -> %.6g %s", k++ ? ", " : "", x->code, x->index, sim_axis_names[x->axis], x->old_value,
           x->new_value, x->unit);
  }
  printf(k ? "\n" : "not given\n");
}

static void uncertainty_text(const ce_compare_result *r, const compare_args *c) {
  if (r->from_repeats)
    printf("uncertainty from the repeats: a piece's zone mean scatters by %.2f um (%d dof); floor: the CMM's\n"
           "            %.2f um per point\n", r->scatter * 1e6, r->scatter_dof, r->noise * 1e6);
  else
    printf("NOTE        one piece %s: the uncertainty is the CMM's repeatability alone (%.2f um per point).\n"
           "            What changes from piece to piece (set-up, temperature, tool) is not in it, so a change\n"
           "            may look significant that is not. Cut two pieces of each to measure it.\n",
           c->nbefore == 1 && c->nafter == 1 ? "on each side" : "on one side", r->noise * 1e6);
}

static void zones_text(const sim_piece *pc, const ce_compare_result *r) {
  printf("\nzone  before_um  after_um  change_um   u_um  p        significant%s\n",
         r->has_prediction ? "  predicted_um  z      agrees" : "");
  for (int z = 0; z < r->nzones; z++) {
    const ce_compare_zone *cz = &r->zone[z];
    char pt[16];
    printf("%-5s %9.2f %9.2f %10.2f %6.2f  %-8s %-*s", pc->zone_names[z], cz->before_mean * 1e6,
           cz->after_mean * 1e6, cz->change * 1e6, cz->u * 1e6, cli_p_text(cz->p_value, pt, sizeof pt),
           r->has_prediction ? 11 : 0, cz->significant ? "yes" : "no");
    if (r->has_prediction)
      printf("  %12.2f %6.2f  %s", cz->predicted * 1e6, cz->z_pred, cz->differs ? "NO" : "yes");
    printf("\n");
  }
}

static void prediction_text(const ce_compare_result *r, const change *ch) {
  if (!r->has_prediction) {
    printf("\nprediction  none: %s\n", ch->why_not);
    return;
  }
  printf("\nprediction  chi2 %.1f for %d zones, p = %.3g: %s\n", r->pred_chi2, r->pred_dof, r->pred_p,
         r->pred_matches ? "the measured change agrees with the predicted one"
                         : "the measured change does NOT agree with the predicted one");
}

static void print_text(const compare_args *c, const sim_machine *m, const sim_piece *pc, const pieces *p,
                       const change *ch, const ce_compare_result *r) {
  if (r->has_prediction && !r->pred_matches)
    printf("PREDICTION NOT MET  the pieces after the change differ from what the model predicts for it\n"
           "                    (chi2 %.1f for %d zones, p = %.2g; %d zones outside their band): the change did\n"
           "                    not act as modelled, or the machine changed otherwise too (set-up, tool,\n"
           "                    temperature, another fault). Identify the pieces after it before changing more.\n\n",
           r->pred_chi2, r->pred_dof, r->pred_p, r->ndiffer);
  printf("machine     %s (%s)\n", m->name, m->source);
  file_list("before", c->before, c->nbefore, p, 0);
  file_list("after", c->after_files, c->nafter, p, 1);
  change_text(c, ch);
  uncertainty_text(r, c);
  printf("mean |error| %.2f -> %.2f um (%+.1f %%), max |error| %.2f -> %.2f um; %d of %d zones changed\n"
         "            significantly (p < %g)\n", r->before_mean_abs * 1e6, r->after_mean_abs * 1e6,
         100 * r->mean_abs_change_rel, r->before_max_abs * 1e6, r->after_max_abs * 1e6, r->nsignificant, r->nzones,
         r->alpha);
  zones_text(pc, r);
  prediction_text(r, ch);
}

/* ---- JSON ------------------------------------------------------------------------------- */

static cJSON *files_json(const char *const *files, int n) {
  cJSON *a = cJSON_CreateArray();
  for (int j = 0; j < n; j++) cJSON_AddItemToArray(a, cJSON_CreateString(files[j]));
  return a;
}

static cJSON *zones_json(const sim_piece *pc, const ce_compare_result *r) {
  cJSON *a = cJSON_CreateArray();
  for (int z = 0; z < r->nzones; z++) {
    const ce_compare_zone *cz = &r->zone[z];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "zone", pc->zone_names[z]);
    cJSON_AddNumberToObject(o, "before_mean_um", cz->before_mean * 1e6);
    cJSON_AddNumberToObject(o, "after_mean_um", cz->after_mean * 1e6);
    cJSON_AddNumberToObject(o, "change_um", cz->change * 1e6);
    cJSON_AddNumberToObject(o, "u_um", cz->u * 1e6);
    cJSON_AddNumberToObject(o, "p_value", cz->p_value);
    cJSON_AddBoolToObject(o, "significant", cz->significant);
    cJSON_AddNumberToObject(o, "before_mean_abs_um", cz->before_mean_abs * 1e6);
    cJSON_AddNumberToObject(o, "after_mean_abs_um", cz->after_mean_abs * 1e6);
    cJSON_AddNumberToObject(o, "before_max_abs_um", cz->before_max_abs * 1e6);
    cJSON_AddNumberToObject(o, "after_max_abs_um", cz->after_max_abs * 1e6);
    if (r->has_prediction) {
      cJSON_AddNumberToObject(o, "predicted_um", cz->predicted * 1e6);
      cJSON_AddNumberToObject(o, "z", cz->z_pred);
      cJSON_AddBoolToObject(o, "agrees", !cz->differs);
    }
    cJSON_AddItemToArray(a, o);
  }
  return a;
}

static cJSON *change_json(const compare_args *c, const change *ch) {
  cJSON *o = cJSON_CreateObject(), *sets = cJSON_AddArrayToObject(o, "sets"), *md = cJSON_AddArrayToObject(o, "md");
  for (int i = 0; i < c->nchange_sets; i++) cJSON_AddItemToArray(sets, cJSON_CreateString(c->change_sets[i]));
  for (int i = 0; ch->md && i < ch->md->nchanges; i++) {
    cJSON_AddItemToArray(md, cli_md_change_json(&ch->md->c[i], "before", "after"));
  }
  return o;
}

static cJSON *prediction_json(const ce_compare_result *r, const change *ch) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddBoolToObject(o, "made", r->has_prediction);
  if (!r->has_prediction) {
    cJSON_AddStringToObject(o, "reason", ch->why_not);
    return o;
  }
  cJSON_AddNumberToObject(o, "chi2", r->pred_chi2);
  cJSON_AddNumberToObject(o, "dof", r->pred_dof);
  cJSON_AddNumberToObject(o, "p_value", r->pred_p);
  cJSON_AddBoolToObject(o, "matches", r->pred_matches);
  cJSON_AddNumberToObject(o, "zones_outside", r->ndiffer);
  return o;
}

static void print_json(const compare_args *c, const sim_machine *m, const sim_piece *pc, const change *ch,
                       const ce_compare_result *r) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "case", m->source);
  cJSON_AddStringToObject(o, "machine", m->name);
  cJSON_AddItemToObject(o, "before", files_json(c->before, c->nbefore));
  cJSON_AddItemToObject(o, "after", files_json(c->after_files, c->nafter));
  cJSON_AddBoolToObject(o, "from_repeats", r->from_repeats);
  cJSON_AddNumberToObject(o, "scatter_um", r->scatter * 1e6);
  cJSON_AddNumberToObject(o, "scatter_dof", r->scatter_dof);
  cJSON_AddNumberToObject(o, "noise_um", r->noise * 1e6);
  cJSON_AddNumberToObject(o, "alpha", r->alpha);
  cJSON_AddNumberToObject(o, "before_mean_abs_um", r->before_mean_abs * 1e6);
  cJSON_AddNumberToObject(o, "after_mean_abs_um", r->after_mean_abs * 1e6);
  cJSON_AddNumberToObject(o, "mean_abs_change_pct", 100 * r->mean_abs_change_rel);
  cJSON_AddNumberToObject(o, "before_max_abs_um", r->before_max_abs * 1e6);
  cJSON_AddNumberToObject(o, "after_max_abs_um", r->after_max_abs * 1e6);
  cJSON_AddNumberToObject(o, "zones_significant", r->nsignificant);
  cJSON_AddItemToObject(o, "zones", zones_json(pc, r));
  cJSON_AddItemToObject(o, "change", change_json(c, ch));
  cJSON_AddItemToObject(o, "prediction", prediction_json(r, ch));
  char *s = cJSON_Print(o);
  if (s) puts(s);
  free(s);
  cJSON_Delete(o);
}

/* ---- command ---------------------------------------------------------------------------- */

typedef struct state {
  sim_machine before;
  sim_piece pc;
  sim_result nominal;
  pieces p;
  change ch;
  ce_compare_result r;
} state;

/* --before-from: the machine before as the saved identification of the
 * pieces before found it (checked against them: one piece, or their mean),
 * and its simulated deviations as the base of the prediction. */
static int identified_before(const compare_args *c, state *st) {
  sim_meas mean = {0};
  const sim_meas *ms = &st->p.before[0];
  int dropped, rc = 0;
  dyn_err err;
  dyn_err_clear(&err);
  if (c->nbefore > 1) {
    if (sim_meas_mean(st->p.before, c->nbefore, &mean, &dropped, &err)) return cli_fail(&err);
    ms = &mean;
  }
  ident_set s;
  ident_result r;
  sim_machine *idm = malloc(sizeof *idm);
  if (!idm) rc = cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  if (!rc && !(rc = cli_ident_from(c->before_from, &st->before, ms, &s, &r))) {
    if (tune_identified_machine(&st->before, &s, &r, idm, &err)) rc = cli_fail(&err);
    ident_result_free(&r);
  }
  sim_meas_free(&mean);
  if (!rc) {
    st->before = *idm;
    sim_result_free(&st->nominal);
    rc = cli_pipe_nominal(&st->before, &st->nominal);
  }
  free(idm);
  return rc;
}

static int run(const compare_args *c, state *st) {
  dyn_err err;
  dyn_err_clear(&err);
  int rc = cli_load_machine(&c->base, &st->before);
  if (!rc && c->md_before) rc = read_md(c, &st->ch);
  if (!rc && sim_piece_build(&st->before, SIM_PIECE_S, &st->pc, &err)) rc = cli_fail(&err);
  if (!rc) rc = cli_pipe_nominal(&st->before, &st->nominal);
  if (!rc) rc = read_pieces(c, &st->pc, st->nominal.dev, &st->p);
  if (!rc && c->before_from) rc = identified_before(c, st);
  if (!rc) rc = predict(c, &st->before, &st->pc, st->nominal.dev, &st->ch);
  if (!rc) rc = run_compare(c, &st->before, &st->pc, &st->p, &st->ch, &st->r);
  if (rc) return rc;
  if (c->json) print_json(c, &st->before, &st->pc, &st->ch, &st->r);
  else print_text(c, &st->before, &st->pc, &st->p, &st->ch, &st->r);
  return 0;
}

int cmd_compare(int argc, char **argv) {
  compare_args *c = calloc(1, sizeof *c);
  state *st = calloc(1, sizeof *st);
  int rc = c && st ? parse(argc, argv, c) : cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  if (rc == 0) rc = run(c, st);
  else if (rc < 0) rc = 0;
  if (st) {
    pieces_free(&st->p);
    sim_result_free(&st->nominal);
    sim_piece_free(&st->pc);
    free(st->ch.md);
  }
  free(st);
  free(c);
  return rc;
}
