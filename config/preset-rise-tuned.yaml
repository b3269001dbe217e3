# Controller preset rise-tuned (presets.py), for a 1 ms period (plant and controller rate
# 1000 Hz): RISE tuned by `iwip tune --controller rise --preset table2-theta0-no-e2
# --scenarios sim1-0,sim1-20,sim1-50 --search-duration 6 --budget 300` (automatic gain
# tuning, the paper's future work), 5 N m limit.
rise_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    alpha1: 19.6166
    alpha2: 0.0100107
    beta: 3.90756
    ks: 156.031
    torque_scale: 0.0470549
    use_initial_e2: false
    torque_limit: 5.0
    anti_windup: false
