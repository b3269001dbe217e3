# Controller preset table2-theta0 (presets.py), for a 1 ms period (plant and controller
# rate 1000 Hz): Table 2 gains, tau = Theta0 u with Theta0 = 0.0092, with the -(ks+1)
# e2(0) term of eq. 47, 5 N m limit. Stable at 1 kHz with about 1 N m peak torque; slower
# than Table 3. The package default.
rise_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    alpha1: 15.3
    alpha2: 1.5
    beta: 14.05
    ks: 125.0
    torque_scale: 0.0092
    use_initial_e2: true
    torque_limit: 5.0
    anti_windup: false
