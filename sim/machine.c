/* The parameter table: the one place that knows every scalar of a machine
 * description, its edge unit, its scale to SI and its allowed range. */
#include "dynacc/sim/machine.h"

#include "dynacc/sim/geometry/piece.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

const char *const sim_axis_names[SIM_NAXES] = {"X", "Y", "Z", "A", "B"};

#define DEG (M_PI / 180.0)
#define REV (2.0 * M_PI)
#define AX(f) offsetof(sim_axis, f)
#define MA(f) offsetof(sim_machine, f)

/* Stage tags (SIM_STAGE_*, machine.h): the stages whose code reads the
 * field. G: sim_piece_build / sim_toolpath_build; PL: sim_feed_plan /
 * sim_fine_interp; PLC: the circle's path ramp (circle_extra_angle in
 * sim/geometry/toolpath.c, built with the circle's plan: X, Y, Z only); SV:
 * sim_servo_follow; CT: sim_contour_eval; REC: nothing (recorded only). KIN,
 * every field of sim_kinematics: the feed planner's inverse kinematics and
 * the contour's forward kinematics read all of them, and the planning takes
 * the post-processor's (POST_KIN); wp_origin x and y also place the cone and
 * the circle (G). */
#define G SIM_STAGE_GEOMETRY
#define PL SIM_STAGE_PLAN
#define PLC SIM_STAGE_PLAN_CIRCLE
#define SV SIM_STAGE_SERVO
#define CT SIM_STAGE_CONTOUR
#define REC SIM_STAGE_RECORD
#define KIN (SIM_STAGE_PLAN | SIM_STAGE_CONTOUR | SIM_STAGE_POST_KIN)

/* Shorthands for the table rows. R: required, D: with default. */
#define P_LIN(name, unit, scale, lo, hi, req, def, off, doc, st) \
  {"axis", name, SIM_PT_REAL, SIM_PA_LINEAR, unit, NULL, scale, 0, lo, hi, 0, 0, req, def, NULL, off, doc, st}
#define P_ROT(name, unit, scale, lo, hi, req, def, off, doc, st) \
  {"axis", name, SIM_PT_REAL, SIM_PA_ROTARY, NULL, unit, 0, scale, 0, 0, lo, hi, req, def, NULL, off, doc, st}
#define P_BOTH(name, ul, ur, sl, sr, lol, hil, lor, hir, req, def, off, doc, st) \
  {"axis", name, SIM_PT_REAL, SIM_PA_BOTH, ul, ur, sl, sr, lol, hil, lor, hir, req, def, NULL, off, doc, st}
#define P_SAME(name, unit, scale, lo, hi, req, def, off, doc, st) \
  P_BOTH(name, unit, unit, scale, scale, lo, hi, lo, hi, req, def, off, doc, st)
#define P_GRP(group, name, unit, scale, lo, hi, req, def, off, doc, st) \
  {group, name, SIM_PT_REAL, SIM_PA_BOTH, unit, NULL, scale, 0, lo, hi, 0, 0, req, def, NULL, off, doc, st}
#define P_INT(group, name, lo, hi, req, def, off, doc, st) \
  {group, name, SIM_PT_INT, SIM_PA_BOTH, "1", NULL, 1, 0, lo, hi, 0, 0, req, def, NULL, off, doc, st}
#define P_ENUM(group, name, names, req, def, off, doc, st) \
  {group, name, SIM_PT_ENUM, SIM_PA_BOTH, "", NULL, 1, 1, 0, 0, 0, 0, req, def, names, off, doc, st}

const sim_param_desc sim_param_table[] = {
  /* kinematics */
  P_GRP("kinematics", "tool_length_mm", "mm", 1e-3, 10, 1000, 1, 0, MA(kin.tool_length), "tool length, spindle gauge line to tip", KIN),
  P_GRP("kinematics", "a_offset_x_mm", "mm", 1e-3, -2000, 2000, 0, 0, MA(kin.a_offset.x), "A axis position in the Z-slide frame, x", KIN),
  P_GRP("kinematics", "a_offset_y_mm", "mm", 1e-3, -2000, 2000, 0, 0, MA(kin.a_offset.y), "A axis position in the Z-slide frame, y", KIN),
  P_GRP("kinematics", "a_offset_z_mm", "mm", 1e-3, -2000, 2000, 0, 0, MA(kin.a_offset.z), "A axis position in the Z-slide frame, z", KIN),
  P_GRP("kinematics", "b_offset_x_mm", "mm", 1e-3, -2000, 2000, 0, 0, MA(kin.b_offset.x), "B axis position in the A-cradle frame, x (pivot offset)", KIN),
  P_GRP("kinematics", "b_offset_y_mm", "mm", 1e-3, -2000, 2000, 0, 0, MA(kin.b_offset.y), "B axis position in the A-cradle frame, y (pivot offset)", KIN),
  P_GRP("kinematics", "b_offset_z_mm", "mm", 1e-3, -2000, 2000, 0, 0, MA(kin.b_offset.z), "B axis position in the A-cradle frame, z (pivot offset)", KIN),
  P_GRP("kinematics", "wp_origin_x_mm", "mm", 1e-3, -2000, 2000, 1, 0, MA(kin.wp_origin.x), "workpiece origin in the B-table frame, x", G | KIN),
  P_GRP("kinematics", "wp_origin_y_mm", "mm", 1e-3, -2000, 2000, 1, 0, MA(kin.wp_origin.y), "workpiece origin in the B-table frame, y", G | KIN),
  P_GRP("kinematics", "wp_origin_z_mm", "mm", 1e-3, -2000, 2000, 1, 0, MA(kin.wp_origin.z), "workpiece origin in the B-table frame, z (base height above the A axis)", KIN),
  P_GRP("kinematics", "wp_rot_x_deg", "deg", DEG, -180, 180, 0, 0, MA(kin.wp_rot.x), "workpiece set-up rotation about the table x axis", KIN),
  P_GRP("kinematics", "wp_rot_y_deg", "deg", DEG, -180, 180, 0, 0, MA(kin.wp_rot.y), "workpiece set-up rotation about the table y axis", KIN),
  P_GRP("kinematics", "wp_rot_z_deg", "deg", DEG, -180, 180, 0, 0, MA(kin.wp_rot.z), "workpiece set-up rotation about the table z axis", KIN),
  P_GRP("kinematics", "a_tilt_y_deg", "deg", DEG, -5, 5, 0, 0, MA(kin.a_tilt_y), "A axis line orientation error about y (ISO 230-7 EB0A)", KIN),
  P_GRP("kinematics", "a_tilt_z_deg", "deg", DEG, -5, 5, 0, 0, MA(kin.a_tilt_z), "A axis line orientation error about z (ISO 230-7 EC0A)", KIN),
  P_GRP("kinematics", "b_tilt_x_deg", "deg", DEG, -5, 5, 0, 0, MA(kin.b_tilt_x), "B axis line orientation error about the cradle x (ISO 230-7 EA0B)", KIN),
  P_GRP("kinematics", "b_tilt_z_deg", "deg", DEG, -5, 5, 0, 0, MA(kin.b_tilt_z), "B axis line orientation error about the cradle z (ISO 230-7 EC0B)", KIN),

  /* errors of the actual machine against the controller's kinematic model: the cut only */
  P_GRP("errors", "tool_length_mm", "mm", 1e-3, -10, 10, 0, 0, MA(kin_err.tool_length), "actual tool length minus the controller's (the tool offset's error)", CT),
  P_GRP("errors", "a_offset_x_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.a_offset.x), "A axis position error, x (ISO 230-7 location error)", CT),
  P_GRP("errors", "a_offset_y_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.a_offset.y), "A axis position error, y (EYOA)", CT),
  P_GRP("errors", "a_offset_z_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.a_offset.z), "A axis position error, z (EZOA)", CT),
  P_GRP("errors", "b_offset_x_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.b_offset.x), "B axis position error in the cradle, x (EXOB; pivot offset)", CT),
  P_GRP("errors", "b_offset_y_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.b_offset.y), "B axis position error in the cradle, y (EYOB)", CT),
  P_GRP("errors", "b_offset_z_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.b_offset.z), "B axis position error in the cradle, z", CT),
  P_GRP("errors", "wp_origin_x_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.wp_origin.x), "workpiece set-up error, x (actual minus the controller's work offset)", CT),
  P_GRP("errors", "wp_origin_y_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.wp_origin.y), "workpiece set-up error, y", CT),
  P_GRP("errors", "wp_origin_z_mm", "mm", 1e-3, -5, 5, 0, 0, MA(kin_err.wp_origin.z), "workpiece set-up error, z", CT),
  P_GRP("errors", "wp_rot_x_deg", "deg", DEG, -1, 1, 0, 0, MA(kin_err.wp_rot.x), "workpiece set-up rotation error about the table x axis", CT),
  P_GRP("errors", "wp_rot_y_deg", "deg", DEG, -1, 1, 0, 0, MA(kin_err.wp_rot.y), "workpiece set-up rotation error about the table y axis", CT),
  P_GRP("errors", "wp_rot_z_deg", "deg", DEG, -1, 1, 0, 0, MA(kin_err.wp_rot.z), "workpiece set-up rotation error about the table z axis", CT),
  P_GRP("errors", "a_tilt_y_deg", "deg", DEG, -1, 1, 0, 0, MA(kin_err.a_tilt_y), "A axis line orientation error about y (EB0A) the controller does not know", CT),
  P_GRP("errors", "a_tilt_z_deg", "deg", DEG, -1, 1, 0, 0, MA(kin_err.a_tilt_z), "A axis line orientation error about z (EC0A)", CT),
  P_GRP("errors", "b_tilt_x_deg", "deg", DEG, -1, 1, 0, 0, MA(kin_err.b_tilt_x), "B axis line orientation error about the cradle's x (EA0B)", CT),
  P_GRP("errors", "b_tilt_z_deg", "deg", DEG, -1, 1, 0, 0, MA(kin_err.b_tilt_z), "B axis line orientation error about the cradle's z (EC0B)", CT),

  /* controller (machine-wide cycles) */
  P_GRP("controller", "ipo_cycle_ms", "ms", 1e-3, 0.125, 20, 1, 0, MA(ctl.ipo_cycle), "interpolation cycle (MD10071 IPO_CYCLE_TIME)", PL),
  P_GRP("controller", "posctrl_cycle_ms", "ms", 1e-3, 0.0625, 20, 1, 0, MA(ctl.posctrl_cycle), "position-control cycle (MD10061 POSCTRL_CYCLE_TIME)", PL | SV),
  P_GRP("controller", "speedctrl_cycle_us", "us", 1e-6, 31.25, 4000, 1, 0, MA(ctl.speedctrl_cycle), "speed-control cycle (SINAMICS p0115)", SV),
  P_INT("controller", "lookahead_blocks", 1, 100000, 0, 10, MA(ctl.lookahead_blocks), "blocks the continuous-path control looks ahead (bounded by MD28060 MM_IPO_BUFFER_SIZE)", PL),
  P_GRP("controller", "dead_time_ms", "ms", 1e-3, 0, 20, 0, 0, MA(ctl.dead_time), "computation dead time of the position loop", SV),

  /* process */
  P_GRP("process", "feed_mm_min", "mm/min", 1e-3 / 60.0, 1, 60000, 1, 0, MA(proc.feed), "programmed feed", PL),
  P_GRP("process", "spindle_rpm", "1/min", 1, 1, 100000, 0, 6000, MA(proc.spindle_rpm), "spindle speed (M3): with teeth and the feed, the chip thickness of the cutting forces", PL),
  P_GRP("process", "cutter_diameter_mm", "mm", 1e-3, 0.5, 100, 1, 0, MA(proc.cutter_diameter), "cutter diameter", G | CT),
  P_GRP("process", "flute_length_mm", "mm", 1e-3, 1, 300, 1, 0, MA(proc.flute_length), "cutting length of the flank", G | CT),
  P_GRP("process", "radial_depth_mm", "mm", 1e-3, 0, 100, 0, 0.05, MA(proc.radial_depth), "radial depth ae of the finishing cut (0: no cutting forces)", PL),
  P_INT("process", "teeth", 1, 20, 0, 4, MA(proc.teeth), "flutes of the cutter", PL),
  P_GRP("process", "helix_deg", "deg", DEG, -59, 59, 0, 30, MA(proc.helix), "helix angle of the flutes", PL),
  P_GRP("process", "stickout_mm", "mm", 1e-3, 1, 500, 0, 50, MA(proc.stickout), "free length of the tool, holder face to tip", PL),
  P_GRP("process", "bend_factor", "1", 1, 0.3, 1, 0, 0.8, MA(proc.bend_factor), "equivalent bending diameter of the fluted tool / cutter diameter", PL),
  P_GRP("process", "tool_modulus_gpa", "GPa", 1e9, 50, 1000, 0, 600, MA(proc.tool_modulus), "Young's modulus of the tool (carbide 600)", PL),
  P_GRP("process", "spindle_k_n_um", "N/um", 1e6, 1, 100000, 0, 200, MA(proc.spindle_k), "radial stiffness of spindle + holder at the gauge line", PL),
  P_GRP("process", "spindle_krot_nm_mrad", "N m/mrad", 1e3, 1, 1e6, 0, 600, MA(proc.spindle_krot), "rotational stiffness of spindle + holder at the gauge line", PL),
  P_GRP("process", "ktc_n_mm2", "N/mm^2", 1e6, 0, 20000, 0, 796, MA(proc.ktc), "tangential cutting-force coefficient (Al7075: 796)", PL),
  P_GRP("process", "krc_n_mm2", "N/mm^2", 1e6, 0, 20000, 0, 168, MA(proc.krc), "radial cutting-force coefficient (Al7075: 168)", PL),
  P_GRP("process", "kac_n_mm2", "N/mm^2", 1e6, -20000, 20000, 0, 222, MA(proc.kac), "axial cutting-force coefficient (Al7075: 222)", PL),
  P_GRP("process", "kte_n_mm", "N/mm", 1e3, 0, 1000, 0, 27.7, MA(proc.kte), "tangential edge-force coefficient (Al7075: 27.7)", PL),
  P_GRP("process", "kre_n_mm", "N/mm", 1e3, 0, 1000, 0, 30.8, MA(proc.kre), "radial edge-force coefficient (Al7075: 30.8)", PL),
  P_GRP("process", "kae_n_mm", "N/mm", 1e3, -1000, 1000, 0, 1.8, MA(proc.kae), "axial edge-force coefficient (Al7075: 1.8)", PL),

  /* the part program of the S piece and the cone (docs/part-program.md, docs/feed-planning.md) */
  P_ENUM("program", "planning", "blocks|smooth", 0, SIM_PLAN_BLOCKS, MA(prog.planning), "plan the part program's G1 blocks under continuous-path control (blocks) or the tool path as one curve (smooth, for comparison)", PL),
  P_GRP("program", "chord_tol_mm", "mm", 1e-3, 0.0001, 1, 0, 0.005, MA(prog.chord_tol), "chord tolerance of the G1 blocks (CAM tolerance; written as CTOL)", PL),
  P_GRP("program", "orient_tol_deg", "deg", DEG, 0.0001, 10, 0, 0.05, MA(prog.orient_tol), "tool-axis tolerance of the G1 blocks (written as OTOL)", PL),
  P_GRP("program", "max_block_mm", "mm", 1e-3, 0.01, 1000, 0, 10, MA(prog.max_block), "longest G1 block", PL),
  P_ENUM("program", "smoothing", "soft|brisk", 0, 0, MA(prog.brisk), "SOFT (axis jerk limited by MD32431) or BRISK (no jerk limit)", PL),
  P_ENUM("program", "interpolation", "axes|traori", 0, 0, MA(prog.traori), "G1 blocks in machine axes X Y Z A B (axes) or under TRAORI with tool-tip positions and orientation vectors (traori)", PL),

  /* S test piece */
  {"s_piece", "curves", SIM_PT_STRING, SIM_PA_BOTH, "", NULL, 1, 0, 0, sizeof(((sim_machine *)0)->spiece.curves) - 1, 0, 0, 1, 0, NULL, MA(spiece.curves), "guide-curve data file (path relative to the case, or an embedded name)", G},
  P_INT("s_piece", "points_per_surface", SIM_SPIECE_MIN_POINTS, 1000, 0, 50, MA(spiece.points_per_surface), "measuring points per side surface in the default plan", G),

  /* cone frustum */
  P_GRP("cone", "bottom_diameter_mm", "mm", 1e-3, 10, 1000, 0, 80, MA(cone.bottom_diameter), "diameter at the base", G),
  P_GRP("cone", "half_angle_deg", "deg", DEG, 0, 45, 0, 15, MA(cone.half_angle), "half angle between ruling and cone axis (NAS 979: 15)", G),
  P_GRP("cone", "height_mm", "mm", 1e-3, 1, 200, 0, 30, MA(cone.height), "height of the frustum", G),
  P_GRP("cone", "base_tilt_deg", "deg", DEG, 0, 30, 0, 10, MA(cone.base_tilt), "cone axis tilted about workpiece x (NAS 979: 10)", G),
  P_INT("cone", "points", 8, 100000, 0, 72, MA(cone.points), "measuring points on the cone", G),

  /* ISO 230-4 circular test */
  P_GRP("circle", "radius_mm", "mm", 1e-3, 1, 1000, 0, 50, MA(circle.radius), "circle radius", G),
  P_ENUM("circle", "plane", "xy|yz|zx", 0, SIM_PLANE_XY, MA(circle.plane), "plane of the circle (workpiece frame)", G),
  P_ENUM("circle", "direction", "ccw|cw", 0, SIM_DIR_CCW, MA(circle.direction), "direction of travel", G),
  P_GRP("circle", "revolutions", "1", 1, 1, 100, 0, 1, MA(circle.revolutions), "revolutions at the programmed feed", G),
  P_INT("circle", "points", 4, 100000, 0, 360, MA(circle.points), "evaluation points on the circle", G),

  /* how the piece is measured */
  P_GRP("measurement", "repeatability_um", "um", 1e-6, 0.01, 1000, 0, 1, MA(meas.repeatability), "the CMM's repeatability (1 sigma of one point's deviation): the noise of the lack-of-fit test when no --noise-um is given", SIM_STAGE_EVAL),
  P_GRP("measurement", "tolerance_um", "um", 1e-6, 0, 10000, 0, 0, MA(meas.tolerance), "the largest |deviation| the piece may show (half the width of a profile tolerance): evaluate grades the zones' accuracy against it and gives a verdict; 0: none agreed, not graded", SIM_STAGE_EVAL),

  /* per axis: travel and planning limits */
  P_BOTH("travel_min", "mm", "deg", 1e-3, DEG, -10000, 10000, -100000, 100000, 1, 0, AX(travel_min), "lower software limit (MD36100)", PL),
  P_BOTH("travel_max", "mm", "deg", 1e-3, DEG, -10000, 10000, -100000, 100000, 1, 0, AX(travel_max), "upper software limit (MD36110)", PL),
  P_BOTH("vmax", "m/min", "rev/min", 1.0 / 60.0, REV / 60.0, 0.001, 500, 0.001, 1000, 1, 0, AX(vmax), "maximum axis velocity (MD32000 MAX_AX_VELO)", PL | SV),
  P_BOTH("accel", "m/s^2", "rev/s^2", 1, REV, 0.001, 100, 0.001, 100, 1, 0, AX(amax), "maximum axis acceleration (MD32300 MAX_AX_ACCEL)", PL),
  P_BOTH("jerk", "m/s^3", "rev/s^3", 1, REV, 0.01, 10000, 0.01, 10000, 1, 0, AX(jmax), "maximum axis jerk (MD32431 MAX_AX_JERK)", PL),
  P_BOTH("trans_jerk", "m/s^3", "rev/s^3", 1, REV, 0, 100000, 0, 100000, 0, 0, AX(trans_jerk), "jerk at block transitions without constant curvature, SOFT (MD32432 PATH_TRANS_JERK_LIM; 0 = the axis' jerk)", PL),
  P_SAME("accel_ovl_factor", "1", 1, 1, 10, 0, 1.2, AX(accel_ovl), "overload factor for velocity jumps at block transitions (MD32310 MAX_ACCEL_OVL_FACTOR)", PL),

  /* per axis: controller */
  P_SAME("kv", "(m/min)/mm", 1000.0 / 60.0, 0.05, 50, 1, 0, AX(kv), "position-loop gain (MD32200 POSCTRL_GAIN)", SV | PLC),
  P_SAME("kvp", "N m s/rad", 1, 1e-6, 1e4, 1, 0, AX(kvp), "speed-controller P gain, motor side (p1460)", SV),
  P_SAME("ti_ms", "ms", 1e-3, 0.1, 10000, 1, 0, AX(ti), "speed-controller integral time (p1462)", SV),
  P_SAME("vel_loop", "1", 1, 0.1, 1.9, 0, 1, AX(vel_loop), "velocity-loop factor s: kvp*s, ti*(2-s)", SV),
  P_SAME("ffw", "1", 1, 0, 1, 0, 0, AX(ffw), "velocity feedforward weight (MD32610 VELO_FFW_WEIGHT; 0 = off)", SV),
  P_SAME("ffw_time_ms", "ms", 1e-3, 0, 100, 0, 0, AX(ffw_time), "equivalent speed-loop time for feedforward balancing (MD32810)", SV),
  P_SAME("torque_max", "N m", 1, 0.01, 1e5, 1, 0, AX(torque_max), "motor torque limit", SV),
  P_SAME("t_current_ms", "ms", 1e-3, 0.01, 50, 1, 0, AX(t_current), "current-loop equivalent time constant", SV),
  P_BOTH("backlash", "mm", "deg", 1e-3, DEG, 0, 10, 0, 10, 0, 0, AX(backlash), "mechanical lost motion (nut / worm mesh)", SV),
  P_BOTH("backlash_comp", "mm", "deg", 1e-3, DEG, 0, 10, 0, 10, 0, 0, AX(backlash_comp), "controller backlash compensation (MD32450 BACKLASH)", SV),
  P_BOTH("frict_comp", "mm/min", "rev/min", 1e-3 / 60.0, REV / 60.0, 0, 10000, 0, 100, 0, 0, AX(frict_comp), "friction compensation: speed-setpoint pulse at a reversal of the setpoint (MD32500 FRICT_COMP_ENABLE, MD32520 FRICT_COMP_CONST_MAX; 0 = off)", SV),
  P_SAME("frict_comp_time_ms", "ms", 1e-3, 0.1, 10000, 0, 15, AX(frict_comp_time), "time constant of the friction-compensation pulse (MD32540 FRICT_COMP_TIME)", SV),
  {"axis", "position_encoder", SIM_PT_ENUM, SIM_PA_BOTH, "", "", 1, 1, 0, 0, 0, 0, 1, 0, "load|motor", AX(encoder),
   "position measured on the load (direct scale, table encoder) or on the motor (semi-closed loop)", SV},

  /* per axis: mechanics */
  P_SAME("motor_inertia", "kg m^2", 1, 1e-7, 100, 1, 0, AX(motor_inertia), "motor rotor inertia (+ coupling)", SV),
  P_SAME("motor_damping", "N m s/rad", 1, 0, 1e3, 1, 0, AX(motor_damping), "motor-side viscous damping c_b / c_m", SV),
  P_SAME("motor_friction", "N m", 1, 0, 1e3, 1, 0, AX(motor_friction), "motor-side Coulomb friction f_b / f_m", SV),
  P_BOTH("load_mass", "kg", "kg m^2", 1, 1, 0.01, 1e5, 1e-4, 1e5, 1, 0, AX(load_mass), "table mass M_t (linear) or table inertia J_t (rotary)", SV),
  P_BOTH("load_damping", "N s/m", "N m s/rad", 1, 1, 0, 1e7, 0, 1e7, 1, 0, AX(load_damping), "guide / bearing viscous damping c_t", SV),
  P_BOTH("load_friction", "N", "N m", 1, 1, 0, 1e6, 0, 1e6, 1, 0, AX(load_friction), "guide / bearing Coulomb friction f_t", SV),
  P_BOTH("friction_vel", "mm/s", "deg/s", 1e-3, DEG, 1e-6, 10, 1e-6, 10, 0, 0.01, AX(friction_vel), "regularisation velocity of Coulomb friction", SV),
  P_LIN("screw_lead_mm", "mm", 1e-3, 0.5, 100, 1, 0, AX(screw_lead), "ball-screw lead l (table travel per motor revolution)", SV),
  P_LIN("axial_stiffness", "N/um", 1e6, 1, 1e4, 1, 0, AX(axial_stiffness), "equivalent axial stiffness K of screw, nut and bearings", SV),
  P_LIN("axial_damping", "N s/m", 1, 0, 1e8, 1, 0, AX(axial_damping), "equivalent axial damping c_i", SV),
  P_ROT("gear_ratio", "1", 1, 1, 1000, 1, 0, AX(gear_ratio), "gear ratio R_g (motor rev per worm rev)", SV),
  P_ROT("gear_stiffness", "N m/rad", 1, 1, 1e9, 1, 0, AX(gear_stiffness), "gear coupling stiffness, worm-shaft side", SV),
  P_ROT("gear_damping", "N m s/rad", 1, 0, 1e6, 1, 0, AX(gear_damping), "gear coupling damping c_ig", SV),
  P_ROT("worm_inertia", "kg m^2", 1, 1e-7, 100, 1, 0, AX(worm_inertia), "worm shaft inertia J_w", SV),
  P_ROT("worm_damping", "N m s/rad", 1, 0, 1e4, 1, 0, AX(worm_damping), "worm bearing damping c_w", SV),
  P_ROT("worm_friction", "N m", 1, 0, 1e4, 1, 0, AX(worm_friction), "worm bearing Coulomb friction f_w", SV),
  P_ROT("worm_ratio", "1", 1, 1, 1000, 1, 0, AX(worm_ratio), "worm-gear ratio R_w (worm rev per table rev)", SV),
  P_ROT("mesh_stiffness", "N m/rad", 1, 1, 1e10, 1, 0, AX(mesh_stiffness), "worm-mesh stiffness, table side", SV),
  P_ROT("mesh_damping", "N m s/rad", 1, 0, 1e8, 1, 0, AX(mesh_damping), "worm-mesh damping c_iw", SV),
  {NULL, NULL, 0, 0, NULL, NULL, 0, 0, 0, 0, 0, 0, 0, 0, NULL, 0, NULL, 0},
};

#undef G
#undef PL
#undef PLC
#undef SV
#undef CT
#undef REC
#undef KIN

void sim_machine_actual_kin(const sim_machine *m, sim_kinematics *out) {
  const sim_kinematics *k = &m->kin, *e = &m->kin_err;
  *out = *k; /* a field without an error term stays the controller's */
  out->tool_length = k->tool_length + e->tool_length;
  out->a_offset = sim_v3_add(k->a_offset, e->a_offset);
  out->b_offset = sim_v3_add(k->b_offset, e->b_offset);
  out->wp_origin = sim_v3_add(k->wp_origin, e->wp_origin);
  out->wp_rot = sim_v3_add(k->wp_rot, e->wp_rot);
  out->a_tilt_y = k->a_tilt_y + e->a_tilt_y;
  out->a_tilt_z = k->a_tilt_z + e->a_tilt_z;
  out->b_tilt_x = k->b_tilt_x + e->b_tilt_x;
  out->b_tilt_z = k->b_tilt_z + e->b_tilt_z;
}

const char *sim_stage_names(unsigned mask, char *buf, size_t n) {
  static const char *const names[] = {"geometry", "plan", "plan_circle", "servo", "contour", "eval", "record", "post_kin"};
  size_t used = 0;
  if (n) buf[0] = 0;
  for (unsigned b = 0; b < sizeof names / sizeof names[0]; b++) {
    if (!(mask & (1u << b))) continue;
    if (used >= n) break; /* truncated */
    int k = snprintf(buf + used, n - used, "%s%s", used ? "|" : "", names[b]);
    if (k > 0) used += (size_t)k;
  }
  return buf;
}

const sim_param_desc *sim_param_find(const char *group, const char *name) {
  for (const sim_param_desc *p = sim_param_table; p->name; p++)
    if (strcmp(p->group, group) == 0 && strcmp(p->name, name) == 0) return p;
  return NULL;
}

int sim_param_is_axis(const sim_param_desc *p) { return strcmp(p->group, "axis") == 0; }

size_t sim_param_offset(const sim_param_desc *p, int axis) {
  return (sim_param_is_axis(p) ? offsetof(sim_machine, axis) + (size_t)axis * sizeof(sim_axis) : 0) + p->offset;
}

int sim_param_applies(const sim_param_desc *p, int axis) {
  if (!sim_param_is_axis(p)) return 1;
  return (p->applies & (sim_axis_is_rotary(axis) ? SIM_PA_ROTARY : SIM_PA_LINEAR)) != 0;
}

static int use_rot(const sim_param_desc *p, int axis) {
  return sim_param_is_axis(p) && sim_axis_is_rotary(axis);
}

const char *sim_param_unit(const sim_param_desc *p, int axis) {
  return use_rot(p, axis) ? p->unit_rot : p->unit_lin;
}

double sim_param_scale(const sim_param_desc *p, int axis) {
  return use_rot(p, axis) ? p->scale_rot : p->scale_lin;
}

void sim_param_range(const sim_param_desc *p, int axis, double *min, double *max) {
  if (p->type == SIM_PT_ENUM) {
    int n = 1;
    for (const char *c = p->enum_names; *c; c++) n += (*c == '|');
    *min = 0;
    *max = n - 1;
    return;
  }
  *min = use_rot(p, axis) ? p->min_rot : p->min_lin;
  *max = use_rot(p, axis) ? p->max_rot : p->max_lin;
}

static char *param_addr(const sim_machine *m, const sim_param_desc *p, int axis) {
  return (char *)m + sim_param_offset(p, axis);
}

double sim_param_get(const sim_machine *m, const sim_param_desc *p, int axis) {
  const char *a = param_addr(m, p, axis);
  if (p->type == SIM_PT_INT || p->type == SIM_PT_ENUM) return *(const int *)a;
  return *(const double *)a / sim_param_scale(p, axis);
}

/* "X.kv" or "process.feed_mm_min" */
static void field_name(const sim_param_desc *p, int axis, char *buf, size_t n) {
  if (sim_param_is_axis(p)) snprintf(buf, n, "%s.%s", sim_axis_names[axis], p->name);
  else snprintf(buf, n, "%s.%s", p->group, p->name);
}

int sim_param_set(sim_machine *m, const sim_param_desc *p, int axis, double v, dyn_err *err) {
  char field[96];
  field_name(p, axis, field, sizeof field);
  if (p->type == SIM_PT_STRING)
    return dyn_err_set(err, DYN_EINVAL, "%s: a text field, not a number", field);
  if (!sim_param_applies(p, axis))
    return dyn_err_set(err, DYN_EINVAL, "%s: not a parameter of a %s axis", field,
                       sim_axis_is_rotary(axis) ? "rotary" : "linear");
  double lo, hi;
  sim_param_range(p, axis, &lo, &hi);
  if (!isfinite(v) || v < lo || v > hi) {
    const char *unit = sim_param_unit(p, axis);
    int unitless = !unit || !*unit || strcmp(unit, "1") == 0;
    return dyn_err_set(err, DYN_ERANGE, "%s: %g is out of range (allowed %g .. %g%s%s)", field, v, lo, hi,
                       unitless ? "" : " ", unitless ? "" : unit);
  }
  char *a = param_addr(m, p, axis);
  if (p->type == SIM_PT_INT || p->type == SIM_PT_ENUM) {
    if (v != floor(v)) return dyn_err_set(err, DYN_ERANGE, "%s: %g is not a whole number", field, v);
    *(int *)a = (int)v;
  } else {
    *(double *)a = v * sim_param_scale(p, axis);
  }
  return DYN_OK;
}

double sim_axis_kvp_eff(const sim_axis *a) { return a->kvp * a->vel_loop; }
double sim_axis_ti_eff(const sim_axis *a) { return a->ti * (2.0 - a->vel_loop); }

/* The relations between one axis' parameters, in its edge unit (mm, deg). */
static int check_axis(const sim_axis *a, int ax, dyn_err *err) {
  const char *name = sim_axis_names[ax], *unit = sim_axis_is_rotary(ax) ? "deg" : "mm";
  double k = sim_axis_is_rotary(ax) ? 180.0 / M_PI : 1e3;
  if (!(a->travel_min < a->travel_max))
    return dyn_err_set(err, DYN_ERANGE, "axes.%s.travel_min: %g %s must be below axes.%s.travel_max = %g %s", name,
                       a->travel_min * k, unit, name, a->travel_max * k, unit);
  double travel = a->travel_max - a->travel_min;
  if (a->backlash >= travel)
    return dyn_err_set(err, DYN_ERANGE, "axes.%s.backlash: %g %s is not below the axis travel (allowed 0 .. below %g %s)",
                       name, a->backlash * k, unit, travel * k, unit);
  if (a->backlash_comp >= travel)
    return dyn_err_set(err, DYN_ERANGE,
                       "axes.%s.backlash_comp: %g %s is not below the axis travel (allowed 0 .. below %g %s)", name,
                       a->backlash_comp * k, unit, travel * k, unit);
  return DYN_OK;
}

int sim_machine_check(const sim_machine *m, dyn_err *err) {
  for (int i = 0; i < SIM_NAXES; i++) {
    int rc = check_axis(&m->axis[i], i, err);
    if (rc) return rc;
  }
  if (m->proc.flute_length <= 0 || m->proc.cutter_diameter <= 0)
    return dyn_err_set(err, DYN_ERANGE, "process: cutter dimensions must be positive");
  if (m->proc.radial_depth > m->proc.cutter_diameter)
    return dyn_err_set(err, DYN_ERANGE,
                       "process.radial_depth_mm: %g mm is more than the cutter diameter %g mm (allowed 0 .. the diameter)",
                       m->proc.radial_depth * 1e3, m->proc.cutter_diameter * 1e3);
  if (m->proc.radial_depth > 0 && m->proc.stickout > m->kin.tool_length)
    return dyn_err_set(err, DYN_ERANGE,
                       "process.stickout_mm: %g mm is longer than the tool, kinematics.tool_length_mm = %g mm (allowed "
                       "up to the tool length)",
                       m->proc.stickout * 1e3, m->kin.tool_length * 1e3);
  if (m->ctl.posctrl_cycle > m->ctl.ipo_cycle * (1 + 1e-12))
    return dyn_err_set(err, DYN_ERANGE,
                       "controller.posctrl_cycle_ms: %g ms is longer than the interpolation cycle (allowed at most "
                       "controller.ipo_cycle_ms = %g ms)",
                       m->ctl.posctrl_cycle * 1e3, m->ctl.ipo_cycle * 1e3);
  if (m->ctl.speedctrl_cycle > m->ctl.posctrl_cycle * (1 + 1e-12))
    return dyn_err_set(err, DYN_ERANGE,
                       "controller.speedctrl_cycle_us: %g us is longer than the position-control cycle (allowed at "
                       "most controller.posctrl_cycle_ms = %g ms)",
                       m->ctl.speedctrl_cycle * 1e6, m->ctl.posctrl_cycle * 1e3);
  double r = m->ctl.posctrl_cycle / m->ctl.speedctrl_cycle;
  if (fabs(r - floor(r + 0.5)) > 1e-9)
    return dyn_err_set(err, DYN_ERANGE,
                       "controller.posctrl_cycle_ms: %g ms must be a whole multiple of the speed-control cycle "
                       "controller.speedctrl_cycle_us = %g us",
                       m->ctl.posctrl_cycle * 1e3, m->ctl.speedctrl_cycle * 1e6);
  r = m->ctl.ipo_cycle / m->ctl.posctrl_cycle;
  if (fabs(r - floor(r + 0.5)) > 1e-9)
    return dyn_err_set(err, DYN_ERANGE,
                       "controller.ipo_cycle_ms: %g ms must be a whole multiple of the position-control cycle "
                       "controller.posctrl_cycle_ms = %g ms",
                       m->ctl.ipo_cycle * 1e3, m->ctl.posctrl_cycle * 1e3);
  return DYN_OK;
}
