# Parameters of the recorder node (ros2 run cell_recorder recorder --ros-args --params-file ...).
recorder:
  ros__parameters:
    topics:                      # relative names resolve in the node's namespace
      - ft_sensor/wrench
      - cell/trial
      - cell/stage
      - cell/stage_status        # the sequencer's progress per stage (latched)
      - fixture/layout
      - fixture/state
      - fixture/fault
      - joint_states
      - /diagnostics
      - cell/payload_estimate     # the sequencer's weighing of each stage (latched)
      - cell/ft_baseline         # the empty fixture's wrench it weighs against (latched)
    output_dir: bags             # relative to the working directory (the repo root: bags/)
    bag_name: ""                 # empty: cell_<YYYYmmdd_HHMMSS>
    flush_period_s: 0.5          # a kill -9 loses at most this much (must be <= 1 s)
    chunk_size_kib: 256
    compression: none            # none | zstd | lz4
    qos_depth: 0                 # 0: keep all (no reader-side drops); > 0: keep-last depth
    discovery_period_s: 0.5
