# Controller preset table2-theta0-no-e2 (presets.py), for a 1 ms period (plant and
# controller rate 1000 Hz): Table 2 gains, tau = Theta0 u, without the e2(0) term: the
# initial error acts proportionally, about 4 N m peak; close to Table 3 at 1 kHz.
rise_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    alpha1: 15.3
    alpha2: 1.5
    beta: 14.05
    ks: 125.0
    torque_scale: 0.0092
    use_initial_e2: false
    torque_limit: 5.0
    anti_windup: false
