# Controller preset table2-tau-u-e2 (presets.py), for a 0.2 ms period (plant and
# controller rate 5000 Hz): Table 2 gains, tau = u with the e2(0) term of eq. 47, 0.2 ms
# period.
rise_controller:
  ros__parameters:
    max_torque: 2000.0
    max_wheel_speed: 2394640.0
    alpha1: 15.3
    alpha2: 1.5
    beta: 14.05
    ks: 125.0
    torque_scale: 1.0
    use_initial_e2: true
    torque_limit: 1000.0
    anti_windup: false
