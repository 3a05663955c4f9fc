/* Benchmark of the forward simulation of the S piece (bench/README.md).
 *
 * Loads the embedded default case and measures, for 1 and 2 OpenMP threads:
 *   (a) the full forward model, sim_run (both side surfaces, all 5 axes);
 *   (a') the same on a prepared piece (sim_prepared_create once, then
 *       sim_run_prepared with X kv changed by -10 %: piece, tool path and
 *       plan reused, servo and contour run), and sim_prepared_create itself;
 *   (a'') the 26-run zone sensitivity table (sim_sensitivity, -sens RUNS
 *       runs per median, 0 = skip), 1 and 2 threads;
 *   (b) the servo part alone, sim_servo_follow on the planned commands of
 *       both passes, with the fast integrator (median of N runs) and with
 *       the CVODES reference (one run);
 * as ms per simulation, axis-steps (speed-controller steps of one axis) per
 * second and the peak resident memory so far (getrusage ru_maxrss). Also
 * prints how far the fast result is from CVODES and whether the 1- and
 * 2-thread results are bit-identical.
 *
 * Usage: bench_sim [-n RUNS] [-c CASE] [-nocv] [-v] [-servo] [-substeps] [-sens RUNS] [-stages] [-first]
 *                  [-columns] [-default-malloc]
 *   defaults: 11 runs, default.yaml; -nocv: no CVODES run; -v: per-axis
 *   counts; -servo: only the fast servo part; -substeps: the fast
 *   integrator without the combined cycle maps (substeps_only); -stages:
 *   only the CPU time of piece, tool path and feed plan of each pass;
 *   -first: only the first sim_run of the process (one thread), with its
 *   page faults: what one `dynacc simulate` pays on top of the steady state;
 *   -columns: only the CPU time of each kind of the identification's
 *   Jacobian column (a servo, a set-up and a limit column, near and with
 *   the window search; bench_columns), one thread;
 *   -default-malloc: without dyn_keep_freed_memory (which the dynacc
 *   program calls), i.e. glibc's defaults. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "dynacc/util/memtune.h"
#include "dynacc/io/case.h"
#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/planning/pass.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/studies/sensitivity.h"
#include "dynacc/sim/servo/servo.h"
#include "dynacc/sim/simulate.h"
#include "dynacc/sim/geometry/toolpath.h"

typedef struct bench_cmds {
  int npass;
  sim_traj cmd[SIM_MAX_SURF];
} bench_cmds;

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* CPU time of the whole process (all threads). */
static double cpu_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double peak_mib(void) {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0; /* Linux: KiB */
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double median(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static int die(const char *what, int rc, const dyn_err *err) {
  fprintf(stderr, "bench_sim: %s failed (%d): %s\n", what, rc, err->msg);
  return 1;
}

/* The feed-planned commands of every pass of the S piece. */
static int plan_commands(const sim_machine *m, bench_cmds *bc, dyn_err *err) {
  sim_piece pc;
  sim_toolpath tp;
  memset(bc, 0, sizeof *bc);
  int rc = sim_piece_build(m, SIM_PIECE_S, &pc, err);
  if (rc) return rc;
  rc = sim_toolpath_build(m, &pc, &tp, err);
  if (rc) {
    sim_piece_free(&pc);
    return rc;
  }
  for (int p = 0; p < tp.npass && !rc; p++) {
    rc = sim_pass_plan(m, &tp.pass[p], NULL, 0, &bc->cmd[p], err);
    if (!rc) bc->npass = p + 1;
  }
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
  return rc;
}

static void free_outputs(sim_traj *act, int npass) {
  for (int p = 0; p < npass; p++) sim_traj_free(&act[p]);
}

/* One servo simulation of every pass; *steps = axis-steps; act kept. */
static int verbose = 0;
static int substeps = 0; /* -substeps: the fast integrator without combined cycle maps */

static int servo_all(const sim_machine *m, const bench_cmds *bc, int integrator, int threads, sim_traj *act,
                     long *steps, dyn_err *err) {
  sim_servo_opts o;
  sim_servo_diag diag[SIM_NAXES];
  sim_servo_opts_init(&o);
  o.integrator = integrator;
  o.threads = threads;
  o.substeps_only = substeps;
  o.diag = diag;
  *steps = 0;
  for (int p = 0; p < bc->npass; p++) {
    int rc = sim_servo_follow(m, &bc->cmd[p], &o, NULL, &act[p], err);
    if (rc) {
      free_outputs(act, p);
      return rc;
    }
    for (int a = 0; a < SIM_NAXES; a++) *steps += diag[a].steps;
    if (verbose)
      for (int a = 0; a < SIM_NAXES; a++)
        printf("  pass %d axis %s: %ld speed steps, %ld of %ld position cycles combined, %ld mode switches, "
               "%ld saturated, max torque %.3g N m\n",
               p + 1, sim_axis_names[a], diag[a].steps, diag[a].combined_cycles, bc->cmd[p].n > 0 ? diag[a].steps / (long)(m->ctl.posctrl_cycle / m->ctl.speedctrl_cycle + 0.5) : 0,
               diag[a].mode_switches, diag[a].saturated_samples, diag[a].max_torque);
  }
  return DYN_OK;
}

/* Largest |difference| of the actual positions of two runs, m or rad. */
static double max_diff(const sim_traj *a, const sim_traj *b, int npass) {
  double d = 0;
  for (int p = 0; p < npass; p++)
    for (long i = 0; i < (long)a[p].n * SIM_NAXES; i++) d = fmax(d, fabs(a[p].q[i] - b[p].q[i]));
  return d;
}

static int bit_identical(const sim_traj *a, const sim_traj *b, int npass) {
  for (int p = 0; p < npass; p++)
    if (a[p].n != b[p].n || memcmp(a[p].q, b[p].q, sizeof(double) * a[p].n * SIM_NAXES)) return 0;
  return 1;
}

static int bench_run(const sim_machine *m, int threads, int runs, double *t_med, double *c_med, dyn_err *err) {
  double *t = malloc(sizeof(double) * 2 * runs), *cpu = t + runs;
  if (!t) return DYN_ENOMEM;
  omp_set_num_threads(threads); /* sim_run leaves the thread count to OpenMP */
  for (int i = 0; i < runs; i++) {
    sim_result r;
    double t0 = now_s(), c0 = cpu_s();
    int rc = sim_run(m, NULL, &r, err);
    t[i] = now_s() - t0;
    cpu[i] = cpu_s() - c0;
    sim_result_free(&r);
    if (rc) {
      free(t);
      return rc;
    }
  }
  *t_med = median(t, runs);
  *c_med = median(cpu, runs);
  free(t);
  return DYN_OK;
}

/* sim_prepared_create (median over runs) and sim_run_prepared on one prepared
 * object with X kv -10 % (the plan is cached after the first run, which is
 * not timed). */
static int bench_prepared(const sim_machine *m, int threads, int runs, double *t_med, double *c_med,
                          double *c_prep, dyn_err *err) {
  double *t = malloc(sizeof(double) * 3 * runs), *cpu = t + runs, *cp = t + 2 * runs;
  if (!t) return DYN_ENOMEM;
  omp_set_num_threads(threads);
  sim_machine mk = *m;
  mk.axis[SIM_X].kv *= 0.9;
  sim_prepared *p = NULL;
  for (int i = 0; i < runs; i++) {
    sim_prepared_free(&p);
    double c0 = cpu_s();
    int prc = sim_prepared_create(m, NULL, &p, err);
    cp[i] = cpu_s() - c0;
    if (prc) {
      free(t);
      return err->code;
    }
  }
  int rc = sim_prepared_plan(p, &mk, err);
  for (int i = 0; i < runs && !rc; i++) {
    sim_result r;
    double t0 = now_s(), c0 = cpu_s();
    rc = sim_run_prepared(p, &mk, &r, err);
    t[i] = now_s() - t0;
    cpu[i] = cpu_s() - c0;
    sim_result_free(&r);
  }
  sim_prepared_free(&p);
  if (!rc) {
    *t_med = median(t, runs);
    *c_med = median(cpu, runs);
    *c_prep = median(cp, runs);
  }
  free(t);
  return rc;
}

/* The 26-run sensitivity table with the given thread count. */
static int bench_sens(const sim_machine *m, int threads, int runs, double *t_med, double *c_med, dyn_err *err) {
  double *t = malloc(sizeof(double) * 2 * runs), *cpu = t + runs;
  if (!t) return DYN_ENOMEM;
  sim_sens_opts o;
  sim_sens_opts_init(&o);
  o.threads = threads;
  int rc = DYN_OK;
  for (int i = 0; i < runs && !rc; i++) {
    sim_sens_table tab;
    double t0 = now_s(), c0 = cpu_s();
    rc = sim_sensitivity(m, &o, &tab, err);
    t[i] = now_s() - t0;
    cpu[i] = cpu_s() - c0;
    sim_sens_table_free(&tab);
  }
  if (!rc) {
    *t_med = median(t, runs);
    *c_med = median(cpu, runs);
  }
  free(t);
  return rc;
}

static int bench_servo(const sim_machine *m, const bench_cmds *bc, int threads, int runs, sim_traj *act,
                       long *steps, double *t_med, double *c_med, dyn_err *err) {
  double *t = malloc(sizeof(double) * 2 * runs), *cpu = t + runs;
  if (!t) return DYN_ENOMEM;
  for (int i = 0; i < runs; i++) {
    if (i > 0) free_outputs(act, bc->npass);
    double t0 = now_s(), c0 = cpu_s();
    int rc = servo_all(m, bc, SIM_SERVO_FAST, threads, act, steps, err);
    t[i] = now_s() - t0;
    cpu[i] = cpu_s() - c0;
    if (rc) {
      free(t);
      return rc;
    }
  }
  *t_med = median(t, runs);
  *c_med = median(cpu, runs);
  free(t);
  return DYN_OK;
}

/* -stages: CPU time of each public stage before the servo (piece, tool
 * path, feed plan of each pass), best and median of runs, 1 thread. */
static int bench_stages(const sim_machine *m, int runs, dyn_err *err) {
  enum { NST = 2 + SIM_MAX_SURF };
  double *c = calloc((size_t)NST * runs, sizeof *c);
  if (!c) return DYN_ENOMEM;
  int rc = DYN_OK, npass = 0;
  for (int i = 0; i < runs && !rc; i++) {
    sim_piece pc;
    sim_toolpath tp;
    double c0 = cpu_s();
    rc = sim_piece_build(m, SIM_PIECE_S, &pc, err);
    double c1 = cpu_s();
    c[0 * runs + i] = c1 - c0;
    if (rc) break;
    rc = sim_toolpath_build(m, &pc, &tp, err);
    c[1 * runs + i] = cpu_s() - c1;
    npass = rc ? 0 : tp.npass;
    for (int p = 0; p < npass && !rc; p++) {
      sim_traj cmd;
      double c2 = cpu_s();
      rc = sim_pass_plan(m, &tp.pass[p], NULL, 0, &cmd, err);
      c[(2 + p) * runs + i] = cpu_s() - c2;
      sim_traj_free(&cmd);
    }
    if (npass) sim_toolpath_free(&tp);
    sim_piece_free(&pc);
  }
  static const char *names[NST] = {"sim_piece_build", "sim_toolpath_build", "sim_feed_plan pass 1",
                                   "sim_feed_plan pass 2"};
  for (int s = 0; s < 2 + npass && !rc; s++) {
    double *v = c + (size_t)s * runs;
    qsort(v, (size_t)runs, sizeof *v, cmp_double);
    printf("%-32s cpu best %8.2f ms  median %8.2f ms\n", names[s], v[0] * 1e3, median(v, runs) * 1e3);
  }
  free(c);
  return rc;
}

/* One kind of Jacobian column (bench_columns): a machine changed from the
 * base by one field, run near (sim_run_prepared_near) or not. */
typedef struct column_kind {
  const char *what;
  sim_machine m;
  int near;
} column_kind;

/* CPU time of the identification's kinds of Jacobian column, one thread,
 * on an object prepared as the identification prepares it (reuse_motion,
 * post_kin): after the base run, each kind is run `runs` times (a kind
 * whose plan differs plans once, and its later runs find it cached, as
 * every column of one unknown does over the iterations only once). */
static int bench_columns(const sim_machine *m, int runs, dyn_err *err) {
  omp_set_num_threads(1);
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.post_kin = &m->kin;
  o.reuse_motion = 1;
  column_kind k[6];
  int nk = 0;
  k[nk] = (column_kind){"base point (window search)", *m, 0}, nk++;
  k[nk] = (column_kind){"X.kv +0.1 %, window search", *m, 0}, k[nk].m.axis[SIM_X].kv *= 1.001, nk++;
  k[nk] = (column_kind){"X.kv +0.1 %, near", *m, 1}, k[nk].m.axis[SIM_X].kv *= 1.001, nk++;
  k[nk] = (column_kind){"set-up offset x +1 um, window", *m, 0}, k[nk].m.kin.wp_origin.x += 1e-6, nk++;
  k[nk] = (column_kind){"set-up offset x +1 um, near", *m, 1}, k[nk].m.kin.wp_origin.x += 1e-6, nk++;
  k[nk] = (column_kind){"A.jerk +2 % (plans), near", *m, 1}, k[nk].m.axis[SIM_A].jmax *= 1.02, nk++;
  sim_prepared *p = NULL;
  int rc = sim_prepared_create(m, &o, &p, err);
  double *c = malloc(sizeof(double) * (size_t)runs);
  if (!rc && !c) rc = DYN_ENOMEM;
  sim_result r;
  if (!rc && !(rc = sim_run_prepared(p, m, &r, err))) sim_result_free(&r);
  for (int j = 0; j < nk && !rc; j++) {
    for (int i = 0; i < runs && !rc; i++) {
      double c0 = cpu_s();
      rc = k[j].near ? sim_run_prepared_near(p, &k[j].m, &r, err) : sim_run_prepared(p, &k[j].m, &r, err);
      c[i] = cpu_s() - c0;
      if (!rc) sim_result_free(&r);
    }
    if (rc) break;
    double first = c[0];
    qsort(c, (size_t)runs, sizeof *c, cmp_double);
    printf("%-32s threads 1  cpu first %8.2f ms  median %8.2f ms\n", k[j].what, first * 1e3, median(c, runs) * 1e3);
  }
  free(c);
  sim_prepared_free(&p);
  return rc;
}

/* Wall time (the figure), CPU time of all threads (robust against a loaded
 * machine for 1 thread), axis-steps per wall second, peak memory so far. */
/* The first sim_run of this process, one thread: CPU time and the page
 * faults it takes (fresh memory and code pages). */
static int bench_first(const sim_machine *m, dyn_err *err) {
  struct rusage r0, r1;
  sim_result r;
  omp_set_num_threads(1);
  getrusage(RUSAGE_SELF, &r0);
  double t0 = now_s(), c0 = cpu_s();
  int rc = sim_run(m, NULL, &r, err);
  double t = now_s() - t0, c = cpu_s() - c0;
  getrusage(RUSAGE_SELF, &r1);
  if (rc) return rc;
  sim_result_free(&r);
  printf("%-32s threads 1  wall %9.2f ms  cpu %9.2f ms  %ld page faults  peak %6.1f MiB\n",
         "sim_run, first in the process", t * 1e3, c * 1e3, r1.ru_minflt - r0.ru_minflt, peak_mib());
  return DYN_OK;
}

static void line(const char *what, int threads, double t, double cpu, long steps) {
  printf("%-32s threads %d  wall %9.2f ms  cpu %9.2f ms  %8.3g axis-steps/s  peak %6.1f MiB\n", what, threads,
         t * 1e3, cpu * 1e3, steps / t, peak_mib());
}

int main(int argc, char **argv) {
  int runs = 11, cv = 1, servo_only = 0, sens_runs = 3, stages_only = 0, first_only = 0, keep_memory = 1;
  int columns_only = 0;
  const char *case_name = "default.yaml";
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "-n") && i + 1 < argc)
      runs = atoi(argv[++i]);
    else if (!strcmp(argv[i], "-c") && i + 1 < argc)
      case_name = argv[++i];
    else if (!strcmp(argv[i], "-nocv"))
      cv = 0;
    else if (!strcmp(argv[i], "-v"))
      verbose = 1;
    else if (!strcmp(argv[i], "-servo"))
      servo_only = 1;
    else if (!strcmp(argv[i], "-substeps"))
      substeps = 1;
    else if (!strcmp(argv[i], "-sens") && i + 1 < argc)
      sens_runs = atoi(argv[++i]);
    else if (!strcmp(argv[i], "-stages"))
      stages_only = 1;
    else if (!strcmp(argv[i], "-first"))
      first_only = 1;
    else if (!strcmp(argv[i], "-columns"))
      columns_only = 1;
    else if (!strcmp(argv[i], "-default-malloc"))
      keep_memory = 0;
    else {
      fprintf(stderr, "usage: bench_sim [-n RUNS] [-c EMBEDDED_CASE] [-nocv] [-v] [-servo] [-substeps] [-sens RUNS] [-stages] [-first] [-columns] [-default-malloc]\n");
      return 2;
    }
  }
  if (runs < 1) runs = 1;
  if (keep_memory) dyn_keep_freed_memory(); /* as the dynacc program does */
  sim_machine m;
  dyn_err err;
  dyn_err_clear(&err);
  int rc = io_case_load_embedded(case_name, &m, &err);
  if (rc) return die("loading the case", rc, &err);
  if (first_only) {
    rc = bench_first(&m, &err);
    return rc ? die("sim_run", rc, &err) : 0;
  }
  if (columns_only) {
    rc = bench_columns(&m, runs, &err);
    return rc ? die("columns", rc, &err) : 0;
  }
  if (stages_only) {
    rc = bench_stages(&m, runs, &err);
    return rc ? die("stages", rc, &err) : 0;
  }
  bench_cmds bc;
  rc = plan_commands(&m, &bc, &err);
  if (rc) return die("planning", rc, &err);
  long nfine = 0;
  for (int p = 0; p < bc.npass; p++) nfine += (long)(bc.cmd[p].n - 1) * (long)(bc.cmd[p].dt / m.ctl.posctrl_cycle + 0.5);
  printf("case %s: %d passes, %.2f s of motion, posctrl %.3g ms, speedctrl %.4g us, %d runs per median\n",
         case_name, bc.npass, nfine * m.ctl.posctrl_cycle, m.ctl.posctrl_cycle * 1e3, m.ctl.speedctrl_cycle * 1e6,
         runs);
  sim_traj act1[SIM_MAX_SURF], act2[SIM_MAX_SURF], actcv[SIM_MAX_SURF];
  long steps = 0;
  if (verbose) {
    rc = servo_all(&m, &bc, SIM_SERVO_FAST, 1, act1, &steps, &err);
    if (rc) return die("servo (fast)", rc, &err);
    free_outputs(act1, bc.npass);
    verbose = 0;
  }
  for (int threads = 1; threads <= 2; threads++) {
    double t_run, t_servo, c_run, c_servo;
    sim_traj *act = threads == 1 ? act1 : act2;
    rc = bench_servo(&m, &bc, threads, runs, act, &steps, &t_servo, &c_servo, &err);
    if (rc) return die("servo (fast)", rc, &err);
    if (servo_only) {
      line(substeps ? "servo, fast, sub-steps only" : "servo, fast integrator", threads, t_servo, c_servo, steps);
      free_outputs(act, bc.npass);
      continue;
    }
    rc = bench_run(&m, threads, runs, &t_run, &c_run, &err);
    if (rc) return die("sim_run", rc, &err);
    line("sim_run (full S piece)", threads, t_run, c_run, steps);
    double t_prep = 0, c_prep = 0, c_make = 0;
    rc = bench_prepared(&m, threads, runs, &t_prep, &c_prep, &c_make, &err);
    if (rc) return die("sim_run_prepared", rc, &err);
    line("sim_run_prepared (X kv -10 %)", threads, t_prep, c_prep, steps);
    printf("%-32s threads %d  cpu %9.2f ms\n", "sim_prepared_create", threads, c_make * 1e3);
    if (sens_runs > 0) {
      double t_sens = 0, c_sens = 0;
      rc = bench_sens(&m, threads, sens_runs, &t_sens, &c_sens, &err);
      if (rc) return die("sim_sensitivity", rc, &err);
      printf("%-32s threads %d  wall %9.2f ms  cpu %9.2f ms  (median of %d)\n", "sensitivity table (26 runs)",
             threads, t_sens * 1e3, c_sens * 1e3, sens_runs);
    }
    line(substeps ? "servo, fast, sub-steps only" : "servo, fast integrator", threads, t_servo, c_servo, steps);
  }
  if (servo_only) return 0;
  printf("fast 1 vs 2 threads: %s\n", bit_identical(act1, act2, bc.npass) ? "bit-identical" : "DIFFERENT");
  if (cv) {
    double t0 = now_s(), c0 = cpu_s();
    rc = servo_all(&m, &bc, SIM_SERVO_CVODES, 1, actcv, &steps, &err);
    double t_cv = now_s() - t0, c_cv = cpu_s() - c0;
    if (rc) return die("servo (CVODES)", rc, &err);
    line("servo, CVODES (1 run)", 1, t_cv, c_cv, steps);
    printf("fast vs CVODES: max |difference| of the actual positions %.3g (m or rad)\n",
           max_diff(act1, actcv, bc.npass));
    free_outputs(actcv, bc.npass);
  }
  free_outputs(act1, bc.npass);
  free_outputs(act2, bc.npass);
  for (int p = 0; p < bc.npass; p++) sim_traj_free(&bc.cmd[p]);
  return 0;
}
