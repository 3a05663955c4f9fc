/* Cutter locations of a test piece: one flank-milling pass per side surface
 * (S piece, cone) or the tool-tip circle of the ISO 230-4 test. */
#ifndef SIM_TOOLPATH_H
#define SIM_TOOLPATH_H

#include "dynacc/err.h"
#include "sim/machine.h"
#include "sim/path.h"
#include "sim/piece.h"

typedef struct sim_toolpath {
  int npass;
  sim_path pass[SIM_MAX_SURF];
  void *ctx[SIM_MAX_SURF];   /* owned evaluation contexts of the passes */
  /* circle: the path parameter is the angle travelled; the steady revolution(s)
   * at the programmed feed span [steady_u0, steady_u1] */
  double steady_u0, steady_u1;
} sim_toolpath;

/* Builds the passes for pc with the cutter of m (radius = cutter_diameter/2).
 * S piece: tool positioning by the method documented in docs/toolpath.md. */
int sim_toolpath_build(const sim_machine *m, const sim_piece *pc, sim_toolpath *tp, dyn_err *err);
void sim_toolpath_free(sim_toolpath *tp);

#endif
