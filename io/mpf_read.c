/* Reading a SINUMERIK part program of the documented subset (dynacc/io/mpf.h). */
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/io/mpf.h"
#include "dynacc/sim/geometry/kin.h"
#include "dynacc/util/readfile.h"

#define DEG (M_PI / 180.0)
#define MAX_BLOCKS 10000000

typedef struct reader {
  const char *name;
  int line;
  const sim_machine *m;
  io_mpf_program *out;
  int cap, ncap;
  /* modal state */
  int incremental, inverse_time, motion, traori, oriaxes, soft, ffw, cont, ended, moved;
  double feed_g94;        /* m/s, 0 until programmed */
  double ctol, otol;
  double q[SIM_NAXES];    /* current machine axes */
  sim_cl cl;              /* current pose */
  dyn_err *err;
} reader;

/* One block's words, as read. */
typedef struct words {
  int has[SIM_NAXES], has_vec, has_f, motion;
  double ax[SIM_NAXES], vec[3], f;
  char word[64];          /* the block's first axis word, for messages */
} words;

static int fail(reader *r, int code, const char *word, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static int fail(reader *r, int code, const char *word, const char *fmt, ...) {
  char msg[600];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  char q[80];
  return dyn_err_set(r->err, code, "%s:%d: %s: %s", r->name, r->line, dyn_quote(word, (size_t)-1, q, sizeof q), msg);
}

static int notice(reader *r, const char *word, const char *what) {
  io_mpf_program *p = r->out;
  if (p->nnotice == r->ncap) {
    int nc = r->ncap ? 2 * r->ncap : 16;
    void *nn = realloc(p->notice, (size_t)nc * sizeof *p->notice);
    if (!nn) return dyn_err_set(r->err, DYN_ENOMEM, "%s: out of memory", r->name);
    p->notice = nn, r->ncap = nc;
  }
  snprintf(p->notice[p->nnotice++], sizeof p->notice[0], "%s:%d: %s: %s", r->name, r->line, word, what);
  return DYN_OK;
}

static int number(reader *r, const char *word, const char *text, double *v) {
  char *end;
  *v = strtod(text, &end);
  if (!*text || *end || !isfinite(*v)) return fail(r, DYN_EPARSE, word, "'%s' is not a number", text);
  return DYN_OK;
}

/* G codes of the subset. */
static int g_word(reader *r, words *w, const char *tok, double v) {
  if (!(v >= 0 && v <= 9999) || v != floor(v)) return fail(r, DYN_EPARSE, tok, "not a G code of the subset");
  int g = (int)v;
  switch (g) {
    case 0: w->motion = IO_MPF_RAPID; return DYN_OK;
    case 1: w->motion = IO_MPF_LINEAR; return DYN_OK;
    case 90: r->incremental = 0; return DYN_OK;
    case 91: r->incremental = 1; return DYN_OK;
    case 93: r->inverse_time = 1; return DYN_OK;
    case 94: r->inverse_time = 0; return DYN_OK;
    case 64: r->cont = IO_MPF_G64; return DYN_OK;
    case 642: r->cont = IO_MPF_G642; return DYN_OK;
    case 17: return notice(r, tok, "working plane XY (the subset's only plane)");
    case 71: return notice(r, tok, "metric (the subset's only unit)");
    case 40: return notice(r, tok, "no cutter radius compensation (the program gives the tool tip)");
    case 500: return notice(r, tok, "no settable work offset: the machine axes are the case's set-up");
    case 54: return notice(r, tok, "work offset: the case's workpiece set-up is taken");
    default:
      return fail(r, DYN_EPARSE, tok,
                  "not in the subset (allowed G0 G1 G90 G91 G93 G94 G64 G642; G17 G71 G40 G500 G54 with a notice)");
  }
}

static int keyword(reader *r, const char *tok) {
  if (!strcmp(tok, "SOFT")) return r->soft = 1, DYN_OK;
  if (!strcmp(tok, "BRISK")) return r->soft = 0, DYN_OK;
  if (!strcmp(tok, "FFWON")) return r->ffw = 1, DYN_OK;
  if (!strcmp(tok, "FFWOF")) return r->ffw = 0, DYN_OK;
  if (!strcmp(tok, "TRAORI")) return r->traori = 1, DYN_OK;
  if (!strcmp(tok, "TRAFOOF")) return r->traori = 0, DYN_OK;
  if (!strcmp(tok, "ORIVECT")) return r->oriaxes = 0, DYN_OK;
  if (!strcmp(tok, "ORIAXES")) return r->oriaxes = 1, DYN_OK;
  if (!strcmp(tok, "ORIWKS")) return DYN_OK;
  if (!strncmp(tok, "CYCLE832", 8))
    return fail(r, DYN_EPARSE, tok, "not modelled (program the tolerances with G642 and CTOL/OTOL instead)");
  return fail(r, DYN_EPARSE, tok, "not in the subset (docs/part-program.md, \"Reading a program\")");
}

static int axis_index(const char *name) {
  static const char *const n[SIM_NAXES] = {"X", "Y", "Z", "A", "B"};
  for (int a = 0; a < SIM_NAXES; a++)
    if (!strcmp(name, n[a])) return a;
  return -1;
}

/* One word "NAME", "NAMEnumber" or "NAME=number". */
static int word(reader *r, words *w, const char *tok) {
  char name[16];
  const char *val;
  const char *eq = strchr(tok, '=');
  size_t k = 0;
  if (!strncmp(tok, "CYCLE832", 8)) return keyword(r, tok);
  if (eq) {
    k = (size_t)(eq - tok);
    val = eq + 1;
  } else {
    while (isupper((unsigned char)tok[k])) k++;
    val = tok + k;
  }
  if (k == 0 || k >= sizeof name) return fail(r, DYN_EPARSE, tok, "not a word of the subset");
  memcpy(name, tok, k), name[k] = 0;
  if (!*val && !eq) return keyword(r, tok);
  double v;
  int rc = number(r, tok, val, &v), a = axis_index(name);
  if (rc) return rc;
  if (a >= 0) {
    w->has[a] = 1;
    w->ax[a] = a >= SIM_A ? v * DEG : v * 1e-3;
    if (!w->word[0]) snprintf(w->word, sizeof w->word, "%s", tok);
    return DYN_OK;
  }
  if (!strcmp(name, "A3") || !strcmp(name, "B3") || !strcmp(name, "C3"))
    return w->has_vec = 1, w->vec[name[0] - 'A'] = v, DYN_OK;
  if (!strcmp(name, "N")) return DYN_OK;
  if (!strcmp(name, "G")) return g_word(r, w, tok, v);
  if (!strcmp(name, "F")) {
    if (!(v > 0))
      return fail(r, DYN_ERANGE, tok, "the feed must be positive (allowed F > 0: mm/min with G94, 1/min with G93)");
    return w->has_f = 1, w->f = v, DYN_OK;
  }
  if (!strcmp(name, "CTOL")) return r->ctol = v * 1e-3, DYN_OK;
  if (!strcmp(name, "OTOL")) return r->otol = v * DEG, DYN_OK;
  if (!strcmp(name, "S")) return notice(r, tok, "spindle speed: not simulated");
  if (!strcmp(name, "T") || !strcmp(name, "D")) return notice(r, tok, "tool and offset: the case's tool is taken");
  if (!strcmp(name, "M")) {
    if (v == 30) return r->ended = 1, DYN_OK;
    if (v == 3 || v == 5) return notice(r, tok, "spindle on or off: not simulated");
    return fail(r, DYN_EPARSE, tok, "not in the subset (allowed M30; M3, M5 with a notice)");
  }
  return fail(r, DYN_EPARSE, tok, "not in the subset (docs/part-program.md, \"Reading a program\")");
}

/* The end pose of a block: machine axes, or tip and orientation under TRAORI. */
static int end_pose(reader *r, const words *w, io_mpf_block *b) {
  double q[SIM_NAXES];
  memcpy(q, r->q, sizeof q);
  if (!r->traori) {
    if (w->has_vec) return fail(r, DYN_EPARSE, "A3/B3/C3", "an orientation vector needs TRAORI");
    for (int a = 0; a < SIM_NAXES; a++)
      if (w->has[a]) q[a] = r->incremental ? q[a] + w->ax[a] : w->ax[a];
    memcpy(b->q, q, sizeof q);
    sim_fk(&r->m->kin, q, &b->cl.tip, &b->cl.axis);
    return DYN_OK;
  }
  if (w->has[SIM_A] || w->has[SIM_B])
    return fail(r, DYN_EPARSE, w->word, "under TRAORI the subset programs the orientation with A3 B3 C3");
  sim_cl cl = r->cl;
  double *t[3] = {&cl.tip.x, &cl.tip.y, &cl.tip.z};
  for (int a = SIM_X; a <= SIM_Z; a++)
    if (w->has[a]) *t[a] = r->incremental ? *t[a] + w->ax[a] : w->ax[a];
  if (w->has_vec) {
    sim_vec3 v = sim_v3(w->vec[0], w->vec[1], w->vec[2]);
    if (!(sim_v3_norm(v) > 1e-9))
      return fail(r, DYN_ERANGE, "A3/B3/C3", "the orientation vector is zero (allowed any non-zero vector)");
    cl.axis = sim_v3_unit(v);
  }
  dyn_err e;
  if (sim_ik(r->m, cl.tip, cl.axis, r->moved ? r->q : NULL, b->q, &e))
    return fail(r, DYN_ERANGE, "A3/B3/C3", "the machine cannot reach this pose (%s)", e.msg);
  b->cl = cl;
  return DYN_OK;
}

static int in_travel(reader *r, const words *w, const io_mpf_block *b) {
  for (int a = 0; a < SIM_NAXES; a++) {
    const sim_axis *ax = &r->m->axis[a];
    if (b->q[a] >= ax->travel_min && b->q[a] <= ax->travel_max) continue;
    double s = a >= SIM_A ? 1 / DEG : 1e3;
    return fail(r, DYN_ERANGE, w->word[0] ? w->word : sim_axis_names[a],
                "axis %s = %.4f %s is beyond its travel (allowed %.4f .. %.4f %s)", sim_axis_names[a], b->q[a] * s,
                a >= SIM_A ? "deg" : "mm", ax->travel_min * s, ax->travel_max * s, a >= SIM_A ? "deg" : "mm");
  }
  return DYN_OK;
}

static int feed_of(reader *r, const words *w, io_mpf_block *b) {
  b->inverse_time = r->inverse_time;
  if (b->motion == IO_MPF_RAPID) return b->feed = 0, DYN_OK;
  if (r->inverse_time) {
    if (!w->has_f) return fail(r, DYN_EPARSE, "G1", "G93 needs F in every block (1 / block time, 1/min)");
    return b->feed = w->f / 60, DYN_OK;
  }
  if (w->has_f) r->feed_g94 = w->f * 1e-3 / 60;
  if (!(r->feed_g94 > 0)) return fail(r, DYN_EPARSE, "G1", "no feed programmed yet (program F in mm/min)");
  return b->feed = r->feed_g94, DYN_OK;
}

static int append(reader *r, const io_mpf_block *b) {
  io_mpf_program *p = r->out;
  if (p->n == r->cap) {
    if (r->cap >= MAX_BLOCKS) return dyn_err_set(r->err, DYN_ERANGE, "%s: more than %d blocks", r->name, MAX_BLOCKS);
    int nc = r->cap ? 2 * r->cap : 1024;
    io_mpf_block *nb = realloc(p->b, (size_t)nc * sizeof *nb);
    if (!nb) return dyn_err_set(r->err, DYN_ENOMEM, "%s: out of memory", r->name);
    p->b = nb, r->cap = nc;
  }
  p->b[p->n++] = *b;
  return DYN_OK;
}

/* One line: its words, then the motion it programs (if any). */
static int block(reader *r, char *text) {
  char *c = strchr(text, ';');
  if (c) *c = 0;
  words w;
  memset(&w, 0, sizeof w);
  w.motion = -1;
  long n = -1;
  int rc = DYN_OK, any_axis = 0;
  char *save = NULL;
  for (char *tok = strtok_r(text, " \t\r", &save); !rc && tok; tok = strtok_r(NULL, " \t\r", &save)) {
    if (r->ended) return fail(r, DYN_EPARSE, tok, "after M30 (the program has ended)");
    if (tok[0] == 'N' && isdigit((unsigned char)tok[1])) n = strtol(tok + 1, NULL, 10);
    rc = word(r, &w, tok);
  }
  if (rc) return rc;
  if (w.motion >= 0) r->motion = w.motion;
  for (int a = 0; a < SIM_NAXES; a++) any_axis |= w.has[a];
  if (!any_axis && !w.has_vec) return DYN_OK;
  if (r->motion < 0) return fail(r, DYN_EPARSE, w.word, "a motion without G0 or G1");
  io_mpf_block b = {.line = r->line, .n = n, .motion = r->motion, .traori = r->traori, .oriaxes = r->oriaxes,
                    .soft = r->soft, .ffw = r->ffw, .cont = r->cont, .ctol = r->ctol, .otol = r->otol};
  if ((rc = end_pose(r, &w, &b)) || (rc = in_travel(r, &w, &b)) || (rc = feed_of(r, &w, &b))) return rc;
  memcpy(r->q, b.q, sizeof r->q);
  r->cl = b.cl;
  r->moved = 1;
  return append(r, &b);
}

int io_mpf_read_text(const char *text, size_t len, const char *name, const sim_machine *m, io_mpf_program *out,
                     dyn_err *err) {
  memset(out, 0, sizeof *out);
  if (!text || !m) return dyn_err_set(err, DYN_EINVAL, "io_mpf_read_text: NULL argument");
  reader r = {.name = name ? name : "<program>", .m = m, .out = out, .motion = -1, .soft = 0, .cont = IO_MPF_G64,
              .err = err};
  sim_fk(&m->kin, r.q, &r.cl.tip, &r.cl.axis);
  int rc = DYN_OK;
  for (size_t i = 0; !rc && i < len;) {
    size_t j = i;
    while (j < len && text[j] != '\n') j++;
    r.line++;
    char buf[4096];
    if (j - i >= sizeof buf) return fail(&r, DYN_EPARSE, "line", "longer than %zu characters", sizeof buf - 1);
    memcpy(buf, text + i, j - i), buf[j - i] = 0;
    if (memchr(buf, 0, j - i)) return fail(&r, DYN_EPARSE, "line", "holds a NUL byte");
    rc = block(&r, buf);
    i = j + 1;
  }
  if (!rc && !r.ended) rc = dyn_err_set(err, DYN_EPARSE, "%s: no M30: the program does not end", r.name);
  if (!rc && out->n == 0) rc = dyn_err_set(err, DYN_EPARSE, "%s: no motion", r.name);
  return rc;
}

int io_mpf_read(const char *path, const sim_machine *m, io_mpf_program *out, dyn_err *err) {
  memset(out, 0, sizeof *out);
  char *text;
  size_t len;
  int rc = dyn_read_text_file(path, DYN_DATA_FILE_MAX, "part program", &text, &len, err);
  if (rc) return rc;
  rc = io_mpf_read_text(text, len, path, m, out, err);
  free(text);
  return rc;
}

void io_mpf_program_free(io_mpf_program *p) {
  if (!p) return;
  free(p->b);
  free(p->notice);
  memset(p, 0, sizeof *p);
}
