/* dynacc points: export the measuring plan for programming a CMM. */
#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "sim/meas.h"
#include "sim/piece.h"

static const char usage[] =
    "usage: dynacc points [CASE] [--piece s|cone|circle] [--set ...]... [--out plan.csv]\n"
    "\n"
    "Writes the default measuring plan of the test piece: one row per point,\n"
    "surface,point,zone,x,y,z,i,j,k (nominal point in mm in the workpiece frame,\n"
    "unit outward normal). Without --out the plan goes to standard output.\n";

static int write_plan(FILE *out, const void *ctx, dyn_err *err) {
  return cli_io_status(sim_plan_write_csv(out, ctx), err);
}

int cmd_points(int argc, char **argv) {
  static const struct option lo[] = {
    {"set", 1, 0, 's'}, {"out", 1, 0, 'o'}, {"piece", 1, 0, 'p'}, {"help", 0, 0, 'h'}, {0, 0, 0, 0}};
  cli_machine_args margs = {0};
  const char *out = "-";
  int piece = SIM_PIECE_S, c, rc = 0;
  opterr = 0;
  optind = 1;
  while (!rc && (c = getopt_long(argc, argv, "", lo, NULL)) != -1) {
    if (c == 's') rc = cli_add_set(&margs, optarg);
    else if (c == 'o') out = optarg;
    else if (c == 'p') rc = cli_parse_piece("points", optarg, &piece);
    else if (c == 'h') return fputs(usage, stdout), 0;
    else return cli_usage_error("points", "unknown or incomplete option '%s'", argv[optind - 1]);
  }
  if (rc) return rc;
  if (optind < argc) margs.case_spec = argv[optind++];
  if (optind < argc) return cli_usage_error("points", "unexpected argument '%s'", argv[optind]);
  sim_machine m;
  if ((rc = cli_load_machine(&margs, &m))) return rc;
  sim_piece pc;
  dyn_err err;
  dyn_err_clear(&err);
  if (sim_piece_build(&m, piece, &pc, &err)) {
    sim_piece_free(&pc);
    return cli_fail(&err);
  }
  rc = cli_write_file(out, write_plan, &pc);
  sim_piece_free(&pc);
  return rc;
}
