/* The continuous plant of one axis and its piecewise-linear modes
 * (docs/servo-model.md, "Mechanics"). */
#include "servo_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int positive(double v) { return isfinite(v) && v > 0; }

static int check_axis(const sim_axis *a, int axis, dyn_err *err) {
  const char *nm = sim_axis_names[axis];
  const struct { const char *name; double v; } need[] = {
      {"motor_inertia", a->motor_inertia}, {"load_mass", a->load_mass}, {"t_current_ms", a->t_current},
      {"kvp", a->kvp}, {"ti_ms", a->ti}, {"kv", a->kv}, {"torque_max", a->torque_max},
      {"vel_loop", a->vel_loop}};
  for (size_t i = 0; i < sizeof need / sizeof need[0]; i++)
    if (!positive(need[i].v))
      return dyn_err_set(err, DYN_EINVAL, "servo: %s.%s: %g must be positive", nm, need[i].name, need[i].v);
  if ((a->motor_friction > 0 || a->load_friction > 0 || a->worm_friction > 0) && !positive(a->friction_vel))
    return dyn_err_set(err, DYN_EINVAL, "servo: %s.friction_vel: %g must be positive when there is friction", nm,
                       a->friction_vel);
  if (!sim_axis_is_rotary(axis)) {
    if (!positive(a->screw_lead) || !positive(a->axial_stiffness))
      return dyn_err_set(err, DYN_EINVAL, "servo: %s.screw_lead_mm and %s.axial_stiffness must be positive", nm, nm);
    return DYN_OK;
  }
  if (!positive(a->gear_ratio) || !positive(a->worm_ratio) || !positive(a->worm_inertia) ||
      !positive(a->gear_stiffness) || !positive(a->mesh_stiffness))
    return dyn_err_set(err, DYN_EINVAL,
                       "servo: %s: gear_ratio, worm_ratio, worm_inertia, gear_stiffness and mesh_stiffness "
                       "must be positive",
                       nm);
  return DYN_OK;
}

static void set_body(srv_plant *p, int b, double J, double d, double f, double fv) {
  p->inertia[b] = J;
  p->damping[b] = d;
  p->fric[b] = (srv_fric){b, f, fv};
}

static void build_linear(srv_plant *p, const sim_axis *a) {
  double r = a->screw_lead / (2.0 * M_PI);
  p->nbody = 2;
  p->motor_per_load = 1.0 / r;
  set_body(p, 0, a->motor_inertia, a->motor_damping, a->motor_friction, a->friction_vel / r);
  set_body(p, 1, a->load_mass, a->load_damping, a->load_friction, a->friction_vel);
  p->ntrans = 1;
  p->trans[0] = (srv_trans){0, 1, r, a->axial_stiffness, a->axial_damping, 0.5 * a->backlash};
}

static void build_rotary(srv_plant *p, const sim_axis *a) {
  double rg = a->gear_ratio, rw = a->worm_ratio;
  p->nbody = 3;
  p->motor_per_load = rg * rw;
  set_body(p, 0, a->motor_inertia, a->motor_damping, a->motor_friction, a->friction_vel * rg * rw);
  set_body(p, 1, a->worm_inertia, a->worm_damping, a->worm_friction, a->friction_vel * rw);
  set_body(p, 2, a->load_mass, a->load_damping, a->load_friction, a->friction_vel);
  p->ntrans = 2;
  p->trans[0] = (srv_trans){0, 1, 1.0 / rg, a->gear_stiffness, a->gear_damping, 0.0};
  p->trans[1] = (srv_trans){1, 2, 1.0 / rw, a->mesh_stiffness, a->mesh_damping, 0.5 * a->backlash};
}

int srv_plant_init(srv_plant *p, const sim_axis *a, int axis, double h, int nd, dyn_err *err) {
  memset(p, 0, sizeof *p);
  int rc = check_axis(a, axis, err);
  if (rc) return rc;
  p->axis = axis;
  p->rotary = sim_axis_is_rotary(axis);
  if (p->rotary)
    build_rotary(p, a);
  else
    build_linear(p, a);
  p->n = 2 * p->nbody + 1;
  p->nd = nd ? 1 : 0;
  p->w = p->n + 2 + p->nd;
  p->t_current = a->t_current;
  p->encoder = a->encoder;
  p->nfric = p->nbody;
  p->nelem = p->nfric + p->ntrans;
  p->nmodes = 1;
  for (int e = 0; e < p->nelem; e++) {
    p->can_switch[e] = e < p->nfric ? p->fric[e].f > 0 : p->trans[e - p->nfric].half_gap > 0;
    p->nmodes *= 3;
  }
  p->h_cache = h;
  int w = p->w;
  size_t lev = (size_t)(SRV_TLEV_MAX + 1) * w * w, per_slot = SRV_QUARTERS * SRV_QMAP + lev;
  p->step_pool = malloc(sizeof *p->step_pool * (size_t)p->nmodes * p->n * w);
  p->step_map = calloc((size_t)p->nmodes, sizeof *p->step_map);
  p->sw_pool = malloc(sizeof *p->sw_pool * SRV_QSLOTS * per_slot);
  if (!p->step_pool || !p->step_map || !p->sw_pool) {
    srv_plant_free(p);
    return dyn_err_set(err, DYN_ENOMEM, "servo: %s: out of memory for the mode maps", sim_axis_names[axis]);
  }
  for (int i = 0; i < SRV_QSLOTS; i++) {
    srv_switch_slot *sl = &p->sw_slot[i];
    sl->scan_mode = sl->levels_mode = -1;
    sl->scan = p->sw_pool + (size_t)i * per_slot;
    sl->levels = sl->scan + SRV_QUARTERS * SRV_QMAP;
  }
  return DYN_OK;
}

void srv_plant_free(srv_plant *p) {
  if (!p) return;
  free(p->step_pool);
  free(p->step_map);
  free(p->sw_pool);
  p->step_pool = NULL;
  p->step_map = NULL;
  p->sw_pool = NULL;
  for (int i = 0; i < SRV_QSLOTS; i++) p->sw_slot[i].scan = p->sw_slot[i].levels = NULL;
}

/* Adds the transmission force of t (mode region r) to the speed rows of its
 * two bodies. */
static void add_trans(const srv_plant *p, const srv_trans *t, int r, double *M) {
  int w = p->w;
  if (t->half_gap > 0 && r == 1) return; /* in the gap: no force */
  double sigma = t->half_gap > 0 ? (r == 2 ? 1.0 : -1.0) : 0.0;
  double fx[SRV_ZMAX] = {0};
  fx[2 * t->b1] = t->k * t->a1;
  fx[2 * t->b2] = -t->k;
  fx[2 * t->b1 + 1] = t->c * t->a1;
  fx[2 * t->b2 + 1] = -t->c;
  fx[p->n + 1] = -sigma * t->k * t->half_gap;
  double g2 = 1.0 / p->inertia[t->b2], g1 = -t->a1 / p->inertia[t->b1];
  for (int j = 0; j < w; j++) {
    M[(2 * t->b2 + 1) * w + j] += g2 * fx[j];
    M[(2 * t->b1 + 1) * w + j] += g1 * fx[j];
  }
}

static void add_fric(const srv_plant *p, const srv_fric *f, int r, double *M) {
  int w = p->w, row = 2 * f->body + 1;
  double J = p->inertia[f->body];
  if (f->f <= 0) return;
  if (r == 1)
    M[row * w + row] -= f->f / f->fv / J;
  else
    M[row * w + p->n + 1] += (r == 0 ? 1.0 : -1.0) * f->f / J;
}

void srv_system(const srv_plant *p, const int *region, double *M) {
  int n = p->n, w = p->w;
  memset(M, 0, sizeof(double) * w * w);
  for (int b = 0; b < p->nbody; b++) {
    M[(2 * b) * w + 2 * b + 1] = 1.0;
    M[(2 * b + 1) * w + 2 * b + 1] = -p->damping[b] / p->inertia[b];
  }
  M[1 * w + n - 1] = 1.0 / p->inertia[0];
  M[(n - 1) * w + n - 1] = -1.0 / p->t_current;
  M[(n - 1) * w + n] = 1.0 / p->t_current;
  for (int e = 0; e < p->nfric; e++) add_fric(p, &p->fric[e], region[e], M);
  for (int e = 0; e < p->ntrans; e++) add_trans(p, &p->trans[e], region[p->nfric + e], M);
  /* the load disturbance: a force (torque) d on the load body, column n + 2 */
  if (p->nd) M[(2 * (p->nbody - 1) + 1) * w + n + 2] = 1.0 / p->inertia[p->nbody - 1];
}

double srv_elem_value(const srv_plant *p, int e, const double *x) {
  if (e < p->nfric) return x[2 * p->fric[e].body + 1];
  const srv_trans *t = &p->trans[e - p->nfric];
  return t->a1 * x[2 * t->b1] - x[2 * t->b2];
}

void srv_elem_bounds(const srv_plant *p, int e, double *lo, double *hi) {
  double h = e < p->nfric ? p->fric[e].fv : p->trans[e - p->nfric].half_gap;
  *lo = -h;
  *hi = h;
}

int srv_elem_inside(const srv_plant *p, int e, int region, const double *x) {
  if (!p->can_switch[e]) return 1;
  double lo, hi, v = srv_elem_value(p, e, x);
  srv_elem_bounds(p, e, &lo, &hi);
  if (region == 0) return v <= lo;
  if (region == 2) return v >= hi;
  return v >= lo && v <= hi;
}


void srv_equilibrium(const srv_plant *p, double s0, int dir, double bc, double *x, int *region) {
  memset(x, 0, sizeof(double) * p->n);
  double pos[3];
  if (p->encoder == SIM_ENC_MOTOR) {
    pos[0] = (s0 + dir * 0.5 * bc) * p->motor_per_load;
    for (int i = 0; i < p->ntrans; i++) {
      const srv_trans *t = &p->trans[i];
      pos[t->b2] = t->a1 * pos[t->b1] - dir * t->half_gap;
    }
  } else {
    pos[p->nbody - 1] = s0;
    for (int i = p->ntrans - 1; i >= 0; i--) {
      const srv_trans *t = &p->trans[i];
      pos[t->b1] = (pos[t->b2] + dir * t->half_gap) / t->a1;
    }
  }
  for (int b = 0; b < p->nbody; b++) x[2 * b] = pos[b];
  for (int e = 0; e < p->nelem; e++)
    region[e] = (e >= p->nfric && p->can_switch[e]) ? (dir > 0 ? 2 : 0) : (e >= p->nfric ? 2 : 1);
}
