# iiwa_bridge settings (SI units; the unit is in every name). The node exposes every leaf as a ROS
# parameter with a dotted name, e.g. `-p limits.max_force_n:=80.0`; this file gives the defaults.
# Validated on load: a bad value is reported with this file's path, the field and the value.

control:
  period_s: 0.01              # control loop: guard, setpoint, /joint_states (sim) every 10 ms
  command_lookahead_s: 0.02   # joint_trajectory backend: time_from_start of each streamed point
  stall_s: 0.1                # a cycle this late means the loop was not scheduled: it then commands
  stall_settle_s: 0.1         #   nothing (the arm rests at its last setpoint) until its inputs caught up

limits:                       # the safety guard (command_guard.py); stops motion in the same cycle
  max_force_n: 120.0          # |F| at the fixture (DynPick) minus the operation baseline; the
  max_torque_nm: 12.0         #   paper's directional peaks reach 89 N and 6.4 N·m
  max_external_force_n: 60.0  # the arm's own external-wrench estimate (real backend, if published)
  max_external_torque_nm: 15.0
  ft_timeout_s: 0.25          # newest F/T sample (its stamp's time) this old stops motion (DynPick: 50 Hz)
  fixture_state_timeout_s: 0.3  # no /fixture/state for this long stops motion (balloon_hand_io: >= 10 Hz)
  input_hold_s: 0.15          # either input this old: the arm rests (no new setpoint) until it is fresh
  workspace_min_m: [0.15, -0.5, 0.02]   # TCP position box, world frame
  workspace_max_m: [0.9, 0.5, 0.9]

motion:
  max_linear_speed_m_s: 0.1
  max_linear_acc_m_s2: 0.5
  max_angular_speed_rad_s: 0.5
  max_angular_acc_rad_s2: 2.0
  joint_velocity_scale: 0.5   # fraction of KUKA's axis speeds (85, 85, 100, 75, 130, 135, 135 deg/s)
  # KUKA publishes no axis accelerations; conservative values for slow disassembly work
  joint_acceleration_limits_rad_s2: [2.0, 2.0, 2.5, 2.5, 3.0, 3.0, 3.0]
  path_step_m: 0.002          # IK waypoint spacing along straight lines
  path_step_rad: 0.02         # ... and rotations
  home_joint_positions_rad: [0.0, 0.40, 0.0, -1.45, 0.0, 1.29, 0.0]   # gripper TCP ~0.15 m above the object
  ik: {max_iterations: 200, tolerance_m: 1.0e-05, tolerance_rad: 1.0e-04, damping: 1.0e-03,
       limit_margin_rad: 0.02, limit_zone_rad: 0.25, posture_gain: 0.05, max_step_rad: 0.25}

screw:                        # screw removal and tightening (OnRobot Screwdriver)
  approach_height_m: 0.03     # TCP above the screw head before descending
  standoff_m: 0.002           # bit tip above the screw head while the shank works
  descend_speed_m_s: 0.02
  screw_length_m: 0.008       # passed to sd_loosen / sd_tighten (0..35 mm)
  default_force_n: 18.0       # axial force when the goal gives 0 (paper: 18 N; tool range 18..30 N)
  default_torque_nm: 0.5      # tightening torque when the goal gives 0 (paper: 0.5 N·m)
  press_confirm_fraction: 0.5 # press confirmed when |dF| at the fixture reaches this x force
  press_timeout_s: 1.0        # ... or after this long (phase label only; not a failure)
  axial_force_tolerance: 0.5  # abort when |dF| exceeds force x (1 + this)
  torque_tolerance: 0.1       # tightening fails below target x (1 - this)
  tool_timeout_s: 30.0

component:                    # component removal (Robotiq Hand-E)
  approach_height_m: 0.05
  descend_speed_m_s: 0.05     # the last approach_height_m down to every grasp (also directional tests)
  grasp_force_n: 60.0         # Hand-E 20..185 N
  grasp_speed_m_s: 0.05       # Hand-E 20..150 mm/s
  open_width_m: 0.05          # fully open (50 mm stroke)
  pull_speed_m_s: 0.005
  max_pull_distance_m: 0.03
  default_pull_force_limit_n: 40.0   # when the goal's force is 0
  lift_height_m: 0.05
  tool_timeout_s: 10.0

handling:                     # a layout repair: the Hand-E holds the product while the fixture reconfigures
  grasp_force_n: 100.0        # Hand-E 20..185 N
  lift_speed_m_s: 0.01        # product_lift: off the pads and back
  max_lift_m: 0.05            # the largest product_lift a goal may ask
  place_speed_m_s: 0.004      # product_place: the guarded descent onto the pads
  place_contact_force_n: 1.0  # |dFz| at the fixture sensor: the pads have taken the product
  default_place_travel_m: 0.03   # no landing within this (max_displacement 0): the place fails

directional:                  # the paper's 11 directional-load tests
  approach_height_m: 0.05
  settle_s: 0.5               # hold after the grasp, then re-take the baseline (median just before loading)
  grasp_force_n: 100.0
  default_translation_rate_m_s: 0.002   # when the goal's rate is 0
  default_rotation_rate_rad_s: 0.02
  default_max_translation_m: 0.03       # when the goal's max_displacement is 0
  default_max_rotation_rad: 0.35
  back_off_m: 0.005           # after the stop, reverse by this much (at most the displacement)
  back_off_rad: 0.05
  max_translation_bound_m: 0.10         # the largest max_displacement a goal may ask (goal_validation.py)
  max_rotation_bound_rad: 1.0

support_loss:                 # support_loss.py: rise, then collapse below a fraction of the peak
  smoothing_window_s: 0.1     # moving average of |dF| and |dM| (the paper's 0.1 s window)
  min_rise_force_n: 2.0       # a channel counts once its peak reaches this
  min_rise_moment_nm: 0.2
  collapse_fraction: 0.5      # loss when an armed channel drops below this x its peak ...
  confirm_samples: 3          # ... for this many consecutive F/T samples

baseline:                     # F/T baseline subtracted from the wrench (tare in software)
  samples: 25                 # median of the last 25 samples (0.5 s at 50 Hz) before the operation
  min_samples: 5              # refuse to start with fewer, or when the newest is older than ft_timeout_s
