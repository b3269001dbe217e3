# Controller preset rise-robust (presets.py), for a 1 ms period (plant and controller rate
# 1000 Hz): RISE tuned against a distribution of plants by `iwip tune --robust
# --controller rise --preset rise-tuned --search-duration 5` (CMA-ES, 2000 gain sets on
# 100 plants; dI0, dm0 uniform in [-50 %, +100 %], theta0 in [-0.3, 0.3], scenario noisy,
# Levant): mean + worst decile of the tracking IAE 0.313 -> 0.114 on 100 fresh plants, no
# fall.
rise_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    alpha1: 9.24928
    alpha2: 0.0590232
    beta: 52.2611
    ks: 1422.9
    torque_scale: 0.00134756
    use_initial_e2: false
    torque_limit: 5.0
    anti_windup: false
