# Scenario nominal (scenarios.py): Nominal plant, no noise, 10 s.
plant:
  ros__parameters:
    theta0: 0.2
    uncertainty: 0.0
    uncertainty_I0: 0.0
    uncertainty_m0: 0.0
    actuation_delay: 0
    noise_std: 0.0
    encoder_cpr: 0
    duration: 10.0
