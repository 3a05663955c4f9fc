/* dynacc sensitivity: the zone sensitivity tables of a machine. */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <time.h>

#include <cjson/cJSON.h>

#include "cli.h"
#include "dynacc/util/atomic_file.h"
#include "plot.h"
#include "dynacc/io/sens_cache.h"

static const char usage[] =
    "usage: dynacc sensitivity [CASE] [--set ...]... [--piece s|cone] [--json] [--out DIR]\n"
    "                          [--kv-change P%] [--vel-loop S] [--accel-change P%] [--jerk-change P%]\n"
    "                          [--backlash-mm MM] [--threads N] [--no-cache]\n"
    "\n"
    "For every axis and change mode, simulates the machine against its nominal state\n"
    "and prints the average change of the contour error in each zone (um) and the\n"
    "affected zones, one Markdown table per axis (the source's Tables 5-9).\n"
    "  --json            print {\"rows\": [{\"axis\", \"mode\", \"delta_um\": {zone: um}, \"affected\": [...]}]}\n"
    "  --out DIR         also write DIR/sensitivity.md, .csv, .json and the heat map heatmap.png\n"
    "  --kv-change P%    Kv change (default -10%)\n"
    "  --vel-loop S      velocity-loop factor: Kvp*S, Ti*(2-S) (default 0.9: Kvp -10 %, Ti +10 %)\n"
    "  --accel-change P% acceleration-limit change (default -40%)\n"
    "  --jerk-change P%  jerk-limit change (default -40%)\n"
    "  --backlash-mm MM  backlash added at the piece (default 0.05; rotary axes: the equivalent angle)\n"
    "  --threads N       simulations in parallel (default: all cores); results do not depend on it\n"
    "  --no-cache        recompute even if the tables of this machine are cached\n";

static const char *mode_label[SIM_SENS_NMODES] = {"Kv", "Kvp", "accel", "jerk", "backlash"};

static int parse_percent(const char *opt, const char *text, double *out) {
  char buf[64];
  snprintf(buf, sizeof buf, "%s", text);
  size_t n = strlen(buf);
  if (n && buf[n - 1] == '%') buf[n - 1] = '\0';
  double v;
  int rc = cli_parse_double("sensitivity", opt, buf, -90, 900, &v);
  if (!rc && v == 0) /* a zero change measures nothing and would make every table step 0 */
    return cli_usage_error("sensitivity", "%s: 0 %% is no change (allowed -90 .. 900 %%, not 0)", opt);
  if (!rc) *out = v / 100.0;
  return rc;
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The table's run: start time, simulations, whether it came from the cache. */
typedef struct sens_run {
  double t0, wall_s;
  int simulations, from_cache;
} sens_run;

static sens_run last_run;

static void progress(void *ctx, int done, int total) {
  (void)ctx;
  double el = now_s() - last_run.t0;
  fprintf(stderr, "\r\033[Ksensitivity: %d of %d simulations, %.1f s", done, total, el);
  if (done > 0 && done < total) fprintf(stderr, "; left: ~%.0f s", el / done * (total - done));
  if (done == total) fputc('\n', stderr);
  fflush(stderr);
}

static const char *cache_dir(char *buf, size_t n) {
  const char *d = getenv("DYNACC_CACHE_DIR"), *x = getenv("XDG_CACHE_HOME"), *h = getenv("HOME");
  if (d && *d) snprintf(buf, n, "%s", d);
  else if (x && *x) snprintf(buf, n, "%s/dynacc", x);
  else if (h && *h) snprintf(buf, n, "%s/.cache/dynacc", h);
  else return NULL;
  return buf;
}

/* ---- outputs ---------------------------------------------------------------- */

static void change_text(const sim_sens_table *t, const sim_sens_row *r, const sim_machine *m, char *buf, size_t n) {
  static const char *pname[SIM_SENS_NMODES] = {"kv", "kvp", "accel", "jerk", "backlash"};
  const char *unit = sim_param_unit(sim_param_find("axis", pname[r->mode]), r->axis);
  (void)t;
  (void)m;
  if (r->mode == SIM_SENS_BACKLASH)
    snprintf(buf, n, "%s +%.4g %s", mode_label[r->mode], r->changed_edge - r->base_edge, unit);
  else if (r->mode == SIM_SENS_VEL_LOOP)
    snprintf(buf, n, "Kvp %+.0f %%, Ti %+.0f %% (Kvp %.4g -> %.4g %s)", 100 * (r->changed_edge / r->base_edge - 1),
             100 * (1 - r->changed_edge / r->base_edge), r->base_edge, r->changed_edge, unit);
  else
    snprintf(buf, n, "%s %+.0f %% (%.4g -> %.4g %s)", mode_label[r->mode],
             100 * (r->changed_edge / r->base_edge - 1), r->base_edge, r->changed_edge, unit);
}

static void affected_text(const sim_sens_table *t, const sim_sens_row *r, char *buf, size_t n) {
  buf[0] = '\0';
  for (int z = 0; z < t->nzones; z++)
    if (r->affected & (1u << z)) snprintf(buf + strlen(buf), n - strlen(buf), "%s%s", buf[0] ? " " : "", t->zone_names[z]);
  if (!buf[0]) snprintf(buf, n, "none");
}

/* Boundaries carrying at least half of the largest boundary change, when
 * that is above the affected-zone floor. */
static void boundary_text(const sim_sens_table *t, const sim_sens_row *r, double floor_abs, char *buf, size_t n) {
  double mx = 0;
  buf[0] = '\0';
  for (int b = 0; b + 1 < t->nzones; b++) mx = fmax(mx, r->boundary[b]);
  for (int b = 0; mx >= floor_abs && b + 1 < t->nzones; b++)
    if (r->boundary[b] >= 0.5 * mx)
      snprintf(buf + strlen(buf), n - strlen(buf), "%s%s/%s", buf[0] ? " " : "", t->zone_names[b], t->zone_names[b + 1]);
}

static int write_md(FILE *out, const void *ctx, dyn_err *err) {
  const sim_sens_table *t = ctx;
  char ch[160], af[160], bd[160];
  for (int a = 0; a < SIM_NAXES; a++) {
    fprintf(out, "### %s axis: average change of the contour error per zone (um)\n\n| change |", sim_axis_names[a]);
    for (int z = 0; z < t->nzones; z++) fprintf(out, " %s |", t->zone_names[z]);
    fprintf(out, " affected zones |\n|---|");
    for (int z = 0; z <= t->nzones; z++) fprintf(out, "---:|");
    fputc('\n', out);
    for (int k = 0; k < SIM_SENS_NMODES; k++) {
      const sim_sens_row *r = &t->row[a * SIM_SENS_NMODES + k];
      change_text(t, r, NULL, ch, sizeof ch);
      affected_text(t, r, af, sizeof af);
      fprintf(out, "| %s |", ch);
      for (int z = 0; z < t->nzones; z++) fprintf(out, " %.2f |", r->delta[z] * 1e6);
      boundary_text(t, r, t->affected_floor, bd, sizeof bd);
      if (r->mode == SIM_SENS_BACKLASH && bd[0]) fprintf(out, " %s (at %s) |\n", af, bd);
      else fprintf(out, " %s |\n", af);
    }
    fputc('\n', out);
  }
  return cli_io_status(ferror(out) ? DYN_EIO : 0, err);
}

static int write_csv(FILE *out, const void *ctx, dyn_err *err) {
  const sim_sens_table *t = ctx;
  fprintf(out, "axis,mode,from,to");
  for (int z = 0; z < t->nzones; z++) fprintf(out, ",%s", t->zone_names[z]);
  fprintf(out, ",affected\n");
  char af[160];
  for (int i = 0; i < t->nrows; i++) {
    const sim_sens_row *r = &t->row[i];
    fprintf(out, "%s,%s,%.10g,%.10g", sim_axis_names[r->axis], sim_sens_mode_names[r->mode], r->base_edge,
            r->changed_edge);
    for (int z = 0; z < t->nzones; z++) fprintf(out, ",%.4f", r->delta[z] * 1e6);
    affected_text(t, r, af, sizeof af);
    fprintf(out, ",%s\n", af);
  }
  return cli_io_status(ferror(out) ? DYN_EIO : 0, err);
}

static cJSON *table_json(const sim_sens_table *t) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "piece", t->piece == SIM_PIECE_CONE ? "cone" : "s");
  cJSON_AddStringToObject(root, "key", t->key);
  cJSON *nom = cJSON_AddObjectToObject(root, "nominal_mean_um");
  for (int z = 0; z < t->nzones; z++) cJSON_AddNumberToObject(nom, t->zone_names[z], t->nominal_mean[z] * 1e6);
  cJSON *rows = cJSON_AddArrayToObject(root, "rows");
  char bd[160];
  for (int i = 0; i < t->nrows; i++) {
    const sim_sens_row *r = &t->row[i];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "axis", sim_axis_names[r->axis]);
    cJSON_AddStringToObject(o, "mode", sim_sens_mode_names[r->mode]);
    cJSON_AddNumberToObject(o, "from", r->base_edge);
    cJSON_AddNumberToObject(o, "to", r->changed_edge);
    cJSON *d = cJSON_AddObjectToObject(o, "delta_um");
    for (int z = 0; z < t->nzones; z++) cJSON_AddNumberToObject(d, t->zone_names[z], r->delta[z] * 1e6);
    cJSON *af = cJSON_AddArrayToObject(o, "affected");
    for (int z = 0; z < t->nzones; z++)
      if (r->affected & (1u << z)) cJSON_AddItemToArray(af, cJSON_CreateString(t->zone_names[z]));
    if (r->mode == SIM_SENS_BACKLASH) {
      boundary_text(t, r, t->affected_floor, bd, sizeof bd);
      cJSON *b = cJSON_AddArrayToObject(o, "boundaries");
      for (char *tok = strtok(bd, " "); tok; tok = strtok(NULL, " ")) cJSON_AddItemToArray(b, cJSON_CreateString(tok));
    }
    cJSON_AddItemToArray(rows, o);
  }
  return root;
}

static int write_json(FILE *out, const void *ctx, dyn_err *err) {
  cJSON *j = table_json(ctx);
  if (j && out == stdout) { /* the run summary on standard output only: the --out file stays the table's */
    cJSON *r = cJSON_AddObjectToObject(j, "run");
    cJSON_AddNumberToObject(r, "wall_time_s", last_run.wall_s);
    cJSON_AddNumberToObject(r, "simulations", last_run.simulations);
    cJSON_AddBoolToObject(r, "from_cache", last_run.from_cache);
  }
  char *s = j ? cJSON_Print(j) : NULL;
  int rc = s ? (fputs(s, out) < 0 || fputc('\n', out) < 0 ? DYN_EIO : 0) : DYN_ENOMEM;
  free(s);
  cJSON_Delete(j);
  return cli_io_status(rc, err);
}

/* The four files of --out DIR are written together: the three text files as
 * temporary files, then the heat map, then the renames; a failure on the
 * way leaves none of them. */
static int write_dir(const char *dir, const sim_sens_table *t) {
  static const char *const names[3] = {"sensitivity.md", "sensitivity.csv", "sensitivity.json"};
  static const cli_writer writers[3] = {write_md, write_csv, write_json};
  char path[3][4096], png[4096];
  dyn_afile *f[3] = {NULL, NULL, NULL};
  dyn_err err;
  dyn_err_clear(&err);
  int rc = cli_make_dir(dir);
  for (int i = 0; i < 3 && !rc; i++) {
    snprintf(path[i], sizeof path[i], "%s/%s", dir, names[i]);
    if (!(f[i] = dyn_afile_open(path[i], &err))) rc = cli_fail(&err);
    else if (writers[i](dyn_afile_stream(f[i]), t, &err)) rc = cli_fail(&err);
  }
  snprintf(png, sizeof png, "%s/heatmap.png", dir);
  int png_done = 0;
  if (!rc) png_done = !(rc = plot_heatmap_png(png, t));
  int committed[3] = {0, 0, 0};
  for (int i = 0; i < 3; i++) {
    if (!rc && f[i] && dyn_afile_commit(f[i], &err)) rc = cli_fail(&err);
    else if (rc && f[i]) dyn_afile_abort(f[i]);
    else committed[i] = f[i] != NULL;
    f[i] = NULL;
  }
  for (int i = 0; i < 3 && rc; i++)
    if (committed[i]) remove(path[i]);
  if (rc && png_done) remove(png);
  return rc;
}

/* ---- command ---------------------------------------------------------------- */

typedef struct sens_cli {
  cli_machine_args margs;
  sim_sens_opts opts;
  const char *out;
  int json, no_cache;
} sens_cli;

static int parse(int argc, char **argv, sens_cli *c) {
  enum { O_SET = 256, O_PIECE, O_JSON, O_OUT, O_KV, O_VL, O_ACC, O_JERK, O_BL, O_THR, O_NOCACHE, O_HELP };
  static const struct option lo[] = {
    {"set", 1, 0, O_SET},          {"piece", 1, 0, O_PIECE},       {"json", 0, 0, O_JSON},
    {"out", 1, 0, O_OUT},          {"kv-change", 1, 0, O_KV},      {"vel-loop", 1, 0, O_VL},
    {"accel-change", 1, 0, O_ACC}, {"jerk-change", 1, 0, O_JERK},  {"backlash-mm", 1, 0, O_BL},
    {"threads", 1, 0, O_THR},      {"no-cache", 0, 0, O_NOCACHE},  {"help", 0, 0, O_HELP},
    {0, 0, 0, 0}};
  int o, rc = 0;
  double v;
  opterr = 0;
  optind = 1;
  while (!rc && (o = getopt_long(argc, argv, ":", lo, NULL)) != -1) {
    switch (o) {
      case O_SET: rc = cli_add_set(&c->margs, optarg); break;
      case O_PIECE:
        rc = cli_parse_piece("sensitivity", optarg, &c->opts.piece);
        if (!rc && c->opts.piece == SIM_PIECE_CIRCLE)
          rc = cli_usage_error("sensitivity", "--piece: circle has no zones (allowed s, cone)");
        break;
      case O_JSON: c->json = 1; break;
      case O_OUT: c->out = optarg; break;
      case O_KV: rc = parse_percent("--kv-change", optarg, &c->opts.kv_change); break;
      case O_VL: rc = cli_parse_double("sensitivity", "--vel-loop", optarg, 0.1, 1.9, &c->opts.vel_loop); break;
      case O_ACC: rc = parse_percent("--accel-change", optarg, &c->opts.accel_change); break;
      case O_JERK: rc = parse_percent("--jerk-change", optarg, &c->opts.jerk_change); break;
      case O_BL:
        rc = cli_parse_double("sensitivity", "--backlash-mm", optarg, 0.0001, 1, &v);
        c->opts.backlash = v * 1e-3;
        break;
      case O_THR:
        rc = cli_parse_count("sensitivity", "--threads", optarg, 1, 256, &c->opts.threads);
        break;
      case O_NOCACHE: c->no_cache = 1; break;
      case O_HELP: fputs(usage, stdout); return -1;
      case ':': return cli_usage_error("sensitivity", "option '%s' needs a value", argv[optind - 1]);
      default: return cli_usage_error("sensitivity", "unknown option '%s'", argv[optind - 1]);
    }
  }
  if (rc) return rc;
  if (optind < argc) c->margs.case_spec = argv[optind++];
  if (optind < argc) return cli_usage_error("sensitivity", "unexpected argument '%s'", argv[optind]);
  return 0;
}

int cli_sensitivity_tables(const sim_machine *m, sim_sens_opts *o, int use_cache, sim_sens_table *t) {
  char dir[4096];
  dyn_err err;
  dyn_err_clear(&err);
  if (isatty(2)) o->progress = progress;
  last_run.t0 = now_s();
  int rc = io_sensitivity_cached(m, o, use_cache ? cache_dir(dir, sizeof dir) : NULL, t, &last_run.from_cache, &err);
  last_run.wall_s = now_s() - last_run.t0;
  last_run.simulations = rc || last_run.from_cache ? 0 : t->nrows + 1;
  return rc ? cli_fail(&err) : 0;
}

int cmd_sensitivity(int argc, char **argv) {
  sens_cli c;
  memset(&c, 0, sizeof c);
  sim_sens_opts_init(&c.opts);
  int rc = parse(argc, argv, &c);
  if (rc) return rc < 0 ? 0 : rc;
  sim_machine m;
  if ((rc = cli_load_machine(&c.margs, &m))) return rc;
  sim_sens_table t;
  if ((rc = cli_sensitivity_tables(&m, &c.opts, !c.no_cache, &t))) return rc;
  if (c.out) rc = write_dir(c.out, &t);
  if (!rc) rc = cli_write_file("-", c.json ? write_json : write_md, &t);
  sim_sens_table_free(&t);
  return rc;
}
