# Controller preset smc-well-tuned (presets.py), for a 1 ms period (plant and controller
# rate 1000 Hz): The best tracking IAE on sim1-20 that `iwip tune --controller smc
# --scenarios sim1-20 --budget 300` found under the same 5 N m limit as the RISE: in
# effect a saturated PD with the nominal equivalent control. Chatters at the limit under
# sensor noise.
smc_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    surface_slope: 29.3584
    switching_gain: 10.6743
    boundary_layer: 0.170353
    equivalent_control: true
    torque_limit: 5.0
    blend_time: 0.02
