# Controller preset table5-tau-u (presets.py), for a 1 ms period (plant and controller
# rate 1000 Hz): Table 5 gains with tau = u saturated at 2 N m: settles into a limit cycle
# rather than converging (paper-notes.md); the real command was scaled or saturated.
rise_controller:
  ros__parameters:
    max_torque: 4.0
    max_wheel_speed: 4790.0
    alpha1: 7.3
    alpha2: 3.2
    beta: 14.05
    ks: 19.09
    torque_scale: 1.0
    use_initial_e2: true
    torque_limit: 2.0
    anti_windup: false
