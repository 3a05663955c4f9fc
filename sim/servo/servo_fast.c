/* Fast integrator: exact discretisation of the piecewise-affine plant.
 *
 * Within a mode z(t) = expm(M t) z(0) exactly (z = [x; u; 1], or [x; u; 1; d]
 * with the load disturbance d; u and d held). The
 * map for a whole speed-controller step is computed once per mode and cached.
 * When the state at the end of the step has left its mode, the step is
 * scanned at quarter points for the first sub-interval in which an element
 * leaves its region, the crossing time of each such element is located by
 * Illinois false position on the exact solution, the earliest crossing is
 * taken (the state just past it, so the new mode is consistent), and the
 * rest of the step continues in the new mode. Within one stretch (one mode,
 * one start state) every state computed is kept by its time, and the scan
 * points of whole steps use cached maps, so no matrix exponential is
 * evaluated twice for the same time. */
#include "servo_impl.h"

#include <math.h>
#include <string.h>

#define MAX_SWITCHES_PER_STEP 1000
#define SCAN_POINTS (SRV_QUARTERS + 1)
#define MEMO 8 /* states kept per stretch */
#define TAYLOR_MAX 60 /* terms of the series used to locate a crossing */

/* Upper / lower bound of region r of element e (closed regions). */
static void region_bounds(const srv_plant *p, int e, int r, double *lo, double *hi) {
  double l, h;
  srv_elem_bounds(p, e, &l, &h);
  *lo = r == 0 ? -INFINITY : (r == 1 ? l : h);
  *hi = r == 2 ? INFINITY : (r == 1 ? h : l);
}

/* Which side element e has left its region on: +1 above, -1 below, 0 inside. */
static int outside(const srv_plant *p, int e, int r, const double *x, double *thr) {
  if (!p->can_switch[e]) return 0;
  double lo, hi, v = srv_elem_value(p, e, x);
  region_bounds(p, e, r, &lo, &hi);
  if (v > hi) {
    *thr = hi;
    return 1;
  }
  if (v < lo) {
    *thr = lo;
    return -1;
  }
  return 0;
}

/* Moves every element into the region that contains its value. */
static void settle(const srv_plant *p, const double *x, int *region, long *nswitch) {
  for (int e = 0; e < p->nelem; e++) {
    double thr;
    int d;
    while ((d = outside(p, e, region[e], x, &thr)) != 0) {
      region[e] += d;
      (*nswitch)++;
    }
  }
}

/* Rows 0..n-1 of expm(M t): the map z(0) -> x(t). */
static void map_at(const srv_plant *p, const double *M, double t, double *Phi) {
  double E[SRV_ZMAX * SRV_ZMAX];
  int w = p->w;
  srv_expm(M, w, t, E);
  memcpy(Phi, E, sizeof(double) * p->n * w);
}

const double *srv_step_map(srv_plant *p, const int *region) {
  int idx = srv_mode_index(p, region);
  double *Phi = p->step_map[idx];
  if (!Phi) {
    double M[SRV_ZMAX * SRV_ZMAX];
    Phi = p->step_pool + (size_t)idx * p->n * p->w;
    srv_system(p, region, M);
    map_at(p, M, p->h_cache, Phi);
    p->step_map[idx] = Phi;
  }
  return Phi;
}

static void apply(const double *Phi, int n, int w, const double *z, double *x) {
  for (int i = 0; i < n; i++) {
    const double *row = Phi + i * w;
    double s = 0;
    for (int j = 0; j < w; j++) s += row[j] * z[j];
    x[i] = s;
  }
}

/* One stretch of a step: mode `region` (matrix M), start z = [x; u; 1 (; d)], and
 * the states x(t) computed on it so far (the last MEMO, by time). */
typedef struct span {
  srv_plant *p;
  const int *region;
  const double *z;
  double M[SRV_ZMAX * SRV_ZMAX];
  int nmemo;
  double mt[MEMO], mx[MEMO][SRV_NMAX];
} span;

static void span_init(span *s, srv_plant *p, const int *region, const double *z) {
  s->p = p;
  s->region = region;
  s->z = z;
  s->nmemo = 0;
  srv_system(p, region, s->M);
}

static void memo_put(span *s, double t, const double *x) {
  int k = s->nmemo++ % MEMO;
  s->mt[k] = t;
  memcpy(s->mx[k], x, sizeof(double) * s->p->n);
}

/* The squaring levels of the stretch's mode for a whole step (cached by
 * mode); *J the deepest level, -1 when there are too many. */
static const double *levels(span *s, int *J) {
  srv_plant *p = s->p;
  int idx = srv_mode_index(p, s->region);
  srv_switch_slot *sl = &p->sw_slot[idx % SRV_QSLOTS];
  if (sl->levels_mode != idx) {
    sl->deepest = srv_expm_levels(s->M, p->w, p->h_cache, SRV_TLEV_MAX, sl->levels);
    sl->levels_mode = idx;
  }
  *J = sl->deepest;
  return sl->levels;
}

/* x(t) = expm(M t) z for 0 <= t <= h_cache from the levels: t is taken
 * apart greedily into the level times h 2^-j (each subtraction exact: the
 * rest stays below twice the next level's time), the level maps applied to
 * z one by one, and the remainder r < h 2^-J (||M r|| < 1/2) by the Taylor
 * series on the vector, summed until its terms no longer change the sum. */
static void propagate(const srv_plant *p, const double *M, const double *L, int J, const double *z, double t,
                      double *x) {
  int n = p->n, w = p->w;
  double v[SRV_ZMAX], y[SRV_ZMAX], term[SRV_ZMAX], r = t;
  memcpy(v, z, sizeof(double) * w);
  for (int j = 0; j <= J && r > 0; j++) {
    double hj = ldexp(p->h_cache, -j);
    if (r < hj) continue;
    const double *E = L + (size_t)j * w * w;
    for (int i = 0; i < n; i++) { /* rows n.. of a level are those of the identity */
      double sum = 0;
      for (int k = 0; k < w; k++) sum += E[i * w + k] * v[k];
      y[i] = sum;
    }
    memcpy(v, y, sizeof(double) * n);
    r -= hj;
  }
  memcpy(x, v, sizeof(double) * n);
  if (r <= 0) return;
  memcpy(term, v, sizeof(double) * w);
  for (int k = 1; k < TAYLOR_MAX; k++) {
    double big = 0, size = 0;
    for (int i = 0; i < n; i++) { /* rows n.. of M are zero */
      double sum = 0;
      for (int c = 0; c < w; c++) sum += M[i * w + c] * term[c];
      y[i] = sum * r / k;
    }
    for (int i = 0; i < n; i++) {
      term[i] = y[i];
      x[i] += y[i];
      big = fmax(big, fabs(y[i]));
      size = fmax(size, fabs(x[i]));
    }
    term[n] = term[n + 1] = term[w - 1] = 0.0; /* the held inputs and the 1 (w - 1: d, or the 1 again) */
    if (!(big > 1e-18 * size)) break;
  }
}

/* x(t) on the stretch: kept, or expm(M t) z (then kept). */
static void state_at(span *s, double t, double *x) {
  int n = s->p->n, have = s->nmemo < MEMO ? s->nmemo : MEMO;
  for (int k = 0; k < have; k++)
    if (s->mt[k] == t) {
      memcpy(x, s->mx[k], sizeof(double) * n);
      return;
    }
  int J;
  const double *L = t <= s->p->h_cache ? levels(s, &J) : NULL;
  if (L && J >= 0) {
    propagate(s->p, s->M, L, J, s->z, t, x);
  } else {
    double Phi[SRV_NMAX * SRV_ZMAX];
    map_at(s->p, s->M, t, Phi);
    apply(Phi, n, s->p->w, s->z, x);
  }
  memo_put(s, t, x);
}

/* Maps to the scan points of a whole step in the stretch's mode (cached by
 * mode; the same times and matrix as state_at would use, so the same bits).
 * The quarter and the half step are squaring levels 2 and 1 of the step
 * (srv_expm_squarings decides, they are then srv_expm's result bit for
 * bit): only the three-quarter point takes a matrix exponential of its own. */
static const double *scan_maps(span *s) {
  srv_plant *p = s->p;
  int idx = srv_mode_index(p, s->region), w = p->w;
  srv_switch_slot *sl = &p->sw_slot[idx % SRV_QSLOTS];
  double *Q = sl->scan;
  if (sl->scan_mode != idx) {
    int J;
    const double *L = levels(s, &J);
    for (int i = 1; i < SCAN_POINTS; i++) {
      double t = p->h_cache * i / SCAN_POINTS;
      int j = SCAN_POINTS == 4 ? (i == 1 ? 2 : (i == 2 ? 1 : 0)) : 0;
      if (j > 0 && J >= j && srv_expm_squarings(s->M, w, t) == J - j)
        memcpy(Q + (size_t)(i - 1) * SRV_QMAP, L + (size_t)j * w * w, sizeof(double) * p->n * w);
      else
        map_at(p, s->M, t, Q + (size_t)(i - 1) * SRV_QMAP);
    }
    sl->scan_mode = idx;
  }
  return Q;
}

/* g(t) = side * (value_e(x(t)) - thr): <= 0 inside, > 0 past the crossing. */
static double guard(span *s, int e, int side, double thr, double t) {
  double x[SRV_NMAX];
  state_at(s, t, x);
  return side * (srv_elem_value(s->p, e, x) - thr);
}

/* Illinois false position for g on [a, b] with ga = g(a) <= 0 < gb = g(b);
 * returns the right end of the final bracket (a time at which the crossing
 * has happened). Every 4th step bisects, so a flat side cannot stall it. */
typedef double (*bracket_fn)(const void *ctx, double t);

static double illinois(bracket_fn g_at, const void *ctx, double a, double b, double ga, double gb, double tol) {
  int kept = 0;
  for (int it = 0; it < 200 && b - a > tol; it++) {
    double t = (it % 4 == 3) ? 0.5 * (a + b) : a - ga * (b - a) / (gb - ga);
    if (!(t > a && t < b)) t = 0.5 * (a + b);
    double g = g_at(ctx, t);
    if (g > 0) {
      b = t;
      gb = g;
      if (kept == -1) ga *= 0.5;
      kept = -1;
    } else {
      a = t;
      ga = g;
      if (kept == 1) gb *= 0.5;
      kept = 1;
    }
  }
  return b;
}

typedef struct guard_ctx {
  span *s;
  int e, side;
  double thr;
} guard_ctx;

static double guard_at(const void *ctx, double t) {
  const guard_ctx *c = ctx;
  return guard(c->s, c->e, c->side, c->thr, t);
}

/* The crossing of element e's guard in [a, b] (g(a) <= 0 < g(b)). */
static double locate(span *s, int e, int side, double thr, double a, double b, double tol) {
  guard_ctx c = {s, e, side, thr};
  double ga = guard(s, e, side, thr, a), gb = guard(s, e, side, thr, b); /* in this order: state_at caches */
  return illinois(guard_at, &c, a, b, ga, gb, tol);
}

/* The first scan interval [*ta, *tb] of [0, left] at whose end some element
 * is outside its region (the end of the step is known to be one, its state
 * kept); xa, xb the states at its ends. A whole step's scan points come from
 * the cached maps. */
static void first_interval(span *s, double left, double *ta, double *tb, double *xa, double *xb) {
  const srv_plant *p = s->p;
  const double *Q = left == p->h_cache ? scan_maps(s) : NULL;
  double thr;
  *ta = 0;
  memcpy(xa, s->z, sizeof(double) * p->n);
  for (int i = 1; i < SCAN_POINTS; i++) {
    double t = left * i / SCAN_POINTS;
    if (Q) {
      apply(Q + (size_t)(i - 1) * SRV_QMAP, p->n, p->w, s->z, xb);
      memo_put(s, t, xb);
    } else {
      state_at(s, t, xb);
    }
    for (int e = 0; e < p->nelem; e++)
      if (outside(p, e, s->region[e], xb, &thr)) {
        *tb = t;
        return;
      }
    *ta = t;
    memcpy(xa, xb, sizeof(double) * p->n);
  }
  *tb = left;
  state_at(s, left, xb);
}

/* Taylor coefficients of the state over [ta, ta + W] in the scaled time
 * s = (t - ta) / W: D[k] = M^k z(ta) W^k / k!, so x(ta + s W) = sum D[k] s^k.
 * Returns the number of terms, or 0 when the series has not converged to
 * rounding within TAYLOR_MAX terms (then the exact guard is used). */
static int taylor(const srv_plant *p, const double *M, const double *xa, const double *z, double W, double *D) {
  int w = p->w, small_prev = 0;
  double scale = 0;
  memcpy(D, xa, sizeof(double) * p->n);
  D[p->n] = z[p->n]; /* the held inputs u (, d) and the 1 (w - 1: d, or the 1 again) */
  D[p->n + 1] = z[p->n + 1];
  D[w - 1] = z[w - 1];
  for (int i = 0; i < p->n; i++) scale = fmax(scale, fabs(D[i]));
  for (int k = 1; k < TAYLOR_MAX; k++) {
    const double *prev = D + (k - 1) * w;
    double *cur = D + k * w, big = 0;
    for (int i = 0; i < w; i++) {
      double sum = 0;
      for (int j = 0; j < w; j++) sum += M[i * w + j] * prev[j];
      cur[i] = sum * W / k;
      big = fmax(big, fabs(cur[i]));
    }
    scale = fmax(scale, big);
    /* two negligible terms in a row: the rest (a factor W ||M|| / k smaller each) is below rounding */
    if (big <= 1e-18 * scale && small_prev) return k + 1;
    small_prev = big <= 1e-18 * scale;
  }
  return 0;
}

typedef struct poly_ctx {
  const double *c;
  int K, side;
  double thr;
} poly_ctx;

static double poly_at(const void *ctx, double t) {
  const poly_ctx *p = ctx;
  double g = 0;
  for (int k = p->K - 1; k >= 0; k--) g = g * t + p->c[k];
  return p->side * (g - p->thr);
}

/* The crossing of g(s) = side (sum c[k] s^k - thr) in [0, 1], g(0) <= 0. */
static double locate_poly(const double *c, int K, int side, double thr, double tol) {
  double gb = 0;
  for (int k = K - 1; k >= 0; k--) gb = gb + c[k];
  poly_ctx p = {c, K, side, thr};
  return illinois(poly_at, &p, 0, 1, side * (c[0] - thr), side * (gb - thr), tol);
}

/* Earliest crossing inside [ta, tb]: element, side, time. The crossing of
 * each element leaving its region by tb is located on the Taylor series of
 * the exact solution from ta (cheap, converged to rounding), or on the exact
 * solution itself if the series does not converge. */
static double earliest(span *s, double ta, double tb, const double *xa, const double *xb, double tol, int *e_out,
                       int *side_out) {
  const srv_plant *p = s->p;
  double best = tb, D[TAYLOR_MAX * SRV_ZMAX], c[TAYLOR_MAX];
  int K = -1, w = p->w;
  *e_out = -1;
  for (int e = 0; e < p->nelem; e++) {
    double thr, t;
    int side = outside(p, e, s->region[e], xb, &thr);
    if (!side) continue;
    if (K < 0) K = taylor(p, s->M, xa, s->z, tb - ta, D);
    if (K > 0) {
      for (int k = 0; k < K; k++) c[k] = srv_elem_value(p, e, D + k * w);
      t = ta + (tb - ta) * locate_poly(c, K, side, thr, tol / (tb - ta));
      /* The new mode needs the exact state past the crossing: where the
       * series and the exact solution disagree in the last bits, finish on
       * the exact solution (else the switch would be undone and retried). */
      if (t < tb && !(guard(s, e, side, thr, t) > 0)) t = locate(s, e, side, thr, t, tb, tol);
    } else {
      t = locate(s, e, side, thr, ta, tb, tol);
    }
    if (*e_out < 0 || t < best) {
      best = t;
      *e_out = e;
      *side_out = side;
    }
  }
  return best;
}

static int all_inside(const srv_plant *p, const int *region, const double *x) {
  for (int e = 0; e < p->nelem; e++)
    if (!srv_elem_inside(p, e, region[e], x)) return 0;
  return 1;
}

int srv_fast_step(srv_plant *p, double *x, int *region, double u, double d, double h, double event_tol,
                  long *nswitch, dyn_err *err) {
  int n = p->n;
  double left = h, z[SRV_ZMAX], x1[SRV_NMAX];
  span sp;
  settle(p, x, region, nswitch);
  for (int sw = 0; sw < MAX_SWITCHES_PER_STEP; sw++) {
    memcpy(z, x, sizeof(double) * n);
    z[n] = u;
    z[n + 1] = 1.0;
    z[n + 2] = d; /* read only when p->nd (w = n + 3); z has room for it either way */
    if (left == p->h_cache) {
      apply(srv_step_map(p, region), n, p->w, z, x1);
      if (all_inside(p, region, x1)) {
        memcpy(x, x1, sizeof(double) * n);
        return DYN_OK;
      }
    }
    span_init(&sp, p, region, z);
    if (left == p->h_cache) memo_put(&sp, left, x1);
    state_at(&sp, left, x1);
    if (left != p->h_cache && all_inside(p, region, x1)) {
      memcpy(x, x1, sizeof(double) * n);
      return DYN_OK;
    }
    double ta, tb, xa[SRV_NMAX], xb[SRV_NMAX];
    int e, side = 0;
    first_interval(&sp, left, &ta, &tb, xa, xb);
    double t = earliest(&sp, ta, tb, xa, xb, event_tol, &e, &side);
    if (e < 0) return dyn_err_set(err, DYN_EINTERNAL, "servo: mode switch detected but not located");
    state_at(&sp, t, x);
    region[e] += side;
    (*nswitch)++;
    settle(p, x, region, nswitch);
    left -= t;
    if (left <= 0) return DYN_OK;
  }
  return dyn_err_set(err, DYN_ESOLVER, "servo: more than %d friction/backlash mode switches in one %g s step",
                     MAX_SWITCHES_PER_STEP, h);
}
