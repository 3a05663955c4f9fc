/* Simulating a part program (io/mpf_passes.c, sim_blocks_locate in
 * sim/planning/blocks.c; docs/part-program.md, "Simulating a program"):
 *   - locate() on a helix (closed form) and on the S piece's own blocks
 *     returns the right u, reports the first block off the curve and is not
 *     moved by it;
 *   - the program `post --format mpf` writes for the default case, read back
 *     and simulated, gives the default simulation's deviations within what
 *     its 4-decimal coordinates allow (and the builder's exact blocks,
 *     located, the same bits);
 *   - a program of another piece, a block off the path, passes out of order
 *     or missing, a pass mixing TRAORI and machine axes, mixed SOFT / BRISK are refused with FILE:LINE;
 *   - feeds (G93, G94), G642 / G64, SOFT / BRISK and FFWON / FFWOF become
 *     the blocks' feed, tolerances and the machine's modes, with notices. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/io/case.h"
#include "dynacc/io/mpf.h"
#include "dynacc/sim/planning/pass.h"
#include "dynacc/sim/geometry/toolpath.h"
#include "dynacc/sim/simulate.h"
#include "fixtures.h"
#include "testutil.h"

/* ---- sim_blocks_locate -------------------------------------------------- */

/* A helix of radius R and pitch c per radian: the point at u offset by d
 * along the outward radius has its nearest point of the helix at u (for d
 * small against R), at distance d. */
typedef struct helix {
  double r, c;
} helix;

static int helix_eval(const void *ctx, double u, sim_cl *cl) {
  const helix *h = ctx;
  cl->tip = sim_v3(h->r * cos(u), h->r * sin(u), h->c * u);
  cl->axis = sim_v3(0, 0, 1);
  return DYN_OK;
}

static void test_locate_helix(void **state) {
  (void)state;
  helix h = {0.05, 0.01};
  sim_path p = {helix_eval, &h, 0.0, 2 * M_PI, -1, 0};
  enum { N = 40 };
  sim_block blk[N];
  memset(blk, 0, sizeof blk);
  double want[N], off[N];
  for (int k = 0; k < N; k++) {
    want[k] = 2 * M_PI * k / (N - 1);
    off[k] = (k % 3) * 1e-6; /* 0, 1, 2 um off the curve */
    sim_cl cl;
    helix_eval(&h, want[k], &cl);
    blk[k].cl.tip = sim_v3_add(cl.tip, sim_v3(off[k] * cos(want[k]), off[k] * sin(want[k]), 0));
    blk[k].u = -1;
  }
  /* block 20 is 3 mm off (outward): reported, and the search goes on from block 19 */
  double u20 = want[20];
  blk[20].cl.tip = sim_v3(0.053 * cos(u20), 0.053 * sin(u20), h.c * u20);
  sim_blocks b = {N, blk, {0}};
  int bad;
  double dist;
  dyn_err err;
  assert_int_equal(sim_blocks_locate(&p, &b, 50e-6, &bad, &dist, &err), DYN_OK);
  assert_int_equal(bad, 20);
  assert_close(dist, 3e-3, 1e-12, 0, "distance of the block off the curve");
  double worst_u = 0;
  for (int k = 0; k < N; k++) {
    if (k == 20) continue;
    worst_u = fmax(worst_u, fabs(b.b[k].u - want[k]));
    if (k > 0 && k != 21) assert_true(b.b[k].u >= b.b[k - 1].u);
  }
  fprintf(stderr, "helix: u located within %.3g rad of the closed form; block 20 off by %.6f mm\n", worst_u,
          dist * 1e3);
  assert_true(worst_u < 1e-7);
  assert_close(b.b[20].u, u20, 1e-6, 0, "the off block's nearest point (outward radius)");
  /* all on the curve: bad -1, dist the largest (2 um) */
  blk[20].cl.tip = sim_v3(h.r * cos(u20), h.r * sin(u20), h.c * u20);
  assert_int_equal(sim_blocks_locate(&p, &b, 50e-6, &bad, &dist, &err), DYN_OK);
  assert_int_equal(bad, -1);
  assert_close(dist, 2e-6, 1e-12, 0, "largest distance");
  /* a closed curve: a circle, the first block at its start, the last at its end (the same point) */
  helix circ = {0.05, 0};
  sim_path pc = {helix_eval, &circ, 0.0, 2 * M_PI, -1, 0};
  for (int k = 0; k < N; k++) {
    sim_cl cl;
    helix_eval(&circ, want[k], &cl);
    blk[k].cl.tip = cl.tip;
  }
  assert_int_equal(sim_blocks_locate(&pc, &b, 50e-6, &bad, &dist, &err), DYN_OK);
  assert_int_equal(bad, -1);
  assert_true(b.b[0].u < 1e-6);
  assert_true(b.b[N - 1].u > 2 * M_PI - 1e-6);
  for (int k = 1; k < N; k++) assert_true(b.b[k].u >= b.b[k - 1].u);
  /* bad arguments */
  assert_int_equal(sim_blocks_locate(&p, &b, 0, &bad, &dist, &err), DYN_EINVAL);
}

/* The builder's blocks of the S piece lie on the path at their u: located
 * from their tips alone, the same u. */
static void test_locate_s_piece(void **state) {
  (void)state;
  sim_machine m;
  sim_piece pc;
  sim_toolpath tp;
  tu_piece_load(SIM_PIECE_S, &m, &pc, &tp);
  for (int k = 0; k < tp.npass; k++) {
    sim_blocks b, c;
    dyn_err err;
    assert_int_equal(sim_blocks_build(&m, &tp.pass[k], NULL, &b, &err), DYN_OK);
    c = b;
    c.b = malloc((size_t)b.n * sizeof *c.b);
    assert_non_null(c.b);
    memcpy(c.b, b.b, (size_t)b.n * sizeof *c.b);
    for (int i = 0; i < c.n; i++) c.b[i].u = 0;
    int bad;
    double dist, du = 0, dx = 0;
    assert_int_equal(sim_blocks_locate(&tp.pass[k], &c, 50e-6, &bad, &dist, &err), DYN_OK);
    assert_int_equal(bad, -1);
    for (int i = 0; i < c.n; i++) {
      sim_cl cl;
      assert_int_equal(tp.pass[k].eval(tp.pass[k].ctx, c.b[i].u, &cl), DYN_OK);
      du = fmax(du, fabs(c.b[i].u - b.b[i].u) / (tp.pass[k].u1 - tp.pass[k].u0));
      dx = fmax(dx, sim_v3_norm(sim_v3_sub(cl.tip, b.b[i].cl.tip)));
    }
    fprintf(stderr, "S piece pass %d: %d block ends located within %.3g of the u range, tip %.3g m; largest "
            "distance %.3g m\n", k + 1, c.n, du, dx, dist);
    assert_true(du < 1e-9);
    assert_true(dx < 1e-10);
    assert_true(dist < 1e-10);
    sim_blocks_free(&b);
    sim_blocks_free(&c);
  }
  tu_piece_free(&pc, &tp);
}

/* ---- programs ------------------------------------------------------------ */

/* The blocks the default simulation cuts (sim/planning/pass.c): within the
 * case's program tolerances. */
static void program_blocks(const sim_machine *m, const sim_toolpath *tp, sim_blocks *b) {
  dyn_err err;
  for (int k = 0; k < tp->npass; k++)
    if (sim_pass_blocks(m, &tp->pass[k], &b[k], &err)) fail_msg("blocks: %s", err.msg);
}

/* The program `post --format mpf` writes for piece kind of machine m, passes
 * in the order given (order NULL: the piece's), npass of them; traori: under
 * TRAORI. */
static char *post_text(const sim_machine *m, int kind, int traori, const int *order, int npass) {
  sim_piece pc;
  sim_toolpath tp;
  dyn_err err;
  if (sim_piece_build(m, kind, &pc, &err) || sim_toolpath_build(m, &pc, &tp, &err)) fail_msg("%s", err.msg);
  sim_blocks b[SIM_MAX_SURF], w[SIM_MAX_SURF];
  memset(b, 0, sizeof b);
  sim_blocks_opts bo;
  sim_blocks_opts_init(&bo);
  bo.interp = traori ? SIM_BLOCKS_TRAORI : SIM_BLOCKS_AXES;
  for (int k = 0; k < tp.npass; k++)
    if (sim_blocks_build(m, &tp.pass[k], &bo, &b[k], &err)) fail_msg("blocks: %s", err.msg);
  if (npass <= 0) npass = tp.npass;
  for (int k = 0; k < npass; k++) w[k] = b[order ? order[k] : k];
  char *text = NULL;
  size_t len = 0;
  FILE *f = open_memstream(&text, &len);
  assert_non_null(f);
  if (io_mpf_write(f, m, &pc, npass, w, NULL, &err)) fail_msg("write: %s", err.msg);
  fclose(f);
  for (int k = 0; k < tp.npass; k++) sim_blocks_free(&b[k]);
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
  return text;
}

/* text with every `from` replaced by `to` (malloc'd; text freed). */
static char *subst(char *text, const char *from, const char *to) {
  size_t nf = strlen(from), nt = strlen(to), n = 0;
  assert_true(nf > 0);
  for (const char *s = text; (s = strstr(s, from)); s += nf) n++;
  char *out = malloc(strlen(text) + n * (nt + 1) + 1), *o = out;
  assert_non_null(out);
  const char *s = text;
  for (const char *h; (h = strstr(s, from)); s = h + nf) {
    memcpy(o, s, (size_t)(h - s)), o += h - s;
    memcpy(o, to, nt), o += nt;
  }
  strcpy(o, s);
  free(text);
  return out;
}

/* The line that begins with `head` (e.g. "\nN500 ", the newline not
 * copied), copied into buf. */
static const char *line_of(const char *text, const char *head, char *buf, size_t n) {
  const char *s = strstr(text, head);
  assert_non_null(s);
  if (*s == '\n') s++;
  size_t k = strcspn(s, "\n");
  assert_true(k < n);
  memcpy(buf, s, k), buf[k] = 0;
  return buf;
}

/* Reads text as `name` for m and cuts it into the passes of piece kind. */
static int passes_of(const char *text, const char *name, const sim_machine *m, int kind, io_mpf_passes *out,
                     io_mpf_program *g, dyn_err *err) {
  sim_piece pc;
  sim_toolpath tp;
  memset(out, 0, sizeof *out);
  memset(g, 0, sizeof *g);
  int rc = io_mpf_read_text(text, strlen(text), name, m, g, err);
  if (rc) return rc;
  if (sim_piece_build(m, kind, &pc, err) || sim_toolpath_build(m, &pc, &tp, err)) fail_msg("%s", err->msg);
  rc = io_mpf_passes_build(g, name, m, &tp, out, err);
  sim_toolpath_free(&tp);
  sim_piece_free(&pc);
  return rc;
}

static sim_machine load_case(const char *name) {
  sim_machine m;
  dyn_err err;
  if (io_case_load(name, &m, &err)) fail_msg("%s: %s", name ? name : "default", err.msg);
  return m;
}

static void run(const sim_machine *m, const sim_blocks *program, int npass, sim_result *r) {
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.program = program;
  o.program_npass = npass;
  dyn_err err;
  if (sim_run(m, &o, r, &err)) fail_msg("simulation: %s", err.msg);
}

static double max_diff(int n, const double *a, const double *b, int *at) {
  double w = 0;
  for (int i = 0; i < n; i++)
    if (fabs(a[i] - b[i]) > w) w = fabs(a[i] - b[i]), *at = i;
  return w;
}

/* The program of the default case read back and simulated: the default
 * simulation's deviations, within what the written digits allow. */
static void test_program_matches_default(void **state) {
  (void)state;
  sim_machine m = load_case(NULL);
  sim_result ref, got, exact;
  run(&m, NULL, 0, &ref);

  /* the builder's exact blocks, located from their tips: the same bits (u
   * only positions the contour search) */
  sim_piece pc;
  sim_toolpath tp;
  dyn_err err;
  tu_piece_load(SIM_PIECE_S, &m, &pc, &tp);
  sim_blocks b[SIM_MAX_SURF];
  program_blocks(&m, &tp, b);
  for (int k = 0; k < tp.npass; k++) {
    for (int i = 0; i < b[k].n; i++) b[k].b[i].u = 0;
    int bad;
    assert_int_equal(sim_blocks_locate(&tp.pass[k], &b[k], 50e-6, &bad, NULL, &err), DYN_OK);
    assert_int_equal(bad, -1);
  }
  run(&m, b, tp.npass, &exact);
  int n = ref.piece.npts, at_d = 0, at_g = 0;
  double ed = max_diff(n, exact.dev, ref.dev, &at_d), eg = max_diff(n, exact.geom, ref.geom, &at_g);
  fprintf(stderr, "exact blocks, located: deviations within %.3g m, geom within %.3g m, cut time %.17g vs %.17g s\n",
          ed, eg, exact.cut_time, ref.cut_time);
  assert_true(ed < 1e-12 && eg < 1e-12);
  assert_true(exact.cut_time == ref.cut_time);

  /* the written program */
  char *text = post_text(&m, SIM_PIECE_S, 0, NULL, 0);
  io_mpf_passes p;
  io_mpf_program g;
  if (passes_of(text, "s.mpf", &m, SIM_PIECE_S, &p, &g, &err)) fail_msg("%s", err.msg);
  sim_machine mp = m;
  io_mpf_passes_apply(&p, &mp);
  for (int i = 0; i < p.nnotice; i++) fprintf(stderr, "notice: %s\n", p.notice[i]);
  assert_int_equal(p.nnotice, 0); /* SOFT, FFWOF, 800 mm/min: as the case */
  assert_int_equal(p.npass, 2);
  assert_int_equal(p.nblocks, b[0].n - 1 + b[1].n - 1);
  assert_int_equal(p.soft, 1);
  assert_int_equal(p.ffw, 0);
  assert_close(p.feed, m.proc.feed, 0, 1e-5, "the program's mean tool-tip feed");
  assert_true(p.max_dist < 0.2e-6);
  /* G93: F x the chord of the written numbers, F to 3 decimals (< 5e-6 relative): the tool-tip feed
   * within what the rounding of the block ends changes the chord (< 0.2 um) */
  double worst_f = 0, worst_fl = 0;
  for (int k = 0; k < 2; k++) {
    assert_int_equal(p.pass[k].n, b[k].n);
    for (int i = 1; i < p.pass[k].n; i++) {
      const sim_block *e = &p.pass[k].b[i];
      assert_close(e->ctol, m.prog.chord_tol, 0, 1e-9, "CTOL");
      assert_close(e->otol, m.prog.orient_tol, 0, 1e-3, "OTOL (3 decimals of deg)");
      double len = sim_v3_norm(sim_v3_sub(e->cl.tip, p.pass[k].b[i - 1].cl.tip)), rel = fabs(e->feed / m.proc.feed - 1);
      worst_f = fmax(worst_f, rel);
      worst_fl = fmax(worst_fl, rel * len);
      assert_true(rel < 5e-6 + 0.2e-6 / len);
    }
  }
  fprintf(stderr, "G93 feeds: the tool-tip feed within %.3g relative, %.3g um x chord\n", worst_f, worst_fl * 1e6);
  run(&mp, p.pass, p.npass, &got);
  double dd = max_diff(n, got.dev, ref.dev, &at_d), dg = max_diff(n, got.geom, ref.geom, &at_g);
  double dq = 0, dtip = 0;
  for (int k = 0; k < 2; k++)
    for (int i = 0; i < b[k].n; i++) {
      for (int a = SIM_X; a <= SIM_Z; a++) dq = fmax(dq, fabs(p.pass[k].b[i].q[a] - b[k].b[i].q[a]));
      dtip = fmax(dtip, sim_v3_norm(sim_v3_sub(p.pass[k].b[i].cl.tip, b[k].b[i].cl.tip)));
    }
  fprintf(stderr, "program read back: linear axes within %.3g um, tool tip within %.3g um of the exact blocks; "
          "deviations within %.4f um (point %d: %.4f vs %.4f), geom within %.4f um (point %d), cut time %.6f vs "
          "%.6f s\n", dq * 1e6, dtip * 1e6, dd * 1e6, at_d + 1, got.dev[at_d] * 1e6, ref.dev[at_d] * 1e6, dg * 1e6,
          at_g + 1, got.cut_time, ref.cut_time);
  /* the written digits move each block end by up to 0.05 um per linear axis and 0.5e-5 deg per rotary
   * axis (~0.03 um at the piece): the cut moves by about as much */
  assert_true(dd < 0.1e-6);
  assert_true(dg < 0.1e-6);
  assert_close(got.cut_time, ref.cut_time, 0, 1e-3, "cut time");
  sim_result_free(&ref);
  sim_result_free(&got);
  sim_result_free(&exact);
  io_mpf_passes_free(&p);
  io_mpf_program_free(&g);
  free(text);
  for (int k = 0; k < tp.npass; k++) sim_blocks_free(&b[k]);
  tu_piece_free(&pc, &tp);
}

static void expect_refused(const char *text, const char *name, const sim_machine *m, int kind, const char *msg) {
  io_mpf_passes p;
  io_mpf_program g;
  dyn_err err;
  int rc = passes_of(text, name, m, kind, &p, &g, &err);
  fprintf(stderr, "refused (%d): %s\n", rc, err.msg);
  assert_int_equal(rc, DYN_EINVAL);
  if (!strstr(err.msg, msg)) fail_msg("'%s' does not hold '%s'", err.msg, msg);
  io_mpf_passes_free(&p);
  io_mpf_program_free(&g);
}

/* A program of another piece: FILE:LINE, the distance, the pass. */
static void test_other_piece(void **state) {
  (void)state;
  sim_machine m = load_case(NULL);
  char *cone = post_text(&m, SIM_PIECE_CONE, 0, NULL, 0), *s = post_text(&m, SIM_PIECE_S, 0, NULL, 0);
  expect_refused(cone, "cone.mpf", &m, SIM_PIECE_S, "mm from the piece's pass 1 (allowed 0.05 mm): this program "
                 "does not cut this piece");
  expect_refused(cone, "cone.mpf", &m, SIM_PIECE_S, "cone.mpf:");
  expect_refused(s, "s.mpf", &m, SIM_PIECE_CONE, "mm from the piece's pass 1 (allowed 0.05 mm): this program does "
                 "not cut this piece");
  /* the cone's own program is fine */
  io_mpf_passes p;
  io_mpf_program g;
  dyn_err err;
  if (passes_of(cone, "cone.mpf", &m, SIM_PIECE_CONE, &p, &g, &err)) fail_msg("%s", err.msg);
  assert_int_equal(p.npass, 1);
  io_mpf_passes_free(&p);
  io_mpf_program_free(&g);
  free(cone);
  free(s);
}

/* A block moved 1 mm off the path in the middle of pass 1. */
static void test_block_off_path(void **state) {
  (void)state;
  sim_machine m = load_case(NULL);
  char *s = post_text(&m, SIM_PIECE_S, 0, NULL, 0), line[256], moved[300];
  line_of(s, "\nN500 G1 X", line, sizeof line);
  double x = strtod(strstr(line, " X") + 2, NULL);
  char xw[64], xn[64];
  snprintf(xw, sizeof xw, " X%.4f ", x);
  snprintf(xn, sizeof xn, " X%.4f ", x + 1.0);
  assert_non_null(strstr(line, xw));
  snprintf(moved, sizeof moved, "%s", line);
  char *t = subst(strdup(moved), xw, xn);
  s = subst(s, line, t);
  /* the line number of N500 */
  int ln = 1;
  for (const char *c = s; c < strstr(s, "\nN500 "); c++) ln += *c == '\n';
  char want[128];
  snprintf(want, sizeof want, "s.mpf:%d: N500: the tool tip is ", ln + 1);
  expect_refused(s, "s.mpf", &m, SIM_PIECE_S, want);
  expect_refused(s, "s.mpf", &m, SIM_PIECE_S, "mm from the piece's pass 1 (allowed 0.05 mm): this program does not "
                 "cut this piece");
  free(t);
  free(s);
}

/* Passes out of the piece's order; one pass missing. */
static void test_order_count(void **state) {
  (void)state;
  sim_machine m = load_case(NULL);
  int swap[2] = {1, 0}, one[1] = {0};
  char *sw = post_text(&m, SIM_PIECE_S, 0, swap, 2), *p1 = post_text(&m, SIM_PIECE_S, 0, one, 1);
  expect_refused(sw, "sw.mpf", &m, SIM_PIECE_S, "the program's pass 1 cuts the piece's pass 2: the passes must be in "
                 "the piece's order");
  expect_refused(p1, "p1.mpf", &m, SIM_PIECE_S, "p1.mpf: the program has 1 pass (runs of G1 blocks after a G0), the "
                 "piece 2");
  free(sw);
  free(p1);
}

/* The TRAORI program of the default case read back: its passes are planned
 * under TRAORI, and the cut is the one of the builder's exact TRAORI blocks
 * within what the written digits allow; a pass that changes between TRAORI
 * and machine axes is refused with FILE:LINE. */
static void test_traori_program(void **state) {
  (void)state;
  sim_machine m = load_case(NULL);
  sim_piece pc;
  sim_toolpath tp;
  dyn_err err;
  tu_piece_load(SIM_PIECE_S, &m, &pc, &tp);
  sim_blocks b[SIM_MAX_SURF];
  sim_machine mt = m;
  mt.prog.traori = 1; /* the builder's TRAORI blocks, as program.interpolation: traori cuts them */
  program_blocks(&mt, &tp, b);
  sim_result exact, got;
  run(&m, b, tp.npass, &exact);
  char *text = post_text(&m, SIM_PIECE_S, 1, NULL, 0);
  io_mpf_passes p;
  io_mpf_program g;
  if (passes_of(text, "tr.mpf", &m, SIM_PIECE_S, &p, &g, &err)) fail_msg("%s", err.msg);
  sim_machine mp = m;
  io_mpf_passes_apply(&p, &mp);
  assert_int_equal(p.npass, 2);
  for (int k = 0; k < 2; k++) assert_int_equal(p.pass[k].opts.interp, SIM_BLOCKS_TRAORI);
  run(&mp, p.pass, p.npass, &got);
  int n = exact.piece.npts, at_d = 0, at_g = 0;
  double dd = max_diff(n, got.dev, exact.dev, &at_d), dg = max_diff(n, got.geom, exact.geom, &at_g);
  fprintf(stderr, "TRAORI program read back: deviations within %.4f um, geom within %.4f um, cut time %.6f vs %.6f s\n",
          dd * 1e6, dg * 1e6, got.cut_time, exact.cut_time);
  assert_true(dd < 0.1e-6 && dg < 0.1e-6);
  assert_close(got.cut_time, exact.cut_time, 0, 1e-3, "cut time");
  /* block N500 of pass 1 written with machine axes between TRAFOOF and TRAORI */
  const io_mpf_block *e = NULL;
  for (int j = 0; j < g.n; j++)
    if (g.b[j].n == 500) e = &g.b[j];
  assert_non_null(e);
  char old[200], repl[400];
  line_of(text, "\nN500 ", old, sizeof old);
  snprintf(repl, sizeof repl, "N497 TRAFOOF\nN500 G1 X%.4f Y%.4f Z%.4f A%.5f B%.5f\nN503 TRAORI", e->q[SIM_X] * 1e3,
           e->q[SIM_Y] * 1e3, e->q[SIM_Z] * 1e3, e->q[SIM_A] * 180 / M_PI, e->q[SIM_B] * 180 / M_PI);
  char *mixed = subst(strdup(text), old, repl);
  expect_refused(mixed, "mx.mpf", &m, SIM_PIECE_S, "TRAFOOF: the cut of pass 1 changes from TRAORI (line");
  free(mixed);
  /* ORIAXES: the passes planned so; ORIVECT in the middle of a pass refused */
  char *oa = subst(strdup(text), "ORIWKS ORIVECT", "ORIWKS ORIAXES");
  io_mpf_passes pa;
  io_mpf_program ga;
  if (passes_of(oa, "oa.mpf", &m, SIM_PIECE_S, &pa, &ga, &err)) fail_msg("%s", err.msg);
  for (int k = 0; k < 2; k++) assert_int_equal(pa.pass[k].opts.interp, SIM_BLOCKS_TRAORI_AXES);
  io_mpf_passes_free(&pa);
  io_mpf_program_free(&ga);
  char *oam = subst(oa, "\nN500 ", "\nN497 ORIVECT\nN500 ");
  expect_refused(oam, "oam.mpf", &m, SIM_PIECE_S, "ORIVECT: the cut of pass 1 changes from ORIAXES (line");
  free(oam);
  sim_result_free(&exact);
  sim_result_free(&got);
  io_mpf_passes_free(&p);
  io_mpf_program_free(&g);
  free(text);
  for (int k = 0; k < tp.npass; k++) sim_blocks_free(&b[k]);
  tu_piece_free(&pc, &tp);
}

/* Modes and feeds: BRISK FFWON, mixed modes, G94, G64, FFWOF on a case with feedforward. */
static void test_modes_feeds(void **state) {
  (void)state;
  sim_machine m = load_case(NULL);
  io_mpf_passes p;
  io_mpf_program g;
  dyn_err err;
  char *s = post_text(&m, SIM_PIECE_S, 0, NULL, 0);

  char *bf = subst(strdup(s), "SOFT FFWOF", "BRISK FFWON");
  if (passes_of(bf, "bf.mpf", &m, SIM_PIECE_S, &p, &g, &err)) fail_msg("%s", err.msg);
  sim_machine mb = m;
  io_mpf_passes_apply(&p, &mb);
  for (int i = 0; i < p.nnotice; i++) fprintf(stderr, "notice: %s\n", p.notice[i]);
  assert_int_equal(p.soft, 0);
  assert_int_equal(p.ffw, 1);
  assert_int_equal(mb.prog.brisk, 1);
  assert_int_equal(p.nnotice, 2);
  assert_non_null(strstr(p.notice[0], "BRISK: the program cuts with BRISK: the case's program.smoothing soft is "
                                      "replaced"));
  assert_non_null(strstr(p.notice[1], "FFWON: every axis' ffw (MD32610) is 0 in the case"));
  io_mpf_passes_free(&p);
  io_mpf_program_free(&g);
  free(bf);

  /* BRISK in the middle of pass 1 */
  char line[256], mixed[300];
  line_of(s, "\nN500 G1 X", line, sizeof line);
  snprintf(mixed, sizeof mixed, "%s\nN501 BRISK", line);
  char *mx = subst(strdup(s), line, mixed);
  expect_refused(mx, "mx.mpf", &m, SIM_PIECE_S, "BRISK: the cut changes from SOFT (line 17) to BRISK");
  free(mx);

  /* G94 with the plunge's F800 modal: every block at the tool-tip feed, a notice; G64: no rounding */
  char *g94 = strdup(s);
  for (int k = 0; k < 2; k++) { /* each pass's "Nxx G93" line becomes G94 */
    const char *h = strstr(g94, " G93\n");
    assert_non_null(h);
    const char *b0 = h;
    while (b0 > g94 && b0[-1] != '\n') b0--;
    char old[64], neu[64];
    snprintf(old, sizeof old, "%.*s G93\n", (int)(h - b0), b0);
    snprintf(neu, sizeof neu, "%.*s G94\n", (int)(h - b0), b0);
    g94 = subst(g94, old, neu);
  }
  /* drop the F words of the cutting blocks (3 decimals; the approach and retract have 1) */
  for (char *c = g94; (c = strstr(c, " F"));) {
    char *e = c + 2;
    while (*e && *e != '\n') e++;
    const char *dot = memchr(c, '.', (size_t)(e - c));
    if (dot && e - dot == 4) memmove(c, e, strlen(e) + 1);
    else c = e;
  }
  g94 = subst(g94, "G642", "G64");
  if (passes_of(g94, "g94.mpf", &m, SIM_PIECE_S, &p, &g, &err)) fail_msg("%s", err.msg);
  for (int i = 0; i < p.nnotice; i++) fprintf(stderr, "notice: %s\n", p.notice[i]);
  assert_int_equal(p.nnotice, 1);
  assert_non_null(strstr(p.notice[0], "G94: the feed of a machine-axis block is taken as the tool tip's speed"));
  for (int k = 0; k < 2; k++)
    for (int i = 1; i < p.pass[k].n; i++) {
      assert_close(p.pass[k].b[i].feed, 800e-3 / 60, 1e-15, 0, "G94 F800: the tool-tip feed");
      assert_true(p.pass[k].b[i].ctol == 0 && p.pass[k].b[i].otol == 0);
    }
  io_mpf_passes_free(&p);
  io_mpf_program_free(&g);
  free(g94);

  /* FFWOF on the case with feedforward: every axis' ffw 0, a notice */
  sim_machine mf = load_case("default-ffw.yaml");
  if (passes_of(s, "s.mpf", &mf, SIM_PIECE_S, &p, &g, &err)) fail_msg("%s", err.msg);
  io_mpf_passes_apply(&p, &mf);
  for (int i = 0; i < p.nnotice; i++) fprintf(stderr, "notice: %s\n", p.notice[i]);
  assert_int_equal(p.nnotice, 1);
  assert_non_null(strstr(p.notice[0], "FFWOF: the program cuts without feedforward: every axis' ffw (MD32610) is "
                                      "set to 0"));
  for (int a = 0; a < SIM_NAXES; a++) assert_true(mf.axis[a].ffw == 0);
  io_mpf_passes_free(&p);
  io_mpf_program_free(&g);

  /* a program at 600 mm/min replaces the case's feed */
  sim_machine m6 = m;
  m6.proc.feed = 600e-3 / 60;
  char *f6 = post_text(&m6, SIM_PIECE_S, 0, NULL, 0);
  if (passes_of(f6, "f6.mpf", &m, SIM_PIECE_S, &p, &g, &err)) fail_msg("%s", err.msg);
  sim_machine mm = m;
  io_mpf_passes_apply(&p, &mm);
  for (int i = 0; i < p.nnotice; i++) fprintf(stderr, "notice: %s\n", p.notice[i]);
  assert_int_equal(p.nnotice, 1);
  assert_non_null(strstr(p.notice[0], "F: the program's feed is 600.0 mm/min at the tool tip"));
  assert_close(mm.proc.feed, 600e-3 / 60, 0, 1e-5, "the program's feed");
  io_mpf_passes_free(&p);
  io_mpf_program_free(&g);
  free(f6);
  free(s);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_locate_helix),
      cmocka_unit_test(test_locate_s_piece),
      cmocka_unit_test(test_program_matches_default),
      cmocka_unit_test(test_other_piece),
      cmocka_unit_test(test_block_off_path),
      cmocka_unit_test(test_order_count),
      cmocka_unit_test(test_traori_program),
      cmocka_unit_test(test_modes_feeds),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
