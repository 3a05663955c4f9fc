/* A part program's G1 blocks as the passes of a piece's tool path, for the
 * simulation (dynacc/io/mpf.h; docs/part-program.md, "Simulating a program"). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/io/mpf.h"
#include "dynacc/sim/geometry/toolpath.h"

#define DEG (180.0 / M_PI)
#define MM_MIN 60e3 /* m/s -> mm/min */

/* A run of consecutive G1 blocks: the program's blocks j0 .. j1. */
typedef struct run {
  int j0, j1;
} run;

typedef struct builder {
  const io_mpf_program *g;
  const char *name;
  const sim_machine *m;
  const sim_toolpath *tp;
  io_mpf_passes *out;
  dyn_err *err;
  int notice_g642_ctol, notice_g642_otol, notice_g94;
  int soft_line, ffw_line; /* line of the first cutting block (its SOFT / FFW mode), 0 before */
  double len, time;        /* m, s: the cut so far */
} builder;

/* "N1230", or "G1" for a block without a number. */
static const char *block_word(const io_mpf_block *b, char *buf, size_t n) {
  if (b->n >= 0) snprintf(buf, n, "N%ld", b->n);
  else snprintf(buf, n, "%s", b->motion == IO_MPF_RAPID ? "G0" : "G1");
  return buf;
}

static int fail_at(builder *w, const io_mpf_block *b, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int fail_at(builder *w, const io_mpf_block *b, const char *fmt, ...) {
  char msg[700], word[32];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return dyn_err_set(w->err, DYN_EINVAL, "%s:%d: %s: %s", w->name, b->line, block_word(b, word, sizeof word), msg);
}

static void add_notice(io_mpf_passes *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void add_notice(io_mpf_passes *p, const char *fmt, ...) {
  if (p->nnotice >= IO_MPF_MAX_NOTICES) return;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(p->notice[p->nnotice++], sizeof p->notice[0], fmt, ap);
  va_end(ap);
}

static int tip_of(const sim_path *path, double u, sim_vec3 *x, dyn_err *err) {
  sim_cl cl;
  int rc = path->eval(path->ctx, u, &cl);
  if (rc) return dyn_err_set(err, rc, "part program: cannot evaluate the tool path at u = %.9g", u);
  *x = cl.tip;
  return DYN_OK;
}

/* The program's blocks j0 .. j1 as sim blocks (pose, no u yet). */
static int to_blocks(const io_mpf_program *g, int j0, int j1, const sim_blocks_opts *o, sim_blocks *b,
                     dyn_err *err) {
  memset(b, 0, sizeof *b);
  b->n = j1 - j0 + 1;
  b->b = calloc((size_t)b->n, sizeof *b->b);
  if (!b->b) return b->n = 0, dyn_err_set(err, DYN_ENOMEM, "part program: out of memory");
  b->opts = *o;
  for (int i = 0; i < b->n; i++) {
    b->b[i].cl = g->b[j0 + i].cl;
    memcpy(b->b[i].q, g->b[j0 + i].q, sizeof b->b[i].q);
  }
  return DYN_OK;
}

/* The distance of every block end of run r from pass `path` (d[i], m),
 * located forward along the pass (sim_blocks_locate). */
static int run_dist(builder *w, run r, const sim_path *path, const sim_blocks_opts *o, double *d) {
  sim_blocks b;
  int rc = to_blocks(w->g, r.j0, r.j1, o, &b, w->err);
  if (!rc) rc = sim_blocks_locate(path, &b, w->out->allowed, NULL, NULL, w->err);
  for (int i = 0; !rc && i < b.n; i++) {
    sim_vec3 x = b.b[i].cl.tip;
    rc = tip_of(path, b.b[i].u, &x, w->err);
    if (!rc) d[i] = sim_v3_norm(sim_v3_sub(x, b.b[i].cl.tip));
  }
  sim_blocks_free(&b);
  return rc;
}

/* The mode of a cutting block against the cut's so far. */
static int check_modes(builder *w, const io_mpf_block *b) {
  io_mpf_passes *p = w->out;
  if (!w->soft_line) {
    w->soft_line = w->ffw_line = b->line;
    p->soft = b->soft, p->ffw = b->ffw, p->mode_line = b->line;
    return DYN_OK;
  }
  if (b->soft != p->soft)
    return fail_at(w, b, "%s: the cut changes from %s (line %d) to %s: the simulation takes one of SOFT and BRISK "
                   "for the whole cut", b->soft ? "SOFT" : "BRISK", p->soft ? "SOFT" : "BRISK", w->soft_line,
                   b->soft ? "SOFT" : "BRISK");
  if (b->ffw != p->ffw)
    return fail_at(w, b, "%s: the cut changes from %s (line %d) to %s: the simulation takes one of FFWON and FFWOF "
                   "for the whole cut", b->ffw ? "FFWON" : "FFWOF", p->ffw ? "FFWON" : "FFWOF", w->ffw_line,
                   b->ffw ? "FFWON" : "FFWOF");
  return DYN_OK;
}

/* Feed and continuous-path mode of sim block k from the program's block b
 * (k >= 1: the block from b[k-1] ends there). */
static int block_fill(builder *w, const io_mpf_block *b, sim_block *s, const sim_block *prev) {
  const sim_machine *m = w->m;
  io_mpf_passes *p = w->out;
  if (b->cont == IO_MPF_G642) {
    s->ctol = b->ctol, s->otol = b->otol;
    if (!(s->ctol > 0)) {
      s->ctol = m->prog.chord_tol;
      if (!w->notice_g642_ctol++)
        add_notice(p, "%s:%d: G642: no CTOL programmed: the case's program.chord_tol_mm %.4g mm is taken",
                   w->name, b->line, m->prog.chord_tol * 1e3);
    }
    if (!(s->otol > 0)) {
      s->otol = m->prog.orient_tol;
      if (!w->notice_g642_otol++)
        add_notice(p, "%s:%d: G642: no OTOL programmed: the case's program.orient_tol_deg %.4g deg is taken",
                   w->name, b->line, m->prog.orient_tol * DEG);
    }
  } else {
    s->ctol = s->otol = 0; /* G64: kinks, no rounding */
  }
  if (!prev) return DYN_OK;
  double len = sim_v3_norm(sim_v3_sub(s->cl.tip, prev->cl.tip));
  if (!(len > 1e-9))
    return fail_at(w, b, "the tool tip moves %.3g mm: a block that only turns the tool is not planned (allowed at "
                   "least 1e-6 mm of tool-tip chord)", len * 1e3);
  int rc = check_modes(w, b);
  if (rc) return rc;
  if (b->inverse_time) {
    s->feed = len * b->feed; /* G93: F = 1 / block time */
  } else {
    s->feed = b->feed;       /* G94: at the tool tip (under TRAORI the path is the tool tip's) */
    if (!b->traori && !w->notice_g94++)
      add_notice(p, "%s:%d: G94: the feed of a machine-axis block is taken as the tool tip's speed (the post "
                 "programs G93 there; a control may refer a G94 feed to the linear axes' path)", w->name, b->line);
  }
  w->len += len;
  w->time += len / s->feed;
  p->feed_min = p->nblocks ? fmin(p->feed_min, s->feed) : s->feed;
  p->feed_max = p->nblocks ? fmax(p->feed_max, s->feed) : s->feed;
  p->nblocks++;
  return DYN_OK;
}

/* Run r as pass k of the piece: the cut from its first block end on the
 * pass to its last, every one between on it, located. */
static int build_pass(builder *w, run r, int k, const double *d, const sim_blocks_opts *o) {
  const io_mpf_program *g = w->g;
  io_mpf_passes *p = w->out;
  const sim_path *path = &w->tp->pass[k];
  int n = r.j1 - r.j0 + 1, f = -1, l = -1;
  for (int i = 0; i < n; i++)
    if (d[i] <= p->allowed) l = i, f = f < 0 ? i : f;
  for (int i = f + 1; i < l; i++)
    if (d[i] > p->allowed)
      return fail_at(w, &g->b[r.j0 + i], "the tool tip is %.4f mm from the piece's pass %d (allowed %g mm): this "
                     "program does not cut this piece", d[i] * 1e3, k + 1, p->allowed * 1e3);
  if (l <= f)
    return fail_at(w, &g->b[r.j0 + f], "the program's pass %d has one block end on the piece's pass %d and no "
                   "block along it", k + 1, k + 1);
  /* one interpolation for the pass, its blocks' (the first end is where the cut starts) */
  const io_mpf_block *b1 = &g->b[r.j0 + f + 1];
  for (int i = f + 2; i <= l; i++) {
    const io_mpf_block *bi = &g->b[r.j0 + i];
    if (bi->traori != b1->traori)
      return fail_at(w, bi, "%s: the cut of pass %d changes from %s (line %d) to %s: the simulation interpolates a "
                     "pass one way, TRAORI or machine axes", b1->traori ? "TRAFOOF" : "TRAORI", k + 1,
                     b1->traori ? "TRAORI" : "machine axes", b1->line, b1->traori ? "machine axes" : "TRAORI");
    if (bi->traori && bi->oriaxes != b1->oriaxes)
      return fail_at(w, bi, "%s: the cut of pass %d changes from %s (line %d) to %s: the simulation interpolates the "
                     "orientation of a pass one way", bi->oriaxes ? "ORIAXES" : "ORIVECT", k + 1,
                     b1->oriaxes ? "ORIAXES" : "ORIVECT", b1->line, bi->oriaxes ? "ORIAXES" : "ORIVECT");
  }
  sim_blocks *b = &p->pass[k];
  int bad, rc = to_blocks(g, r.j0 + f, r.j0 + l, o, b, w->err);
  double dist;
  if (!rc) b->opts.interp = !b1->traori ? SIM_BLOCKS_AXES : b1->oriaxes ? SIM_BLOCKS_TRAORI_AXES : SIM_BLOCKS_TRAORI;
  if (!rc) rc = sim_blocks_locate(path, b, p->allowed, &bad, &dist, w->err);
  if (rc) return rc;
  if (bad >= 0) /* cannot happen: every end was found on the pass above */
    return fail_at(w, &g->b[r.j0 + f + bad], "the tool tip is %.4f mm from the piece's pass %d (allowed %g mm): "
                   "this program does not cut this piece", dist * 1e3, k + 1, p->allowed * 1e3);
  p->max_dist = fmax(p->max_dist, dist);
  p->line0[k] = g->b[r.j0 + f].line;
  p->line1[k] = g->b[r.j0 + l].line;
  /* the cut must run over the whole pass, in the path's direction */
  sim_vec3 s0 = {0, 0, 0}, s1 = s0, e0 = s0, e1 = s0;
  if ((rc = tip_of(path, path->u0, &s0, w->err)) || (rc = tip_of(path, b->b[0].u, &s1, w->err)) ||
      (rc = tip_of(path, path->u1, &e1, w->err)) || (rc = tip_of(path, b->b[b->n - 1].u, &e0, w->err)))
    return rc;
  double ds = sim_v3_norm(sim_v3_sub(s1, s0)), de = sim_v3_norm(sim_v3_sub(e1, e0));
  if (ds > p->allowed)
    return fail_at(w, &g->b[r.j0 + f], "the program's pass %d starts %.4f mm from the start of the piece's pass %d "
                   "(allowed %g mm): the program does not cut the whole pass in the tool path's direction", k + 1,
                   ds * 1e3, k + 1, p->allowed * 1e3);
  if (de > p->allowed)
    return fail_at(w, &g->b[r.j0 + l], "the program's pass %d ends %.4f mm from the end of the piece's pass %d "
                   "(allowed %g mm): the program does not cut the whole pass in the tool path's direction", k + 1,
                   de * 1e3, k + 1, p->allowed * 1e3);
  for (int i = 0; !rc && i < b->n; i++) rc = block_fill(w, &g->b[r.j0 + f + i], &b->b[i], i ? &b->b[i - 1] : NULL);
  return rc;
}

/* The runs of consecutive G1 blocks. */
static int find_runs(const io_mpf_program *g, run *runs, int max, int *nrun) {
  int n = 0;
  for (int j = 0; j < g->n;) {
    if (g->b[j].motion != IO_MPF_LINEAR) {
      j++;
      continue;
    }
    int j1 = j;
    while (j1 + 1 < g->n && g->b[j1 + 1].motion == IO_MPF_LINEAR) j1++;
    if (n == max) return *nrun = n, j; /* one more than allowed: where it starts */
    runs[n++] = (run){j, j1};
    j = j1 + 1;
  }
  *nrun = n;
  return -1;
}

int io_mpf_passes_build(const io_mpf_program *g, const char *name, const sim_machine *m,
                        const struct sim_toolpath *tp, io_mpf_passes *out, dyn_err *err) {
  memset(out, 0, sizeof *out);
  if (!g || !m || !tp || tp->npass < 1 || tp->npass > SIM_MAX_SURF)
    return dyn_err_set(err, DYN_EINVAL, "part program: no program or no tool path");
  builder w = {.g = g, .name = name ? name : "<program>", .m = m, .tp = tp, .out = out, .err = err};
  out->npass = tp->npass;
  out->allowed = IO_MPF_ON_PATH * m->prog.chord_tol;
  out->soft = !m->prog.brisk;
  snprintf(out->name, sizeof out->name, "%s", w.name);
  run runs[SIM_MAX_SURF];
  int nrun, extra = find_runs(g, runs, tp->npass, &nrun);
  sim_blocks_opts o;
  sim_blocks_opts_init(&o);
  o.tol = m->prog.chord_tol, o.otol = m->prog.orient_tol, o.max_len = m->prog.max_block;
  int rc = DYN_OK;
  /* the passes the program has, each on its pass of the piece; then their number */
  for (int r = 0; !rc && r < nrun; r++) {
    int n = runs[r].j1 - runs[r].j0 + 1;
    double *d = malloc((size_t)n * tp->npass * sizeof *d);
    if (!d) return dyn_err_set(err, DYN_ENOMEM, "part program: out of memory");
    /* the pass of the piece its block ends lie on: the one with the most of them */
    int best = -1, nbest = 0, first = 0;
    for (int k = 0; !rc && k < tp->npass; k++) {
      rc = run_dist(&w, runs[r], &tp->pass[k], &o, d + (size_t)k * n);
      int cnt = 0, f = -1;
      for (int i = 0; !rc && i < n; i++)
        if (d[(size_t)k * n + i] <= out->allowed) cnt++, f = f < 0 ? i : f;
      if (!rc && (cnt > nbest || (cnt == nbest && cnt > 0 && k == r))) best = k, nbest = cnt, first = f;
    }
    if (!rc && best < 0) { /* on no pass: the nearest end to the pass it should cut */
      const double *dr = d + (size_t)r * n;
      int near = 0;
      for (int i = 1; i < n; i++)
        if (dr[i] < dr[near]) near = i;
      rc = fail_at(&w, &g->b[runs[r].j0 + near], "the tool tip is %.4f mm from the piece's pass %d (allowed %g mm): "
                   "this program does not cut this piece", dr[near] * 1e3, r + 1, out->allowed * 1e3);
    } else if (!rc && best != r) {
      rc = fail_at(&w, &g->b[runs[r].j0 + first], "the program's pass %d cuts the piece's pass %d: the passes must be "
                   "in the piece's order (its pass %d here)", r + 1, best + 1, r + 1);
    }
    if (!rc) rc = build_pass(&w, runs[r], r, d + (size_t)r * n, &o);
    free(d);
  }
  if (!rc && extra >= 0)
    rc = fail_at(&w, &g->b[extra], "the program's pass %d: the piece has %d pass%s: this program does not cut "
                 "this piece", tp->npass + 1, tp->npass, tp->npass == 1 ? "" : "es");
  if (!rc && nrun < tp->npass)
    rc = dyn_err_set(err, DYN_EINVAL, "%s: the program has %d pass%s (runs of G1 blocks after a G0), the piece "
                     "%d: this program does not cut the whole piece", w.name, nrun, nrun == 1 ? "" : "es",
                     tp->npass);
  if (!rc) out->feed = w.len / w.time;
  if (!rc) out->interp = out->pass[0].opts.interp;
  for (int k = 1; !rc && k < out->npass; k++)
    if (out->pass[k].opts.interp != out->pass[0].opts.interp) out->interp = -1;
  return rc;
}

void io_mpf_passes_apply(io_mpf_passes *p, sim_machine *m) {
  const char *file = p->name;
  int line = p->mode_line;
  if (m->prog.brisk != !p->soft) {
    add_notice(p, "%s:%d: %s: the program cuts with %s: the case's program.smoothing %s is replaced", file, line,
               p->soft ? "SOFT" : "BRISK", p->soft ? "SOFT" : "BRISK", m->prog.brisk ? "brisk" : "soft");
    m->prog.brisk = !p->soft;
  }
  int traori = p->interp != SIM_BLOCKS_AXES;
  if (p->interp >= 0 && m->prog.traori != traori) {
    add_notice(p, "%s: %s: the program cuts %s: the case's program.interpolation %s is replaced", file,
               traori ? "TRAORI" : "TRAFOOF", traori ? "under TRAORI" : "with machine axes",
               m->prog.traori ? "traori" : "axes");
    m->prog.traori = traori;
  }
  int any = 0;
  char had[200] = "";
  size_t len = 0;
  for (int a = 0; a < SIM_NAXES; a++)
    if (m->axis[a].ffw > 0) {
      any = 1;
      if (len < sizeof had)
        len += (size_t)snprintf(had + len, sizeof had - len, "%s%s.ffw %g", len ? ", " : "", sim_axis_names[a],
                                m->axis[a].ffw);
    }
  if (!p->ffw && any) {
    add_notice(p, "%s:%d: FFWOF: the program cuts without feedforward: every axis' ffw (MD32610) is set to 0 "
               "(the case has %s)", file, line, had);
    for (int a = 0; a < SIM_NAXES; a++) m->axis[a].ffw = 0;
  } else if (p->ffw && !any) {
    add_notice(p, "%s:%d: FFWON: every axis' ffw (MD32610) is 0 in the case: the feedforward it switches on has "
               "no weight", file, line);
  }
  if (p->feed_max > p->feed_min * 1.001)
    add_notice(p, "%s: F: the blocks' feeds range from %.1f to %.1f mm/min at the tool tip", file,
               p->feed_min * MM_MIN, p->feed_max * MM_MIN);
  if (p->feed > 0 && fabs(p->feed - m->proc.feed) > 1e-3 * m->proc.feed) {
    add_notice(p, "%s: F: the program's feed is %.1f mm/min at the tool tip (the cut's length over its programmed "
               "time): it replaces the case's process.feed_mm_min %.1f", file, p->feed * MM_MIN,
               m->proc.feed * MM_MIN);
    m->proc.feed = p->feed;
  }
}

void io_mpf_passes_free(io_mpf_passes *p) {
  if (!p) return;
  for (int k = 0; k < SIM_MAX_SURF; k++) sim_blocks_free(&p->pass[k]);
  memset(p, 0, sizeof *p);
}
