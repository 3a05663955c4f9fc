/* The cutting process along a pass: forces, axis loads, deflection (cut_load.h). */
#include "dynacc/sim/process/cut_load.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/sim/geometry/kin.h"

void sim_cut_from_machine(const sim_machine *m, sim_cut_material *mat, sim_cut_tool *tool) {
  const sim_process *p = &m->proc;
  *mat = (sim_cut_material){p->ktc, p->krc, p->kac, p->kte, p->kre, p->kae};
  sim_cut_tool_init(tool);
  tool->diameter = p->cutter_diameter;
  tool->teeth = p->teeth;
  tool->helix = p->helix;
  tool->stickout = p->stickout;
  tool->holder_length = m->kin.tool_length - p->stickout;
  tool->bend_factor = p->bend_factor;
  tool->youngs = p->tool_modulus;
  tool->k_radial = p->spindle_k;
  tool->k_rot = p->spindle_krot;
}

int sim_cut_active(const sim_machine *m, const sim_path *path) {
  return m->proc.radial_depth > 0 && path->surface >= 0;
}

/* Pose at sample i (clamped to the motion). */
static void pose(const sim_kin_cache *kc, const sim_traj *t, int i, sim_vec3 *tip, sim_vec3 *axis) {
  i = i < 0 ? 0 : (i >= t->n ? t->n - 1 : i);
  sim_fk_cached(kc, t->q + (size_t)i * SIM_NAXES, tip, axis);
}

/* The wall at the pass's path parameter p: bottom point, ruling (bottom to
 * top) and outward unit normal. */
static void wall(const sim_piece *pc, const sim_path *path, double p, sim_vec3 *bottom, sim_vec3 *ruling,
                 sim_vec3 *normal) {
  const sim_surface *s = &pc->surf[path->surface];
  double u = sim_path_param_of(path, p);
  u = u < s->u0 ? s->u0 : (u > s->u1 ? s->u1 : u);
  sim_vec3 su, sv;
  sim_surface_eval(s, u, 0.0, bottom, &su, &sv);
  *ruling = sv;
  *normal = sim_v3_unit(sim_v3_scale(sim_v3_cross(su, sv), (double)s->side));
}

/* Tool frame x: the tip's velocity across the tool axis (the wall's tangent
 * when it does not move); y = z x x. */
static void tool_frame(sim_vec3 vel, sim_vec3 axis, sim_vec3 normal, sim_vec3 *ex, sim_vec3 *ey) {
  sim_vec3 vp = sim_v3_sub(vel, sim_v3_scale(axis, sim_v3_dot(vel, axis)));
  if (!(sim_v3_norm(vp) > 0)) vp = sim_v3_cross(normal, axis);
  *ex = sim_v3_unit(vp);
  *ey = sim_v3_cross(axis, *ex);
}

/* What every sample of a pass shares: the machine, its prepared kinematics,
 * the material and the tool (made once, not per sample). */
typedef struct cut_ctx {
  const sim_machine *m;
  sim_kin_cache kc;
  sim_cut_material mat;
  sim_cut_tool tool;
} cut_ctx;

static void ctx_init(cut_ctx *c, const sim_machine *m) {
  c->m = m;
  sim_kin_prepare(&m->kin, &c->kc);
  sim_cut_from_machine(m, &c->mat, &c->tool);
}

/* The poses of samples i - 1, i, i + 1 (clamped to the motion): tip and axis. */
typedef struct pose3 {
  sim_vec3 tip[3], axis[3];
} pose3;

static void pose3_at(const sim_kin_cache *kc, const sim_traj *t, int i, pose3 *p) {
  for (int k = 0; k < 3; k++) pose(kc, t, i - 1 + k, &p->tip[k], &p->axis[k]);
}

/* p from sample i - 1's to sample i's: one new pose (the same values as pose3_at). */
static void pose3_next(const sim_kin_cache *kc, const sim_traj *t, int i, pose3 *p) {
  p->tip[0] = p->tip[1], p->axis[0] = p->axis[1];
  p->tip[1] = p->tip[2], p->axis[1] = p->axis[2];
  pose(kc, t, i + 1, &p->tip[2], &p->axis[2]);
}

/* The cutting state at sample i of t from the poses p of samples i - 1, i, i + 1. */
static int state_poses(const cut_ctx *c, const sim_piece *pc, const sim_path *path, const sim_traj *t, int i,
                       const pose3 *p, sim_cut_state *st, dyn_err *err) {
  const sim_machine *m = c->m;
  sim_vec3 ta = p->tip[0], tb = p->tip[2], bottom, ruling, normal;
  st->tip = p->tip[1], st->axis = p->axis[1];
  int span = (i + 1 < t->n ? i + 1 : t->n - 1) - (i > 0 ? i - 1 : 0);
  sim_vec3 vel = span > 0 ? sim_v3_scale(sim_v3_sub(tb, ta), 1.0 / (span * t->dt)) : (sim_vec3){0, 0, 0};
  wall(pc, path, t->u[i], &bottom, &ruling, &normal);
  tool_frame(vel, st->axis, normal, &st->ex, &st->ey);
  double z_top = fmin(m->proc.flute_length, c->tool.stickout);
  double z0 = fmin(fmax(0.0, sim_v3_dot(sim_v3_sub(bottom, st->tip), st->axis)), 0.5 * z_top);
  double ap = fmin(sim_v3_norm(ruling), z_top - z0);
  double speed = sim_v3_norm(sim_v3_sub(vel, sim_v3_scale(st->axis, sim_v3_dot(vel, st->axis))));
  double ft = speed / (m->proc.teeth * m->proc.spindle_rpm / 60.0);
  /* the wall lies at -normal: on -y of the tool frame the flutes leave it (climb) */
  sim_cut_engagement e = {m->proc.radial_depth, ap, z0, fmax(ft, SIM_CUT_C_MIN),
                          sim_v3_dot(normal, st->ey) > 0 ? SIM_CUT_DOWN : SIM_CUT_UP};
  int rc = sim_cut_load_mean(&c->mat, &c->tool, &e, &st->load, err);
  if (rc) return dyn_err_prefix(err, "cutting forces");
  double scale = ft < SIM_CUT_C_MIN ? ft / SIM_CUT_C_MIN : 1.0;
  for (int k = 0; k < 3; k++) st->load.f[k] *= scale;
  st->force = sim_v3_add(sim_v3_add(sim_v3_scale(st->ex, st->load.f[0]), sim_v3_scale(st->ey, st->load.f[1])),
                         sim_v3_scale(st->axis, st->load.f[2]));
  return DYN_OK;
}

static int state_kc(const cut_ctx *c, const sim_piece *pc, const sim_path *path, const sim_traj *t, int i,
                    sim_cut_state *st, dyn_err *err) {
  pose3 p;
  pose3_at(&c->kc, t, i, &p);
  return state_poses(c, pc, path, t, i, &p, st, err);
}

int sim_cut_state_at(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *t, int i,
                     sim_cut_state *st, dyn_err *err) {
  if (!m || !pc || !path || !t || !st || i < 0 || i >= t->n || path->surface < 0 || path->surface >= pc->nsurf)
    return dyn_err_set(err, DYN_EINVAL, "cutting forces: bad arguments");
  cut_ctx c;
  ctx_init(&c, m);
  return state_kc(&c, pc, path, t, i, st, err);
}

/* The contact point (line of action on the tool) for axis positions q. */
static sim_vec3 contact(const sim_kin_cache *kc, const double *q, double z_action) {
  sim_vec3 tip, axis;
  sim_fk_cached(kc, q, &tip, &axis);
  return sim_v3_axpy(z_action, axis, tip);
}

/* Generalised forces: F . d(contact)/dq_ax by forward differences (the
 * contact point at q itself from the state's pose). */
static void axis_loads(const sim_kin_cache *kc, const double *q, const sim_cut_state *st, double *out) {
  const double step = 1e-7;
  sim_vec3 c0 = sim_v3_axpy(st->load.z_action, st->axis, st->tip);
  for (int ax = 0; ax < SIM_NAXES; ax++) {
    double qq[SIM_NAXES];
    memcpy(qq, q, sizeof qq);
    qq[ax] += step;
    sim_vec3 d = sim_v3_scale(sim_v3_sub(contact(kc, qq, st->load.z_action), c0), 1.0 / step);
    out[ax] = sim_v3_dot(st->force, d);
  }
}

int sim_cut_pass_loads(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *t,
                       sim_traj *out, dyn_err *err) {
  int rc = sim_traj_alloc(out, t->n, t->dt, err);
  if (rc) return rc;
  memcpy(out->u, t->u, (size_t)t->n * sizeof *out->u);
  if (!sim_cut_active(m, path)) return DYN_OK;
  cut_ctx c;
  ctx_init(&c, m);
  pose3 p;
  for (int i = 0; i < t->n; i++) {
    sim_cut_state st;
    if (i == 0) pose3_at(&c.kc, t, 0, &p);
    else pose3_next(&c.kc, t, i, &p);
    rc = state_poses(&c, pc, path, t, i, &p, &st, err);
    if (rc) {
      sim_traj_free(out);
      return rc;
    }
    axis_loads(&c.kc, t->q + (size_t)i * SIM_NAXES, &st, out->q + (size_t)i * SIM_NAXES);
  }
  return DYN_OK;
}

int sim_cut_loads_fine(const sim_traj *load, double dt, sim_traj *out, dyn_err *err) {
  int r = (int)lround(load->dt / dt), n = (load->n - 1) * r + 1;
  int rc = sim_traj_alloc(out, n, dt, err);
  if (rc) return rc;
  for (int i = 0; i < n; i++) {
    int k = i / r, k1 = k + 1 < load->n ? k + 1 : k;
    double f = (double)(i - k * r) / r;
    for (int ax = 0; ax < SIM_NAXES; ax++) {
      double a = load->q[(size_t)k * SIM_NAXES + ax], b = load->q[(size_t)k1 * SIM_NAXES + ax];
      out->q[(size_t)i * SIM_NAXES + ax] = a + f * (b - a);
    }
  }
  return DYN_OK;
}

int sim_cut_pass_deflection(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *act,
                            const int *gen, double *defl, dyn_err *err) {
  cut_ctx c;
  ctx_init(&c, m);
  for (int k = 0; k < pc->npts; k++) {
    const sim_mpoint *pt = &pc->pts[k];
    if (pt->surface != path->surface) continue;
    defl[k] = 0;
    if (!sim_cut_active(m, path) || gen[k] < 0) continue;
    sim_cut_state st;
    int rc = state_kc(&c, pc, path, act, gen[k], &st, err);
    if (rc) return dyn_err_prefix(err, "point %d", k + 1);
    double z = fmin(fmax(sim_v3_dot(sim_v3_sub(pt->p, st.tip), st.axis), 0.0), c.tool.stickout), d[2];
    rc = sim_cut_deflection(&c.tool, st.load.f, st.load.z_lo, st.load.z_hi, z, d, err);
    if (rc) return dyn_err_prefix(err, "tool deflection at point %d", k + 1);
    defl[k] = sim_v3_dot(sim_v3_add(sim_v3_scale(st.ex, d[0]), sim_v3_scale(st.ey, d[1])), pt->n);
  }
  return DYN_OK;
}
