/* Pictures (PNG, drawn with cairo). */
#ifndef DYNACC_PLOT_H
#define DYNACC_PLOT_H

#include "sim/machine.h"
#include "sim/simulate.h"

/* The contour error of r over the piece: for the S piece and the cone each
 * side surface unrolled (along the strip x height) with the zones marked and
 * every measuring point coloured by its deviation; for the circle a polar
 * plot of the magnified radial deviation. Writes path atomically; prints the
 * error and returns the exit code on failure, 0 on success. */
int plot_contour_png(const char *path, const sim_machine *m, const sim_result *r);

/* The heat map of a sensitivity table: rows (axis, mode) x zones, cells
 * coloured by the signed change and labelled in um. */
typedef struct sim_sens_table sim_sens_table;
int plot_heatmap_png(const char *path, const sim_sens_table *t);

#endif
