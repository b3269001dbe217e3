# Controller preset tora-smc-robust (presets.py), for a 1 ms period (plant and controller
# rate 1000 Hz): `iwip tune --robust --system tora --controller smc --budget 600 --plants
# 50`: 0.055 -> 0.049 on 50 fresh plants, no fall.
smc_controller:
  ros__parameters:
    system: tora
    surface_slope: 64.7812
    switching_gain: 0.24638
    boundary_layer: 6.35519
    equivalent_control: true
    torque_limit: 0.1
    blend_time: 0.02
