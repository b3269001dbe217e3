# Controller preset tora-rise-robust (presets.py), for a 1 ms period (plant and controller
# rate 1000 Hz): `iwip tune --robust --system tora --controller rise --budget 600 --plants
# 50` (k and m 0.7-1.4 x, q1(0) within 0.04 m, 10 s): mean + worst decile of the q1 IAE
# 0.384 -> 0.071 on 50 fresh plants, no fall. A high gain at the 0.1 N m limit: (ks+1)
# torque_scale 491 N m s/rad, so the torque is saturated most of a swing.
rise_controller:
  ros__parameters:
    system: tora
    alpha1: 3.13141
    alpha2: 9.62314
    beta: 0.135608
    ks: 640.183
    torque_scale: 0.765925
    use_initial_e2: true
    torque_limit: 0.1
    anti_windup: false
