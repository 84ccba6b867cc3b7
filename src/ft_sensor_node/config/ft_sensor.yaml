# Parameters of the ft_sensor node (ros2 run ft_sensor_node ft_sensor --ros-args --params-file ...).
# Defaults shown; the real cell sets port and simulate.
ft_sensor:
  ros__parameters:
    port: ""                     # DynPick device, e.g. /dev/ttyUSB0; empty + simulate: in-process emulator
    simulate: true               # use the emulator when port is empty
    rate_hz: 50.0                # polling rate with 'R', (0, 1000] Hz; the paper sampled at 50 Hz
    frame_id: ft_sensor          # header.frame_id (the DynPick under the fixture base)
    # sensitivities: [24.9, 24.6, 24.5, 1664.7, 1639.7, 1638.0]  # LSB/N x3, LSB/N·m x3; unset: read with 'p'
    continuous: false            # use the sensor's continuous output (S/E) instead of polling
    read_timeout_s: 0.05         # longest wait for one frame
    reconnect_period_s: 1.0      # wait between reconnect attempts
    max_sample_age_s: 0.1        # a sample older than this (honest stamp vs now) is never published
    max_force_rate_n_s: 5000.0   # plausibility: force jump limit (a break-away at 50 Hz stays below)
    max_torque_rate_nm_s: 500.0  # plausibility: torque jump limit
    continuous_rate_hz: 1000.0   # the sensor's output rate in continuous mode (burst stamps)
    qos_depth: 1000              # reliable keep-last depth of /ft_sensor/wrench
    qos_transient_local: true    # a late recorder still gets the last qos_depth samples
    diagnostics_period_s: 1.0
    tare_samples: 50             # samples averaged by /ft_sensor/tare (1 s at 50 Hz)
    tare_hardware: false         # send the hardware offset reset 'O' first
    tare_max_std_force_n: 0.5    # tare refused if the load moves more than this (1 std)
    tare_max_std_torque_nm: 0.05
    sim_wrench: [0.0, 0.0, -20.0, 0.0, 0.0, 0.0]   # simulated load: fixture preload, N and N·m
    sim_noise_force_n: 0.02
    sim_noise_torque_nm: 0.001
