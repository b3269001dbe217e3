# Controller preset acrobot-smc (presets.py), for a 1 ms period (plant and controller rate
# 1000 Hz): SMC on the acrobot's elbow (route A) with the collocated equivalent control,
# 20 N m limit; the best of a 36-point grid, not tuned.
smc_controller:
  ros__parameters:
    system: acrobot
    surface_slope: 5.0
    switching_gain: 1.0
    boundary_layer: 2.0
    equivalent_control: true
    torque_limit: 20.0
    blend_time: 0.02
