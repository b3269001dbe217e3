# Defaults of the rise_controller node (preset table2-theta0), sim time from the plant.
rise_controller:
  ros__parameters:
    use_sim_time: true
    alpha1: 15.3
    alpha2: 1.5
    beta: 14.05
    ks: 125.0
    torque_scale: 0.0092
    use_initial_e2: true
    torque_limit: 5.0
    anti_windup: false
    model_I0: 0.044761929920000006
    model_m0: 0.23170568000000002
    model_i2: 0.0004176
    model_g: 9.8
    rate: 1000.0
    input_timeout: 0.05
    autostart: true
    failover: false
    failover_timeout: 0.003
    handover_at: 0.0
