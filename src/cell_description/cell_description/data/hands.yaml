# cell_description: the balloon-hand catalogue, the one place the SGB models are written down.
#
# Convum SGB balloon hands, paper Table tab:sgb_models (millimetres converted to metres):
#   r_suc_m   suction coverage radius (the sealing circle on the product) [m]
#   r_phy_m   physical collision radius (the hand's own footprint; >= r_suc_m) [m]
#   f_suc_n   maximum suction (tensile) force [N]
#   t_suc_nm  torsional resistance limit about the hand axis [N*m]
#   mu_s      OPTIONAL, ASSUMED (not in the datasheet nor the paper): pad <-> product Coulomb
#             friction. A hand slips when its shear exceeds mu_s (f_i + F_suc/alpha_sf) (planner,
#             physics.slip and the directional limits) or mu_s (F_n + F_suc) (twin seal). Source: the
#             twin's pad friction, cell_twin/data/twin.yaml hand_defaults.friction (0.2); rubber on
#             ABS is typically 0.3-0.8, the vacuum pad's skirt carries most of the normal load on a
#             small area. Absent -> 0.2 (hands.DEFAULT_FRICTION). A product's `surface.friction`
#             (product.yaml) replaces it on that product: friction belongs to the pair, and the
#             built-in products carry values fitted to the paper's Table tab:directional_limits.
#   axial_stiffness_n_per_m, lateral_stiffness_n_per_m, bending_stiffness_nm_per_rad,
#   torsional_stiffness_nm_per_rad
#             OPTIONAL, ASSUMED (not in the datasheet nor the paper): the compliance of balloon +
#             height module. Source: chosen for the twin (a balloon is soft laterally, ~0.6 of its
#             axial stiffness; bending and torsion scale with the disc); the twin's pad joints use
#             them, and the planner's directional limits use them to find the wrench that a
#             rotation about the TCP puts on the hands (physics/directional_limits.py).
# Products refer to these by name (a product.yaml without `models:` uses all of them, in this
# order); the planner's model indices follow this order. The twin adds its pad masses per model in
# cell_twin/data/twin.yaml. Read with cell_description.hands.
models:
  - {name: SGB10, r_suc_m: 0.005, r_phy_m: 0.015, f_suc_n: 7.5, t_suc_nm: 0.06, mu_s: 0.2,
     axial_stiffness_n_per_m: 3000.0, lateral_stiffness_n_per_m: 1800.0,
     bending_stiffness_nm_per_rad: 0.5, torsional_stiffness_nm_per_rad: 0.35}
  - {name: SGB20, r_suc_m: 0.01, r_phy_m: 0.0215, f_suc_n: 23.0, t_suc_nm: 0.11, mu_s: 0.2,
     axial_stiffness_n_per_m: 5000.0, lateral_stiffness_n_per_m: 3000.0,
     bending_stiffness_nm_per_rad: 1.0, torsional_stiffness_nm_per_rad: 0.65}
  - {name: SGB30, r_suc_m: 0.015, r_phy_m: 0.033, f_suc_n: 57.0, t_suc_nm: 0.17, mu_s: 0.2,
     axial_stiffness_n_per_m: 8000.0, lateral_stiffness_n_per_m: 5000.0,
     bending_stiffness_nm_per_rad: 2.0, torsional_stiffness_nm_per_rad: 1.0}
  - {name: SGB40, r_suc_m: 0.02, r_phy_m: 0.0375, f_suc_n: 85.0, t_suc_nm: 0.23, mu_s: 0.2,
     axial_stiffness_n_per_m: 10000.0, lateral_stiffness_n_per_m: 6000.0,
     bending_stiffness_nm_per_rad: 3.0, torsional_stiffness_nm_per_rad: 1.35}
