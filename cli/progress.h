/* The progress line of the identification on stderr (a terminal only):
 * phase, iteration, cost, elapsed, simulations and an estimate of what is
 * left (docs/cli.md, "Progress and time limits"). */
#ifndef CLI_PROGRESS_H
#define CLI_PROGRESS_H

#include "dynacc/ident/identify.h"

typedef struct cli_progress {
  const char *label;       /* the command: "identify", "tune", "report" */
  const char *phase;       /* of the last iteration seen */
  double phase_t0;         /* elapsed when that phase began */
  double cost[3];          /* the last three costs of the phase, newest first */
  int ncost;
  int shown;               /* 1: a line is on the terminal */
} cli_progress;

void cli_progress_init(cli_progress *p, const char *label);

/* An ident_iteration_fn (user = cli_progress *). */
void cli_progress_iteration(void *user, const ident_progress_info *info);

/* An ident_progress_fn (ctx = cli_progress *): simulations before the
 * first iteration (the screening Jacobian). */
void cli_progress_evals(void *ctx, const char *stage, int evals);

/* Ends the line (a newline when one is shown). */
void cli_progress_end(cli_progress *p);

#endif
