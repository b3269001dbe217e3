"""
The paper's scenarios as plant settings (paper-notes.md, 'Scenarios'); no ROS.

Choices the paper leaves open are fields here with stated defaults: sensor noise
(1e-3 rad), encoder resolution (4096 counts/rev), sawtooth period (1 s), the added mass
(0.5 kg at 0.1 m) and the run lengths.
"""
from dataclasses import dataclass, field, replace

from .disturbances import AddedMass, BiasedSine, NoDisturbance, Sawtooth, Sum


@dataclass(frozen=True)
class Scenario:
    """Plant-side settings of one run."""

    theta0: float = 0.2
    uncertainty: float = 0.0          # on both I0 and m0 of the plant, as a fraction
    uncertainty_I0: float = 0.0       # added to uncertainty for I0 only
    uncertainty_m0: float = 0.0       # added to uncertainty for m0 only
    actuation_delay: int = 0          # whole control periods between command and torque
    disturbance: object = field(default_factory=NoDisturbance)
    added_mass: AddedMass = field(default_factory=AddedMass)
    noise_std: float = 0.0
    encoder_cpr: int = 0
    duration: float = 10.0
    theta1_hat0: float = None         # initial estimate of theta1 (Table 5: 0.16)
    doc: str = ''

    @property
    def plant_uncertainty(self) -> tuple:
        """(dI0, dm0) of the plant: ``uncertainty`` plus the per-parameter terms."""
        return (self.uncertainty + self.uncertainty_I0, self.uncertainty + self.uncertainty_m0)

    def with_overrides(self, **changes) -> 'Scenario':
        """Return a copy with some fields replaced (None values are ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


SIM2_DISTURBANCE = Sum((Sawtooth(0.3, 4.0, 3.0, 1.0), BiasedSine(0.15, 0.1, 15.0, 10.0, 13.0)))
EXP2_MASS = AddedMass(0.5, 0.1, ((10.5, 16.5), (21.0, 26.0)))

SCENARIOS = {
    'nominal': Scenario(doc='Nominal plant, no noise, 10 s.'),
    'noisy': Scenario(noise_std=1e-3, encoder_cpr=4096,
                      doc='Nominal plant with 1e-3 rad noise and a 4096 counts/rev encoder, '
                          '10 s: the default of iwip experiment.'),
    'sim1-0': Scenario(doc='Simulation scenario 1, +0 % on I0 and m0.'),
    'sim1-20': Scenario(uncertainty=0.2, doc='Simulation scenario 1, +20 % on I0 and m0.'),
    'sim1-50': Scenario(uncertainty=0.5, doc='Simulation scenario 1, +50 % on I0 and m0.'),
    'sim2': Scenario(disturbance=SIM2_DISTURBANCE, duration=15.0,
                     doc='Simulation scenario 2: 0.3 N m sawtooth (1 s period, assumed) on '
                         '[4, 7) s and 0.1 sin(15 t) + 0.15 N m on [10, 13) s.'),
    'exp1': Scenario(noise_std=1e-3, encoder_cpr=4096, theta1_hat0=0.16, duration=15.0,
                     doc='Experiment-analog scenario 1: nominal plant, 1e-3 rad noise, '
                         '4096 counts/rev encoder, theta1_hat(0) = 0.16.'),
    'exp2': Scenario(noise_std=1e-3, encoder_cpr=4096, theta1_hat0=0.16, duration=30.0,
                     added_mass=EXP2_MASS,
                     doc='Experiment-analog scenario 2: exp1 plus 0.5 kg at 0.1 m on the body '
                         'during [10.5, 16.5) s and [21, 26) s (mass and position assumed).'),
}


def scenario(name: str) -> Scenario:
    """Look up a scenario; unknown names raise ValueError listing the known ones."""
    if name not in SCENARIOS:
        raise ValueError(f'unknown scenario {name!r}; choose one of {sorted(SCENARIOS)}')
    return SCENARIOS[name]


def scenario_parameters(scen: Scenario) -> dict:
    """Plant node parameters reproducing a :class:`Scenario` (disturbances it knows)."""
    values = {'theta0': scen.theta0, 'uncertainty': scen.uncertainty,
              'uncertainty_I0': scen.uncertainty_I0, 'uncertainty_m0': scen.uncertainty_m0,
              'actuation_delay': scen.actuation_delay,
              'noise_std': scen.noise_std, 'encoder_cpr': scen.encoder_cpr,
              'duration': scen.duration}
    parts = scen.disturbance.parts if isinstance(scen.disturbance, Sum) \
        else (scen.disturbance,)
    for part in parts:
        if isinstance(part, Sawtooth):
            values.update(sawtooth_amplitude=part.amplitude, sawtooth_start=part.start,
                          sawtooth_duration=part.duration, sawtooth_period=part.period)
        elif isinstance(part, BiasedSine):
            values.update(sine_offset=part.offset, sine_amplitude=part.amplitude,
                          sine_omega=part.omega, sine_start=part.start, sine_end=part.end)
    mass = scen.added_mass
    if mass.mass > 0.0:
        values.update(added_mass=mass.mass, added_mass_arm=mass.arm,
                      added_mass_intervals=tuple(v for pair in mass.intervals for v in pair))
    return values
