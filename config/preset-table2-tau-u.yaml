# Controller preset table2-tau-u (presets.py), for a 0.2 ms period (plant and controller
# rate 5000 Hz): Table 2 gains read as tau = u (N m), without the e2(0) term: reproduces
# Table 3 closely but asks for hundreds of N m and needs a period below 2 I0/(ks+1) = 0.7
# ms; meant for 0.2 ms. The 1000 N m limit is effectively none.
rise_controller:
  ros__parameters:
    max_torque: 2000.0
    max_wheel_speed: 2394640.0
    alpha1: 15.3
    alpha2: 1.5
    beta: 14.05
    ks: 125.0
    torque_scale: 1.0
    use_initial_e2: false
    torque_limit: 1000.0
    anti_windup: false
