# Controller preset smc-robust (presets.py), for a 1 ms period (plant and controller rate
# 1000 Hz): SMC tuned as rise-robust with the same budget, from smc-well-tuned: mean +
# worst decile of the tracking IAE 0.096 on 100 fresh plants (smc-well-tuned falls on 9 of
# them); the wide boundary layer makes it a saturated PD with equivalent control.
smc_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    surface_slope: 24.4051
    switching_gain: 5.89413
    boundary_layer: 8.30777
    equivalent_control: true
    torque_limit: 5.0
    blend_time: 0.02
