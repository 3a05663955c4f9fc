/* The post-processor: cutter locations -> axis program (inverse kinematics). */
#ifndef SIM_POST_H
#define SIM_POST_H

#include <stdio.h>

#include "dynacc/err.h"
#include "sim/machine.h"
#include "sim/toolpath.h"

/* Writes the axis program of every pass of tp as CSV, one row per cutter
 * location about every `step` metres of tool-tip path:
 * `pass,u,x,y,z,i,j,k,X,Y,Z,A,B` (CL tip in mm in the workpiece frame, unit
 * tool axis, axis positions in mm and deg, continuous along each pass).
 * Errors: inverse-kinematics failures with the pass and position; DYN_EIO. */
int sim_post_write_csv(FILE *out, const sim_machine *m, const sim_toolpath *tp, double step, dyn_err *err);

#endif
