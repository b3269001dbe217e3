# Controller preset table5-theta0 (presets.py), for a 1 ms period (plant and controller
# rate 1000 Hz): Table 5 (experiment) gains with tau = Theta0 u: known to fall over
# (paper-notes.md); kept to show it.
rise_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    alpha1: 7.3
    alpha2: 3.2
    beta: 14.05
    ks: 19.09
    torque_scale: 0.0092
    use_initial_e2: true
    torque_limit: 5.0
    anti_windup: false
