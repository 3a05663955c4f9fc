# dynacc machine description: the embedded default case.
#
# A THM63100-class five-axis machining centre with a tilting rotary table
# (A cradle tilting about X, B table rotating about Y), SINUMERIK 840D with
# SINAMICS drives, in the state of a well-tuned machine after adjustment.
# Units are the machine's own (mm, deg, m/min, (m/min)/mm); every field, its
# unit and its range are listed in docs/case-format.md. Values marked
# "assumption" are plausible engineering values for this class of machine, not
# data of a particular machine; docs/default-machine.md says where each comes from.
name: THM63100-class tilting-table five-axis machine (default)

kinematics:
  tool_length_mm: 120        # assumption: 20 mm end mill in a shrink-fit holder
  a_offset_x_mm: 0           # rotary axes intersect (no pivot offsets)
  a_offset_y_mm: 0
  a_offset_z_mm: 0
  b_offset_x_mm: 0
  b_offset_y_mm: 0
  b_offset_z_mm: 0
  # Workpiece origin (corner of the S piece base, Table 4 coordinates) in the
  # B-table frame: outline centred over the intersection of the rotary axes,
  # base 100 mm above the A axis (fixture + table plate).
  wp_origin_x_mm: -153.0
  wp_origin_y_mm: -97.0
  wp_origin_z_mm: 100.0
  wp_rot_x_deg: 0
  wp_rot_y_deg: 0
  wp_rot_z_deg: 0

controller:
  ipo_cycle_ms: 2            # MD10071 IPO_CYCLE_TIME, typical 840D
  posctrl_cycle_ms: 1        # MD10061 POSCTRL_CYCLE_TIME
  speedctrl_cycle_us: 125    # SINAMICS S120 p0115, method.md sec. 4
  dead_time_ms: 0.5          # assumption: position-loop computation dead time

process:                     # Table 12 of the source study
  feed_mm_min: 800
  spindle_rpm: 6000
  cutter_diameter_mm: 20
  flute_length_mm: 40        # assumption: covers the 30 mm wall

s_piece:
  curves: s-piece-curves.json
  points_per_surface: 50

cone:                        # NAS 979 / ISO 10791-7 cone frustum (assumed dimensions)
  bottom_diameter_mm: 80
  half_angle_deg: 15
  height_mm: 30
  base_tilt_deg: 10
  points: 72

circle:                      # ISO 230-4 circular test
  radius_mm: 50
  plane: xy
  direction: ccw
  revolutions: 1
  points: 360

axes:
  X:                         # bed -> X slide (carries Y and the spindle), ball screw, direct scale
    travel_min: -500
    travel_max: 500
    vmax: 48                 # m/min
    accel: 2.0               # m/s^2, MD32300
    jerk: 40                 # m/s^3, MD32431
    kv: 2.5                  # (m/min)/mm, MD32200
    kvp: 2.6                 # N m s/rad: speed-loop crossover ~ 300 rad/s on the total inertia
    ti_ms: 13                # PI zero a quarter of the crossover
    torque_max: 36
    t_current_ms: 0.4
    backlash: 0
    backlash_comp: 0
    position_encoder: load
    motor_inertia: 0.0065    # 1FT7-class motor + coupling + screw (lumped)
    motor_damping: 0.002
    motor_friction: 0.25
    load_mass: 1200          # X slide with Y slide and spindle
    load_damping: 400
    load_friction: 120       # ~1 % of the weight on roller guides
    friction_vel: 0.1
    screw_lead_mm: 10
    axial_stiffness: 400     # N/um, screw + nut + bearings
    axial_damping: 40000
  Y:                         # X -> Y slide (carries the spindle), ball screw, direct scale
    travel_min: -400
    travel_max: 400
    vmax: 48
    accel: 2.0
    jerk: 40
    kv: 2.5
    kvp: 2.0
    ti_ms: 13
    torque_max: 27
    t_current_ms: 0.4
    backlash: 0
    backlash_comp: 0
    position_encoder: load
    motor_inertia: 0.0050
    motor_damping: 0.002
    motor_friction: 0.2
    load_mass: 600
    load_damping: 300
    load_friction: 60
    friction_vel: 0.1
    screw_lead_mm: 10
    axial_stiffness: 350
    axial_damping: 30000
  Z:                         # bed -> Z slide (carries the A cradle and B table), ball screw, direct scale
    travel_min: -700
    travel_max: 100
    vmax: 36
    accel: 1.5
    jerk: 30
    kv: 2.5
    kvp: 3.2
    ti_ms: 13
    torque_max: 48
    t_current_ms: 0.4
    backlash: 0
    backlash_comp: 0
    position_encoder: load
    motor_inertia: 0.0080
    motor_damping: 0.003
    motor_friction: 0.3
    load_mass: 1500          # Z slide, cradle, table, fixture and workpiece
    load_damping: 500
    load_friction: 150
    friction_vel: 0.1
    screw_lead_mm: 10
    axial_stiffness: 450
    axial_damping: 50000
  A:                         # tilting cradle about X, belt + worm gear, table encoder
    travel_min: -110
    travel_max: 110
    vmax: 10                 # rev/min
    accel: 0.3               # rev/s^2
    jerk: 3                  # rev/s^3
    kv: 2.5
    kvp: 1.3
    ti_ms: 15
    torque_max: 20
    t_current_ms: 0.4
    backlash: 0
    backlash_comp: 0
    position_encoder: load
    motor_inertia: 0.0025
    motor_damping: 0.001
    motor_friction: 0.15
    load_mass: 30            # kg m^2: cradle, table and workpiece about A
    load_damping: 50
    load_friction: 40
    friction_vel: 0.01       # deg/s
    gear_ratio: 2
    gear_stiffness: 20000
    gear_damping: 4
    worm_inertia: 0.004
    worm_damping: 0.01
    worm_friction: 0.3
    worm_ratio: 90
    mesh_stiffness: 2000000
    mesh_damping: 2000
  B:                         # rotary table about Y on the cradle, worm gear, table encoder, endless
    travel_min: -99999
    travel_max: 99999
    vmax: 20
    accel: 0.5
    jerk: 5
    kv: 2.5
    kvp: 0.8
    ti_ms: 15
    torque_max: 13
    t_current_ms: 0.4
    backlash: 0
    backlash_comp: 0
    position_encoder: load
    motor_inertia: 0.0018
    motor_damping: 0.001
    motor_friction: 0.1
    load_mass: 3             # kg m^2: table plate, fixture and workpiece about the B axis
    load_damping: 10
    load_friction: 10
    friction_vel: 0.01
    gear_ratio: 1
    gear_stiffness: 15000
    gear_damping: 3
    worm_inertia: 0.002
    worm_damping: 0.005
    worm_friction: 0.15
    worm_ratio: 90
    mesh_stiffness: 800000
    mesh_damping: 500
