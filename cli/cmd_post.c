/* dynacc post: the axis program of a test piece (inverse kinematics). */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/io/mpf.h"
#include "dynacc/io/post.h"
#include "dynacc/sim/planning/blocks.h"
#include "dynacc/sim/geometry/toolpath.h"

static const char usage[] =
    "usage: dynacc post [CASE] [--piece s|cone|circle] [--set ...]... [--format csv|mpf] [--out FILE]\n"
    "                   [--step-mm MM] [--tol-mm MM] [--otol-deg DEG] [--traori] [--brisk] [--ffw]\n"
    "                   [--clearance-mm MM]\n"
    "\n"
    "Writes the program of the test piece. Default output: stdout.\n"
    "  --format csv      (default) the axis program: cutter locations every --step-mm (default\n"
    "                    0.5 mm) of tool-tip path and the axis positions from the inverse kinematics,\n"
    "                    pass,u,x,y,z,i,j,k,X,Y,Z,A,B (mm, deg)\n"
    "  --format mpf      a SINUMERIK 840D part program: G1 blocks within the chord tolerance,\n"
    "                    G642 with CTOL/OTOL, SOFT or BRISK, FFWOF or FFWON, machine axes, G93\n"
    "                    (docs/part-program.md)\n"
    "  --tol-mm MM       chord tolerance of the tool tip (default: the case's program.chord_tol_mm)\n"
    "  --otol-deg DEG    tolerance of the tool axis (default: program.orient_tol_deg)\n"
    "  --traori          tool tip and orientation vector (A3 B3 C3) under TRAORI, feed at the tip (G94)\n"
    "  --brisk, --ffw    BRISK instead of SOFT, FFWON instead of FFWOF (default: the case's\n"
    "                    program.smoothing; FFWON when an axis of the case has feedforward, ffw > 0)\n"
    "  --clearance-mm MM approach and retract along the tool axis above the piece (default 10 mm)\n";

typedef struct post_text {
  const char *buf;
  size_t len;
} post_text;

static int write_text(FILE *out, const void *vctx, dyn_err *err) {
  const post_text *t = vctx;
  return cli_io_status(fwrite(t->buf, 1, t->len, out) == t->len ? 0 : DYN_EIO, err);
}

/* The program is made in memory first: the inverse kinematics can fail
 * half-way (travel, singularity), and then neither the file nor standard
 * output gets a partial program, nor does the message blame the file. */
typedef struct post_args {
  int piece, mpf;
  double step;          /* m, csv */
  sim_blocks_opts blocks;
  io_mpf_opts mpf_opts;
} post_args;

/* The blocks of every pass, then the part program into mem. */
static int write_mpf(FILE *mem, const sim_machine *m, const sim_piece *pc, const sim_toolpath *tp,
                     const post_args *a, dyn_err *err) {
  sim_blocks b[SIM_MAX_SURF];
  memset(b, 0, sizeof b);
  int rc = DYN_OK;
  for (int k = 0; !rc && k < tp->npass; k++) {
    rc = sim_blocks_build(m, &tp->pass[k], &a->blocks, &b[k], err);
    if (rc) dyn_err_prefix(err, "post: pass %d", k + 1);
  }
  if (!rc) rc = io_mpf_write(mem, m, pc, tp->npass, b, &a->mpf_opts, err);
  for (int k = 0; k < tp->npass; k++) sim_blocks_free(&b[k]);
  return rc;
}

static int run(const sim_machine *m, const post_args *a, const char *out) {
  sim_piece pc;
  sim_toolpath tp = {0};
  dyn_err err;
  dyn_err_clear(&err);
  char *buf = NULL;
  size_t len = 0;
  int rc = sim_piece_build(m, a->piece, &pc, &err);
  if (!rc) rc = sim_toolpath_build(m, &pc, &tp, &err);
  FILE *mem = rc ? NULL : open_memstream(&buf, &len);
  if (!rc && !mem) rc = dyn_err_set(&err, DYN_ENOMEM, "post: out of memory");
  if (!rc) rc = a->mpf ? write_mpf(mem, m, &pc, &tp, a, &err) : io_post_write_csv(mem, m, &tp, a->step, &err);
  if (mem && fclose(mem) && !rc) rc = dyn_err_set(&err, DYN_ENOMEM, "post: out of memory");
  int exit_code = rc ? cli_fail(&err) : 0;
  if (!rc) {
    post_text t = {buf, len};
    exit_code = cli_write_file(out, write_text, &t);
  }
  free(buf);
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
  return exit_code;
}

static int parse_format(const char *v, int *mpf) {
  if (strcmp(v, "csv") == 0) return *mpf = 0, 0;
  if (strcmp(v, "mpf") == 0) return *mpf = 1, 0;
  return cli_usage_error("post", "--format '%s' is not a format (allowed csv, mpf)", v);
}

int cmd_post(int argc, char **argv) {
  enum { O_SET = 's', O_OUT = 'o', O_PIECE = 'p', O_STEP = 't', O_HELP = 'h', O_FORMAT = 256, O_TOL, O_OTOL,
         O_TRAORI, O_BRISK, O_FFW, O_CLEAR };
  static const struct option lo[] = {
      {"set", 1, 0, O_SET},         {"out", 1, 0, O_OUT},       {"piece", 1, 0, O_PIECE},
      {"step-mm", 1, 0, O_STEP},    {"format", 1, 0, O_FORMAT}, {"tol-mm", 1, 0, O_TOL},
      {"otol-deg", 1, 0, O_OTOL},   {"traori", 0, 0, O_TRAORI}, {"brisk", 0, 0, O_BRISK},
      {"ffw", 0, 0, O_FFW},         {"clearance-mm", 1, 0, O_CLEAR}, {"help", 0, 0, O_HELP},
      {0, 0, 0, 0}};
  cli_machine_args margs = {0};
  const char *out = "-";
  post_args a = {.piece = SIM_PIECE_S, .step = 0.5e-3};
  sim_blocks_opts_init(&a.blocks);
  io_mpf_opts_init(&a.mpf_opts);
  int c, rc = 0, mpf_only = 0, tol_given = 0, otol_given = 0, brisk_given = 0, ffw_given = 0, traori_given = 0;
  double v;
  opterr = 0;
  optind = 1;
  while (!rc && (c = getopt_long(argc, argv, ":", lo, NULL)) != -1) {
    switch (c) {
      case O_SET: rc = cli_add_set(&margs, optarg); break;
      case O_OUT: out = optarg; break;
      case O_PIECE: rc = cli_parse_piece("post", optarg, &a.piece); break;
      case O_STEP:
        rc = cli_parse_double("post", "--step-mm", optarg, 0.001, 100, &v);
        a.step = v * 1e-3;
        break;
      case O_FORMAT: rc = parse_format(optarg, &a.mpf); break;
      case O_TOL:
        rc = cli_parse_double("post", "--tol-mm", optarg, 0.0001, 1, &v);
        a.blocks.tol = v * 1e-3, mpf_only = tol_given = 1;
        break;
      case O_OTOL:
        rc = cli_parse_double("post", "--otol-deg", optarg, 0.001, 10, &v);
        a.blocks.otol = v * M_PI / 180, mpf_only = otol_given = 1;
        break;
      case O_CLEAR:
        rc = cli_parse_double("post", "--clearance-mm", optarg, 0.1, 1000, &v);
        a.mpf_opts.clearance = v * 1e-3, mpf_only = 1;
        break;
      case O_TRAORI: a.blocks.interp = SIM_BLOCKS_TRAORI, mpf_only = traori_given = 1; break;
      case O_BRISK: a.mpf_opts.brisk = 1, mpf_only = brisk_given = 1; break;
      case O_FFW: a.mpf_opts.ffw = 1, mpf_only = ffw_given = 1; break;
      case O_HELP: return fputs(usage, stdout), 0;
      case ':': return cli_usage_error("post", "option '%s' needs a value", argv[optind - 1]);
      default: return cli_usage_error("post", "unknown option '%s'", argv[optind - 1]);
    }
  }
  if (rc) return rc;
  if (mpf_only && !a.mpf)
    return cli_usage_error("post", "--tol-mm, --otol-deg, --traori, --brisk, --ffw and --clearance-mm are "
                                   "options of --format mpf");
  if (optind < argc) margs.case_spec = argv[optind++];
  if (optind < argc) return cli_usage_error("post", "unexpected argument '%s'", argv[optind]);
  sim_machine m;
  if ((rc = cli_load_machine(&margs, &m))) return rc;
  /* the program the case's simulation cuts (program.*, the axes' feedforward), unless an option says otherwise */
  if (!tol_given) a.blocks.tol = m.prog.chord_tol;
  if (!otol_given) a.blocks.otol = m.prog.orient_tol;
  a.blocks.max_len = m.prog.max_block;
  if (!brisk_given) a.mpf_opts.brisk = m.prog.brisk;
  if (!traori_given && m.prog.traori) a.blocks.interp = SIM_BLOCKS_TRAORI;
  for (int ax = 0; !ffw_given && ax < SIM_NAXES; ax++)
    if (m.axis[ax].ffw > 0) a.mpf_opts.ffw = 1;
  return run(&m, &a, out);
}
