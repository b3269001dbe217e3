# Defaults of the plant node: Table 1 plant, nominal scenario, realtime at 1 kHz. Load
# with --ros-args --params-file.
plant:
  ros__parameters:
    system: iwip
    i1: 0.031468
    i2: 0.0004176
    l: 0.06
    L: 0.044
    m: 3.228
    M: 0.86422
    g: 9.8
    theta0: 0.2
    theta1_dot0: 0.0
    uncertainty: 0.0
    uncertainty_I0: 0.0
    uncertainty_m0: 0.0
    actuation_delay: 0
    noise_std: 0.0
    encoder_cpr: 0
    seed: 0
    sawtooth_amplitude: 0.0
    sawtooth_start: 4.0
    sawtooth_duration: 3.0
    sawtooth_period: 1.0
    sine_offset: 0.0
    sine_amplitude: 0.0
    sine_omega: 15.0
    sine_start: 10.0
    sine_end: 13.0
    added_mass: 0.0
    added_mass_arm: 0.1
    added_mass_intervals:
    - 10.5
    - 16.5
    - 21.0
    - 26.0
    torque_limit: 5.0
    fall_limit: 1.0
    substeps: 4
    rate: 1000.0
    mode: realtime
    timing_report_period: 1.0
    defer_outputs: true
    duration: 0.0
    exit_when_done: false
    clock_decimation: 1
    pendulum_rate_sensor: false
    ground_truth_subscribers: 0
    lockstep_timeout: 1.0
    recorder_timeout: 10.0
    command_timeout: 0.05
    unactuated_joint: pendulum_joint
    actuated_joint: wheel_joint
    max_torque: 10.0
    realtime_priority: 0
    cpu: -1
