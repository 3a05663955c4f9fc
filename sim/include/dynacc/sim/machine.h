/* The machine description: kinematic chain, per-axis limits, servo and
 * mechanical parameters, process and test-piece settings.
 *
 * Inside the struct every value is SI (m, rad, s, kg, N); at the edges (case
 * files, --set, JSON) the machine's own units are used (mm, deg, m/min,
 * (m/min)/mm, ...). The one table of parameters (sim_param_table) knows the
 * name, the edge unit, the scale to SI and the allowed range of every scalar,
 * and drives the case reader, --set, the JSON dump and the documentation. */
#ifndef SIM_MACHINE_H
#define SIM_MACHINE_H

#include <stddef.h>

#include "dynacc/util/err.h"
#include "dynacc/sim/geometry/geom.h"

#ifdef __cplusplus
extern "C" {
#endif

enum { SIM_X = 0, SIM_Y, SIM_Z, SIM_A, SIM_B, SIM_NAXES };

/* "X", "Y", "Z", "A", "B" */
extern const char *const sim_axis_names[SIM_NAXES];

/* Is the axis index a rotary axis (A, B)? */
static inline int sim_axis_is_rotary(int axis) { return axis >= SIM_A; }

/* Where the position loop takes its actual value from. */
enum { SIM_ENC_LOAD = 0, SIM_ENC_MOTOR = 1 };

typedef struct sim_axis {
  /* travel and path-planning limits (SI: m or rad) */
  double travel_min, travel_max;
  double vmax;            /* m/s or rad/s        (edge: m/min or rev/min; MD32000) */
  double amax;            /* m/s^2 or rad/s^2    (edge: m/s^2 or rev/s^2; MD32300) */
  double jmax;            /* m/s^3 or rad/s^3    (edge: m/s^3 or rev/s^3; MD32431) */
  double trans_jerk;      /* m/s^3 or rad/s^3, jerk allowed at block transitions without constant
                             curvature under SOFT (MD32432 PATH_TRANS_JERK_LIM; edge m/s^3 or rev/s^3) */
  double accel_ovl;       /* overload factor for velocity jumps at block transitions, >= 1
                             (MD32310 MAX_ACCEL_OVL_FACTOR): jump <= amax (accel_ovl - 1) ipo_cycle */

  /* controller */
  double kv;              /* position-loop gain, 1/s (edge: (m/min)/mm, MD32200) */
  double kvp;             /* speed-controller P gain, N m s/rad (motor side; p1460) */
  double ti;              /* speed-controller integral time, s (edge: ms; p1462) */
  double vel_loop;        /* velocity-loop factor s: kvp = s kvp, ti = ti (2 - s) */
  double ffw;             /* velocity feedforward weight 0..1 (MD32610) */
  double ffw_time;        /* equivalent speed-loop time for balancing, s (MD32810) */
  double torque_max;      /* motor torque limit, N m */
  double t_current;       /* current-loop equivalent time constant, s */
  double backlash;        /* mechanical lost motion, m or rad (edge: mm or deg) */
  double backlash_comp;   /* controller backlash compensation, m or rad (MD32450) */
  double frict_comp;      /* friction compensation: speed-setpoint pulse at a setpoint reversal, m/s or rad/s
                             (MD32520 FRICT_COMP_CONST_MAX, edge mm/min or rev/min; 0 = off, MD32500) */
  double frict_comp_time; /* its decay time constant, s (MD32540 FRICT_COMP_TIME; edge ms) */
  int encoder;            /* SIM_ENC_LOAD (direct scale/table encoder) or SIM_ENC_MOTOR */

  /* mechanics, both kinds: motor and load (table) */
  double motor_inertia;   /* kg m^2 */
  double motor_damping;   /* N m s/rad */
  double motor_friction;  /* N m (Coulomb) */
  double load_mass;       /* kg (linear: table + workpiece) or kg m^2 (rotary: table inertia) */
  double load_damping;    /* N s/m or N m s/rad (guide / bearing) */
  double load_friction;   /* N or N m (guide / bearing Coulomb friction) */
  double friction_vel;    /* regularisation velocity of Coulomb friction, m/s or rad/s */

  /* ball screw (linear axes), Eq. 3 */
  double screw_lead;      /* m per motor revolution (edge: mm) */
  double axial_stiffness; /* N/m (edge: N/um) */
  double axial_damping;   /* N s/m */

  /* gear + worm gear (rotary axes), Eq. 4 */
  double gear_ratio;      /* motor rev per worm rev, R_g >= 1 */
  double gear_stiffness;  /* N m/rad on the worm-shaft side of the gear */
  double gear_damping;    /* N m s/rad */
  double worm_inertia;    /* kg m^2 (worm shaft + gear wheel) */
  double worm_damping;    /* N m s/rad */
  double worm_friction;   /* N m */
  double worm_ratio;      /* worm rev per table rev, R_w >= 1 */
  double mesh_stiffness;  /* N m/rad on the table side of the worm mesh */
  double mesh_damping;    /* N m s/rad */
} sim_axis;

/* The kinematic chain [w B A Z b X Y t] with its offsets (docs/kinematics.md):
 *   p_bed = trans(0,0,Z) trans(a_offset) rot(d_A, A) trans(b_offset) rot(d_B, B)
 *           trans(wp_origin) rot(wp_rot) p_w,
 * rot(d, t): rotation by t about the unit direction d (right hand), with the
 * rotary axis directions
 *   d_A = rotz(a_tilt_z) roty(a_tilt_y) (1,0,0)  in the Z-slide frame,
 *   d_B = rotz(b_tilt_z) rotx(b_tilt_x) (0,1,0)  in the A-cradle frame;
 * all tilts zero gives rotx(A), roty(B). Tool tip in the bed frame =
 * (X, Y, -tool_length). All offsets and tilts zero gives the paper's
 * expansion. */
typedef struct sim_kinematics {
  double tool_length;     /* m, spindle gauge line to tool tip */
  sim_vec3 a_offset;      /* m, a point of the A axis in the Z-slide frame */
  sim_vec3 b_offset;      /* m, a point of the B axis in the A-cradle frame (pivot offset) */
  sim_vec3 wp_origin;     /* m, workpiece origin in the B-table frame */
  sim_vec3 wp_rot;        /* rad, small set-up rotations about table x, y, z (applied z, y, x) */
  /* orientation errors of the rotary axis average lines (ISO 230-7 location errors) */
  double a_tilt_y;        /* rad, A axis line turned about y (EB0A; edge: deg) */
  double a_tilt_z;        /* rad, A axis line turned about z (EC0A; edge: deg) */
  double b_tilt_x;        /* rad, B axis line turned about the cradle's x (EA0B; edge: deg) */
  double b_tilt_z;        /* rad, B axis line turned about the cradle's z (EC0B; edge: deg) */
} sim_kinematics;

typedef struct sim_controller {
  double ipo_cycle;       /* interpolation cycle, s (MD10071; edge: ms) */
  double posctrl_cycle;   /* position-control cycle, s (MD10061; edge: ms) */
  double speedctrl_cycle; /* speed-control cycle, s (p0115; edge: us) */
  double dead_time;       /* computation dead time of the position loop, s (edge: ms) */
  int lookahead_blocks;   /* blocks the continuous-path control looks ahead (bounded on a real
                             control by MD28060 MM_IPO_BUFFER_SIZE) */
} sim_controller;

typedef struct sim_process {
  double feed;            /* programmed feed, m/s (edge: mm/min) */
  double spindle_rpm;     /* 1/min: with teeth and the feed, the chip thickness of the cutting forces */
  double cutter_diameter; /* m (edge: mm) */
  double flute_length;    /* m (edge: mm) */
  /* cutting forces and tool deflection (docs/cutting-forces.md) */
  double radial_depth;    /* m, radial depth ae of the finishing cut; 0: no cutting forces (edge: mm) */
  int teeth;              /* flutes */
  double helix;           /* rad, helix angle (edge: deg) */
  double stickout;        /* m, free length of the tool from the holder face to the tip (edge: mm) */
  double bend_factor;     /* equivalent bending diameter / cutter diameter */
  double tool_modulus;    /* Pa, Young's modulus of the tool (edge: GPa) */
  double spindle_k;       /* N/m, radial stiffness of spindle + holder at the gauge line (edge: N/um) */
  double spindle_krot;    /* N m/rad, their rotational stiffness (edge: N m/mrad) */
  double ktc, krc, kac;   /* N/m^2, cutting-force coefficients (edge: N/mm^2) */
  double kte, kre, kae;   /* N/m, edge-force coefficients (edge: N/mm) */
} sim_process;

/* How the commands of the S piece and the cone are planned (the circle is a
 * circular interpolation and always planned as one curve). */
enum { SIM_PLAN_BLOCKS = 0, SIM_PLAN_SMOOTH = 1 };

typedef struct sim_program_cfg {
  int planning;           /* SIM_PLAN_BLOCKS (default): the part program's G1 blocks under G64
                             continuous-path control; SIM_PLAN_SMOOTH: the tool path as one curve */
  double chord_tol;       /* m, chord tolerance of the blocks (edge: mm) */
  double orient_tol;      /* rad, tool-axis tolerance of the blocks (edge: deg) */
  double max_block;       /* m, longest block (edge: mm) */
  int brisk;              /* 0: SOFT (axis jerk limited, MD32431), 1: BRISK */
  int traori;             /* 0: machine axes X Y Z A B interpolated linearly; 1: TRAORI (tool tip on the
                             block's line, tool axis on the great circle, ORIVECT) */
} sim_program_cfg;

/* S test piece: where its guide-curve data comes from and the measuring plan. */
typedef struct sim_spiece_cfg {
  char curves[512];       /* guide-curve file: a path relative to the case file, or an embedded name */
  int points_per_surface; /* default measuring plan size per side surface */
} sim_spiece_cfg;

typedef struct sim_cone_cfg {
  double bottom_diameter; /* m, at the base */
  double half_angle;      /* rad, between ruling and cone axis */
  double height;          /* m */
  double base_tilt;       /* rad, cone axis tilted about the workpiece x axis (NAS 979 uses 10 deg) */
  int points;             /* measuring points */
} sim_cone_cfg;

enum { SIM_PLANE_XY = 0, SIM_PLANE_YZ, SIM_PLANE_ZX };
enum { SIM_DIR_CCW = 0, SIM_DIR_CW = 1 };

typedef struct sim_circle_cfg {
  double radius;          /* m */
  int plane;              /* SIM_PLANE_* */
  int direction;          /* SIM_DIR_* */
  double revolutions;     /* >= 1 at the programmed feed */
  int points;             /* evaluation points on the circle */
} sim_circle_cfg;

/* How the piece is measured (read by the evaluation and the identification,
 * not by the simulation). */
typedef struct sim_meas_cfg {
  double repeatability;   /* m: the CMM's repeatability, 1 sigma of one point's deviation */
  double tolerance;       /* m: the largest |deviation| allowed (0: none agreed, accuracy not graded) */
} sim_meas_cfg;

typedef struct sim_machine {
  char name[128];
  char source[1024];      /* the case file it was read from, or "embedded:NAME" */
  sim_kinematics kin;
  sim_axis axis[SIM_NAXES];
  sim_controller ctl;
  sim_process proc;
  sim_program_cfg prog;
  sim_spiece_cfg spiece;
  sim_cone_cfg cone;
  sim_circle_cfg circle;
  sim_meas_cfg meas;
  /* The actual machine's deviations from kin, the controller's kinematic
   * model (case group `errors`, all 0 by default): added to kin in the
   * forward kinematics of the cut only, while the tool path and the feed
   * planning use kin as the control does (docs/kinematics.md, "Errors of
   * the actual machine"). */
  sim_kinematics kin_err;
} sim_machine;

/* The actual machine's kinematics: m->kin + m->kin_err, field by field. */
void sim_machine_actual_kin(const sim_machine *m, sim_kinematics *out);

/* ---- the parameter table ---------------------------------------------- */

enum { SIM_PT_REAL = 0, SIM_PT_INT, SIM_PT_ENUM, SIM_PT_STRING };
enum { SIM_PA_LINEAR = 1, SIM_PA_ROTARY = 2, SIM_PA_BOTH = 3 };

/* The stages of the forward model a parameter affects (sim_param_desc.stages,
 * a bit mask; docs/model.md "Parameter stages"). A parameter carries the bit
 * of every stage whose code reads it; what a stage computes from it flows
 * on to the later stages and is not tagged again. The prepared-run plan
 * cache, the "geometry must match" check of sim_run_prepared and the
 * sensitivity cache key are derived from these bits (sim/simulate.c,
 * sim/studies/sens_key.c), so a new parameter with the right bits is part of
 * the right keys; tests/test_param_stages.c checks every entry against a
 * fresh simulation.
 *   GEOMETRY   the piece, its measuring plan and the tool path (sim_piece_build,
 *              sim_toolpath_build): sim_run_prepared refuses a machine that
 *              differs in one (prepare again).
 *   PLAN       feed planning and fine interpolation: the commanded motion
 *              (and the ideal-axes deviation geom cut with it); part of the
 *              plan cache key.
 *   PLAN_CIRCLE  the plan of the circle only, and only on the linear axes
 *              X, Y, Z: the circle's tool path is built with its plan, and its
 *              start / stop ramp reads the slowest linear axis' accel, jerk and
 *              kv (a per-axis parameter with this bit is in the circle's plan
 *              key for X, Y, Z only).
 *   SERVO      the servo simulation of every axis (never cached).
 *   CONTOUR    forward kinematics of the motion and the contour error at the
 *              measuring points (never cached, except the ideal-axes geom of
 *              a plan: see POST_KIN).
 *   EVAL       used only after the simulation (noise, CE, identification):
 *              not part of the sensitivity key. (No table entry has it yet:
 *              the noise is a run option.)
 *   RECORD     read by no stage: recorded in the case and its dump only
 *              (process.spindle_rpm); not part of any key.
 * Qualifier:
 *   POST_KIN   a kinematic parameter (sim_kinematics): the geometry and plan
 *              stages take it from the prepared machine, i.e. from
 *              sim_run_opts.post_kin when that is given (then a run machine
 *              may differ in it: its own value enters the CONTOUR stage only,
 *              and geom is cut again per run), else from the machine
 *              prepared, which every run must then match (checked like
 *              GEOMETRY). */
enum {
  SIM_STAGE_GEOMETRY = 1u << 0,
  SIM_STAGE_PLAN = 1u << 1,
  SIM_STAGE_PLAN_CIRCLE = 1u << 2,
  SIM_STAGE_SERVO = 1u << 3,
  SIM_STAGE_CONTOUR = 1u << 4,
  SIM_STAGE_EVAL = 1u << 5,
  SIM_STAGE_RECORD = 1u << 6,
  SIM_STAGE_POST_KIN = 1u << 7,
};
/* Every bit above; and the bits of the parameters a simulation's result
 * depends on (the sensitivity key hashes exactly these). */
#define SIM_STAGE_ALL 0xffu
#define SIM_STAGES_SIMULATION                                                                          \
  (SIM_STAGE_GEOMETRY | SIM_STAGE_PLAN | SIM_STAGE_PLAN_CIRCLE | SIM_STAGE_SERVO | SIM_STAGE_CONTOUR | \
   SIM_STAGE_POST_KIN)

typedef struct sim_param_desc {
  const char *group;      /* "axis" for per-axis parameters, else the section: "kinematics", ... */
  const char *name;       /* key in the case file and in --set, e.g. "kv" */
  int type;               /* SIM_PT_* */
  int applies;            /* per-axis parameters: SIM_PA_*; other groups: SIM_PA_BOTH */
  const char *unit_lin;   /* edge unit for linear axes (and for non-axis parameters) */
  const char *unit_rot;   /* edge unit for rotary axes (NULL for non-axis parameters) */
  double scale_lin;       /* SI value = edge value * scale */
  double scale_rot;
  double min_lin, max_lin;/* allowed range in edge units, inclusive */
  double min_rot, max_rot;
  int required;           /* 1: a case must give it (directly or through base:) */
  double def;             /* default in edge units where not required */
  const char *enum_names; /* SIM_PT_ENUM: names separated by '|', index = value */
  size_t offset;          /* offset in sim_axis (group "axis") or in sim_machine */
  const char *doc;        /* one line: what it is, and the Siemens name where there is one */
  unsigned stages;        /* SIM_STAGE_* bits: the stages that read it (never 0) */
} sim_param_desc;

/* The table, terminated by an entry with name == NULL. */
extern const sim_param_desc sim_param_table[];

/* "geometry|plan|servo", the names of the SIM_STAGE_* bits of mask in bit
 * order ("geometry", "plan", "plan_circle", "servo", "contour", "eval",
 * "record", "post_kin"), separated by '|'; "" for 0. Returns buf. */
const char *sim_stage_names(unsigned mask, char *buf, size_t n);

/* Finds a parameter by group and name (group "axis" for per-axis ones).
 * Returns NULL if there is none. */
const sim_param_desc *sim_param_find(const char *group, const char *name);

/* Does the per-axis parameter apply to this axis? (always 1 for non-axis groups) */
int sim_param_applies(const sim_param_desc *p, int axis);

/* Is p a per-axis parameter (group "axis", section "axes" in a case file)? */
int sim_param_is_axis(const sim_param_desc *p);

/* Where parameter p lives in sim_machine: its byte offset, in the axis
 * struct of `axis` for per-axis parameters (axis SIM_X..SIM_B; ignored for
 * the other groups). */
size_t sim_param_offset(const sim_param_desc *p, int axis);

/* Edge unit, scale and range of p for an axis (axis ignored for non-axis groups). */
const char *sim_param_unit(const sim_param_desc *p, int axis);
double sim_param_scale(const sim_param_desc *p, int axis);
void sim_param_range(const sim_param_desc *p, int axis, double *min, double *max);

/* Reads / writes a numeric parameter in edge units. axis is SIM_X..SIM_B for
 * group "axis" and ignored otherwise. Setting checks the range and fills err
 * with "FIELD: VALUE is out of range (allowed MIN .. MAX UNIT)" when it is not
 * (FIELD = "X.kv" or "process.feed_mm_min"). Not for SIM_PT_STRING. */
double sim_param_get(const sim_machine *m, const sim_param_desc *p, int axis);
int sim_param_set(sim_machine *m, const sim_param_desc *p, int axis, double edge_value, dyn_err *err);

/* Checks the relations between parameters that a single range cannot
 * (travel_min < travel_max, backlash smaller than travel, ...). Fills err with
 * "FIELD: message" and returns a negative status on the first violation. */
int sim_machine_check(const sim_machine *m, dyn_err *err);

/* Effective speed-controller gain and integral time after vel_loop. */
double sim_axis_kvp_eff(const sim_axis *a);
double sim_axis_ti_eff(const sim_axis *a);

#ifdef __cplusplus
}
#endif

#endif
