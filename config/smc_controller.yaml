# Defaults of the smc_controller node (preset smc-paper-like), sim time from the plant.
smc_controller:
  ros__parameters:
    use_sim_time: true
    system: iwip
    surface_slope: 2.0
    switching_gain: 1.2
    boundary_layer: 0.2
    equivalent_control: true
    torque_limit: 5.0
    blend_time: 0.02
    model_I0: 0.044761929920000006
    model_m0: 0.23170568000000002
    model_i2: 0.0004176
    model_g: 9.8
    rate: 1000.0
    input_timeout: 0.05
    unactuated_joint: pendulum_joint
    actuated_joint: wheel_joint
    max_angle: 1.5707963267948966
    max_velocity: 100.7
    max_wheel_speed: 11970.0
    max_torque: 10.0
    future_tolerance: 1.0
    max_stamp_jump: 50
    estimate_timeout: 0.03
    handback_time: 0.2
    handback_tolerance: 0.01
    realtime_priority: 0
    cpu: -1
    effort_output: float64
    autostart: true
    failover: false
    failover_timeout: 0.02
    handover_at: 0.0
