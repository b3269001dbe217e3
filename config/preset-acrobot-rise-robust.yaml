# Controller preset acrobot-rise-robust (presets.py), for a 1 ms period (plant and
# controller rate 1000 Hz): `iwip tune --robust --system acrobot --controller rise
# --budget 600 --plants 50` (lc2 within 5 %, m2 within 20 %, q1(0) within 0.04 rad, 10 s):
# falls on 1 of 50 fresh plants (acrobot-rise: 3), mean q1 IAE of the others 0.278 ->
# 0.126.
rise_controller:
  ros__parameters:
    system: acrobot
    alpha1: 3.78838
    alpha2: 7.16137
    beta: 0.0226819
    ks: 164.921
    torque_scale: 0.0532196
    use_initial_e2: true
    torque_limit: 20.0
    anti_windup: false
