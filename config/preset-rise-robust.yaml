# Controller preset rise-robust (presets.py), for a 1 ms period (plant and controller rate
# 1000 Hz): RISE tuned against a distribution of plants by `iwip tune --robust
# --controller rise --preset rise-tuned --plants 24 --budget 160 --search-duration 5`
# (CMA-ES; dI0, dm0 uniform in [-50 %, +100 %], theta0 in [-0.3, 0.3], scenario noisy,
# Levant): mean + worst decile of the tracking IAE 0.315 -> 0.168 on 24 fresh plants, no
# fall.
rise_controller:
  ros__parameters:
    alpha1: 7.54609
    alpha2: 1.11075
    beta: 0.220692
    ks: 116.394
    torque_scale: 0.0179892
    use_initial_e2: false
    torque_limit: 5.0
    anti_windup: false
    max_torque: 10.0
    max_wheel_speed: 11970.0
