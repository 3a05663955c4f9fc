/* The identification's progress line (cli/progress.h). */
#include "progress.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void cli_progress_init(cli_progress *p, const char *label) {
  memset(p, 0, sizeof *p);
  p->label = label;
}

/* Iterations this solve still needs, estimated from the last two cost
 * decreases falling geometrically to the solver's relative tolerance (at
 * least 1, at most what the iteration limit leaves); -1 when the history
 * does not allow an estimate. */
static int iterations_left(const cli_progress *p, const ident_progress_info *in) {
  int limit_left = in->max_iterations - in->iteration;
  if (p->ncost < 3 || limit_left <= 0) return limit_left > 0 ? -1 : 0;
  double d1 = p->cost[1] - p->cost[0], d2 = p->cost[2] - p->cost[1];
  if (!(d1 > 0 && d2 > 0)) return -1;
  double q = d1 / d2, target = 1e-6 * fmax(p->cost[0], 1e-300);
  if (q >= 1 || d1 <= target) return 1;
  double n = ceil(log(target / d1) / log(q));
  return n < 1 ? 1 : n > limit_left ? limit_left : (int)n;
}

static void left_text(const cli_progress *p, const ident_progress_info *in, char *buf, size_t n) {
  double per_it = in->iteration > 0 ? (in->elapsed_s - p->phase_t0) / in->iteration : 0;
  int it_left = iterations_left(p, in);
  if (per_it <= 0 || it_left < 0) {
    snprintf(buf, n, "left: not yet known");
    return;
  }
  /* a later solve starts from this one's result: a few iterations each */
  double left = per_it * (it_left + 3.0 * in->solves_left);
  if (in->time_limit_s > 0) left = fmin(left, fmax(0, in->time_limit_s - in->elapsed_s));
  snprintf(buf, n, "left: ~%.0f s (%.1f s per iteration)", left, per_it);
}

void cli_progress_iteration(void *user, const ident_progress_info *in) {
  cli_progress *p = user;
  if (!p->phase || strcmp(p->phase, in->phase) != 0 || in->iteration == 0) {
    p->phase = in->phase;
    p->phase_t0 = in->elapsed_s;
    p->ncost = 0;
  }
  memmove(p->cost + 1, p->cost, 2 * sizeof p->cost[0]);
  p->cost[0] = in->cost;
  if (p->ncost < 3) p->ncost++;
  char left[96];
  left_text(p, in, left, sizeof left);
  fprintf(stderr, "\r\033[K%s: %s, iteration %d/%d, cost %.6g, %.1f s, %ld simulations; %s", p->label, in->phase,
          in->iteration, in->max_iterations, in->cost, in->elapsed_s, in->simulations, left);
  if (in->time_limit_s > 0) fprintf(stderr, ", limit %.0f s", in->time_limit_s);
  fflush(stderr);
  p->shown = 1;
}

void cli_progress_evals(void *ctx, const char *stage, int evals) {
  cli_progress *p = ctx;
  if (p->phase) return; /* the iteration line says more */
  fprintf(stderr, "\r\033[K%s: screening the unknowns and evaluating the starts, %d simulations (%s)", p->label, evals, stage);
  fflush(stderr);
  p->shown = 1;
}

void cli_progress_end(cli_progress *p) {
  if (p->shown) fputc('\n', stderr);
  p->shown = 0;
}
