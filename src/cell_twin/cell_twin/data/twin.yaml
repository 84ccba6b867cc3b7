# cell_twin: every constant the physics twin assumes, in SI units (m, kg, N, N*m, rad, s).
#
# The balloon-hand models' r_suc_m, r_phy_m, f_suc_n and t_suc_nm (the paper's Table
# tab:sgb_models) come from the one hand catalogue, cell_description/data/hands.yaml; the rows under
# `models:` here add what the twin assumes per model. Everything here is a twin assumption the paper
# does not state: compliance, friction, pad mass, thresholds. `TwinConfig.load(path)` reads a file of the same shape;
# `TwinConfig.from_dict` accepts a partial mapping and keeps these defaults for missing keys.
# Assumed hand compliance: axial 3-10 N/mm (balloon + height module), lateral 0.6x axial, torsional
# stiffness such that T_suc is reached at about 10 degrees of twist, bending a few N*m/rad.

sim:
  timestep_s: 0.001            # MuJoCo timestep (implicitfast integrator, dense Jacobian, pyramidal cones)
  gravity_m_s2: 9.81
  place_hold_s: 0.05           # object held at its placement pose while the pads settle against it
  settle_s: 0.3                # settle after placement (vacuum sealed) before the support reference is taken
  break_confirm_steps: 3       # a seal / grip / attachment breaks only after its limit is exceeded this many steps in a row

contact:                       # pad <-> object and object <-> worktable contacts (MuJoCo soft contacts)
  solref: [0.004, 1.0]         # time constant (>= 2 timesteps) and damping ratio
  solimp: [0.95, 0.99, 0.001, 0.5, 2.0]
  ring_spheres: 6              # each pad touches the object through this many small spheres on the circle r_suc
  patch_margin_m: 0.010        # the object's contact patch at a hand extends r_phy + this beyond the hand axis
  worktable_friction: 0.5

seal:                          # suction seal = weld equality pad <-> object, broken on measured interface wrench
  solref: [0.004, 1.0]         # weld softness (also of the placement hold)
  solimp: [0.99, 0.999, 0.001, 0.5, 2.0]
  seal_gap_m: 0.001            # vacuum on and pad within this gap of the surface -> the hand seals
  peel: true                   # also break when the bending moment exceeds (F_n + F_suc) * r_suc

grip:                          # tool grasp = weld mocap tool <-> grasped body (object or component)
  solref: [0.004, 1.0]
  solimp: [0.99, 0.999, 0.001, 0.5, 2.0]
  pull_out_force_n: 30.0       # pulled along -tool z (out of the fingers) beyond this -> gripper detaches (paper z-p: ~28-32 N)
  max_force_n: 200.0           # any force beyond this -> fingers slip, gripper detaches
  max_torque_nm: 10.0          # any moment about the TCP beyond this -> gripper detaches
  twist_torque_nm: 10.0        # moment about the tool axis beyond this -> the fingers turn on the product;
                               # a product's surface.grip_twist_torque_nm replaces it (the shaver: 2.6,
                               # fitted to the paper's a-p/a-n; the screwdriver's twist ends by slip)
  torquescale: 1.0             # the grasp weld's rotational stiffness relative to its translation (MuJoCo
                               # weld torquescale); < 1 lets the product pitch in the fingers

attach:                        # removable component = weld component <-> object, broken when |F| > attach_strength_n
  solref: [0.004, 1.0]
  solimp: [0.99, 0.999, 0.001, 0.5, 2.0]

support:                       # SupportState thresholds (see README "Support state")
  liftoff_m: 0.002             # a hand whose pad top is more than this below the object's surface has lost contact
  slip_m: 0.002                # relative sliding pad <-> surface since the reference beyond this counts as slipped
  tilt_rad: 0.035              # object tilt (about horizontal axes) beyond this, with a hand lifted, is tipping

hand_defaults:                 # used by every model unless the model overrides the key
  damping_ratio: 0.7           # of each pad's axial / lateral / angular spring against its share of the object
  friction: 0.2                # pad <-> product Coulomb friction where the product gives none (the
                               # catalogue's mu_s); a product's surface.friction replaces it for every
                               # hand (built-ins: screwdriver 0.19, shaver 0.76, fitted to the paper's
                               # translations, Table tab:directional_limits; see their product.yaml)
  stroke_down_m: 0.015         # pad travel below its planned height (compression stroke)
  stroke_up_m: 0.010           # pad travel above its planned height (balloon stretch)
  lateral_travel_m: 0.015
  tilt_travel_rad: 0.5

models:                        # per catalogue model: pad masses; the datasheet values and the assumed
                               # compliance (stiffnesses) are the catalogue's (cell_description hands.yaml)
  SGB10: {pad_mass_kg: 0.02}
  SGB20: {pad_mass_kg: 0.03}
  SGB30: {pad_mass_kg: 0.05}
  SGB40: {pad_mass_kg: 0.07}
