/* The contour-error engine: from the actual axis motion to the signed
 * normal deviation of the cut at the measuring points, and zone statistics. */
#ifndef SIM_CONTOUR_H
#define SIM_CONTOUR_H

#include "dynacc/util/err.h"
#include "dynacc/sim/machine.h"
#include "dynacc/sim/geometry/path.h"
#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/planning/traj.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sim_contour_opts {
  sim_vec3 tool_offset;   /* m, rigid translation of the cutter in the workpiece frame (tests; normally 0) */
  double radius_offset;   /* m, added to the cutter radius (normally 0) */
  int *gen;               /* out, may be NULL: pc->npts entries; for this pass's points the index of the
                             act sample whose pose generates the point (the nearest sample to the exact
                             entry), -1 on the circle */
  const int *start;       /* in, may be NULL: pc->npts entries; for a point with start >= 0, the generating
                             sample is sought near that sample instead of over the point's whole window:
                             downhill from it, then over the samples within R/20 of travel of where that
                             ends (the ripples on the dip); a start of infinite entry: the window. Where
                             the entry along the samples has one dip within reach of start (a cutter
                             sweeping past the point once) this finds the window search's sample and so
                             gives its very bits; where it has two, the one downhill of start. Ignored on
                             the circle. */
} sim_contour_opts;

/* For every measuring point of pc that lies on path->surface: the signed
 * deviation of the cut from the nominal surface along the outward normal,
 * positive = material left, negative = gouge; the cut is the envelope of the
 * cutter (radius cutter_diameter/2, flank from the tip to flute_length) swept
 * along the actual motion act (positions at act->dt, act->u the commanded path
 * parameter used only to find where to look). For the circle (path->surface
 * == -1): the radial deviation of the actual tool tip from the nominal circle
 * (positive outward) at each evaluation point, on the steady revolution.
 * dev has pc->npts entries; only those of this pass are written. opt may be NULL. */
int sim_contour_eval(const sim_machine *m, const sim_piece *pc, const sim_path *path, const sim_traj *act,
                     const sim_contour_opts *opt, double *dev, dyn_err *err);

typedef struct sim_zone_stat {
  int n;
  double mean, mean_abs, max_abs, rms;   /* m */
} sim_zone_stat;

/* Per-zone statistics of dev over pc's measuring points (zs has pc->nzones
 * entries) and over the whole piece (mean_abs, max_abs; may be NULL). */
void sim_zone_stats(const sim_piece *pc, const double *dev, sim_zone_stat *zs, double *mean_abs, double *max_abs);

#ifdef __cplusplus
}
#endif

#endif
