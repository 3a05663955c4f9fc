/* The measured-piece pipeline shared by `evaluate`, `identify`, `tune` and
 * `report`: their options, the measurement on the machine's S piece, the
 * sensitivity tables, the evaluation, the identification with its CE start
 * and the tuning proposal. One place, so that the commands cannot compute
 * the same thing differently. Every function prints its error and returns
 * the exit code on failure, 0 on success. */
#ifndef DYNACC_CLI_PIPELINE_H
#define DYNACC_CLI_PIPELINE_H

#include "dynacc/ce/compare.h"
#include "dynacc/ce/evaluate.h"
#include "cli.h"
#include "dynacc/eval/input.h"
#include "dynacc/ident/identify.h"
#include "dynacc/ident/kv_level.h"
#include "dynacc/sim/simulate.h"
#include "dynacc/ident/tune.h"
#include "dynacc/sim/contour/measurement.h"
#include "dynacc/sim/studies/sensitivity.h"

/* Option groups a command accepts. */
enum {
  CLI_PIPE_EVAL = 1u << 0,    /* --set --noise-um --allow-missing --no-cache --force --strict --discrepancy-um
                                 (and --help) */
  CLI_PIPE_JSON = 1u << 1,    /* --json */
  CLI_PIPE_IDENT = 1u << 2,   /* --solver --params --zones --no-nuisance --no-ce-start --threads --max-iterations
                                 --no-screen --time-limit */
  CLI_PIPE_TUNE = 1u << 3,    /* --md --axis-map --param-set --from */
  CLI_PIPE_LISTING = 1u << 4, /* --listing FILE */
  CLI_PIPE_OUT = 1u << 5,     /* --out DIR */
  CLI_PIPE_KV = 1u << 6,      /* --kv-reference --kv-level-prior-pct --md --axis-map --param-set */
  CLI_PIPE_ACC = 1u << 7,     /* --tolerance-um */
  CLI_PIPE_META = 1u << 8,    /* --date --part --machine-id --operator (the report's header), --before */
};

#define CLI_PIPE_FIELD_MAX 200  /* bytes of a --part, --machine-id, --operator text */
#define CLI_PIPE_MAX_BEFORE 16  /* report --before pieces */
#define CLI_PIPE_MAX_MEAS 16    /* repeated measurements of one command */

/* The help lines of the solve options identify, tune and report share. */
#define CLI_PIPE_HELP_SOLVE                                                                            \
  "  --max-iterations N  solver iterations (default 50); at the limit: exit 8, not converged\n"        \
  "  --no-screen       iterate on every unknown (default: hold those the piece tells almost\n"         \
  "                    nothing about at their nominal values, listed as held)\n"                       \
  "  --time-limit S    stop the identification after S seconds at the best point found:\n"            \
  "                    exit 8, not converged (default: no limit)\n"
#define CLI_PIPE_HELP_KV                                                                               \
  "  --kv-reference R  the Kv ratios to axis R (X Y Z A B) instead of the mean of the axes the\n"      \
  "                    piece sees (tune keeps R's Kv and brings the others to the design ratio)\n"      \
  "  --kv-level-prior-pct P  1 sigma of the prior on their common Kv level (default 5 %%), which\n"    \
  "                    the piece cannot tell; centred on the MD32200 of --md, else on the case\n"
#define CLI_PIPE_HELP_FIT                                                                              \
  "  --discrepancy-um D  the model's discrepancy from a real cut that the lack-of-fit test allows\n"   \
  "                    beside the noise (default 2 um; the noise: --noise-um, else the case's\n"       \
  "                    measurement.repeatability_um)\n"
#define CLI_PIPE_HELP_TOL                                                                              \
  "  --tolerance-um T  grade the zones' own |error| against T, the largest |deviation| allowed\n"     \
  "                    (half a profile tolerance's width), and give a pass/fail verdict (default:\n"   \
  "                    the case's measurement.tolerance_um; none: not graded)\n"
#define CLI_PIPE_HELP_FORCE                                                                            \
  "  --force           take a deviation column of implausible size in um as it is (default:\n"        \
  "                    refused naming the likely unit); tune, report: propose despite a lack of fit\n" \
  CLI_PIPE_HELP_STRICT
#define CLI_PIPE_HELP_STRICT                                                                           \
  "  --strict          refuse a measurement column dynacc does not read (default: ignored, named)\n"
#define CLI_PIPE_HELP_FROM                                                                             \
  "  --from FILE       take the identification from a saved identify --json result (same case,\n"     \
  "                    --set and measurement; checked) instead of identifying again\n"

typedef struct cli_pipe_args {
  cli_machine_args margs;
  const char *cmd;            /* the command's name, for its usage errors */
  const char *meas;           /* the measurement (positional; the first of several) */
  const char *meas_files[CLI_PIPE_MAX_MEAS]; /* all of them: several are repeated measurements, averaged */
  int nmeas;
  const char *params;         /* --params, NULL = all 25 */
  const char *md_path, *listing, *axis_map, *out;
  const char *from;           /* --from FILE: a saved identify --json result instead of identifying */
  double noise_um;            /* 0 = estimated */
  int threads;                /* 0 = default */
  int max_iterations;         /* --max-iterations; 0 = the library's default (50) */
  double time_limit_s;        /* --time-limit S; 0 = none */
  int param_set;
  int kv_reference;           /* --kv-reference: an axis, or IDENT_KV_REF_MEAN (default) */
  double kv_level_prior_pct;  /* --kv-level-prior-pct; 0 = the library's default (5 %) */
  double discrepancy_um;      /* --discrepancy-um; < 0 = the library's default */
  double tolerance_um;        /* --tolerance-um; 0 = the case's measurement.tolerance_um */
  char date[11];              /* --date YYYY-MM-DD; "" = SOURCE_DATE_EPOCH, else today (UTC) */
  const char *part, *machine_id, *operator_name; /* the report's header fields; NULL = not given */
  const char *before[CLI_PIPE_MAX_BEFORE];       /* report --before: pieces before a change */
  const char *md_before_path;                    /* report --md-before: the listing they were cut with */
  int nbefore;
  int force;                  /* --force: propose despite a lack of fit, take implausible units */
  int strict;                 /* --strict: an unknown column of the measurement is an error */
  int solver, json, zones, allow_missing, no_nuisance, no_ce, no_cache, no_screen;
} cli_pipe_args;

/* Parses `cmd [CASE] MEASURED.csv [options]` with the options of groups
 * into a (cleared first). Returns 0, -1 after printing usage for --help, or
 * the exit code of a usage error (printed). */
int cli_pipe_parse(const char *cmd, const char *usage, unsigned groups, int argc, char **argv, cli_pipe_args *a);

/* --axis-map into map and the --md listing into *md (NULL without --md;
 * free() it). */
int cli_pipe_md(const cli_pipe_args *a, tune_axis_map *map, tune_md **md);

/* The S piece of m and the measurement on its plan (--allow-missing). */
int cli_pipe_measurement(const cli_pipe_args *a, const sim_machine *m, sim_piece *pc, sim_meas *ms);

/* The sigma of one measured deviation: --noise-um, else the repeats'
 * scatter, else the case's measurement.repeatability_um (m). */
double cli_pipe_point_sigma(const cli_pipe_args *a, const sim_machine *m, const sim_meas *ms);

/* The noise of the data as fitted (m; 0 = estimate it): --noise-um or, with
 * repeats, their scatter, each divided by sqrt(repeats) since the data are
 * their mean. */
double cli_pipe_noise(const cli_pipe_args *a, const sim_meas *ms);

/* ce_compare of the measurements before (nbefore) and after (nafter) on
 * the plan of pc, with the point sigma noise as the floor and the predicted
 * zone changes (NULL: none). Returns 0 or the printed error's exit code. */
int cli_pipe_compare(const sim_piece *pc, const sim_meas *before, int nbefore, const sim_meas *after, int nafter,
                     double noise, const double *predicted, ce_compare_result *r);

/* The mean of (after - before) over each zone's plan points of pc (out: nzones). */
void cli_zone_mean_change(const sim_piece *pc, const double *before, const double *after, double *out);

/* 1 when s names a case: ends in .yaml, .yml or .json (any case). */
int cli_is_case_name(const char *s);

/* With repeated measurements (ms->nrepeat > 1): a "repeats" line naming
 * the files, the common points and the scatter (text), or the keys
 * "measurements" (every file) and "repeats" ({"n", "points", "scatter_um",
 * "dof"}, null for one measurement) (JSON). */
void cli_pipe_meas_line(FILE *f, const cli_pipe_args *a, const sim_meas *ms);
struct cJSON;
void cli_pipe_meas_json(struct cJSON *o, const cli_pipe_args *a, const sim_meas *ms);

/* A machine-data change as JSON: {"md", "name", "axis", "index", old_key, new_key, "unit"} (tune writes
 * "old"/"new", compare "before"/"after"). */
struct cJSON *cli_md_change_json(const tune_change *c, const char *old_key, const char *new_key);

/* The S piece of m simulated (its deviations at the plan points in r->dev;
 * free r with sim_result_free). Returns 0 or the printed error's exit code. */
int cli_pipe_nominal(const sim_machine *m, sim_result *r);

/* Reads the measurement path against pc with a's reading options and
 * checks its units against nominal_dev (unless --force); notices on
 * stderr. Returns 0 or the printed error's exit code. */
int cli_pipe_read_meas(const cli_pipe_args *a, const char *path, const sim_piece *pc, const double *nominal_dev,
                       sim_meas *ms);

/* The sensitivity tables of m's S piece (default change sizes), through the
 * cache unless --no-cache; free with sim_sens_table_free (also on failure). */
int cli_pipe_tables(const cli_pipe_args *a, const sim_machine *m, sim_sens_table *t);

/* The comprehensive evaluation of the measurement (--noise-um; the
 * lack-of-fit test with m's measurement.repeatability_um, --discrepancy-um). ce and r
 * are filled; free them with eval_input_free, ce_eval_result_free (also on
 * failure). */
int cli_pipe_evaluate(const cli_pipe_args *a, const sim_machine *m, const sim_piece *pc, const sim_sens_table *t,
                      const sim_meas *ms,
                      eval_input *ce, ce_eval_result *r);

/* The unknowns of m (--params, --no-nuisance). */
int cli_pipe_unknowns(const cli_pipe_args *a, const sim_machine *m, ident_set *s);

/* The identification as `dynacc identify` runs it: the CE start (unless
 * --no-ce-start; from t, or from the tables of m computed here when t is
 * NULL), the model (--zones, --threads, the Kv level prior of
 * --kv-level-prior-pct centred on md's MD32200 where md gives it), the
 * solve (--solver, --noise-um, --time-limit). label prefixes the progress
 * line on a terminal. With --from, the saved result instead (checked
 * against m and ms; s is then the result's unknowns). --kv-reference must
 * name an axis with a kv unknown (checked before solving). r is filled;
 * free with ident_result_free (also on failure). */
int cli_pipe_identify(const cli_pipe_args *a, const char *label, const sim_machine *m, ident_set *s,
                      const sim_piece *pc, const sim_meas *ms, const sim_sens_table *t, const tune_md *md,
                      ident_result *r);

/* The Kv level and ratios of r to --kv-reference into *k. Prints and
 * returns the exit code on failure, 0 on success. */
int cli_pipe_kv(const cli_pipe_args *a, const ident_set *s, const ident_result *r, ident_kv_summary *k);

/* After cli_pipe_identify: 0 if r converged; else prints "LABEL: the
 * identification did not converge (SOLVER_STATUS): HINT" on stderr and returns
 * the exit code of r->solver_code (8 for an iteration limit). identify prints
 * its (best-point) result first; tune and report make no proposal from it. */
int cli_pipe_unconverged(const char *label, const ident_result *r);

/* The proposal as `dynacc tune` makes it (--param-set), checked by
 * simulation. *out is allocated (free() it, also on failure; NULL when out
 * of memory). label prefixes the line on a terminal. */
int cli_pipe_tune(const cli_pipe_args *a, const char *label, const sim_machine *m, const ident_set *s,
                  const ident_result *r, const tune_md *md, tune_result **out);

/* The listing title of `tune`: "MACHINE, measured FILE". */
void cli_pipe_listing_title(const sim_machine *m, const cli_pipe_args *a, char *buf, size_t n);

/* ---- the texts of a cause (evaluate, report) ----------------------------- */

/* "kv", "vel_loop (Kvp, Ti)", ... by SIM_SENS_* mode. */
extern const char *const cli_cause_label[SIM_SENS_NMODES];

/* The parameter change alpha x the table step of row in edge terms:
 * percent, or mm / deg for backlash (*unit). */
double cli_cause_change(int row, double alpha, const eval_input *c, const char **unit);

/* A table row whose step moves no measuring point by this much (m) is "not
 * visible on this piece": its fitted amplitude means nothing. */
#define CLI_CAUSE_VISIBLE 0.01e-6

/* "X kv: alpha 0.98 x (-10 %) = -9.8 %" into buf; "... (at its bound: no
 * estimate)" when the amplitude sits on a bound; "X jerk: not visible on
 * this piece (...)" for a row below CLI_CAUSE_VISIBLE. */
void cli_cause_text(int row, double alpha, const eval_input *c, char *buf, size_t n);

/* The identifiable column of `identify`: "yes", "no (undetermined)", "no
 * (prior)", with ", at lower bound" / ", at upper bound". */
void cli_identifiable_text(const ident_set *s, const ident_estimate *e, char *buf, size_t n);
/* Why the screening held e (a sentence; "" when it was not held). */
void cli_held_reason(const ident_set *s, const ident_estimate *e, char *buf, size_t n);

/* One unknown as JSON, the keys of `identify --json`: axis ("kinematics"
 * for nuisance), name, nominal, value, std, unit, identifiable, and with
 * full also undetermined, at_bound (`tune --json` leaves those out). */
struct cJSON;
/* The one-line run summary of --json: {"wall_time_s", "simulations",
 * "s_per_simulation", "iterations", "unknowns", "held", "time_limited"}. */
struct cJSON *cli_run_json(const ident_result *r);
struct cJSON *cli_unknown_json(const ident_unknown *u, const ident_estimate *e, int full);

#endif
