# fixture_planner_node: THE planner configuration.
#
# Every constant the paper ("Planning a Shared Modular Fixture Layout Across Robotic Disassembly
# Stages") leaves open lives here, once, in SI units (metres, kilograms, newtons, N*m, radians).
# Equation names refer to the paper's \label{eq:...}. A product folder may override any key of the
# sections below in its own `evaluator:` block (same nesting); `fixture-planner ... --config FILE`
# replaces this file. Sections not listed here (e.g. a later `search:` block) are kept as raw dicts.

surface:                        # stage surface model P_s -> R_s, G_s, E_s (Eqs. red_point_set, green_orange_point_sets)
  grid_pitch_m: 0.001           # P_s is the bottom (support) height map sampled on a regular XY grid with this pitch
  grid_pad_m: 0.004             # grid extends this far beyond the mesh's XY bounding box
  r_xy_m: 0.002                 # r_xy: planar neighbourhood radius of the risk test
  z_th_m: 0.002                 # z_th: height jump (m) within r_xy that makes a point "risk" (slope > 45 deg here)
  rho_radius_m: 0.005           # radius of the disk over which the local coverage ratio rho_a is measured
  rho_height_tol_m: 0.004       # a disk sample supports u_a when it exists in P_s and |z - z_a| <= this
  rho_cov: 0.95                 # rho_cov: G_s needs rho_a >= rho_cov, otherwise the point is boundary E_s
  d_map_m: 0.001                # d_map (paper: 1 mm): nearest-candidate mapping radius (Eq. stage_resolved_contact)
  cov_min: 0.90                 # paper: supported fraction of the suction perimeter for an active hand
  cov_perimeter_samples: 48     # samples on the suction perimeter (radius R_suc) for cov(.)
  cov_height_tol_m: 0.010       # perimeter sample is supported when in P_s and |z - z_center| <= this (balloon conformity depth)

geometry:                       # geometric feasibility (Eq. collision_constraint)
  d_gap_m: 0.005                # d_gap: design gap between the physical radii of two active hands
  min_active_hands: 2           # paper: configurations retaining two or three contacts are evaluated physically
  min_active_hands_stage0: 3    # the canonical (intact) stage needs all three hands in contact (three-hand fixture)
  d_edge_min_m: 0.0             # optional hard minimum boundary margin for active hands (0 = no hard check)

physics:                        # finite-contact stability and force-torque capacity (Eqs. external_wrench .. force_torque_capacity)
  g0_m_s2: 9.81                 # g_0
  gravity_direction: [0.0, 0.0, -1.0]   # unit gravity direction d_g in the object frame (z up)
  alpha_sf: 2.0                 # alpha_sf: suction-force safety factor; tensile demand must stay >= -F_suc / alpha_sf
  tip_margin_min_m: 0.004       # configured minimum tipping margin of the CoG inside the support region H
  cog_uncertainty_offsets_m:    # CoG-uncertainty cases (added to the nominal CoG); they enter r_stab only
    - [0.005, 0.0, 0.0]
    - [-0.005, 0.0, 0.0]
    - [0.0, 0.005, 0.0]
    - [0.0, -0.005, 0.0]
  det_tol_m2: 1.0e-9            # |det A| below this (3 active hands) counts as collinear: min-norm pseudo-inverse instead
  slip: false                   # true: slip is a capacity check of every load case, shear <= sum mu_s (f_i + F_suc/alpha_sf)
                                # (mu_s: hand catalogue, assumed); false: J is the paper's

quality:                        # stage quality (Eqs. stage_score_components, stage_quality)
  lambda_force: 0.30            # weight of the normalised force/torsion demand penalty I_force (max capacity utilisation)
  lambda_red: 0.50              # weight of the risk penalty P_red (mean fraction of the suction disks lying on R_s)
  lambda_margin: 0.30           # weight of the boundary-margin reward U_margin = mean clip(d_edge / d_norm, 0, 1)
  lambda_area: 0.30             # weight of the support-area reward U_area = clip(area(H) / (area_ref_fraction * A_s), 0, 1)
  area_ref_fraction: 0.30       # A_s = area of the convex hull of P_s's XY footprint at that stage
  eps_stab: 0.10                # epsilon_stab
  gamma_stab: 2.0               # gamma_stab
  eta_q: 2.0                    # eta_q
  d_norm_m: 0.020               # d_norm: margin-normalisation range (also the BO feature d_bar = d_edge,0 / d_norm)

objective:                      # multi-stage objective (Eqs. stage_feasibility_score .. jk_objective)
  beta: 3.0                     # beta: penalty strength of the soft feasibility exp(-beta v)
  gamma_q: 1.0                  # gamma_Q: gate exponent of Q_k = C_k^gamma_Q Q_rob
  violation_weights:            # paper: 1, 0.8, 0.8, 0.5
    geometry: 1.0               # binary geometry failure (mapping/coverage leaves < min_active_hands, or collision)
    stability: 0.8              # normalised shortfall of the tipping-stability ratio from its feasibility threshold
    operation: 0.8              # fraction of failed load cases (gravity-only + each operation) at the nominal CoG
    margin: 0.5                 # complement of the mean normalised boundary margin
  stability_norm_m: 0.020       # stability ratio = tipping margin / stability_norm_m; threshold = tip_margin_min_m / stability_norm_m
  default_weights: J4           # preset used when none is named
  presets:                      # (w_C, w_mean_C, w_worst_Q); w_Q = 1 - w_C, w_min_C = 1 - w_mean_C, w_mean_Q = 1 - w_worst_Q
    J1: [0.60, 0.70, 0.60]
    J2: [0.50, 0.70, 0.60]
    J3: [0.70, 0.70, 0.60]
    J4: [0.80, 0.70, 0.60]
    J5: [0.60, 0.50, 0.60]
    J6: [0.60, 0.60, 0.60]
    J7: [0.60, 0.80, 0.60]
    J8: [0.60, 0.70, 0.50]
    J9: [0.60, 0.70, 0.70]
    J10: [0.60, 0.70, 0.80]

search:                         # the search, fixture_planner_node.search
  method: evolve                # paper = DDPM initialisation + mixed-kernel BO (the paper's planner); evolve = batched CMA-ES over model combinations + grid polish (search.evolve)
  seeds: 500                    # |B_500|: unique best records handed to BO as its initial data (paper: 500)
  iterations: 1000              # BO iterations after the seeds, one all-stage evaluation each (paper: 1000)
  init: ddpm                    # default initialisation: ddpm, or random (structured-random, the paper's baseline)
  canonical_hand_order: true    # hands re-labelled by increasing (x, y): the modules differ only by model, so one physical layout has one representation (dedup, kernel)
  torch_threads: 1              # torch.set_num_threads for the DDPM (1 = deterministic and polite on the shared 2 cores)

  ddpm:                         # Eq. ddpm_training_loss and the refinement rounds R0..R5
    rounds: 6                   # refinement rounds R0..R5; each trains, generates, assigns models, evaluates
    random_samples: 2000        # structured-random coordinate sets (models assigned by physics) that train R0
    samples_per_round: 800      # coordinate sets generated per round
    train_top: 800              # rounds R1..: train on this many best unique records so far (by J)
    diffusion_steps: 100        # L: diffusion steps
    beta_start: 1.0e-4          # linear noise schedule beta_1 ..
    beta_end: 0.1               # .. beta_L (alpha_bar_L ~ 0.006; 0.2 generated markedly worse seeds under the same training budget, 0.05 leaves alpha_bar_L ~ 0.08)
    hidden: 128                 # width of the shared MLP
    layers: 3                   # hidden layers of the shared MLP (SiLU)
    time_embedding: 32          # sinusoidal timestep-embedding size
    lr: 2.0e-3                  # Adam learning rate
    batch_size: 256             # training mini-batch
    train_steps_first: 1200     # optimiser steps of round R0 (from scratch)
    train_steps_refine: 400     # optimiser steps of each later round (continues from the previous weights)
    lambda_j: 1.0               # lambda_J: weight of the J-head loss
    w_eps: [0.01, 0.99]         # w_eps(J) = a + b J (paper: 0.01 + 0.99 J)
    w_j: [0.2, 0.8]             # w_J(J) = a + b J (paper: 0.2 + 0.8 J)
    guidance_scale: 30.0        # score guidance: mean += scale * beta_l * grad_x J_hat(x_l, l) (normalised coordinates)
    guidance_rounds_from: 1     # first round whose denoising is guided (R0's J head has seen only random layouts)
    clip: 1.1                   # denoised coordinates are clamped to [-clip, clip] (normalised by the G_0 bounds)
    assign_max_combos: 64       # model assignment: at most this many of the 4^3 combinations that pass the stage-0 geometry are evaluated per coordinate set (all = 64)

  bo:                           # Eq. bo_candidate_selection and the candidate pool
    alpha_acq: 0.7              # alpha_acq: a = (1 - alpha) EI_Q0 + alpha EI_J
    ei_xi: 0.0                  # EI exploration offset xi (improvement over best + xi)
    gate_floor: 0.3             # g = gate_floor + (1 - gate_floor) f_proxy (paper: 0.3 + 0.7 f_proxy)
    explore_prob: 0.05          # probability of the exploration step instead of the argmax
    explore_top: 32             # exploration picks from the top-ranked subset of this size ..
    explore_top_prob: 0.5       # .. with this probability, else uniformly from the remaining pool
    pool_size: 2000             # unevaluated candidates K_t scored by one batched posterior
    pool_fresh_fraction: 0.2    # share of a rebuilt pool drawn fresh from the stage-0 domain (structured-random), the rest perturbs the archive's best
    pool_refill_every: 10       # every this many iterations new local candidates are added around the current best ..
    pool_refill: 200            # .. this many (the pool is then trimmed back to pool_size by lowest acquisition)
    parents_top: 16             # local candidates perturb one of the best records (all-stage-feasible first) ..
    perturb_sigma_m: [0.002, 0.005, 0.012]   # .. moving hands by a normal step of one of these sigmas [m] ..
    perturb_one_hand_prob: 0.5  # .. only one hand with this probability (else all three) ..
    model_change_prob: 0.2      # .. and changing one hand's model with this probability

  gp:                           # the two GPs (Q_0 and J) with the mixed kernel (Eqs. mixed_kernel, continuous_kernel, model_kernel)
    tau_m_m: 0.003              # tau_m of the model kernel (paper: 3 mm)
    refit_every: 100            # hyperparameters refitted by marginal likelihood every this many iterations (rank-1 Cholesky updates between)
    fit_max_points: 300         # marginal-likelihood fits use at most this many records (half the best by J, half random)
    length_p_bounds: [0.01, 3.0]     # L_p (normalised-coordinate units)
    length_d_bounds: [0.05, 20.0]    # L_d (d_bar units)
    signal_var_bounds: [0.01, 20.0]  # signal variance (standardised targets)
    noise_var_bounds: [1.0e-6, 1.0]  # noise variance (standardised targets)
    init: [0.2, 1.0, 1.0, 0.05]      # start of the fit: L_p, L_d, signal variance, noise variance
    max_fit_iterations: 80      # L-BFGS-B iterations per fit
    jitter: 1.0e-8              # added to the diagonal for numerical stability
    prior_mean: random_records  # constant GP prior mean: random_records = mean target of the structured-random records (DDPM R0 data, or the random seeds), fixed for the run; training_mean = mean of the GP's data at each refit (elite DDPM seeds then make every unexplored candidate look good)
    context_records: 300        # with DDPM init, this many other evaluated DDPM-phase records (random sample) join the GP data as context (not seeds, not in the statistics): the prior then reflects ordinary layouts, not only the elite seeds

  evolve:                       # method evolve: screening, parallel CMA-ES (cma) over hand-model combinations, grid polish; every phase evaluates in batches
    evaluations: 120000         # physics evaluations of a plan without a time budget (the same seed and number give the same layout)
    screen_fraction: 0.08       # share of the budget for structured-random screening (ranks the model combinations, starts the CMA-ES runs)
    screen_max_fraction: 0.25   # .. screening goes on up to this share while fewer than screen_min_feasible layouts are all-stage feasible
    screen_min_feasible: 4      # (a product whose random layouts are rarely feasible: the tee handle, 1 in 2,000, found none in 9,600 on seed 0)
    cycle_fraction: 0.06        # share of the budget for CMA-ES between two grid polishes (the runs go on from one cycle to the next)
    polish_fraction: 0.2        # a grid polish climbs for this share of the budget at most (the next one goes on from the layouts reached)
    expand_fraction: 0.35       # share kept for the final archive expansion: the grid neighbours of feasible layouts (the alternatives)
    expand_best: 4              # of each group of batch / 256 expanded layouts, this many are the best not yet expanded (a beam that climbs on), the others drawn at random (breadth: their neighbours are feasible twice as often)
    batch: 4096                 # layouts per evaluation batch in screening
    instances: 16               # CMA-ES runs advanced together (one model combination each), one batch per generation
    popsize: 48                 # CMA-ES population per run (48 rather than 24: half the `cma` ask/tell calls per evaluation, which cost about half the phase at 24)
    sigma0: 0.15                # initial CMA-ES step, in G_0-bounding-box units (x and y each scaled to [0, 1])
    stall_generations: 30       # a run without a better layout for this many generations restarts on the next combination
    polish_parents: 8           # grid polish climbs from this many best distinct all-stage-feasible layouts
    polish_radius_m: 0.004      # single-hand moves: every G_0 point within this radius of a hand, plus every model change
    polish_pair_radius_m: 0.0015    # two-hand moves: every pair of G_0 points within this radius (0 = none)

  statistics:                   # Table tab:jk_preset_results statistics (over the BO evaluations, seeds excluded)
    trim_fraction: 0.10         # trimmed means drop this fraction at each end (paper: 10 %)
    top_n: 100                  # J_top100: mean of the this-many highest J

  diagnosis:                    # report when no all-stage-feasible layout is found
    top_reports: 50             # detailed reports of this many best records are aggregated per stage and check

repair:                         # fixture-planner repair / action planner/repair (fixture_planner_node.repair): the smallest change that restores feasibility under measured mass properties
  min_stage_quality: 0.5        # a stage still to come whose Q_s (measured properties) is below this needs a repair as an infeasible one does; a repair must reach it too
  costs:                        # cost of each change; change sets are tried in increasing total cost, the best J among the cheapest that works
    height_per_hand: 1.0        # a hand's module lowered out of contact (height only: nothing moves on the worktable)
    move_per_hand: 2.0          # a hand moved to another x, y of G_0 (by hand or by the arm, on the magnetic worktable)
    model_per_hand: 5.0         # a hand's balloon replaced by another model (defaults: heights, one move, two moves, then models)
  max_cost: 12.0                # change sets costing more are not tried: that is a re-plan (fixture-planner plan)
  max_moved_hands: 2            # at most this many hands moved by one repair (3 would be a re-plan)
  retract_drop_m: 0.02          # a retracted hand's module target: this far below the stage-0 surface at its x, y
  weak_hands:                   # a hand that lost vacuum outside the directional tests ("weak_hands" of the measurements)
    suction_factor: 0.0         # its F_suc is scaled by this: 0 = it only pushes. Why 0: losing vacuum under an operation's load shows its
    torsion_factor: 0.0         # capacity is below that load, which the measurements do not carry; 0 is the one bound that evidence gives
                                # (the twin's weak-hand scenarios are 0.1; the former 0.5 called their hand holding and the pulls failed
                                # again, BENCHMARKS "Closed loop"). Wherever it stands, until its balloon is replaced (a model change)
  propagate: discrepancy        # stages after the last measured one: discrepancy = the measured excess mass and its first moment stay in the product (a part left in), a deficit scales the later masses; file = the file's values
  move_two_pitch_m: 0.008       # two-hand moves: pairs of G_0 points on this coarser lattice first ...
  refine_radius_m: 0.004        # ... then every G_0 point within this radius of the best coarse pairs' hands ...
  refine_top: 8                 # ... for this many best coarse pairs
  batch: 4096                   # candidates per evaluator pass (bounds memory)
  max_candidates: 150000        # candidates evaluated by one repair in all (bounds its time, about 6-20 k/s on one core as busy or not; a larger change set is sub-sampled to fit)
