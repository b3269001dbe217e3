# Controller preset acrobot-smc-robust (presets.py), for a 1 ms period (plant and
# controller rate 1000 Hz): `iwip tune --robust --system acrobot --controller smc --budget
# 600 --plants 50`: 0.757 -> 0.304 on 50 fresh plants, no fall.
smc_controller:
  ros__parameters:
    system: acrobot
    surface_slope: 10.2506
    switching_gain: 13.7759
    boundary_layer: 4.66779
    equivalent_control: true
    torque_limit: 20.0
    blend_time: 0.02
