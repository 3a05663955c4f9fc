/* The forward-model pipeline (docs/model.md; the source's Fig. 8), and
 * prepared simulations that reuse the piece, tool path and plans. */
#include "dynacc/sim/simulate.h"

#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/sim/planning/feed.h"
#include "dynacc/sim/planning/fineipo.h"
#include "dynacc/sim/planning/pass.h"
#include "dynacc/sim/noise.h"
#include "dynacc/sim/process/cut_load.h"
#include "dynacc/sim/servo/servo.h"

void sim_run_opts_init(sim_run_opts *o) {
  memset(o, 0, sizeof *o);
  o->piece = SIM_PIECE_S;
  o->seed = 1;
}

void sim_result_free(sim_result *r) {
  if (!r) return;
  sim_piece_free(&r->piece);
  free(r->dev);
  free(r->geom);
  free(r->defl);
  for (int i = 0; i < SIM_MAX_SURF; i++) {
    sim_traj_free(&r->setpoint[i]);
    sim_traj_free(&r->actual[i]);
  }
  memset(r, 0, sizeof *r);
}

/* ---- the prepared object ----------------------------------------------------- */

/* The keys and checks of a prepared object are derived from the stage tags
 * of the parameter table (SIM_STAGE_*, machine.h): a field of the machine is
 * one (parameter, axis) of sim_param_table. */
typedef struct field_ref {
  const sim_param_desc *p;
  int axis;         /* per-axis parameters: the axis; else 0 */
  size_t off, size; /* in sim_machine; strings: the whole array, compared up to the terminator */
  int is_string;
} field_ref;

typedef struct field_list {
  int n;
  field_ref *f;
} field_list;

/* The fields a prepared object compares, once per object (a few hundred
 * table look-ups; the per-run checks then only compare bytes). */
enum {
  FL_GEOMETRY = 0, /* must equal the prepared machine's (else refused) */
  FL_PLAN,         /* the plan cache key: the plan is computed with the run machine's values */
  FL_RECUT,        /* contour-stage fields a run may change that the plan's geom was cut with */
  FL_MOTION,       /* with the plan, the key of a kept actual motion: every servo-stage field */
  FL_N
};

/* One plan: commands of every pass, the ideal-axes deviation, its errors. */
typedef struct plan {
  sim_machine key;      /* the machine it is planned for: the prepared one with the run's FL_PLAN fields */
  int ready;            /* 1 once filled (rc says how) */
  int rc;
  dyn_err err;
  int npass;
  sim_traj cmd[SIM_MAX_SURF];
  sim_traj load[SIM_MAX_SURF]; /* the cutting loads on the axes at the commands (sim_cut_pass_loads) */
  sim_toolpath tp;      /* circle: this plan's path (it depends on the limits); else unused */
  double *geom;         /* npts, the deviation with ideal axes */
  int *geom_gen;        /* npts, the sample of the setpoints generating each point in geom (-1: none) */
  double cut_time;
  omp_lock_t busy;      /* held by the thread that fills it */
  unsigned long id;     /* unique in its prepared object (a kept motion names its plan by it) */
  int refs;             /* runs using it now (guarded by the prepared object's lock) */
  unsigned long used;   /* the object's plan clock when last asked for */
} plan;

/* The actual motion of a run (opts.reuse_motion): the servo's output for
 * plan e and the run machine key's servo-stage fields (FL_MOTION). */
typedef struct motion {
  unsigned long plan_id; /* the plan's id */
  sim_machine key;
  int npass;
  sim_traj act[SIM_MAX_SURF];
  unsigned long used;   /* the prepared object's clock when last used (0: empty slot) */
} motion;

struct sim_prepared {
  sim_run_opts opts;
  sim_machine geo;      /* the machine it was prepared from (its geometry fields are the key), with
                           opts.post_kin's kinematics when given */
  int post_kin;         /* 1: opts.post_kin was given; run machines may have other kinematics */
  sim_piece piece;
  sim_toolpath tp;      /* S piece, cone (circle: per plan) */
  sim_blocks prog[SIM_MAX_SURF]; /* opts.program's blocks, copied (opts.program points here) */
  field_list fields[FL_N];
  omp_lock_t lock;      /* guards nplans and the plans[] slots */
  /* the G1 blocks of the passes (sim_pass_blocks), kept for re-plans with
   * other limits: built for the machine blk_key (its program tolerances and
   * travel are the key, blocks_key_equal); guarded by blk_lock */
  omp_lock_t blk_lock;
  int blk_ready, blk_rc;
  sim_machine blk_key;
  sim_blocks blk[SIM_MAX_SURF];
  int nplans;
  plan *plans[SIM_PREPARED_MAX_PLANS];
  unsigned long plan_clock, plan_ids;
  omp_lock_t mot_lock;  /* guards motions[] and clock */
  motion motions[SIM_PREPARED_MAX_MOTIONS];
  unsigned long clock;
  long motion_hits;
  long axis_reuses;     /* runs that took a kept motion for some axes and simulated the others */
};


/* Which list a (parameter, axis) belongs to, -1 for none:
 *   FL_GEOMETRY: tagged GEOMETRY, or POST_KIN without opts.post_kin (the
 *     planning's and the piece's kinematics are the prepared ones: a run
 *     must have the same); with post_kin a POST_KIN field is never checked.
 *   FL_PLAN: tagged PLAN, or PLAN_CIRCLE on a linear axis for the circle;
 *     not GEOMETRY (equal anyway) nor POST_KIN (the planning takes the
 *     prepared kinematics).
 *   FL_RECUT: tagged CONTOUR and in neither list (with post_kin: the
 *     kinematics; geom is cut again when the run's differ).
 * SERVO, EVAL, RECORD: in none (never cached). */
static int field_class(const sim_param_desc *d, int axis, int post_kin, int circle) {
  unsigned st = d->stages;
  int kin = (st & SIM_STAGE_POST_KIN) != 0;
  if (kin ? !post_kin : (st & SIM_STAGE_GEOMETRY) != 0) return FL_GEOMETRY;
  int plan = (st & SIM_STAGE_PLAN) || (circle && (st & SIM_STAGE_PLAN_CIRCLE) && !sim_axis_is_rotary(axis));
  if (plan && !kin && !(st & SIM_STAGE_GEOMETRY)) return FL_PLAN;
  if (st & SIM_STAGE_CONTOUR) return FL_RECUT;
  return -1;
}

static void add_field(field_list *l, const sim_param_desc *d, int a) {
  field_ref *f = &l->f[l->n++];
  f->p = d;
  f->axis = a;
  f->off = sim_param_offset(d, a);
  f->is_string = d->type == SIM_PT_STRING;
  f->size = f->is_string ? (size_t)d->max_lin + 1 : d->type == SIM_PT_REAL ? sizeof(double) : sizeof(int);
}

static int build_fields(sim_prepared *p, dyn_err *err) {
  size_t max = 0;
  for (const sim_param_desc *d = sim_param_table; d->name; d++) max += SIM_NAXES;
  for (int k = 0; k < FL_N; k++) {
    p->fields[k].f = malloc(max * sizeof *p->fields[k].f);
    if (!p->fields[k].f) return dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory");
  }
  int circle = p->piece.kind == SIM_PIECE_CIRCLE;
  for (const sim_param_desc *d = sim_param_table; d->name; d++) {
    int per_axis = sim_param_is_axis(d);
    for (int a = 0; a < (per_axis ? SIM_NAXES : 1); a++) {
      if (!sim_param_applies(d, a)) continue;
      int k = field_class(d, a, p->post_kin, circle);
      if (k >= 0) add_field(&p->fields[k], d, a);
      if (d->stages & SIM_STAGE_SERVO) add_field(&p->fields[FL_MOTION], d, a);
    }
  }
  return DYN_OK;
}

static void free_fields(sim_prepared *p) {
  for (int k = 0; k < FL_N; k++) {
    free(p->fields[k].f);
    p->fields[k].f = NULL;
    p->fields[k].n = 0;
  }
}

/* Bitwise equality of a field (doubles by their bits, as memcmp). */
static int field_equal(const field_ref *f, const sim_machine *a, const sim_machine *b) {
  const char *x = (const char *)a + f->off, *y = (const char *)b + f->off;
  return f->is_string ? strncmp(x, y, f->size) == 0 : memcmp(x, y, f->size) == 0;
}

/* The first field of the list that differs between a and b, or NULL. */
static const field_ref *fields_diff(const field_list *l, const sim_machine *a, const sim_machine *b) {
  for (int i = 0; i < l->n; i++)
    if (!field_equal(&l->f[i], a, b)) return &l->f[i];
  return NULL;
}

/* "kinematics.wp_origin_x_mm" or "axes.X.kv" */
static void field_name(const field_ref *f, char *buf, size_t n) {
  if (sim_param_is_axis(f->p)) snprintf(buf, n, "axes.%s.%s", sim_axis_names[f->axis], f->p->name);
  else snprintf(buf, n, "%s.%s", f->p->group, f->p->name);
}

/* The plan machine of m: the prepared machine with m's FL_PLAN fields. The
 * plan is computed from it alone (so a field the planning reads that is not
 * tagged so shows as a stale plan in tests/test_param_stages.c). */
static void plan_machine(const sim_prepared *p, const sim_machine *m, sim_machine *pm) {
  *pm = p->geo;
  const field_list *l = &p->fields[FL_PLAN];
  for (int i = 0; i < l->n; i++) {
    const field_ref *f = &l->f[i];
    char *dst = (char *)pm + f->off;
    const char *src = (const char *)m + f->off;
    if (f->is_string) strncpy(dst, src, f->size);
    else memcpy(dst, src, f->size);
  }
}

/* n generating-sample entries, each -1 (none yet); NULL when out of memory. */
static int *gen_alloc(int n) {
  int *g = malloc((size_t)(n > 0 ? n : 1) * sizeof *g);
  for (int k = 0; g && k < n; k++) g[k] = -1;
  return g;
}

static void plan_free(plan *e) {
  if (!e) return;
  for (int i = 0; i < SIM_MAX_SURF; i++) sim_traj_free(&e->cmd[i]), sim_traj_free(&e->load[i]);
  sim_toolpath_free(&e->tp);
  free(e->geom);
  free(e->geom_gen);
}

/* Do the blocks built for machine a serve machine b: the same program
 * tolerances, interpolation and travel (the rest of what they depend on, the tool path and
 * the kinematics, is the prepared object's)? */
static int blocks_key_equal(const sim_machine *a, const sim_machine *b) {
  if (a->prog.chord_tol != b->prog.chord_tol || a->prog.orient_tol != b->prog.orient_tol ||
      a->prog.max_block != b->prog.max_block || a->prog.traori != b->prog.traori)
    return 0;
  for (int ax = 0; ax < SIM_NAXES; ax++)
    if (a->axis[ax].travel_min != b->axis[ax].travel_min || a->axis[ax].travel_max != b->axis[ax].travel_max)
      return 0;
  return 1;
}

/* The prepared blocks of pass i for plan machine m: built on first use (for
 * the first plan's machine), then reused by every plan whose key matches;
 * NULL (sim_pass_plan builds its own) for the circle, smooth planning, a
 * machine with another key, or when building them failed (the plan then
 * fails with the same error itself). */
static const sim_blocks *prepared_blocks(sim_prepared *p, const sim_machine *m, int i) {
  if (p->piece.kind == SIM_PIECE_CIRCLE || m->prog.planning == SIM_PLAN_SMOOTH) return NULL;
  omp_set_lock(&p->blk_lock);
  if (!p->blk_ready) {
    dyn_err err;
    p->blk_key = *m;
    p->blk_rc = DYN_OK;
    for (int k = 0; k < p->tp.npass && !p->blk_rc; k++) p->blk_rc = sim_pass_blocks(m, &p->tp.pass[k], &p->blk[k], &err);
    p->blk_ready = 1;
  }
  const sim_blocks *b = (!p->blk_rc && blocks_key_equal(&p->blk_key, m)) ? &p->blk[i] : NULL;
  omp_unset_lock(&p->blk_lock);
  return b;
}

/* One pass (i) of a plan or a run, its error into err. */
typedef int (*pass_fn)(void *ctx, int i, dyn_err *err);

/* f for the passes 0 .. n-1, which must be independent: at once (par, two
 * threads) or one after the other until one fails. Returns the first
 * failing pass's status, its error prefixed "pass I" into err. */
static int each_pass(int n, int par, pass_fn f, void *ctx, dyn_err *err) {
  int prc[SIM_MAX_SURF] = {0};
  dyn_err perr[SIM_MAX_SURF];
  for (int i = 0; i < n; i++) dyn_err_clear(&perr[i]);
  if (par) {
#pragma omp parallel for num_threads(2) schedule(static, 1)
    for (int i = 0; i < n; i++) prc[i] = f(ctx, i, &perr[i]);
  } else {
    for (int i = 0; i < n && !(i > 0 && prc[i - 1]); i++) prc[i] = f(ctx, i, &perr[i]);
  }
  for (int i = 0; i < n; i++)
    if (prc[i]) {
      if (err) *err = perr[i];
      dyn_err_prefix(err, "pass %d", i + 1);
      return prc[i];
    }
  return DYN_OK;
}

/* What plan_pass needs besides the pass: the plan, its tool path, the cut time of each pass. */
typedef struct plan_ctx {
  sim_prepared *p;
  plan *e;
  const sim_toolpath *tp;
  double time[SIM_MAX_SURF];
} plan_ctx;

/* Plans pass i for the plan machine e->key and cuts it with ideal axes
 * (the setpoints: the commands fine-interpolated exactly as the servo model
 * does) into e->geom and e->geom_gen (the pass's points), its cutting loads
 * into e->load[i]; its cut time into time[i] (pass_fn, ctx a plan_ctx). */
static int plan_pass(void *ctx, int i, dyn_err *err) {
  plan_ctx *c = ctx;
  sim_prepared *p = c->p;
  plan *e = c->e;
  const sim_machine *m = &e->key;
  const sim_path *path = &c->tp->pass[i];
  sim_contour_opts co = {sim_v3(0, 0, 0), 0, e->geom_gen, NULL};
  sim_traj set = {0};
  const sim_blocks *b = p->opts.program ? &p->opts.program[i] : prepared_blocks(p, m, i);
  int rc = sim_pass_plan(m, path, b, p->piece.kind == SIM_PIECE_CIRCLE, &e->cmd[i], err);
  if (!rc) rc = sim_fine_interp(&e->cmd[i], m->ctl.posctrl_cycle, &set, err);
  if (!rc) rc = sim_contour_eval(m, &p->piece, path, &set, &co, e->geom, err);
  if (!rc && sim_cut_active(m, path)) rc = sim_cut_pass_loads(m, &p->piece, path, &e->cmd[i], &e->load[i], err);
  if (!rc) c->time[i] = (set.n - 1) * set.dt;
  sim_traj_free(&set);
  return rc;
}

/* Plans every pass (plan_pass). Its kinematics, used by the planning's
 * inverse kinematics and the ideal cut, are the prepared machine's (the
 * post-processor's; the run machine's own without post_kin, checked
 * equal). The passes are independent (each writes its own points and
 * commands): outside a parallel region and with more than one thread they
 * are planned at once (two threads); the same bits either way. */
static int plan_fill(sim_prepared *p, plan *e, dyn_err *err) {
  plan_ctx c = {.p = p, .e = e, .tp = &p->tp};
  if (p->piece.kind == SIM_PIECE_CIRCLE) {
    int rc = sim_toolpath_build(&e->key, &p->piece, &e->tp, err);
    if (rc) return rc;
    c.tp = &e->tp;
  }
  e->geom = calloc((size_t)p->piece.npts + 1, sizeof *e->geom);
  e->geom_gen = gen_alloc(p->piece.npts);
  if (!e->geom || !e->geom_gen) return dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory");
  int n = c.tp->npass;
  int rc = each_pass(n, n > 1 && !omp_in_parallel() && omp_get_max_threads() > 1, plan_pass, &c, err);
  if (rc) return rc;
  for (int i = 0; i < n; i++) e->cut_time += c.time[i];
  e->npass = n;
  return DYN_OK;
}

/* A slot for a new plan (under p->lock): a free one, else that of the least
 * recently used plan no run is using (taken out into *evicted, for the
 * caller to free after unlocking), else -1. */
static int plan_slot(sim_prepared *p, plan **evicted) {
  *evicted = NULL;
  if (p->nplans < SIM_PREPARED_MAX_PLANS) return p->nplans++;
  int best = -1;
  for (int i = 0; i < p->nplans; i++)
    if (p->plans[i]->refs == 0 && (best < 0 || p->plans[i]->used < p->plans[best]->used)) best = i;
  if (best >= 0) *evicted = p->plans[best];
  return best;
}

static void plan_destroy(plan *e) {
  if (!e) return;
  omp_destroy_lock(&e->busy);
  plan_free(e);
  free(e);
}

/* The plan for m: cached, being filled by another thread (wait), or filled
 * here; kept in the cache, in place of the least recently used plan no run
 * is using when it is full. *own = 1 when every kept plan is in use: the
 * caller must free it. Release it with plan_release. */
static plan *plan_get(sim_prepared *p, const sim_machine *m, int *own, dyn_err *err) {
  const field_list *key = &p->fields[FL_PLAN];
  *own = 0;
  plan *e = NULL, *evicted = NULL;
  int fill = 0;
  omp_set_lock(&p->lock);
  for (int i = 0; i < p->nplans && !e; i++)
    if (!fields_diff(key, &p->plans[i]->key, m)) e = p->plans[i];
  if (!e) {
    e = calloc(1, sizeof *e);
    if (e) {
      plan_machine(p, m, &e->key);
      omp_init_lock(&e->busy);
      e->id = ++p->plan_ids;
      fill = 1;
      int slot = plan_slot(p, &evicted);
      if (slot >= 0) {
        omp_set_lock(&e->busy);  /* before anyone else can find it */
        p->plans[slot] = e;
      } else {
        *own = 1;
      }
    }
  }
  if (e && !*own) e->refs++, e->used = ++p->plan_clock;
  omp_unset_lock(&p->lock);
  plan_destroy(evicted); /* out of the cache and used by no run: nobody can reach it */
  if (!e) {
    dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory for a plan");
    return NULL;
  }
  if (fill) {
    dyn_err_clear(&e->err);
    e->rc = plan_fill(p, e, &e->err);
    e->ready = 1;
    if (!*own) omp_unset_lock(&e->busy);
  } else {
    omp_set_lock(&e->busy);  /* returns once the filling thread is done */
    omp_unset_lock(&e->busy);
  }
  if (e->rc && err) *err = e->err;
  return e;
}

static void plan_release(sim_prepared *p, plan *e, int own) {
  if (!e) return;
  if (own) {
    plan_destroy(e);
    return;
  }
  omp_set_lock(&p->lock);
  e->refs--;
  omp_unset_lock(&p->lock);
}

/* sim_run_opts.plan: the caller's points replace the default plan as they
 * are (no projection, so a point on a zone boundary keeps its zone). */
static int install_plan(sim_piece *pc, const sim_mpoint *pts, int n, dyn_err *err) {
  if (pc->kind == SIM_PIECE_CIRCLE || n <= 0)
    return dyn_err_set(err, DYN_EINVAL, "simulation: a measuring plan of %d points for piece kind %d (allowed: "
                       "S piece or cone, at least 1 point)", n, pc->kind);
  for (int i = 0; i < n; i++) {
    const sim_mpoint *q = &pts[i];
    if (q->surface < 0 || q->surface >= pc->nsurf || q->zone < 0 || q->zone >= pc->nzones ||
        (i > 0 && q->surface < pts[i - 1].surface))
      return dyn_err_set(err, DYN_EINVAL, "simulation: plan point %d: surface %d, zone %d (allowed surface 0..%d "
                         "in non-decreasing order, zone 0..%d)", i + 1, q->surface, q->zone, pc->nsurf - 1,
                         pc->nzones - 1);
  }
  sim_mpoint *cp = malloc((size_t)n * sizeof *cp);
  if (!cp) return dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory for a plan of %d points", n);
  memcpy(cp, pts, (size_t)n * sizeof *cp);
  free(pc->pts);
  pc->pts = cp;
  pc->npts = n;
  return DYN_OK;
}

/* The part program's blocks of the run options, copied (one per pass). */
static int copy_program(sim_prepared *p, dyn_err *err) {
  const sim_blocks *src = p->opts.program;
  p->opts.program = NULL;
  if (!src) return DYN_OK;
  if (p->piece.kind == SIM_PIECE_CIRCLE)
    return dyn_err_set(err, DYN_EINVAL, "simulation: the circle is a circular interpolation, not a G1 program");
  if (p->opts.program_npass != p->tp.npass)
    return dyn_err_set(err, DYN_EINVAL, "simulation: the program has %d passes, the piece %d", p->opts.program_npass,
                       p->tp.npass);
  for (int i = 0; i < p->tp.npass; i++) {
    if (src[i].n < 2) return dyn_err_set(err, DYN_EINVAL, "simulation: program pass %d has no block", i + 1);
    p->prog[i].b = malloc((size_t)src[i].n * sizeof *src[i].b);
    if (!p->prog[i].b) return dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory for the program");
    memcpy(p->prog[i].b, src[i].b, (size_t)src[i].n * sizeof *src[i].b);
    p->prog[i].n = src[i].n;
    p->prog[i].opts = src[i].opts;
  }
  p->opts.program = p->prog;
  return DYN_OK;
}

static int prepare(const sim_machine *m, const sim_run_opts *o, sim_prepared **out, dyn_err *err) {
  *out = NULL;
  if (!m) return dyn_err_set(err, DYN_EINVAL, "simulation: no machine");
  sim_prepared *p = calloc(1, sizeof *p);
  if (!p) return dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory");
  if (o) p->opts = *o;
  else sim_run_opts_init(&p->opts);
  p->geo = *m;
  if (p->opts.post_kin) {
    p->geo.kin = *p->opts.post_kin;
    p->post_kin = 1;
  }
  p->opts.post_kin = NULL; /* copied into geo */
  m = &p->geo;
  omp_init_lock(&p->lock);
  omp_init_lock(&p->blk_lock);
  omp_init_lock(&p->mot_lock);
  int rc = sim_piece_build(m, p->opts.piece, &p->piece, err);
  if (!rc) rc = build_fields(p, err);
  if (!rc && p->opts.plan) rc = install_plan(&p->piece, p->opts.plan, p->opts.plan_npts, err);
  p->opts.plan = NULL; /* installed (or refused): the caller's array is not kept */
  if (!rc && p->piece.kind != SIM_PIECE_CIRCLE) rc = sim_toolpath_build(m, &p->piece, &p->tp, err);
  if (!rc) rc = copy_program(p, err);
  if (rc) sim_prepared_free(&p);
  *out = p;
  return rc;
}

int sim_prepared_create(const sim_machine *m, const sim_run_opts *o, sim_prepared **out, dyn_err *err) {
  if (!m || !out) return dyn_err_set(err, DYN_EINVAL, "sim_prepared_create: NULL argument");
  return prepare(m, o, out, err);
}

void sim_prepared_free(sim_prepared **pp) {
  if (!pp || !*pp) return;
  sim_prepared *p = *pp;
  for (int i = 0; i < p->nplans; i++) {
    omp_destroy_lock(&p->plans[i]->busy);
    plan_free(p->plans[i]);
    free(p->plans[i]);
  }
  omp_destroy_lock(&p->lock);
  omp_destroy_lock(&p->blk_lock);
  omp_destroy_lock(&p->mot_lock);
  for (int k = 0; k < SIM_PREPARED_MAX_MOTIONS; k++)
    for (int i = 0; i < SIM_MAX_SURF; i++) sim_traj_free(&p->motions[k].act[i]);
  for (int i = 0; i < SIM_MAX_SURF; i++) sim_blocks_free(&p->blk[i]);
  free_fields(p);
  sim_toolpath_free(&p->tp);
  for (int i = 0; i < SIM_MAX_SURF; i++) sim_blocks_free(&p->prog[i]);
  sim_piece_free(&p->piece);
  free(p);
  *pp = NULL;
}

const sim_piece *sim_prepared_piece(const sim_prepared *p) { return p ? &p->piece : NULL; }

/* A counter guarded by mot_lock, read under it. */
static long motion_count(const sim_prepared *p, const long *counter) {
  omp_set_lock((omp_lock_t *)&p->mot_lock);
  long h = *counter;
  omp_unset_lock((omp_lock_t *)&p->mot_lock);
  return h;
}

long sim_prepared_motion_hits(const sim_prepared *p) { return p ? motion_count(p, &p->motion_hits) : 0; }

long sim_prepared_axis_reuses(const sim_prepared *p) { return p ? motion_count(p, &p->axis_reuses) : 0; }

static int check_machine(const sim_prepared *p, const sim_machine *m, dyn_err *err) {
  if (!p || !m) return dyn_err_set(err, DYN_EINVAL, "simulation: missing prepared object or machine");
  /* the case source is not a parameter: the S piece's curve file is found relative to it */
  char diff[128] = "case source";
  const field_ref *f = NULL;
  int same = strcmp(p->geo.source, m->source) == 0;
  if (same && (f = fields_diff(&p->fields[FL_GEOMETRY], &p->geo, m))) field_name(f, diff, sizeof diff);
  if (!same || f)
    return dyn_err_set(err, DYN_EINVAL,
                       "simulation: the machine's %s differs from the one the piece and tool path were prepared "
                       "for (prepare again)",
                       diff);
  return DYN_OK;
}

int sim_prepared_plan(sim_prepared *p, const sim_machine *m, dyn_err *err) {
  int rc = check_machine(p, m, err);
  if (rc) return rc;
  int own;
  plan *e = plan_get(p, m, &own, err);
  if (!e) return DYN_ENOMEM;
  rc = e->rc;
  plan_release(p, e, own);
  return rc;
}

/* ---- one run ------------------------------------------------------------------ */

static int piece_copy(sim_piece *dst, const sim_piece *src, dyn_err *err) {
  *dst = *src;
  dst->pts = NULL;
  for (int k = 0; k < SIM_MAX_SURF; k++) {
    memset(&dst->surf[k].bottom.bs, 0, sizeof dst->surf[k].bottom.bs);
    memset(&dst->surf[k].top.bs, 0, sizeof dst->surf[k].top.bs);
  }
  int rc = DYN_OK;
  for (int k = 0; k < SIM_MAX_SURF && !rc; k++) {
    if (src->surf[k].bottom.kind == SIM_CURVE_BSPLINE && src->surf[k].bottom.bs.ncp > 0)
      rc = sim_bspline_copy(&dst->surf[k].bottom.bs, &src->surf[k].bottom.bs, err);
    if (!rc && src->surf[k].top.kind == SIM_CURVE_BSPLINE && src->surf[k].top.bs.ncp > 0)
      rc = sim_bspline_copy(&dst->surf[k].top.bs, &src->surf[k].top.bs, err);
  }
  if (!rc && src->npts > 0) {
    dst->pts = malloc((size_t)src->npts * sizeof *dst->pts);
    if (!dst->pts) rc = dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory");
    else memcpy(dst->pts, src->pts, (size_t)src->npts * sizeof *dst->pts);
  }
  return rc;
}

static int alloc_result(sim_result *r, dyn_err *err) {
  r->dev = calloc((size_t)r->piece.npts, sizeof *r->dev);
  r->geom = calloc((size_t)r->piece.npts, sizeof *r->geom);
  r->defl = calloc((size_t)r->piece.npts, sizeof *r->defl);
  if (!r->dev || !r->geom || !r->defl) return dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory");
  return DYN_OK;
}

/* The cut of one pass by the actual motion act: the contour error and the
 * tool's deflection at the points that pose generates (added to dev); the
 * generating samples of the pass's points into gen, sought downhill from
 * start's when start is not NULL (sim_contour_opts.start). */
static int cut_pass(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *act,
                    const int *start, int *gen, sim_result *r, dyn_err *err) {
  sim_contour_opts co = {sim_v3(0, 0, 0), 0, gen, start};
  int rc = sim_contour_eval(m, pc, path, act, &co, r->dev, err);
  if (!rc && path->surface >= 0) rc = sim_cut_pass_deflection(m, pc, path, act, gen, r->defl, err);
  for (int k = 0; !rc && path->surface >= 0 && k < pc->npts; k++)
    if (pc->pts[k].surface == path->surface) r->dev[k] += r->defl[k];
  return rc;
}

/* The servo run of pass i with the cutting loads (when there are any). */
static int follow(const sim_machine *m, const plan *e, int i, sim_servo_opts *so, sim_traj *set, sim_traj *act,
                  dyn_err *err) {
  const sim_traj *cmd = &e->cmd[i];
  sim_traj fine = {0};
  int rc = DYN_OK;
  so->load = NULL;
  if (e->load[i].n == cmd->n) {
    rc = sim_cut_loads_fine(&e->load[i], m->ctl.posctrl_cycle, &fine, err);
    so->load = &fine;
  }
  if (!rc) rc = sim_servo_follow(m, cmd, so, set, act, err);
  so->load = NULL;
  sim_traj_free(&fine);
  return rc;
}

/* The motion of pass i: ideal axes, or the servo run. set is kept only
 * with keep_motion. */
static int pass_motion(const sim_prepared *p, const sim_machine *m, const plan *e, int i, sim_servo_opts *so,
                       sim_traj *set, sim_traj *act, dyn_err *err) {
  if (!p->opts.ideal) return follow(m, e, i, so, p->opts.keep_motion ? set : NULL, act, err);
  int rc = sim_fine_interp(&e->cmd[i], m->ctl.posctrl_cycle, set, err);
  return rc ? rc : sim_traj_copy(act, set, err);
}

/* ---- the kept actual motions (opts.reuse_motion) ---- */

static int motion_reusable(const sim_prepared *p, int own) {
  return p->opts.reuse_motion && !p->opts.ideal && !p->opts.keep_motion && !own;
}

/* The axes whose servo-stage fields differ between a and b (a mask), or
 * MOTION_ALL when a field of no axis (the controller's) differs. The axes
 * are simulated independently of each other (the cutting loads come with
 * the plan), so an axis whose fields are equal moves as in the kept motion. */
#define MOTION_ALL ((1u << SIM_NAXES) - 1)
static unsigned motion_axes_diff(const field_list *l, const sim_machine *a, const sim_machine *b) {
  unsigned mask = 0;
  for (int i = 0; i < l->n; i++) {
    if (field_equal(&l->f[i], a, b)) continue;
    if (!sim_param_is_axis(l->f[i].p)) return MOTION_ALL;
    mask |= 1u << l->f[i].axis;
  }
  return mask;
}

/* Copies the kept motion of plan e nearest to m into act: *redo is the
 * axes whose servo-stage fields differ (0: the motion is m's). Returns 1
 * when one was copied, 0 when none serves (then *redo is MOTION_ALL). */
static int motion_get(sim_prepared *p, const plan *e, const sim_machine *m, sim_traj *act, unsigned *redo) {
  int best = -1, rc = DYN_OK;
  unsigned best_mask = MOTION_ALL;
  omp_set_lock(&p->mot_lock);
  for (int k = 0; k < SIM_PREPARED_MAX_MOTIONS; k++) {
    motion *mo = &p->motions[k];
    if (!mo->used || mo->plan_id != e->id) continue;
    unsigned mask = motion_axes_diff(&p->fields[FL_MOTION], &mo->key, m);
    if (mask != MOTION_ALL && (best < 0 || __builtin_popcount(mask) < __builtin_popcount(best_mask)))
      best = k, best_mask = mask;
  }
  if (best >= 0) {
    motion *mo = &p->motions[best];
    if (best_mask) p->axis_reuses++;
    else p->motion_hits++;
    mo->used = ++p->clock;
    for (int i = 0; i < mo->npass && !rc; i++) rc = sim_traj_copy(&act[i], &mo->act[i], NULL);
  }
  omp_unset_lock(&p->mot_lock);
  *redo = best >= 0 ? best_mask : MOTION_ALL;
  if (rc) {
    for (int i = 0; i < SIM_MAX_SURF; i++) sim_traj_free(&act[i]);
    *redo = MOTION_ALL;
    return 0; /* out of memory: simulate instead */
  }
  return best >= 0;
}

/* The servo run of pass i for the axes redo only, the others' columns taken
 * from the kept motion in act (same plan, same fine setpoints). */
static int pass_motion_axes(const sim_machine *m, const plan *e, int i, sim_servo_opts *so, unsigned redo,
                            sim_traj *act, dyn_err *err) {
  sim_traj fresh = {0};
  unsigned all = so->axis_mask;
  so->axis_mask = redo;
  int rc = follow(m, e, i, so, NULL, &fresh, err);
  so->axis_mask = all;
  if (!rc && (fresh.n != act->n || fresh.dt != act->dt))
    rc = dyn_err_set(err, DYN_EINVAL, "simulation: a kept motion of %d samples for a plan of %d", act->n, fresh.n);
  for (int k = 0; !rc && k < fresh.n; k++)
    for (int ax = 0; ax < SIM_NAXES; ax++)
      if (redo & (1u << ax)) act->q[(size_t)k * SIM_NAXES + ax] = fresh.q[(size_t)k * SIM_NAXES + ax];
  sim_traj_free(&fresh);
  return rc;
}

/* Keeps a copy of the motion act (npass) of plan e for m, in the least
 * recently used slot. Out of memory: nothing kept. */
static void motion_put(sim_prepared *p, const plan *e, const sim_machine *m, const sim_traj *act, int npass) {
  omp_set_lock(&p->mot_lock);
  motion *mo = &p->motions[0];
  for (int k = 1; k < SIM_PREPARED_MAX_MOTIONS; k++)
    if (p->motions[k].used < mo->used) mo = &p->motions[k];
  for (int i = 0; i < SIM_MAX_SURF; i++) sim_traj_free(&mo->act[i]);
  mo->used = 0;
  int rc = DYN_OK;
  for (int i = 0; i < npass && !rc; i++) rc = sim_traj_copy(&mo->act[i], &act[i], NULL);
  if (!rc) {
    mo->plan_id = e->id;
    mo->key = *m;
    mo->npass = npass;
    mo->used = ++p->clock;
  }
  omp_unset_lock(&p->mot_lock);
}

/* The servo options of each of npass passes, copies of so; to run at once
 * (par), each pass after the first with a servo map cache of its own.
 * Returns whether they can run at once: when a cache cannot be had, they
 * run one after the other on so's. */
static int pass_opts(const sim_servo_opts *so, int npass, int par, sim_servo_opts *pso) {
  for (int k = 0; k < npass; k++) pso[k] = *so;
  for (int k = 1; par && k < npass; k++) {
    pso[k].cache = NULL;
    if (so->cache && sim_servo_cache_create(&pso[k].cache, NULL)) par = 0;
  }
  for (int k = 1; !par && k < npass; k++) {
    if (pso[k].cache != so->cache) sim_servo_cache_free(&pso[k].cache);
    pso[k].cache = so->cache;
  }
  return par;
}

/* What pass_run needs besides the pass: the run, the kept motion (kept,
 * redo: motion_get), the contacts (start, gen: cut_pass), each pass' servo
 * options, setpoints and actual motion. */
typedef struct run_ctx {
  sim_prepared *p;
  const sim_machine *m;
  const plan *e;
  int kept;
  unsigned redo;
  const int *start;
  int *gen;
  sim_servo_opts *pso;
  sim_traj *set, *act;
  sim_result *r;
} run_ctx;

/* The motion of pass i (simulated, or made from the kept motion in act) and its cut (pass_fn, ctx a run_ctx). */
static int pass_run(void *ctx, int i, dyn_err *err) {
  const run_ctx *c = ctx;
  const plan *e = c->e;
  const sim_toolpath *tp = c->p->piece.kind == SIM_PIECE_CIRCLE ? &e->tp : &c->p->tp;
  int rc = DYN_OK;
  if (!c->kept) rc = pass_motion(c->p, c->m, e, i, &c->pso[i], &c->set[i], &c->act[i], err);
  else if (c->redo) rc = pass_motion_axes(c->m, e, i, &c->pso[i], c->redo, &c->act[i], err);
  if (!rc) rc = cut_pass(c->m, &c->r->piece, &tp->pass[i], &c->act[i], c->start, c->gen, c->r, err);
  return rc;
}

/* Runs every planned pass through the servo model (or ideal axes), or takes
 * the kept motion, and cuts it with the actual motion. The passes are
 * independent (each writes the points of its own surface): outside a
 * parallel region and with fewer threads than axes (so that the servo's
 * parallel loop over the axes could not use them all) they run at once,
 * each with its own servo map cache (the first pass the run's, so);
 * otherwise, or when a second cache cannot be had, one after the other,
 * sharing it. The same bits either way. */
static int cut_passes(sim_prepared *p, const sim_machine *m, const plan *e, int own, const int *st, int *gen,
                      sim_servo_opts *so, sim_result *r, dyn_err *err) {
  int reuse = motion_reusable(p, own);
  sim_traj set[SIM_MAX_SURF] = {{0}}, act[SIM_MAX_SURF] = {{0}};
  sim_servo_opts pso[SIM_MAX_SURF];
  run_ctx c = {.p = p, .m = m, .e = e, .redo = MOTION_ALL, .start = st, .gen = gen, .pso = pso, .set = set,
               .act = act, .r = r};
  c.kept = reuse && motion_get(p, e, m, act, &c.redo);
  int nt = omp_get_max_threads();
  int par = pass_opts(so, e->npass, e->npass > 1 && !omp_in_parallel() && nt > 1 && nt < SIM_NAXES, pso);
  int rc = each_pass(e->npass, par, pass_run, &c, err);
  for (int k = 1; par && k < e->npass; k++) sim_servo_cache_free(&pso[k].cache);
  /* only a motion simulated in full is kept: one made from a kept motion (a Jacobian column of one axis' servo
   * parameter, used once) must not push out the motion it was made from */
  if (!rc && reuse && c.redo == MOTION_ALL) motion_put(p, e, m, act, e->npass);
  for (int k = 0; k < SIM_MAX_SURF; k++) {
    if (!rc && p->opts.keep_motion && k < e->npass) {
      r->setpoint[k] = set[k];
      r->actual[k] = act[k];
      continue;
    }
    sim_traj_free(&set[k]);
    sim_traj_free(&act[k]);
  }
  if (!rc) r->npass = e->npass;
  return rc;
}

/* cut_passes with one servo map cache for the passes of this run (a
 * prepared object may run in several threads at once: the cache is the
 * call's own); near: each point's cut sought from the sample of the plan's
 * setpoints that generates it (sim_run_prepared_near). */
static int cut_servo(sim_prepared *p, const sim_machine *m, const plan *e, int own, int near, sim_result *r,
                     dyn_err *err) {
  sim_servo_opts so;
  sim_servo_opts_init(&so);
  int *gen = gen_alloc(r->piece.npts);
  int rc = gen ? DYN_OK : dyn_err_set(err, DYN_ENOMEM, "simulation: out of memory");
  if (!rc && !p->opts.ideal) rc = sim_servo_cache_create(&so.cache, err);
  if (!rc) rc = cut_passes(p, m, e, own, near ? e->geom_gen : NULL, gen, &so, r, err);
  sim_servo_cache_free(&so.cache);
  free(gen);
  return rc;
}

/* geom of a run machine whose kinematics differ from the post-processor's:
 * the setpoints (ideal axes) cut through the run machine's kinematics
 * (near: each point's cut sought from the plan's generating sample). */
static int cut_geom(const sim_prepared *p, const sim_machine *m, const plan *e, int near, sim_result *r,
                    dyn_err *err) {
  const sim_toolpath *tp = p->piece.kind == SIM_PIECE_CIRCLE ? &e->tp : &p->tp;
  sim_contour_opts co = {sim_v3(0, 0, 0), 0, NULL, near ? e->geom_gen : NULL};
  memset(r->geom, 0, (size_t)r->piece.npts * sizeof *r->geom);
  for (int i = 0; i < e->npass; i++) {
    sim_traj set = {0};
    int rc = sim_fine_interp(&e->cmd[i], m->ctl.posctrl_cycle, &set, err);
    if (!rc) rc = sim_contour_eval(m, &r->piece, &tp->pass[i], &set, &co, r->geom, err);
    sim_traj_free(&set);
    if (rc) return dyn_err_prefix(err, "pass %d: ideal axes", i + 1);
  }
  return DYN_OK;
}

static void add_noise(const sim_run_opts *o, sim_result *r) {
  if (o->noise <= 0) return;
  sim_noise gen;
  sim_noise_seed(&gen, o->seed);
  for (int i = 0; i < r->piece.npts; i++) r->dev[i] += o->noise * sim_noise_gauss(&gen);
}

static int run_prepared(sim_prepared *p, const sim_machine *m, int near, sim_result *r, dyn_err *err) {
  if (!r) return dyn_err_set(err, DYN_EINVAL, "simulation: no result");
  memset(r, 0, sizeof *r);
  int rc = check_machine(p, m, err);
  if (rc) return rc;
  r->feed = m->proc.feed;
  rc = piece_copy(&r->piece, &p->piece, err);
  if (!rc) rc = alloc_result(r, err);
  if (rc) return rc;
  int own;
  plan *e = plan_get(p, m, &own, err);
  if (!e) return DYN_ENOMEM;
  rc = e->rc;
  if (!rc) {
    r->cut_time = e->cut_time;
    if (fields_diff(&p->fields[FL_RECUT], &e->key, m)) rc = cut_geom(p, m, e, near, r, err);
    else memcpy(r->geom, e->geom, (size_t)r->piece.npts * sizeof *r->geom);
    if (!rc) rc = cut_servo(p, m, e, own, near, r, err);
  }
  plan_release(p, e, own);
  if (rc) return rc;
  add_noise(&p->opts, r);
  sim_zone_stats(&r->piece, r->dev, r->zone, &r->mean_abs, &r->max_abs);
  sim_zone_stats(&r->piece, r->geom, r->geom_zone, &r->geom_mean_abs, &r->geom_max_abs);
  sim_zone_stats(&r->piece, r->defl, NULL, &r->defl_mean_abs, &r->defl_max_abs);
  return DYN_OK;
}

int sim_run_prepared(sim_prepared *p, const sim_machine *m, sim_result *r, dyn_err *err) {
  return run_prepared(p, m, 0, r, err);
}

int sim_run_prepared_near(sim_prepared *p, const sim_machine *m, sim_result *r, dyn_err *err) {
  return run_prepared(p, m, 1, r, err);
}

int sim_run(const sim_machine *m, const sim_run_opts *o, sim_result *r, dyn_err *err) {
  if (!r) return dyn_err_set(err, DYN_EINVAL, "simulation: no result");
  memset(r, 0, sizeof *r);
  sim_prepared *p;
  int rc = prepare(m, o, &p, err);
  if (rc) return rc;
  rc = sim_run_prepared(p, m, r, err);
  sim_prepared_free(&p);
  return rc;
}
