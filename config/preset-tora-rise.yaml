# Controller preset tora-rise (presets.py), for a 1 ms period (plant and controller rate
# 1000 Hz): RISE on the TORA's rotor angle (route A, docs/class-one.md) with theta_d =
# -atan(4 z2), 0.1 N m limit: torque_scale (ks+1) = 0.04 N m s/rad, alpha1 20 1/s, about 5
# x the cart's 11.3 rad/s. Chosen by hand on a small grid, not tuned.
rise_controller:
  ros__parameters:
    system: tora
    alpha1: 20.0
    alpha2: 2.0
    beta: 0.5
    ks: 19.0
    torque_scale: 0.002
    use_initial_e2: true
    torque_limit: 0.1
    anti_windup: false
