# Scenario noisy (scenarios.py): Nominal plant with 1e-3 rad noise and a 4096 counts/rev
# encoder, 10 s: the default of iwip experiment.
plant:
  ros__parameters:
    theta0: 0.2
    uncertainty: 0.0
    uncertainty_I0: 0.0
    uncertainty_m0: 0.0
    actuation_delay: 0
    noise_std: 0.001
    encoder_cpr: 4096
    duration: 10.0
