# Defaults of the levant_differentiator node: Levant preset 'standard', implicit scheme,
# sim time from the plant.
levant_differentiator:
  ros__parameters:
    use_sim_time: true
    system: iwip
    method: levant
    lipschitz: 10000.0
    lambda0: 1.1
    lambda1: 1.5
    lambda2: 2.0
    pendulum_velocity: estimate
    use_initial_estimate: false
    initial_estimate: 0.16
    rate: 1000.0
    unactuated_joint: pendulum_joint
    actuated_joint: wheel_joint
    max_angle: 1.5707963267948966
    max_velocity: 100.7
    max_wheel_speed: 11970.0
    max_torque: 10.0
    future_tolerance: 1.0
    max_stamp_jump: 50
    realtime_priority: 0
    cpu: -1
