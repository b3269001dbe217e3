# Controller preset smc-paper-like (presets.py), for a 1 ms period (plant and controller
# rate 1000 Hz): First-order SMC (law not in the paper): slow surface lambda = 2 1/s and K
# = 1.2 N m, as the paper's SMC numbers suggest, with the nominal equivalent control.
smc_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    surface_slope: 2.0
    switching_gain: 1.2
    boundary_layer: 0.2
    equivalent_control: true
    torque_limit: 5.0
    blend_time: 0.02
