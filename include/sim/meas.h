/* The measured-data CSV (docs/formats.md): one row per measuring point,
 * header `surface,point,zone,x,y,z,dev_um,geom_um,i,j,k`; a simulated
 * measurement and a CMM export converted to it look alike. And the
 * measuring-plan CSV that `dynacc points` exports for programming a CMM. */
#ifndef SIM_MEAS_H
#define SIM_MEAS_H

#include <stdio.h>

#include "sim/piece.h"

/* Writes the measured-data CSV of pc's measuring plan: dev (m) per point;
 * geom (m) may be NULL (the column is then left out). Returns DYN_OK or
 * DYN_EIO if the stream reports an error. */
int sim_meas_write_csv(FILE *out, const sim_piece *pc, const double *dev, const double *geom);

/* Writes the measuring plan: `surface,point,zone,x,y,z,i,j,k` (mm, unit normal). */
int sim_plan_write_csv(FILE *out, const sim_piece *pc);

#endif
