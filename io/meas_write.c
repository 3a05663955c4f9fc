#include "dynacc/io/meas.h"

#include "dynacc/util/status.h"

static void write_point_head(FILE *out, const sim_piece *pc, const sim_mpoint *p) {
  fprintf(out, "%d,%d,%s,%.6f,%.6f,%.6f", p->surface + 1, p->index, pc->zone_names[p->zone], p->p.x * 1e3,
          p->p.y * 1e3, p->p.z * 1e3);
}

int io_meas_write_csv(FILE *out, const sim_piece *pc, const double *dev, const double *geom, const double *defl) {
  fprintf(out, "surface,point,zone,x,y,z,dev_um%s%s,i,j,k\n", geom ? ",geom_um" : "", defl ? ",defl_um" : "");
  for (int k = 0; k < pc->npts; k++) {
    const sim_mpoint *p = &pc->pts[k];
    write_point_head(out, pc, p);
    fprintf(out, ",%.4f", dev[k] * 1e6);
    if (geom) fprintf(out, ",%.4f", geom[k] * 1e6);
    if (defl) fprintf(out, ",%.4f", defl[k] * 1e6);
    fprintf(out, ",%.8f,%.8f,%.8f\n", p->n.x, p->n.y, p->n.z);
  }
  return ferror(out) ? DYN_EIO : DYN_OK;
}

int io_plan_write_csv(FILE *out, const sim_piece *pc) {
  fprintf(out, "surface,point,zone,x,y,z,i,j,k\n");
  for (int k = 0; k < pc->npts; k++) {
    const sim_mpoint *p = &pc->pts[k];
    write_point_head(out, pc, p);
    fprintf(out, ",%.8f,%.8f,%.8f\n", p->n.x, p->n.y, p->n.z);
  }
  return ferror(out) ? DYN_EIO : DYN_OK;
}
