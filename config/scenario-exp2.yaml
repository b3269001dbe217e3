# Scenario exp2 (scenarios.py): Experiment-analog scenario 2: exp1 plus 0.5 kg at 0.1 m on
# the body during [10.5, 16.5) s and [21, 26) s (mass and position assumed).
plant:
  ros__parameters:
    theta0: 0.2
    uncertainty: 0.0
    uncertainty_I0: 0.0
    uncertainty_m0: 0.0
    actuation_delay: 0
    noise_std: 0.001
    encoder_cpr: 4096
    duration: 30.0
    added_mass: 0.5
    added_mass_arm: 0.1
    added_mass_intervals:
    - 10.5
    - 16.5
    - 21.0
    - 26.0
