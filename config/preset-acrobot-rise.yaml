# Controller preset acrobot-rise (presets.py), for a 1 ms period (plant and controller
# rate 1000 Hz): RISE on the acrobot's elbow (route A) with q2d = K1 z1 + K2 z2, core
# poles at -3 rad/s, 20 N m limit; chosen by hand on a small grid, not tuned. Local and
# noise-fragile (docs/class-one.md, section 4.3).
rise_controller:
  ros__parameters:
    system: acrobot
    alpha1: 5.0
    alpha2: 1.0
    beta: 0.5
    ks: 49.0
    torque_scale: 0.1
    use_initial_e2: true
    torque_limit: 20.0
    anti_windup: false
