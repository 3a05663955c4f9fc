/* The measured-piece pipeline of evaluate, identify, tune and report. */
#include "pipeline.h"
#include "progress.h"
#include "ident_json.h"
#include "kv_output.h"

#include "dynacc/io/meas.h"
#include "dynacc/sim/simulate.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include <cjson/cJSON.h>

/* ---- options ------------------------------------------------------------------ */

enum { O_SET = 256, O_JSON, O_NOISE, O_MISSING, O_NOCACHE, O_SOLVER, O_PARAMS, O_ZONES, O_NONUIS, O_NOCE,
       O_THREADS, O_MAXIT, O_NOSCREEN, O_TLIMIT, O_FROM, O_MD, O_LISTING, O_AXMAP, O_PSET, O_OUT, O_KVREF, O_KVPRIOR, O_DISC, O_TOL, O_DATE, O_PART, O_MACHID, O_OPERATOR, O_BEFORE, O_MDBEFORE, O_FORCE, O_STRICT, O_HELP };

typedef struct pipe_option {
  struct option o;
  unsigned group;
} pipe_option;

static const pipe_option options[] = {
    {{"set", 1, 0, O_SET}, CLI_PIPE_EVAL},
    {{"solver", 1, 0, O_SOLVER}, CLI_PIPE_IDENT},
    {{"params", 1, 0, O_PARAMS}, CLI_PIPE_IDENT},
    {{"json", 0, 0, O_JSON}, CLI_PIPE_JSON},
    {{"noise-um", 1, 0, O_NOISE}, CLI_PIPE_EVAL},
    {{"zones", 0, 0, O_ZONES}, CLI_PIPE_IDENT},
    {{"allow-missing", 0, 0, O_MISSING}, CLI_PIPE_EVAL},
    {{"no-nuisance", 0, 0, O_NONUIS}, CLI_PIPE_IDENT},
    {{"no-ce-start", 0, 0, O_NOCE}, CLI_PIPE_IDENT},
    {{"no-cache", 0, 0, O_NOCACHE}, CLI_PIPE_EVAL},
    {{"threads", 1, 0, O_THREADS}, CLI_PIPE_IDENT},
    {{"max-iterations", 1, 0, O_MAXIT}, CLI_PIPE_IDENT},
    {{"no-screen", 0, 0, O_NOSCREEN}, CLI_PIPE_IDENT},
    {{"time-limit", 1, 0, O_TLIMIT}, CLI_PIPE_IDENT},
    {{"md", 1, 0, O_MD}, CLI_PIPE_TUNE | CLI_PIPE_KV},
    {{"from", 1, 0, O_FROM}, CLI_PIPE_TUNE},
    {{"listing", 1, 0, O_LISTING}, CLI_PIPE_LISTING},
    {{"axis-map", 1, 0, O_AXMAP}, CLI_PIPE_TUNE | CLI_PIPE_KV},
    {{"param-set", 1, 0, O_PSET}, CLI_PIPE_TUNE | CLI_PIPE_KV},
    {{"kv-reference", 1, 0, O_KVREF}, CLI_PIPE_KV},
    {{"kv-level-prior-pct", 1, 0, O_KVPRIOR}, CLI_PIPE_KV},
    {{"discrepancy-um", 1, 0, O_DISC}, CLI_PIPE_EVAL},
    {{"tolerance-um", 1, 0, O_TOL}, CLI_PIPE_ACC},
    {{"date", 1, 0, O_DATE}, CLI_PIPE_META},
    {{"part", 1, 0, O_PART}, CLI_PIPE_META},
    {{"machine-id", 1, 0, O_MACHID}, CLI_PIPE_META},
    {{"operator", 1, 0, O_OPERATOR}, CLI_PIPE_META},
    {{"before", 1, 0, O_BEFORE}, CLI_PIPE_META},
    {{"md-before", 1, 0, O_MDBEFORE}, CLI_PIPE_META},
    {{"force", 0, 0, O_FORCE}, CLI_PIPE_EVAL},
    {{"strict", 0, 0, O_STRICT}, CLI_PIPE_EVAL},
    {{"out", 1, 0, O_OUT}, CLI_PIPE_OUT},
    {{"help", 0, 0, O_HELP}, CLI_PIPE_EVAL},
};
enum { NOPTIONS = sizeof options / sizeof options[0] };

static int parse_solver(const char *cmd, const char *text, int *solver) {
  if (strcmp(text, "ceres") == 0) *solver = IDENT_SOLVER_CERES;
  else if (strcmp(text, "ipopt") == 0) *solver = IDENT_SOLVER_IPOPT;
  else return cli_usage_error(cmd, "--solver '%s' (allowed ceres, ipopt)", text);
  return 0;
}

static int parse_axis(const char *cmd, const char *opt, const char *text, int *axis) {
  for (int a = 0; a < SIM_NAXES; a++)
    if (strcmp(text, sim_axis_names[a]) == 0) return *axis = a, 0;
  if (strcmp(text, "mean") == 0) return *axis = IDENT_KV_REF_MEAN, 0;
  return cli_usage_error(cmd, "%s '%s' (allowed X, Y, Z, A, B, or mean)", opt, text);
}

/* A free-text field of the report's header: printable text (UTF-8 allowed),
 * no control characters, at most CLI_PIPE_FIELD_MAX bytes. */
static int parse_field(const char *cmd, const char *opt, const char *text, const char **out) {
  size_t n = strlen(text);
  if (n == 0 || n > CLI_PIPE_FIELD_MAX)
    return cli_usage_error(cmd, "%s: %zu bytes (allowed 1 .. %d)", opt, n, CLI_PIPE_FIELD_MAX);
  for (size_t i = 0; i < n; i++)
    if ((unsigned char)text[i] < 0x20 || text[i] == 0x7f)
      return cli_usage_error(cmd, "%s: control character at byte %zu (allowed: printable text)", opt, i + 1);
  *out = text;
  return 0;
}

/* --date YYYY-MM-DD: a calendar date (the report's date of the test). */
static int parse_date(const char *cmd, const char *text, cli_pipe_args *a) {
  int y, mo, d;
  char tail;
  static const int mdays[12] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (strlen(text) != 10 || sscanf(text, "%4d-%2d-%2d%c", &y, &mo, &d, &tail) != 3 || text[4] != '-' ||
      text[7] != '-' || y < 1900 || mo < 1 || mo > 12 || d < 1 || d > mdays[mo - 1] ||
      (mo == 2 && d == 29 && !(y % 4 == 0 && (y % 100 != 0 || y % 400 == 0))))
    return cli_usage_error(cmd, "--date '%s' (allowed a calendar date YYYY-MM-DD, e.g. 2026-12-25)", text);
  snprintf(a->date, sizeof a->date, "%s", text);
  return 0;
}

/* One option; 1 for --help. */
static int parse_option(const char *cmd, int o, cli_pipe_args *a) {
  switch (o) {
    case O_SET: return cli_add_set(&a->margs, optarg);
    case O_SOLVER: return parse_solver(cmd, optarg, &a->solver);
    case O_PARAMS: a->params = optarg; return 0;
    case O_JSON: a->json = 1; return 0;
    case O_NOISE: return cli_parse_double(cmd, "--noise-um", optarg, 0.001, 1000, &a->noise_um);
    case O_ZONES: a->zones = 1; return 0;
    case O_MISSING: a->allow_missing = 1; return 0;
    case O_NONUIS: a->no_nuisance = 1; return 0;
    case O_NOCE: a->no_ce = 1; return 0;
    case O_NOCACHE: a->no_cache = 1; return 0;
    case O_THREADS: return cli_parse_count(cmd, "--threads", optarg, 1, 256, &a->threads);
    case O_MAXIT: return cli_parse_count(cmd, "--max-iterations", optarg, 1, 10000, &a->max_iterations);
    case O_NOSCREEN: a->no_screen = 1; return 0;
    case O_TLIMIT: return cli_parse_double(cmd, "--time-limit", optarg, 0.1, 1e6, &a->time_limit_s);
    case O_MD: a->md_path = optarg; return 0;
    case O_FROM: a->from = optarg; return 0;
    case O_LISTING: a->listing = optarg; return 0;
    case O_AXMAP: a->axis_map = optarg; return 0;
    case O_PSET: return cli_parse_count(cmd, "--param-set", optarg, 0, TUNE_MD_MAX_INDEX - 1, &a->param_set);
    case O_OUT: a->out = optarg; return 0;
    case O_KVREF: return parse_axis(cmd, "--kv-reference", optarg, &a->kv_reference);
    case O_KVPRIOR: return cli_parse_double(cmd, "--kv-level-prior-pct", optarg, 0.01, 100, &a->kv_level_prior_pct);
    case O_DISC: return cli_parse_double(cmd, "--discrepancy-um", optarg, 0, 1000, &a->discrepancy_um);
    case O_TOL: return cli_parse_double(cmd, "--tolerance-um", optarg, 0.01, 10000, &a->tolerance_um);
    case O_DATE: return parse_date(cmd, optarg, a);
    case O_PART: return parse_field(cmd, "--part", optarg, &a->part);
    case O_MACHID: return parse_field(cmd, "--machine-id", optarg, &a->machine_id);
    case O_OPERATOR: return parse_field(cmd, "--operator", optarg, &a->operator_name);
    case O_BEFORE:
      if (a->nbefore >= CLI_PIPE_MAX_BEFORE)
        return cli_usage_error(cmd, "more than %d --before pieces", CLI_PIPE_MAX_BEFORE);
      a->before[a->nbefore++] = optarg;
      return 0;
    case O_MDBEFORE: a->md_before_path = optarg; return 0;
    case O_FORCE: a->force = 1; return 0;
    case O_STRICT: a->strict = 1; return 0;
    default: return 1;
  }
}

static int ends_with(const char *s, const char *tail) {
  size_t n = strlen(s), k = strlen(tail);
  return n > k && strcasecmp(s + n - k, tail) == 0;
}

/* The first of npos >= 2 positionals is the case when it is named as one
 * (.yaml, .yml, .json), or, of exactly two, when it does not
 * end like a measurement (.csv, .txt): `evaluate CASE MEASURED` as before. */
int cli_is_case_name(const char *s) {
  return ends_with(s, ".yaml") || ends_with(s, ".yml") || ends_with(s, ".json");
}

static int looks_like_case(const char *s, int npos) {
  if (cli_is_case_name(s)) return 1;
  return npos == 2 && !ends_with(s, ".csv") && !ends_with(s, ".txt");
}

int cli_pipe_parse(const char *cmd, const char *usage, unsigned groups, int argc, char **argv, cli_pipe_args *a) {
  struct option lo[NOPTIONS + 1];
  int n = 0;
  for (int i = 0; i < NOPTIONS; i++)
    if (options[i].group & groups) lo[n++] = options[i].o;
  memset(&lo[n], 0, sizeof lo[n]);
  memset(a, 0, sizeof *a);
  a->kv_reference = IDENT_KV_REF_MEAN;
  a->discrepancy_um = -1;
  a->cmd = cmd;
  int o, rc = 0;
  opterr = 0;
  optind = 1;
  while (!rc && (o = getopt_long(argc, argv, ":", lo, NULL)) != -1) {
    if (o == O_HELP) {
      fputs(usage, stdout);
      return -1;
    }
    if (o == ':') return cli_usage_error(cmd, "option '%s' needs a value", argv[optind - 1]);
    if (o < O_SET && optopt > 0 && optopt < O_SET) return cli_usage_error(cmd, "unknown option '-%c'", optopt);
    if (o < O_SET) return cli_usage_error(cmd, "unknown option '%s'", argv[optind - 1]);
    rc = parse_option(cmd, o, a);
  }
  if (rc) return rc;
  if (a->from && a->params)
    return cli_usage_error(cmd, "--params cannot be given with --from (the unknowns are the saved result's)");
  if (a->from && a->discrepancy_um >= 0)
    return cli_usage_error(cmd, "--discrepancy-um cannot be given with --from (the saved result was tested with its "
                                "own; identify again with it)");
  if (a->from && a->kv_level_prior_pct > 0)
    return cli_usage_error(cmd, "--kv-level-prior-pct cannot be given with --from (the saved result was identified "
                                "with its own level prior; identify again with it)");
  if (a->md_before_path && (!a->md_path || !a->nbefore))
    return cli_usage_error(cmd, "--md-before needs --md (the listing the piece was cut with) and --before (the pieces "
                                "cut with the listing before)");
  int npos = argc - optind;
  if (npos < 1) return cli_usage_error(cmd, "missing the measurement MEASURED.csv");
  if (npos >= 2 && looks_like_case(argv[optind], npos)) a->margs.case_spec = argv[optind++], npos--;
  if (npos > CLI_PIPE_MAX_MEAS)
    return cli_usage_error(cmd, "%d measurements (allowed 1 .. %d repeated measurements)", npos, CLI_PIPE_MAX_MEAS);
  for (int i = 0; i < npos; i++) a->meas_files[a->nmeas++] = argv[optind + i];
  a->meas = a->meas_files[0];
  return 0;
}

/* ---- the stages ---------------------------------------------------------------- */

int cli_pipe_md(const cli_pipe_args *a, tune_axis_map *map, tune_md **md) {
  dyn_err err;
  dyn_err_clear(&err);
  *md = NULL;
  tune_axis_map_init(map);
  if (a->axis_map && tune_axis_map_parse(a->axis_map, map, &err)) {
    dyn_err_prefix(&err, "--axis-map");
    return cli_fail(&err);
  }
  if (!a->md_path) return 0;
  if (!(*md = calloc(1, sizeof **md))) return cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  if (tune_md_read_file(a->md_path, map, *md, &err)) {
    free(*md);
    *md = NULL;
    return cli_fail(&err);
  }
  return 0;
}

/* The units of the measurement against the nominal machine's error at the
 * same points (docs/formats.md, "Units"): a message naming the likely unit
 * into err, DYN_ERANGE, when they are not plausible. */
static int units_plausible(const char *path, const double *nominal_dev, const sim_meas *ms, dyn_err *err) {
  sim_meas_scale c;
  sim_meas_scale_check(ms, nominal_dev, &c);
  const char *col = ms->from_xyz ? "the deviations from x_meas,y_meas,z_meas" : "dev_um";
  char unit[160] = "";
  if (c.unit)
    snprintf(unit, sizeof unit, ": the column likely holds %s; multiply it by %g for um", c.unit, c.factor);
  if (c.verdict == SIM_MEAS_SCALE_IMPOSSIBLE)
    return dyn_err_set(err, DYN_ERANGE,
                       "%s:%d: %s: a deviation of %.6g um (%.4g mm) is no finishing cut's error (allowed |dev| up to "
                       "%g um)%s; fix the file, or give --force to take it as it is", path, ms->line[c.max_index],
                       col, c.max_abs * 1e6 * (ms->dev[c.max_index] < 0 ? -1 : 1), c.max_abs * 1e3,
                       SIM_MEAS_DEV_MAX * 1e6, unit);
  if (c.verdict == SIM_MEAS_SCALE_SMALL && c.rms == 0)
    return dyn_err_set(err, DYN_ERANGE,
                       "%s: %s: every deviation is 0, where the nominal machine's error at the same points has an RMS "
                       "of %.4g um (an empty export?); fix the file, or give --force to take it as it is", path, col,
                       c.nominal_rms * 1e6);
  if (c.verdict == SIM_MEAS_SCALE_SMALL || c.verdict == SIM_MEAS_SCALE_LARGE)
    return dyn_err_set(err, DYN_ERANGE,
                       "%s: %s: the deviations are %.0f times %s than the nominal machine's error at the same points "
                       "(RMS %.4g um against %.4g um)%s; fix the file, or give --force to take it as it is", path,
                       col, c.verdict == SIM_MEAS_SCALE_SMALL ? 1 / fmax(c.ratio, 1e-300) : c.ratio,
                       c.verdict == SIM_MEAS_SCALE_SMALL ? "smaller" : "larger", c.rms * 1e6, c.nominal_rms * 1e6,
                       unit);
  return DYN_OK;
}

int cli_pipe_nominal(const sim_machine *m, sim_result *r) {
  dyn_err err;
  dyn_err_clear(&err);
  sim_run_opts o;
  sim_run_opts_init(&o);
  if (sim_run(m, &o, r, &err)) {
    sim_result_free(r);
    dyn_err_prefix(&err, "the simulation of the machine %s", m->name);
    return cli_fail(&err);
  }
  return 0;
}

int cli_pipe_read_meas(const cli_pipe_args *a, const char *path, const sim_piece *pc, const double *nominal_dev,
                       sim_meas *ms) {
  dyn_err err;
  dyn_err_clear(&err);
  io_meas_read_opts ro;
  io_meas_read_opts_init(&ro);
  ro.allow_missing = a->allow_missing;
  ro.strict = a->strict;
  char note[300] = "";
  ro.notice = note;
  ro.notice_size = sizeof note;
  if (io_meas_read_csv_opts(path, pc, &ro, ms, &err) || (!a->force && units_plausible(path, nominal_dev, ms, &err)))
    return cli_fail(&err);
  if (note[0]) fprintf(stderr, "dynacc: %s\n", note);
  return 0;
}

/* Several measurements: each read and checked, then their mean (sim_meas_mean). */
static int read_repeats(const cli_pipe_args *a, const sim_piece *pc, const double *nominal, sim_meas *ms) {
  sim_meas *each = calloc((size_t)a->nmeas, sizeof *each);
  if (!each) return cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  int rc = 0, dropped = 0;
  for (int j = 0; !rc && j < a->nmeas; j++) rc = cli_pipe_read_meas(a, a->meas_files[j], pc, nominal, &each[j]);
  dyn_err err;
  dyn_err_clear(&err);
  if (!rc && sim_meas_mean(each, a->nmeas, ms, &dropped, &err)) rc = cli_fail(&err);
  /* without --allow-missing every file has every point, so nothing is dropped */
  if (!rc && dropped)
    fprintf(stderr, "dynacc: %d plan points are measured in some of the %d repeated measurements but not in all: "
                    "left out (the mean uses the %d points all of them give)\n", dropped, a->nmeas, ms->npresent);
  if (!rc && ms->npresent < 3) {
    dyn_err_set(&err, DYN_EPARSE, "the %d repeated measurements have %d points in common (at least 3 are needed)",
                a->nmeas, ms->npresent);
    rc = cli_fail(&err);
  }
  for (int j = 0; j < a->nmeas; j++) sim_meas_free(&each[j]);
  free(each);
  return rc;
}

int cli_pipe_measurement(const cli_pipe_args *a, const sim_machine *m, sim_piece *pc, sim_meas *ms) {
  dyn_err err;
  dyn_err_clear(&err);
  if (sim_piece_build(m, SIM_PIECE_S, pc, &err)) return cli_fail(&err);
  sim_result nom;
  int rc = cli_pipe_nominal(m, &nom);
  if (rc) return rc;
  rc = a->nmeas > 1 ? read_repeats(a, pc, nom.dev, ms) : cli_pipe_read_meas(a, a->meas, pc, nom.dev, ms);
  sim_result_free(&nom);
  return rc;
}

double cli_pipe_point_sigma(const cli_pipe_args *a, const sim_machine *m, const sim_meas *ms) {
  if (a->noise_um > 0) return a->noise_um * 1e-6;
  if (ms->nrepeat > 1) return ms->scatter;
  return m->meas.repeatability;
}

/* The data are the mean of nrepeat measurements: their sigma is a point's / sqrt(nrepeat). */
static double repeat_root(const sim_meas *ms) { return ms->nrepeat > 1 ? sqrt((double)ms->nrepeat) : 1.0; }

double cli_pipe_noise(const cli_pipe_args *a, const sim_meas *ms) {
  if (!(a->noise_um > 0) && ms->nrepeat < 2) return 0.0;
  return (a->noise_um > 0 ? a->noise_um * 1e-6 : ms->scatter) / repeat_root(ms);
}

int cli_pipe_tables(const cli_pipe_args *a, const sim_machine *m, sim_sens_table *t) {
  sim_sens_opts so;
  sim_sens_opts_init(&so);
  so.piece = SIM_PIECE_S;
  memset(t, 0, sizeof *t);
  return cli_sensitivity_tables(m, &so, !a->no_cache, t);
}

int cli_pipe_evaluate(const cli_pipe_args *a, const sim_machine *m, const sim_piece *pc, const sim_sens_table *t,
                      const sim_meas *ms,
                      eval_input *ce, ce_eval_result *r) {
  dyn_err err;
  dyn_err_clear(&err);
  ce_eval_opts eo;
  ce_eval_opts_init(&eo);
  eo.noise_sigma = cli_pipe_noise(a, ms);
  eo.fit_noise = m->meas.repeatability;
  if (a->discrepancy_um >= 0) eo.fit_discrepancy = a->discrepancy_um * 1e-6;
  eo.tolerance = a->tolerance_um > 0 ? a->tolerance_um * 1e-6 : m->meas.tolerance;
  eo.tolerance_u = CE_ACC_COVERAGE_K * cli_pipe_point_sigma(a, m, ms) / repeat_root(ms);
  memset(ce, 0, sizeof *ce);
  memset(r, 0, sizeof *r);
  if (eval_input_init(ce, pc, t, ms, &err) || ce_evaluate(&ce->in, &eo, r, &err)) return cli_fail(&err);
  return 0;
}

int cli_pipe_unknowns(const cli_pipe_args *a, const sim_machine *m, ident_set *s) {
  dyn_err err;
  dyn_err_clear(&err);
  return cli_unknowns(m, a->params, !a->no_nuisance, s);
}

/* The CE ranking's best model as a start: from t, or from m's tables. */
static int ce_start(const cli_pipe_args *a, const sim_machine *m, const ident_set *s, const sim_piece *pc,
                    const sim_meas *ms, const sim_sens_table *t, double *p0, int *found) {
  sim_sens_table own;
  int rc = 0, mine = !t;
  if (mine && !(rc = cli_pipe_tables(a, m, &own))) t = &own;
  dyn_err err;
  dyn_err_clear(&err);
  if (!rc && ident_ce_start(s, pc, t, ms, p0, found, &err)) rc = cli_fail(&err);
  if (mine) sim_sens_table_free(&own);
  return rc;
}

/* --zones fits zone means, so every zone needs a measured point. The model
 * checks this too (its message names its option field); said here, the
 * message names --zones. Prints and returns the exit code, 0 when fine. */
static int zones_measured(const sim_piece *pc, const sim_meas *ms) {
  for (int z = 0; z < pc->nzones; z++) {
    int n = 0;
    for (int i = 0; i < pc->npts && !n; i++) n = ms->present[i] && pc->pts[i].zone == z;
    if (n) continue;
    dyn_err err;
    dyn_err_set(&err, DYN_EINVAL, "identify: --zones: zone %s has no measured point", pc->zone_names[z]);
    return cli_fail(&err);
  }
  return 0;
}

/* The level prior's centre: MD32200 of md (the parameter set of
 * --param-set) over the case's Kv, per axis that md gives. */
static void kv_commanded(const cli_pipe_args *a, const sim_machine *m, const tune_md *md, double *cmd) {
  const sim_param_desc *pk = sim_param_find("axis", "kv");
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    double v;
    cmd[ax] = tune_md_get(md, TUNE_MD_POSCTRL_GAIN, ax, a->param_set, &v) ? v / sim_param_get(m, pk, ax) - 1 : 0;
  }
}

/* --kv-reference names an axis with a kv unknown in s. */
static int kv_reference_check(const cli_pipe_args *a, const ident_set *s) {
  if (a->kv_reference == IDENT_KV_REF_MEAN) return 0;
  for (int j = 0; j < s->nservo; j++)
    if (s->u[j].axis == a->kv_reference && s->u[j].mode == SIM_SENS_KV) return 0;
  return cli_usage_error(a->cmd, "--kv-reference %s: %s.kv is not among the unknowns (add it to --params, or "
                                     "name an axis whose kv is identified)",
                         sim_axis_names[a->kv_reference], sim_axis_names[a->kv_reference]);
}

int cli_pipe_kv(const cli_pipe_args *a, const ident_set *s, const ident_result *r, ident_kv_summary *k) {
  dyn_err err;
  dyn_err_clear(&err);
  return ident_kv_summarise(s, r, a->kv_reference, k, &err) ? cli_fail(&err) : 0;
}

int cli_pipe_identify(const cli_pipe_args *a, const char *label, const sim_machine *m, ident_set *s,
                      const sim_piece *pc, const sim_meas *ms, const sim_sens_table *t, const tune_md *md,
                      ident_result *r) {
  memset(r, 0, sizeof *r);
  if (a->from) {
    int rc = cli_ident_from(a->from, m, ms, s, r);
    return rc ? rc : kv_reference_check(a, s);
  }
  int rc0 = kv_reference_check(a, s);
  if (rc0) return rc0;
  double p0[IDENT_MAX_UNKNOWNS];
  int found = 0, rc;
  if (!a->no_ce && (rc = ce_start(a, m, s, pc, ms, t, p0, &found))) return rc;
  dyn_err err;
  dyn_err_clear(&err);
  ident_model_opts mo;
  ident_model_opts_init(&mo);
  mo.zones = a->zones;
  mo.threads = a->threads;
  mo.kv_level_prior = a->kv_level_prior_pct / 100;
  kv_commanded(a, m, md, mo.kv_commanded);
  cli_progress pr;
  cli_progress_init(&pr, label);
  int tty = isatty(fileno(stderr));
  if (tty) mo.progress = cli_progress_evals, mo.progress_ctx = &pr;
  if (a->zones && (rc = zones_measured(pc, ms))) return rc;
  ident_model *mod = NULL;
  if (ident_model_create(m, s, pc, ms, &mo, &mod, &err)) return cli_fail(&err);
  ident_opts o;
  ident_opts_init(&o);
  o.solver = a->solver;
  o.noise = cli_pipe_noise(a, ms);
  o.start = found ? p0 : NULL;
  if (a->max_iterations) o.max_iterations = a->max_iterations;
  o.no_screen = a->no_screen;
  o.time_limit_s = a->time_limit_s;
  o.fit_noise = m->meas.repeatability;
  if (a->discrepancy_um >= 0) o.fit_discrepancy = a->discrepancy_um * 1e-6;
  if (tty) o.on_iteration = cli_progress_iteration, o.on_iteration_user = &pr;
  rc = ident_solve(mod, &o, r, &err);
  cli_progress_end(&pr);
  ident_model_free(&mod);
  return rc ? cli_fail(&err) : 0;
}

int cli_pipe_unconverged(const char *label, const ident_result *r) {
  if (r->converged) return 0;
  int code = r->solver_code ? r->solver_code : DYN_ENOCONV;
  fprintf(stderr, "dynacc %s: the identification did not converge (%s)%s%s\n", label,
          r->solver_status[0] ? r->solver_status : r->status_text, r->hint[0] ? ": " : "", r->hint);
  return dyn_status_exit_code(code);
}

int cli_pipe_tune(const cli_pipe_args *a, const char *label, const sim_machine *m, const ident_set *s,
                  const ident_result *r, const tune_md *md, tune_result **out) {
  tune_opts o;
  tune_opts_init(&o);
  o.param_set = a->param_set;
  o.kv_reference = a->kv_reference;
  tune_result *t = *out = calloc(1, sizeof *t);
  if (!t) return cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  if (isatty(fileno(stderr))) fprintf(stderr, "%s: checking the proposal by simulation\n", label);
  dyn_err err;
  dyn_err_clear(&err);
  return tune_propose(m, s, r, md, &o, t, &err) ? cli_fail(&err) : 0;
}

void cli_pipe_listing_title(const sim_machine *m, const cli_pipe_args *a, char *buf, size_t n) {
  snprintf(buf, n, "%s, measured %s", m->name, a->meas);
  for (char *p = buf; *p; p++) /* one comment line: a newline would start a live MD line */
    if ((unsigned char)*p < 0x20 || *p == 0x7f) *p = ' ';
}

/* ---- texts ---------------------------------------------------------------------- */

const char *const cli_cause_label[SIM_SENS_NMODES] = {"kv", "vel_loop (Kvp, Ti)", "accel", "jerk", "backlash"};

double cli_cause_change(int row, double alpha, const eval_input *c, const char **unit) {
  int axis = row / SIM_SENS_NMODES, mode = row % SIM_SENS_NMODES;
  if (mode == SIM_SENS_BACKLASH) {
    *unit = sim_param_unit(sim_param_find("axis", "backlash"), axis);
    return alpha * c->step[row];
  }
  *unit = "%";
  return 100 * alpha * c->step[row];
}

void cli_cause_text(int row, double alpha, const eval_input *c, char *buf, size_t n) {
  const char *unit;
  const char *ax = sim_axis_names[row / SIM_SENS_NMODES], *md = cli_cause_label[row % SIM_SENS_NMODES];
  double mx = 0;
  for (int i = 0; i < c->in.npts; i++) mx = fmax(mx, fabs(c->in.point_delta[(size_t)row * c->in.npts + i]));
  if (mx < CLI_CAUSE_VISIBLE) {
    snprintf(buf, n, "%s %s: not visible on this piece (its table step moves no point by %g um)", ax, md,
             CLI_CAUSE_VISIBLE * 1e6);
    return;
  }
  double v = cli_cause_change(row, alpha, c, &unit);
  double step = row % SIM_SENS_NMODES == SIM_SENS_BACKLASH ? c->step[row] : 100 * c->step[row];
  double tol = 1e-9 * fmax(1, c->hi[row] - c->lo[row]);
  int bound = alpha <= c->lo[row] + tol || alpha >= c->hi[row] - tol;
  snprintf(buf, n, "%s %s: alpha %.2f x (%+.4g %s) = %+.4g %s%s", ax, md, alpha, step, unit, v, unit,
           bound ? " (at its bound: no estimate)" : "");
}

void cli_held_reason(const ident_set *s, const ident_estimate *e, char *buf, size_t n) {
  const ident_hold *h = &e->held;
  char partner[64] = "";
  if (h->partner >= 0) ident_unknown_label(&s->u[h->partner], partner, sizeof partner);
  if (h->reason == IDENT_HELD_NO_EFFECT)
    snprintf(buf, n, "no effect: even with every other unknown known, the piece would leave its std at %.2f of its prior",
             h->best_ratio);
  else if (h->reason == IDENT_HELD_COLLINEAR)
    snprintf(buf, n, "collinear with %s (correlation %+.2f at the start): the piece would leave its std at %.2f of its prior",
             partner, h->corr, h->std_ratio);
  else snprintf(buf, n, "%s", "");
}

void cli_identifiable_text(const ident_set *s, const ident_estimate *e, char *buf, size_t n) {
  if (e->held.reason) {
    char partner[64] = "";
    if (e->held.partner >= 0) ident_unknown_label(&s->u[e->held.partner], partner, sizeof partner);
    if (e->held.reason == IDENT_HELD_NO_EFFECT) snprintf(buf, n, "no (held: no effect)");
    else snprintf(buf, n, "no (held: collinear with %s)", partner);
    return;
  }
  snprintf(buf, n, "%s%s%s",
           e->identifiable     ? "yes"
           : e->undetermined   ? "no (undetermined)"
           : e->in_kv_level && fabs(e->level_slope) >= IDENT_LEVEL_SLOPE ? "no (the Kv level's prior; ratio below)"
                               : "no (prior)",
           e->at_bound ? (e->at_bound < 0 ? ", at lower bound" : ", at upper bound") : "",
           e->std_profile ? ", std from the profile" : "");
}

cJSON *cli_run_json(const ident_result *r) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "wall_time_s", r->wall_time_s);
  cJSON_AddNumberToObject(o, "simulations", (double)r->evals);
  cJSON_AddNumberToObject(o, "s_per_simulation", r->evals ? r->wall_time_s / (double)r->evals : 0);
  cJSON_AddNumberToObject(o, "iterations", r->iterations);
  cJSON_AddNumberToObject(o, "unknowns", r->n);
  cJSON_AddNumberToObject(o, "held", r->nheld);
  cJSON_AddBoolToObject(o, "time_limited", r->time_limited);
  return o;
}

cJSON *cli_unknown_json(const ident_unknown *u, const ident_estimate *e, int full) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "axis", u->kind == IDENT_U_SERVO ? sim_axis_names[u->axis] : "kinematics");
  cJSON_AddStringToObject(o, "name", u->name);
  cJSON_AddNumberToObject(o, "nominal", u->nominal);
  cJSON_AddNumberToObject(o, "value", e->value);
  cJSON_AddNumberToObject(o, "std", e->std);
  cJSON_AddStringToObject(o, "unit", u->unit);
  cJSON_AddBoolToObject(o, "identifiable", e->identifiable);
  if (full) {
    cJSON_AddBoolToObject(o, "held", e->held.reason != IDENT_HELD_NO);
    cJSON_AddBoolToObject(o, "undetermined", e->undetermined);
    cJSON_AddNumberToObject(o, "at_bound", e->at_bound);
    cJSON_AddBoolToObject(o, "std_profile", e->std_profile);
    cJSON_AddStringToObject(o, "determined_by", cli_determined_by(e->prior_dominated));
    cJSON_AddNumberToObject(o, "prior_std_ratio", e->prior_std_ratio);
    cJSON_AddNumberToObject(o, "level_slope", e->level_slope);
    cJSON_AddBoolToObject(o, "in_kv_level", e->in_kv_level);
  }
  return o;
}

/* ---- repeated measurements in the output ------------------------------------------------ */

void cli_pipe_meas_line(FILE *f, const cli_pipe_args *a, const sim_meas *ms) {
  if (ms->nrepeat < 2) return;
  fprintf(f, "repeats      the mean of %d measurements (", ms->nrepeat);
  for (int j = 0; j < a->nmeas; j++) fprintf(f, "%s%s", j ? ", " : "", a->meas_files[j]);
  fprintf(f, ") at the %d points all of them give;\n             one measurement scatters by %.3g um per point "
             "about it (%d dof): the noise\n", ms->npresent, ms->scatter * 1e6, ms->scatter_dof);
}

cJSON *cli_md_change_json(const tune_change *c, const char *old_key, const char *new_key) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "md", c->code);
  cJSON_AddStringToObject(o, "name", c->name);
  cJSON_AddStringToObject(o, "axis", sim_axis_names[c->axis]);
  cJSON_AddNumberToObject(o, "index", c->index);
  cJSON_AddNumberToObject(o, old_key, c->old_value);
  cJSON_AddNumberToObject(o, new_key, c->new_value);
  cJSON_AddStringToObject(o, "unit", c->unit);
  return o;
}

void cli_pipe_meas_json(cJSON *o, const cli_pipe_args *a, const sim_meas *ms) {
  cJSON *files = cJSON_AddArrayToObject(o, "measurements");
  for (int j = 0; j < a->nmeas; j++) cJSON_AddItemToArray(files, cJSON_CreateString(a->meas_files[j]));
  if (ms->nrepeat < 2) {
    cJSON_AddNullToObject(o, "repeats");
    return;
  }
  cJSON *r = cJSON_AddObjectToObject(o, "repeats");
  cJSON_AddNumberToObject(r, "n", ms->nrepeat);
  cJSON_AddNumberToObject(r, "points", ms->npresent);
  cJSON_AddNumberToObject(r, "scatter_um", ms->scatter * 1e6);
  cJSON_AddNumberToObject(r, "dof", ms->scatter_dof);
}

void cli_zone_mean_change(const sim_piece *pc, const double *before, const double *after, double *out) {
  int n[SIM_MAX_ZONES] = {0};
  for (int z = 0; z < pc->nzones; z++) out[z] = 0;
  for (int i = 0; i < pc->npts; i++) {
    out[pc->pts[i].zone] += after[i] - before[i];
    n[pc->pts[i].zone]++;
  }
  for (int z = 0; z < pc->nzones; z++) out[z] /= n[z] ? n[z] : 1;
}

int cli_pipe_compare(const sim_piece *pc, const sim_meas *before, int nbefore, const sim_meas *after, int nafter,
                     double noise, const double *predicted, ce_compare_result *r) {
  const double *bdev[CE_COMPARE_MAX_PIECES], *adev[CE_COMPARE_MAX_PIECES];
  const unsigned char *bpres[CE_COMPARE_MAX_PIECES], *apres[CE_COMPARE_MAX_PIECES];
  const char *names[SIM_MAX_ZONES];
  int *pt_zone = malloc(sizeof *pt_zone * (size_t)pc->npts);
  if (!pt_zone) return cli_fail(&(dyn_err){DYN_ENOMEM, "out of memory"});
  for (int j = 0; j < nbefore; j++) bdev[j] = before[j].dev, bpres[j] = before[j].present;
  for (int j = 0; j < nafter; j++) adev[j] = after[j].dev, apres[j] = after[j].present;
  for (int i = 0; i < pc->npts; i++) pt_zone[i] = pc->pts[i].zone;
  for (int z = 0; z < pc->nzones; z++) names[z] = pc->zone_names[z];
  ce_compare_input in = {.nzones = pc->nzones, .npts = pc->npts, .zone_names = names, .pt_zone = pt_zone,
                         .nbefore = nbefore, .nafter = nafter, .before = bdev, .after = adev,
                         .before_present = bpres, .after_present = apres, .noise = noise, .predicted = predicted};
  dyn_err err;
  dyn_err_clear(&err);
  int rc = ce_compare(&in, r, &err) ? cli_fail(&err) : 0;
  free(pt_zone);
  return rc;
}
