# Controller preset adaptive-rise-nominal (presets.py), for a 1 ms period (plant and
# controller rate 1000 Hz): Adaptive RISE (docs/adaptive-rise.md) on the table2-theta0
# reading (tau = Theta0 u, e2(0) term, 5 N m limit, alpha1, alpha2 of Table 2): beta_hat
# from 1 in [0, 60], ks_hat from 60 in [60, 400], dead zone 0.5 rad/s, leakage 0.5 1/s.
# Not tuned.
adaptive_rise_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    alpha1: 15.3
    alpha2: 1.5
    beta: 1.0
    ks: 60.0
    torque_scale: 0.0092
    use_initial_e2: true
    torque_limit: 5.0
    anti_windup: false
    beta_min: 0.0
    beta_max: 60.0
    beta_rate: 20.0
    beta_leakage: 0.5
    ks_min: 60.0
    ks_max: 400.0
    ks_rate: 100.0
    ks_leakage: 0.5
    dead_zone: 0.5
