# fixture-planner plan-batch catalogue: the screwdriver's robustness sweep and the shaver.
#   tools/isolated fixture-planner plan-batch src/fixture_planner_node/examples/robustness_sweep.yaml --out sweep/
# Format: src/fixture_planner_node/README.md, "plan-batch". Product paths are relative to this file.
format_version: 1
defaults:
  seed: 0
  time_budget_s: 60          # each plan stops here and keeps its best layout so far [s]
entries:
  - product: screwdriver
    scenarios:
      - name: nominal
      - name: heavy_early    # stages 0-2 20 % heavier, the last as written (one value per stage)
        mass_scale: [1.2, 1.2, 1.2, 1.0]
    sweep:                   # 2 x 2 more: every mass scale with every CoG offset [m]
      mass_scale: [0.9, 1.1]
      cog_offset_m: [[0.005, 0.0, 0.0], [0.0, 0.004, 0.0]]
  - product: shaver
    name: shaver_random_init
    init: random
