# Defaults of the smc_controller node (preset smc-paper-like), sim time from the plant.
smc_controller:
  ros__parameters:
    use_sim_time: true
    surface_slope: 2.0
    switching_gain: 1.2
    boundary_layer: 0.2
    equivalent_control: true
    torque_limit: 5.0
    blend_time: 0.02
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
