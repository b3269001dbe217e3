# Scenario sim2 (scenarios.py): Simulation scenario 2: 0.3 N m sawtooth (1 s period,
# assumed) on [4, 7) s and 0.1 sin(15 t) + 0.15 N m on [10, 13) s.
plant:
  ros__parameters:
    theta0: 0.2
    uncertainty: 0.0
    uncertainty_I0: 0.0
    uncertainty_m0: 0.0
    actuation_delay: 0
    noise_std: 0.0
    encoder_cpr: 0
    duration: 15.0
    sawtooth_amplitude: 0.3
    sawtooth_start: 4.0
    sawtooth_duration: 3.0
    sawtooth_period: 1.0
    sine_offset: 0.15
    sine_amplitude: 0.1
    sine_omega: 15.0
    sine_start: 10.0
    sine_end: 13.0
