/* The cutting process along a pass (docs/cutting-forces.md, "In the
 * simulation"): the mean flank-milling force at every commanded sample, the
 * load it puts on every axis through the kinematics (the servo rejects it),
 * and the tool's deflection at the measuring points (defl, part of dev).
 *
 * Engagement: the cutter's flank on the pass's wall, radial depth
 * process.radial_depth_mm, the flute engaged over the wall's ruling from the
 * tip upward (at most flute_length); feed per tooth from the tool tip's
 * speed relative to the workpiece, process.teeth and spindle_rpm (M3:
 * clockwise seen from the spindle); up or down milling follows from the side
 * of the wall and the direction of travel. The mean force of a tooth period
 * is used (the teeth are not resolved). Below SIM_CUT_C_MIN per tooth the
 * force falls linearly to zero (no chip, no force at standstill). */
#ifndef DYNACC_SIM_PROCESS_CUT_LOAD_H
#define DYNACC_SIM_PROCESS_CUT_LOAD_H

#include "dynacc/util/err.h"
#include "dynacc/sim/geometry/path.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/machine.h"
#include "dynacc/sim/planning/traj.h"
#include "dynacc/sim/process/cutting.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SIM_CUT_C_MIN 1e-6 /* m per tooth */

/* The material and tool of m's process fields (tool holder length =
 * kinematics.tool_length - process.stickout). */
void sim_cut_from_machine(const sim_machine *m, sim_cut_material *mat, sim_cut_tool *tool);

/* Does m cut with forces (process.radial_depth_mm > 0) on this pass (a wall:
 * path->surface >= 0)? */
int sim_cut_active(const sim_machine *m, const sim_path *path);

/* The cutting state at sample i of the motion t (axis positions, m and rad,
 * at t->dt) on pass `path` of piece pc: the mean force on the tool in the
 * workpiece frame (N), the tool frame (x feed, y = z x x, z tool axis), the
 * load and its band. */
typedef struct sim_cut_state {
  sim_vec3 tip, axis;      /* pose, workpiece frame */
  sim_vec3 ex, ey;         /* tool frame x (feed) and y */
  sim_cut_load load;       /* mean force in the tool frame, band, line of action */
  sim_vec3 force;          /* the same force in the workpiece frame, N */
} sim_cut_state;

int sim_cut_state_at(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *t, int i,
                     sim_cut_state *st, dyn_err *err);

/* The loads of a pass: out (allocated here, sim_traj_free) has t->n samples
 * at t->dt, out->q[i SIM_NAXES + ax] the force (N, linear axes) or torque
 * (N m, rotary axes) the cutting puts on axis ax in its + direction: the
 * mean force at the line of action times d(contact point)/dq_ax (virtual
 * work; the reaction on the workpiece side included). out->u = t->u. Zero
 * without cutting forces (sim_cut_active). */
int sim_cut_pass_loads(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *t,
                       sim_traj *out, dyn_err *err);

/* The loads of sim_cut_pass_loads (at the interpolation cycle) for the
 * servo: linearly interpolated to the position-control cycle dt (load->dt a
 * whole multiple of it), (load->n - 1) load->dt / dt + 1 samples, as many as
 * the servo's setpoints of the same commands; out allocated here. */
int sim_cut_loads_fine(const sim_traj *load, double dt, sim_traj *out, dyn_err *err);

/* The tool's deflection at every measuring point of this pass, along its
 * outward normal (m; positive = the tool pushed off the wall, material
 * left): the cantilever and holder under the mean force at the sample gen[k]
 * of the actual motion act that generates point k (from sim_contour_eval),
 * evaluated at the point's height along the tool. defl has pc->npts
 * entries; only this pass's points are written (0 without cutting forces). */
int sim_cut_pass_deflection(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *act,
                            const int *gen, double *defl, dyn_err *err);

#ifdef __cplusplus
}
#endif

#endif
