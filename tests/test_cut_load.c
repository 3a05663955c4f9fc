/* The cutting process in the simulation (sim/process/cut_load.c): the axis
 * loads against the forces and torques computed by hand at the zero pose of
 * the rotary axes (virtual work against statics), the deflection at the
 * measuring points against the cantilever integrated numerically from the
 * point-load formula, and a cut without forces. */
#include "testutil.h"
#include "fixtures.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dynacc/sim/contour/contour.h"
#include "dynacc/sim/geometry/kin.h"
#include "dynacc/sim/planning/fineipo.h"
#include "dynacc/sim/planning/pass.h"
#include "dynacc/sim/process/cut_load.h"
#include "dynacc/sim/simulate.h"

/* Three samples along X at the rotary axes' zero pose, 13.3 mm/s. */
static sim_traj zero_pose_traj(const sim_traj *plan, int i) {
  sim_traj t;
  dyn_err err;
  if (sim_traj_alloc(&t, 3, plan->dt, &err)) fail_msg("%s", err.msg);
  for (int k = 0; k < 3; k++) {
    memcpy(t.q + k * SIM_NAXES, plan->q + (size_t)i * SIM_NAXES, SIM_NAXES * sizeof(double));
    t.q[k * SIM_NAXES + SIM_A] = t.q[k * SIM_NAXES + SIM_B] = 0;
    t.q[k * SIM_NAXES + SIM_X] += k * 13.3e-3 * plan->dt;
    t.u[k] = plan->u[i];
  }
  return t;
}

/* At A = B = 0 (no set-up rotation) the workpiece frame is parallel to the
 * bed's: X and Y carry the tool (load = the force on it), Z, A and B the
 * workpiece (load = the reaction, -F, and its torque about the axis lines). */
static void test_axis_loads_statics(void **state) {
  (void)state;
  sim_machine m;
  sim_piece pc;
  sim_toolpath tp;
  tu_piece_load(SIM_PIECE_S, &m, &pc, &tp);
  dyn_err err;
  sim_traj plan;
  if (sim_pass_plan(&m, &tp.pass[0], NULL, 0, &plan, &err)) fail_msg("%s", err.msg);
  for (int which = 1; which <= 3; which++) {
    sim_traj t = zero_pose_traj(&plan, which * plan.n / 4), load;
    sim_cut_state st;
    if (sim_cut_state_at(&m, &pc, &tp.pass[0], &t, 1, &st, &err)) fail_msg("%s", err.msg);
    if (sim_cut_pass_loads(&m, &pc, &tp.pass[0], &t, &load, &err)) fail_msg("%s", err.msg);
    sim_vec3 f = st.force, c = sim_v3_axpy(st.load.z_action, st.axis, st.tip), pa, da, pb, db;
    sim_kin_axis_line(&m.kin, SIM_A, &pa, &da);
    sim_kin_axis_line(&m.kin, SIM_B, &pb, &db);
    sim_vec3 react = sim_v3_scale(f, -1);
    double want[SIM_NAXES] = {f.x, f.y, -f.z, sim_v3_dot(da, sim_v3_cross(sim_v3_sub(c, pa), react)),
                              sim_v3_dot(db, sim_v3_cross(sim_v3_sub(c, pb), react))};
    printf("force %.2f %.2f %.2f N; loads X %.3f N Y %.3f N Z %.3f N A %.4f N m B %.4f N m\n", f.x, f.y, f.z,
           load.q[SIM_NAXES + 0], load.q[SIM_NAXES + 1], load.q[SIM_NAXES + 2], load.q[SIM_NAXES + 3],
           load.q[SIM_NAXES + 4]);
    assert_true(sim_v3_norm(f) > 10); /* a real cut */
    for (int ax = 0; ax < SIM_NAXES; ax++)
      assert_close(load.q[SIM_NAXES + ax], want[ax], 1e-5 * sim_v3_norm(f), 1e-6, sim_axis_names[ax]);
    sim_traj_free(&t);
    sim_traj_free(&load);
  }
  sim_traj_free(&plan);
  tu_piece_free(&pc, &tp);
}

/* Cantilever of length L clamped at the holder face, x from the clamp: a
 * point load P at x = a bends it at x by P x^2 (3a - x) / 6EI (x <= a) or
 * P a^2 (3x - a) / 6EI (x > a); the uniform load over the band by Simpson's
 * rule over a. Plus the springs at the gauge line, holder length h: F / k
 * and the rotation F (h + L - z_c) / k_rot times the arm (h + L - z). */
static double cantilever(const sim_cut_tool *t, double f, double z_lo, double z_hi, double z) {
  double d = t->bend_factor * t->diameter, ei = t->youngs * M_PI * pow(d, 4) / 64, len = t->stickout;
  double x = len - z, sum = 0;
  const int n = 2000;
  for (int k = 0; k <= n; k++) {
    double a = len - (z_lo + (z_hi - z_lo) * k / n), w = (k == 0 || k == n) ? 1 : (k % 2 ? 4 : 2);
    double y = x <= a ? x * x * (3 * a - x) : a * a * (3 * x - a);
    sum += w * y;
  }
  double beam = f / (z_hi - z_lo) * sum * (z_hi - z_lo) / (3.0 * n) / (6 * ei);
  double zc = 0.5 * (z_lo + z_hi), h = t->holder_length;
  return beam + f / t->k_radial + f * (h + len - zc) * (h + len - z) / t->k_rot;
}

static void test_deflection_cantilever(void **state) {
  (void)state;
  sim_machine m;
  sim_piece pc;
  sim_toolpath tp;
  tu_piece_load(SIM_PIECE_S, &m, &pc, &tp);
  dyn_err err;
  sim_cut_material mat;
  sim_cut_tool tool;
  sim_cut_from_machine(&m, &mat, &tool);
  int checked = 0;
  for (int p = 0; p < tp.npass; p++) {
    sim_traj cmd, set;
    if (sim_pass_plan(&m, &tp.pass[p], NULL, 0, &cmd, &err)) fail_msg("%s", err.msg);
    if (sim_fine_interp(&cmd, m.ctl.posctrl_cycle, &set, &err)) fail_msg("%s", err.msg);
    int *gen = malloc((size_t)pc.npts * sizeof *gen);
    double *dev = calloc((size_t)pc.npts, sizeof *dev), *defl = calloc((size_t)pc.npts, sizeof *defl);
    sim_contour_opts co = {sim_v3(0, 0, 0), 0, gen, NULL};
    if (sim_contour_eval(&m, &pc, &tp.pass[p], &set, &co, dev, &err)) fail_msg("%s", err.msg);
    if (sim_cut_pass_deflection(&m, &pc, &tp.pass[p], &set, gen, defl, &err)) fail_msg("%s", err.msg);
    for (int k = 0; k < pc.npts; k++) {
      if (pc.pts[k].surface != tp.pass[p].surface) continue;
      sim_cut_state st;
      if (sim_cut_state_at(&m, &pc, &tp.pass[p], &set, gen[k], &st, &err)) fail_msg("%s", err.msg);
      double z = sim_v3_dot(sim_v3_sub(pc.pts[k].p, st.tip), st.axis);
      double dx = cantilever(&tool, st.load.f[0], st.load.z_lo, st.load.z_hi, z);
      double dy = cantilever(&tool, st.load.f[1], st.load.z_lo, st.load.z_hi, z);
      double want = sim_v3_dot(sim_v3_add(sim_v3_scale(st.ex, dx), sim_v3_scale(st.ey, dy)), pc.pts[k].n);
      assert_close(defl[k], want, 1e-12, 1e-6, "deflection at a measuring point");
      /* the radial force pushes the tool off the wall: material left */
      assert_true(defl[k] > 0);
      checked++;
    }
    free(gen);
    free(dev);
    free(defl);
    sim_traj_free(&cmd);
    sim_traj_free(&set);
  }
  assert_int_equal(checked, pc.npts);
  tu_piece_free(&pc, &tp);
}

/* Without cutting forces (radial depth 0) nothing is deflected and no load
 * reaches the servo: the run equals the contour error of the actual motion. */
static void test_no_forces(void **state) {
  (void)state;
  sim_machine m;
  sim_piece pc;
  sim_toolpath tp;
  tu_piece_load(SIM_PIECE_S, &m, &pc, &tp);
  m.proc.radial_depth = 0;
  dyn_err err;
  sim_result r;
  if (sim_run(&m, NULL, &r, &err)) fail_msg("%s", err.msg);
  for (int k = 0; k < r.piece.npts; k++) assert_true(r.defl[k] == 0);
  assert_true(r.defl_max_abs == 0);
  sim_result_free(&r);
  tu_piece_free(&pc, &tp);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_axis_loads_statics),
      cmocka_unit_test(test_deflection_cantilever),
      cmocka_unit_test(test_no_forces),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
