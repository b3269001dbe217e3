# Controller preset adaptive-rise-robust (presets.py), for a 1 ms period (plant and
# controller rate 1000 Hz): Adaptive RISE tuned as rise-robust was before issue 18 (`iwip
# tune --robust --controller adaptive_rise --preset adaptive-rise-nominal --plants 24
# --budget 160 --search-duration 5`): mean + worst decile of the tracking IAE 0.573 ->
# 0.219 on 24 fresh plants, no fall. The search kept ks_hat at its floor (ks_max 60.13,
# ks_rate 0.01): only beta_hat adapts.
adaptive_rise_controller:
  ros__parameters:
    max_torque: 10.0
    max_wheel_speed: 11970.0
    alpha1: 3.47195
    alpha2: 95.2581
    beta: 1.0
    ks: 60.0
    torque_scale: 0.027316
    use_initial_e2: true
    torque_limit: 5.0
    anti_windup: false
    beta_min: 0.0
    beta_max: 37.9296
    beta_rate: 8.79317
    beta_leakage: 0.5
    ks_min: 60.0
    ks_max: 60.1313
    ks_rate: 0.0100863
    ks_leakage: 0.5
    dead_zone: 1.95446
