# Controller preset tora-smc (presets.py), for a 1 ms period (plant and controller rate
# 1000 Hz): SMC on the TORA's rotor angle (route A) with the collocated equivalent control
# Theta (theta_d acceleration + lambda e1 rate) + Upsilon (eqs. 12-14), 0.1 N m limit; the
# best of a 36-point grid (lambda, K, phi), not tuned.
smc_controller:
  ros__parameters:
    system: tora
    surface_slope: 20.0
    switching_gain: 0.02
    boundary_layer: 8.0
    equivalent_control: true
    torque_limit: 0.1
    blend_time: 0.02
