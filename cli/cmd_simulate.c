/* dynacc simulate: the forward model on a case, per-zone contour error. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "cli.h"
#include "dynacc/util/atomic_file.h"
#include "plot.h"
#include "dynacc/io/meas.h"
#include "dynacc/io/mpf.h"
#include "dynacc/sim/geometry/toolpath.h"
#include "dynacc/sim/simulate.h"
#include "dynacc/io/trace.h"

static const char usage[] =
    "usage: dynacc simulate [CASE] [--piece s|cone|circle] [--set AXIS.PARAM=VALUE]...\n"
    "                       [--feed MM_PER_MIN] [--out FILE.csv] [--json] [--trace FILE.csv]\n"
    "                       [--png FILE.png] [--ideal] [--noise-um S --seed N]\n"
    "                       [--radius MM] [--plane xy|yz|zx] [--direction ccw|cw]\n"
    "                       [--program FILE.mpf]\n"
    "\n"
    "Simulates machining the test piece on the machine CASE (default: the embedded\n"
    "default case) and prints the contour error per zone.\n"
    "  --piece P        s (ISO 10791-7 S piece, default), cone (NAS 979), circle (ISO 230-4)\n"
    "  --set A.P=V      override a parameter (repeatable, left to right); A.P*=F scales it\n"
    "  --feed F         programmed feed, mm/min (same as --set process.feed_mm_min=F)\n"
    "  --out FILE.csv   write the measured-data CSV (surface,point,zone,x,y,z,dev_um,geom_um,defl_um,i,j,k)\n"
    "  --json           print a JSON summary instead of the table\n"
    "  --trace FILE.csv write commanded and actual axis positions per position-control cycle\n"
    "  --png FILE.png   draw the contour error over the piece, zones marked\n"
    "  --ideal          ideal axes (actual = commanded): only the flank-milling principle error\n"
    "  --noise-um S     add normal measurement noise of standard deviation S um to dev_um\n"
    "  --seed N         seed of the noise (default 1); same seed, same noise\n"
    "  --radius MM, --plane P, --direction D   circle test settings (circle.radius_mm, ...)\n"
    "  --program F.mpf  simulate this part program (machine axes, G1; S piece or cone, --piece):\n"
    "                   its G1 blocks, feeds, G642 CTOL/OTOL, SOFT/BRISK and FFWON/FFWOF are planned\n"
    "                   instead of the case's own blocks (docs/part-program.md, \"Simulating a program\")\n";

/* --feed, --radius, --plane, --direction are --set assignments in the order
 * given, each labelled with the option text so that a message names what
 * the user typed ("--feed 600: process.feed_mm_min: ..."). */
#define EXTRA_MAX 64
#define EXTRA_LEN 96

typedef struct sim_cli_opts {
  cli_machine_args margs;
  sim_run_opts run;
  const char *out, *trace, *png;
  const char *program;                /* --program FILE.mpf */
  int program_blocks, program_soft, program_ffw, program_interp; /* what it cuts, once read (interp: as
                                                                  io_mpf_passes.interp) */
  int json, feed_given, seed_given;
  char extra[EXTRA_MAX][EXTRA_LEN];   /* "process.feed_mm_min=600" */
  char label[EXTRA_MAX][2 * EXTRA_LEN]; /* "--feed 600: process.feed_mm_min" */
  int nextra;
} sim_cli_opts;

static int add_extra(sim_cli_opts *o, const char *opt, const char *key, const char *value) {
  if (o->nextra >= EXTRA_MAX)
    return cli_usage_error("simulate", "%s: given too often (at most %d of --feed, --radius, --plane, --direction)",
                           opt, EXTRA_MAX);
  if (snprintf(o->extra[o->nextra], EXTRA_LEN, "%s=%s", key, value) >= EXTRA_LEN)
    return cli_usage_error("simulate", "%s: the value is too long (%zu characters)", opt, strlen(value));
  snprintf(o->label[o->nextra], sizeof o->label[0], "%s %s: %s", opt, value, key);
  int k = o->nextra++;
  return cli_add_set_as(&o->margs, o->extra[k], o->label[k]);
}

static int parse_seed(const char *text, unsigned long *seed) {
  char *end;
  errno = 0;
  unsigned long long v = strtoull(text, &end, 10);
  if (!*text || *end || errno || text[0] == '-' || text[0] == '+' || v > 4294967295ULL)
    return cli_usage_error("simulate", "--seed: '%s' is not a whole number (allowed 0 .. 4294967295)", text);
  *seed = (unsigned long)v;
  return 0;
}

static int parse(int argc, char **argv, sim_cli_opts *o) {
  enum { O_SET = 256, O_FEED, O_OUT, O_JSON, O_TRACE, O_PNG, O_IDEAL, O_NOISE, O_SEED, O_RADIUS, O_PLANE,
         O_DIR, O_PIECE, O_PROGRAM, O_HELP };
  static const struct option lo[] = {
    {"set", 1, 0, O_SET},     {"feed", 1, 0, O_FEED},     {"out", 1, 0, O_OUT},     {"json", 0, 0, O_JSON},
    {"trace", 1, 0, O_TRACE}, {"png", 1, 0, O_PNG},       {"ideal", 0, 0, O_IDEAL}, {"noise-um", 1, 0, O_NOISE},
    {"seed", 1, 0, O_SEED},   {"radius", 1, 0, O_RADIUS}, {"plane", 1, 0, O_PLANE}, {"direction", 1, 0, O_DIR},
    {"piece", 1, 0, O_PIECE}, {"program", 1, 0, O_PROGRAM}, {"help", 0, 0, O_HELP}, {0, 0, 0, 0}};
  int c, rc = 0;
  double v;
  opterr = 0;
  optind = 1;
  while (!rc && (c = getopt_long(argc, argv, ":", lo, NULL)) != -1) {
    switch (c) {
      case O_SET: rc = cli_add_set(&o->margs, optarg); break;
      case O_FEED: rc = add_extra(o, "--feed", "process.feed_mm_min", optarg), o->feed_given = 1; break;
      case O_RADIUS: rc = add_extra(o, "--radius", "circle.radius_mm", optarg); break;
      case O_PLANE: rc = add_extra(o, "--plane", "circle.plane", optarg); break;
      case O_DIR: rc = add_extra(o, "--direction", "circle.direction", optarg); break;
      case O_OUT: o->out = optarg; break;
      case O_JSON: o->json = 1; break;
      case O_TRACE: o->trace = optarg; o->run.keep_motion = 1; break;
      case O_PNG: o->png = optarg; break;
      case O_IDEAL: o->run.ideal = 1; break;
      case O_NOISE:
        rc = cli_parse_double("simulate", "--noise-um", optarg, 0, 1000, &v);
        o->run.noise = v * 1e-6;
        break;
      case O_SEED: rc = parse_seed(optarg, &o->run.seed), o->seed_given = 1; break;
      case O_PIECE: rc = cli_parse_piece("simulate", optarg, &o->run.piece); break;
      case O_PROGRAM: o->program = optarg; break;
      case O_HELP: fputs(usage, stdout); return -1;
      case ':': return cli_usage_error("simulate", "option '%s' needs a value", argv[optind - 1]);
      default: return cli_usage_error("simulate", "unknown option '%s'", argv[optind - 1]);
    }
  }
  if (rc) return rc;
  if (optind < argc) o->margs.case_spec = argv[optind++];
  if (optind < argc) return cli_usage_error("simulate", "unexpected argument '%s'", argv[optind]);
  if (o->program && o->run.piece == SIM_PIECE_CIRCLE)
    return cli_usage_error("simulate", "--program: the circle is a circular interpolation, not a G1 program "
                                       "(allowed --piece s or cone)");
  if (o->seed_given && !(o->run.noise > 0))
    return cli_usage_error("simulate", "--seed sets the seed of the measurement noise: give --noise-um S with it "
                                       "(without noise the seed changes nothing)");
  if (o->program && o->feed_given)
    return cli_usage_error("simulate", "--feed: with --program the program's F words set the feed");
  const char *paths[3] = {o->out, o->trace, o->png};
  static const char *const names[3] = {"--out", "--trace", "--png"};
  for (int i = 0; i < 3; i++)
    for (int j = i + 1; j < 3; j++)
      if (paths[i] && paths[j] && strcmp(paths[i], paths[j]) == 0 && strcmp(paths[i], "-") != 0)
        return cli_usage_error("simulate", "%s and %s name the same file '%s'", names[i], names[j], paths[i]);
  return 0;
}

static cJSON *zone_json(const sim_piece *pc, const sim_zone_stat *zs, int z) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "zone", pc->zone_names[z]);
  cJSON_AddNumberToObject(o, "n", zs[z].n);
  cJSON_AddNumberToObject(o, "mean_um", zs[z].mean * 1e6);
  cJSON_AddNumberToObject(o, "mean_abs_um", zs[z].mean_abs * 1e6);
  cJSON_AddNumberToObject(o, "max_abs_um", zs[z].max_abs * 1e6);
  cJSON_AddNumberToObject(o, "rms_um", zs[z].rms * 1e6);
  return o;
}

static const char *piece_name(int kind) {
  return kind == SIM_PIECE_CONE ? "cone" : kind == SIM_PIECE_CIRCLE ? "circle" : "s";
}

/* The program's interpolation (io_mpf_passes.interp) for the JSON (text 0) or the table (text 1). */
static const char *interp_name(int interp, int text) {
  static const char *json[] = {"axes", "traori", "traori_oriaxes"},
                    *table[] = {"machine axes", "TRAORI", "TRAORI ORIAXES"};
  if (interp < SIM_BLOCKS_AXES || interp > SIM_BLOCKS_TRAORI_AXES)
    return text ? "passes interpolated differently" : "mixed";
  return text ? table[interp] : json[interp];
}

static void print_json(const sim_machine *m, const sim_cli_opts *o, const sim_result *r) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "case", m->source);
  cJSON_AddStringToObject(root, "machine", m->name);
  cJSON_AddStringToObject(root, "piece", piece_name(o->run.piece));
  cJSON_AddStringToObject(root, "axes", o->run.ideal ? "ideal" : "servo");
  if (o->program) {
    cJSON_AddStringToObject(root, "program", o->program);
    cJSON_AddNumberToObject(root, "program_blocks", o->program_blocks);
    cJSON_AddStringToObject(root, "program_interpolation", interp_name(o->program_interp, 0));
  }
  cJSON_AddNumberToObject(root, "feed_mm_min", r->feed * 60e3);
  cJSON_AddNumberToObject(root, "points", r->piece.npts);
  cJSON_AddNumberToObject(root, "cut_time_s", r->cut_time);
  cJSON_AddNumberToObject(root, "mean_abs_um", r->mean_abs * 1e6);
  cJSON_AddNumberToObject(root, "max_abs_um", r->max_abs * 1e6);
  cJSON_AddNumberToObject(root, "geom_mean_abs_um", r->geom_mean_abs * 1e6);
  cJSON_AddNumberToObject(root, "geom_max_abs_um", r->geom_max_abs * 1e6);
  cJSON_AddNumberToObject(root, "defl_mean_abs_um", r->defl_mean_abs * 1e6);
  cJSON_AddNumberToObject(root, "defl_max_abs_um", r->defl_max_abs * 1e6);
  cJSON *zones = cJSON_AddArrayToObject(root, "zones");
  for (int z = 0; z < r->piece.nzones; z++) cJSON_AddItemToArray(zones, zone_json(&r->piece, r->zone, z));
  char *s = cJSON_Print(root);
  if (s) puts(s);
  free(s);
  cJSON_Delete(root);
}

static void print_table(const sim_machine *m, const sim_cli_opts *o, const sim_result *r) {
  printf("machine  %s (%s)\n", m->name, m->source);
  if (o->program)
    printf("program  %s, %d G1 blocks in %d passes, %s %s, %s\n", o->program, o->program_blocks, r->npass,
           o->program_soft ? "SOFT" : "BRISK", o->program_ffw ? "FFWON" : "FFWOF", interp_name(o->program_interp, 1));
  printf("piece    %s, %d passes, %d measuring points, feed %.0f mm/min, cutting time %.1f s, %s axes\n\n",
         piece_name(o->run.piece), r->npass, r->piece.npts, r->feed * 60e3, r->cut_time,
         o->run.ideal ? "ideal" : "servo-model");
  printf("zone    n   mean_um  mean_abs_um  max_abs_um    rms_um   geom_mean_abs_um\n");
  for (int z = 0; z < r->piece.nzones; z++) {
    const sim_zone_stat *s = &r->zone[z];
    printf("%-5s %3d  %8.2f  %11.2f  %10.2f  %8.2f   %16.2f\n", r->piece.zone_names[z], s->n, s->mean * 1e6,
           s->mean_abs * 1e6, s->max_abs * 1e6, s->rms * 1e6, r->geom_zone[z].mean_abs * 1e6);
  }
  printf("\nall: mean |error| %.2f um, max |error| %.2f um\n", r->mean_abs * 1e6, r->max_abs * 1e6);
  printf("     with ideal axes (flank-milling principle error, program chords and rounding): mean %.2f um, max %.2f "
         "um\n     tool deflection under the cutting force: mean %.2f um, max %.2f um\n",
         r->geom_mean_abs * 1e6, r->geom_max_abs * 1e6, r->defl_mean_abs * 1e6, r->defl_max_abs * 1e6);
}

static int write_meas(FILE *out, const void *ctx, dyn_err *err) {
  const sim_result *r = ctx;
  return cli_io_status(io_meas_write_csv(out, &r->piece, r->dev, r->geom, r->defl), err);
}

static int write_trace(FILE *out, const void *ctx, dyn_err *err) {
  return cli_io_status(io_trace_write_csv(out, ctx), err);
}

/* The output files of one run: --out and --trace are opened (as temporary
 * files beside their targets) and --png's place is tried before the
 * simulation, so that a path that cannot be written fails at once; they are
 * renamed onto their targets only when every output was written. A failed
 * run leaves none of them behind. */
typedef struct out_files {
  dyn_afile *out, *trace;
} out_files;

static void abort_outputs(out_files *f) {
  dyn_afile_abort(f->out);
  dyn_afile_abort(f->trace);
  f->out = f->trace = NULL;
}

static int open_one(const char *path, dyn_afile **f) {
  dyn_err err;
  dyn_err_clear(&err);
  *f = NULL;
  if (!path || strcmp(path, "-") == 0) return 0;
  if (!(*f = dyn_afile_open(path, &err))) return cli_fail(&err);
  return 0;
}

static int open_outputs(const sim_cli_opts *o, out_files *f) {
  dyn_afile *probe = NULL;
  int rc = open_one(o->out, &f->out);
  if (!rc) rc = open_one(o->trace, &f->trace);
  if (!rc) rc = open_one(o->png, &probe);
  dyn_afile_abort(probe);
  if (rc) abort_outputs(f);
  return rc;
}

static int write_one(dyn_afile *f, const char *path, cli_writer writer, const void *ctx) {
  if (!path) return 0;
  dyn_err err;
  dyn_err_clear(&err);
  FILE *s = f ? dyn_afile_stream(f) : stdout;
  if (writer(s, ctx, &err) == 0 && (f || fflush(stdout) == 0)) return 0;
  if (!err.msg[0]) dyn_err_set(&err, DYN_EIO, "write error");
  dyn_err_prefix(&err, "%s", path);
  return cli_fail(&err);
}

static int commit_one(dyn_afile **f) {
  dyn_err err;
  dyn_err_clear(&err);
  int rc = *f && dyn_afile_commit(*f, &err) ? cli_fail(&err) : 0;
  *f = NULL;
  return rc;
}

static int write_outputs(const sim_machine *m, const sim_cli_opts *o, const sim_result *r, out_files *f) {
  int rc = write_one(f->out, o->out, write_meas, r);
  if (!rc) rc = write_one(f->trace, o->trace, write_trace, r);
  int png_done = 0;
  if (!rc && o->png) png_done = !(rc = plot_contour_png(o->png, m, r));
  if (!rc) rc = commit_one(&f->out);
  if (!rc) rc = commit_one(&f->trace);
  if (rc && png_done) remove(o->png); /* a later rename failed: nothing of this run stays */
  abort_outputs(f);
  return rc;
}

/* --program: the part program read for m and cut into the passes of the
 * piece's tool path; m then cuts as the program says (SOFT/BRISK, FFW, feed).
 * Notices on stderr. Prints and returns the exit code on failure. */
static int load_program(sim_cli_opts *o, sim_machine *m, io_mpf_passes *passes) {
  if (m->prog.planning != SIM_PLAN_BLOCKS)
    return cli_usage_error("simulate", "--program: program.planning is smooth: a part program is planned as its G1 "
                                       "blocks (drop program.planning=smooth from the case or --set)");
  dyn_err err;
  dyn_err_clear(&err);
  io_mpf_program g;
  sim_piece pc;
  sim_toolpath tp = {0};
  memset(&pc, 0, sizeof pc);
  int rc = io_mpf_read(o->program, m, &g, &err);
  for (int i = 0; !rc && i < g.nnotice; i++) fprintf(stderr, "notice: %s\n", g.notice[i]);
  if (!rc) rc = sim_piece_build(m, o->run.piece, &pc, &err);
  if (!rc) rc = sim_toolpath_build(m, &pc, &tp, &err);
  if (!rc) rc = io_mpf_passes_build(&g, o->program, m, &tp, passes, &err);
  if (!rc) {
    io_mpf_passes_apply(passes, m);
    for (int i = 0; i < passes->nnotice; i++) fprintf(stderr, "notice: %s\n", passes->notice[i]);
    o->run.program = passes->pass;
    o->run.program_npass = passes->npass;
    o->program_blocks = passes->nblocks;
    o->program_soft = passes->soft;
    o->program_ffw = passes->ffw;
    o->program_interp = passes->interp;
  }
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
  io_mpf_program_free(&g);
  return rc ? cli_fail(&err) : 0;
}

int cmd_simulate(int argc, char **argv) {
  sim_cli_opts o;
  memset(&o, 0, sizeof o);
  sim_run_opts_init(&o.run);
  int rc = parse(argc, argv, &o);
  if (rc) return rc < 0 ? 0 : rc;
  sim_machine m;
  if ((rc = cli_load_machine(&o.margs, &m))) return rc;
  io_mpf_passes passes;
  memset(&passes, 0, sizeof passes);
  if (o.program && (rc = load_program(&o, &m, &passes))) {
    io_mpf_passes_free(&passes);
    return rc;
  }
  out_files f = {0};
  if ((rc = open_outputs(&o, &f))) {
    io_mpf_passes_free(&passes);
    return rc;
  }
  sim_result r;
  dyn_err err;
  dyn_err_clear(&err);
  int run_rc = sim_run(&m, &o.run, &r, &err);
  io_mpf_passes_free(&passes); /* sim_run copied the blocks */
  o.run.program = NULL;
  if (run_rc) {
    abort_outputs(&f);
    sim_result_free(&r);
    return cli_fail(&err);
  }
  rc = write_outputs(&m, &o, &r, &f);
  if (!rc) {
    if (o.json) print_json(&m, &o, &r);
    else print_table(&m, &o, &r);
  }
  sim_result_free(&r);
  return rc;
}
