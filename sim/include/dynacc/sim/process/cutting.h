/* Flank milling with an end mill: mechanistic cutting forces (linear edge-force
 * model) and the static deflection of the tool under them (docs/cutting-forces.md).
 *
 * SI throughout: m, rad, N, Pa. Pure functions of explicit structs; no machine.
 *
 * Tool frame (Altintas' frame of the milling mechanics):
 *   z  the tool axis, from the tip towards the spindle; heights z are measured
 *      from the tool tip (z = 0) upwards;
 *   x  the feed direction (the tool moves along +x relative to the work);
 *   y  = z cross x.
 * The tool turns clockwise seen from the spindle (from +z, a right-hand cut).
 * The immersion angle phi of a point of a flute is measured from +y towards +x
 * (clockwise): the point sits at R (sin phi, cos phi) and cuts a chip of
 * thickness h = c sin phi (c the feed per tooth) for phi in [phi_st, phi_ex].
 * Up milling: phi_st = 0, the finished wall is on the +y side of the tool.
 * Down (climb) milling: phi_ex = pi, the finished wall is on the -y side.
 * Forces are the forces the work exerts ON THE TOOL, in this frame.
 * The spindle angle phi_rotation is the immersion angle of flute 0 at the
 * tip (it grows with time); flute j is at phi_rotation + j 2 pi / N there, and
 * at height z at that angle minus z tan(helix) / R (the helix lag, R = D/2). */
#ifndef SIM_PROCESS_CUTTING_H
#define SIM_PROCESS_CUTTING_H

#include "dynacc/util/err.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Linear edge-force coefficients per unit axial length of flute (db = dz):
 * dFt = (ktc h + kte) db, dFr = (krc h + kre) db, dFa = (kac h + kae) db. */
typedef struct sim_cut_material {
  double ktc, krc, kac; /* cutting (shearing) coefficients, N/m^2 */
  double kte, kre, kae; /* edge (ploughing) coefficients, N/m */
} sim_cut_material;

/* Al7075-T6 with a carbide end mill (Altintas' example, docs/cutting-forces.md):
 * ktc 796, krc 168, kac 222 N/mm^2; kte 27.7, kre 30.8, kae 1.8 N/mm. */
void sim_cut_material_init(sim_cut_material *m);

typedef struct sim_cut_tool {
  double diameter;      /* cutting diameter D, m */
  int teeth;            /* number of flutes N */
  double helix;         /* helix angle, rad; > 0 right-hand helix; |helix| < 60 deg */
  double stickout;      /* free length L from the holder face (the clamp) to the tip, m */
  double holder_length; /* gauge line to the holder face, m (the holder taken rigid) */
  double bend_factor;   /* equivalent bending diameter / D (fluted section about 0.8) */
  double youngs;        /* Young's modulus of the tool, Pa */
  double k_radial;      /* radial stiffness of spindle + holder at the gauge line, N/m (INFINITY: rigid) */
  double k_rot;         /* rotational stiffness there, N m/rad (INFINITY: rigid) */
} sim_cut_tool;

/* 20 mm 4-flute solid carbide end mill, 30 deg helix, in a shrink-fit holder
 * on an HSK-A63 spindle: stickout 50 mm, holder 70 mm (120 mm gauge line to
 * tip), bend_factor 0.8, youngs 600 GPa, k_radial 2e8 N/m, k_rot 6e5 N m/rad. */
void sim_cut_tool_init(sim_cut_tool *t);

typedef enum sim_cut_mode {
  SIM_CUT_UP = 0,  /* conventional: the chip starts at zero thickness */
  SIM_CUT_DOWN = 1 /* climb: the chip ends at zero thickness */
} sim_cut_mode;

typedef struct sim_cut_engagement {
  double ae;             /* radial depth of cut, m, 0 < ae <= D */
  double ap;             /* axial depth of cut, m: the flute is engaged from z0 to z0 + ap */
  double z0;             /* lower end of the engaged flute, height from the tip, m */
  double feed_per_tooth; /* c, m */
  sim_cut_mode mode;
} sim_cut_engagement;

/* The mean force spread over the engaged band: the input of sim_cut_deflection. */
typedef struct sim_cut_load {
  double f[3];       /* mean force on the tool over a tooth period, N, tool frame */
  double z_lo, z_hi; /* the band it is spread over uniformly (z0, z0 + ap), m */
  double z_action;   /* height of its line of action (the band's centre), m */
} sim_cut_load;

/* Range checks; every function below makes them. DYN_EINVAL for a NULL
 * argument or an unknown mode, DYN_ERANGE for a value out of its range (the
 * message names the field and the allowed range). The engagement is checked
 * against its tool (ae <= D, z0 + ap <= stickout). */
int sim_cut_material_check(const sim_cut_material *m, dyn_err *err);
int sim_cut_tool_check(const sim_cut_tool *t, dyn_err *err);
int sim_cut_engagement_check(const sim_cut_engagement *e, const sim_cut_tool *t, dyn_err *err);

/* Entry and exit immersion angles of the cut, rad, 0 <= phi_st < phi_ex <= pi. */
int sim_cut_immersion(const sim_cut_tool *t, const sim_cut_engagement *e, double *phi_st, double *phi_ex,
                      dyn_err *err);

/* Mean force on the tool over one tooth period, N (closed form). */
int sim_cut_force_mean(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                       double out[3], dyn_err *err);

/* The same as a load: mean force, band and line of action. */
int sim_cut_load_mean(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                      sim_cut_load *out, dyn_err *err);

/* Instantaneous force on the tool at spindle angle phi_rotation, N: every
 * flute integrated numerically over the engaged depth, with the helix lag. */
int sim_cut_force_time(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                       double phi_rotation, double out[3], dyn_err *err);

/* Force per unit length of the tool at height z, N/m: instantaneous at
 * phi_rotation (all flutes), and its mean over a tooth period (closed form;
 * uniform over the band, 0 outside it). */
int sim_cut_force_line(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                       double phi_rotation, double z, double out[3], dyn_err *err);
int sim_cut_force_line_mean(const sim_cut_material *m, const sim_cut_tool *t, const sim_cut_engagement *e,
                            double z, double out[3], dyn_err *err);

/* Deflection (m, along x and y) at height z_eval of the tool under the radial
 * force force_xy (N) spread uniformly over heights [z_lo, z_hi] (z_lo == z_hi:
 * a point load): Euler-Bernoulli cantilever of free length stickout clamped in
 * a rigid holder that sits on the radial and rotational springs at the gauge
 * line. 0 <= z_lo <= z_hi <= stickout, 0 <= z_eval <= stickout. */
int sim_cut_deflection(const sim_cut_tool *t, const double force_xy[2], double z_lo, double z_hi, double z_eval,
                       double out[2], dyn_err *err);

#ifdef __cplusplus
}
#endif

#endif
