# Scenario exp1 (scenarios.py): Experiment-analog scenario 1: nominal plant, 1e-3 rad
# noise, 4096 counts/rev encoder, theta1_hat(0) = 0.16.
plant:
  ros__parameters:
    theta0: 0.2
    uncertainty: 0.0
    uncertainty_I0: 0.0
    uncertainty_m0: 0.0
    actuation_delay: 0
    noise_std: 0.001
    encoder_cpr: 4096
    duration: 15.0
