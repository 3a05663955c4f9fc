/* Kinematics of the [w B A Z b X Y t] five-axis machine (method.md sec. 1).
 * Axis vectors are double q[SIM_NAXES] = {X, Y, Z, A, B} in SI (m, rad). */
#ifndef SIM_KIN_H
#define SIM_KIN_H

#include "dynacc/err.h"
#include "sim/geom.h"
#include "sim/machine.h"

/* |cos A| below this is treated as the A = +-90 deg singularity by the
 * inverse kinematics (B is undetermined there). */
#define SIM_IK_SINGULAR_COS_DEFAULT 1e-4

/* Forward kinematics: axis positions -> tool tip and unit tool axis (tip
 * towards spindle) in the workpiece frame. Never fails. tip or axis may be NULL. */
void sim_fk(const sim_kinematics *k, const double q[SIM_NAXES], sim_vec3 *tip, sim_vec3 *axis);

/* The same through the product of 4x4 homogeneous transforms (slow; the
 * reference the closed form is tested against). */
void sim_fk_transforms(const sim_kinematics *k, const double q[SIM_NAXES], sim_vec3 *tip, sim_vec3 *axis);

/* Inverse kinematics in closed form: tip + tool axis (need not be unit) in the
 * workpiece frame -> axis positions q.
 * q_prev: the previous point of a path, or NULL for the first one. With
 * q_prev the branch (cos A > 0 or < 0) and the 2 pi turn of B nearest to
 * q_prev are chosen, so axes stay continuous along a path (B may run past
 * +-180 deg where its travel allows). Without it the branch inside the
 * travel limits with |A| smallest is chosen, B in (-pi, pi] shifted by
 * 2 pi n into travel if needed.
 * Returns DYN_OK; DYN_ESINGULAR (with the A angle in the message) when
 * |cos A| < SIM_IK_SINGULAR_COS_DEFAULT; DYN_ETRAVEL (naming the axis, the
 * value and its limits in mm/deg) when no branch is inside the travel limits
 * of m. */
int sim_ik(const sim_machine *m, sim_vec3 tip, sim_vec3 axis, const double *q_prev, double q[SIM_NAXES],
           dyn_err *err);

#endif
