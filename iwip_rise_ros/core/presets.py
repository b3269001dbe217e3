"""
Named readings of the paper's gain tables (paper-notes.md), and the controller kinds; no ROS.

``KINDS`` is the one registry of controller kinds ('rise', 'smc', 'adaptive_rise'): gains
class, controller class, the signals of its ``controller_state`` and its default preset;
every path (sim, batch, experiment, replay, the managed controller) looks a kind up there.
Each preset says what it assumes. Controller presets give a ``kind``, a gain set and the
control period they are meant for; Levant presets give L and (lambda0, lambda1, lambda2).
"""
from dataclasses import dataclass

from .controllers import (adaptive_rise_survival_problem, AdaptiveRiseController,
                          AdaptiveRiseGains, rise_survival_problem, RiseController, RiseGains,
                          SmcController, SmcGains)


@dataclass(frozen=True)
class ControllerKind:
    """A controller kind: gains and law classes, state signals, default preset, survival check."""

    name: str
    gains: type
    controller: type
    signals: tuple
    default_preset: str
    survival: object = None     # (gains, model, period) -> why the loop cannot survive, or None

    @property
    def node(self) -> str:
        """Return the node name of this kind: ``rise_controller``, ``smc_controller``."""
        return f'{self.name}_controller'


KINDS = {kind.name: kind for kind in (
    ControllerKind('rise', RiseGains, RiseController, ('e2', 'vf'), 'table2-theta0',
                   rise_survival_problem),
    ControllerKind('smc', SmcGains, SmcController, ('s', 'blend'), 'smc-paper-like'),
    ControllerKind('adaptive_rise', AdaptiveRiseGains, AdaptiveRiseController,
                   ('e2', 'vf', 'beta_hat', 'ks_hat'), 'adaptive-rise-nominal',
                   adaptive_rise_survival_problem))}


@dataclass(frozen=True)
class ControllerPreset:
    """A controller reading: kind, gains, the period it needs, what it assumes, its system."""

    kind: str
    gains: object
    period: float
    doc: str
    system: str = 'iwip'


@dataclass(frozen=True)
class LevantPreset:
    """A Levant differentiator reading: L, (lambda0, lambda1, lambda2), what it assumes."""

    lipschitz: float
    lambdas: tuple
    doc: str


CONTROLLER_PRESETS = {
    'table2-theta0': ControllerPreset('rise', RiseGains(
        alpha1=15.3, alpha2=1.5, beta=14.05, ks=125.0, torque_scale=0.0092,
        use_initial_e2=True, torque_limit=5.0), 1e-3,
        'Table 2 gains, tau = Theta0 u with Theta0 = 0.0092, with the -(ks+1) e2(0) term of '
        'eq. 47, 5 N m limit. Stable at 1 kHz with about 1 N m peak torque; slower than '
        'Table 3. The package default.'),
    'table2-tau-u': ControllerPreset('rise', RiseGains(
        alpha1=15.3, alpha2=1.5, beta=14.05, ks=125.0, torque_scale=1.0,
        use_initial_e2=False, torque_limit=1000.0), 2e-4,
        'Table 2 gains read as tau = u (N m), without the e2(0) term: reproduces Table 3 '
        'closely but asks for hundreds of N m and needs a period below 2 I0/(ks+1) = 0.7 ms; '
        'meant for 0.2 ms. The 1000 N m limit is effectively none.'),
    'table2-theta0-no-e2': ControllerPreset('rise', RiseGains(
        alpha1=15.3, alpha2=1.5, beta=14.05, ks=125.0, torque_scale=0.0092,
        use_initial_e2=False, torque_limit=5.0), 1e-3,
        'Table 2 gains, tau = Theta0 u, without the e2(0) term: the initial error acts '
        'proportionally, about 4 N m peak; close to Table 3 at 1 kHz.'),
    'table2-tau-u-e2': ControllerPreset('rise', RiseGains(
        alpha1=15.3, alpha2=1.5, beta=14.05, ks=125.0, torque_scale=1.0,
        use_initial_e2=True, torque_limit=1000.0), 2e-4,
        'Table 2 gains, tau = u with the e2(0) term of eq. 47, 0.2 ms period.'),
    'table5-theta0': ControllerPreset('rise', RiseGains(
        alpha1=7.3, alpha2=3.2, beta=14.05, ks=19.09, torque_scale=0.0092,
        use_initial_e2=True, torque_limit=5.0), 1e-3,
        'Table 5 (experiment) gains with tau = Theta0 u: known to fall over (paper-notes.md); '
        'kept to show it.'),
    'table5-tau-u': ControllerPreset('rise', RiseGains(
        alpha1=7.3, alpha2=3.2, beta=14.05, ks=19.09, torque_scale=1.0,
        use_initial_e2=True, torque_limit=2.0), 1e-3,
        'Table 5 gains with tau = u saturated at 2 N m: settles into a limit cycle rather '
        'than converging (paper-notes.md); the real command was scaled or saturated.'),
    'smc-paper-like': ControllerPreset('smc', SmcGains(
        surface_slope=2.0, switching_gain=1.2, boundary_layer=0.2,
        equivalent_control=True, torque_limit=5.0), 1e-3,
        'First-order SMC (law not in the paper): slow surface lambda = 2 1/s and K = 1.2 N m, '
        "as the paper's SMC numbers suggest, with the nominal equivalent control."),
    'smc-well-tuned': ControllerPreset('smc', SmcGains(
        surface_slope=29.3584, switching_gain=10.6743, boundary_layer=0.170353,
        equivalent_control=True, torque_limit=5.0), 1e-3,
        'The best tracking IAE on sim1-20 that `iwip tune --controller smc --scenarios sim1-20 '
        '--budget 300` found under the same 5 N m limit as the RISE: in effect a saturated PD '
        'with the nominal equivalent control. Chatters at the limit under sensor noise.'),
    'rise-tuned': ControllerPreset('rise', RiseGains(
        alpha1=19.6166, alpha2=0.0100107, beta=3.90756, ks=156.031, torque_scale=0.0470549,
        use_initial_e2=False, torque_limit=5.0), 1e-3,
        'RISE tuned by `iwip tune --controller rise --preset table2-theta0-no-e2 --scenarios '
        'sim1-0,sim1-20,sim1-50 --search-duration 6 --budget 300` (automatic gain tuning, the '
        "paper's future work), 5 N m limit."),
    'rise-robust': ControllerPreset('rise', RiseGains(
        alpha1=9.24928, alpha2=0.0590232, beta=52.2611, ks=1422.9, torque_scale=0.00134756,
        use_initial_e2=False, torque_limit=5.0), 1e-3,
        'RISE tuned against a distribution of plants by `iwip tune --robust --controller rise '
        '--preset rise-tuned --search-duration 5` (CMA-ES, 2000 gain sets on 100 plants; dI0, '
        'dm0 uniform in [-50 %, +100 %], theta0 in [-0.3, 0.3], scenario noisy, Levant): mean '
        '+ worst decile of the tracking IAE 0.313 -> 0.114 on 100 fresh plants, no fall.'),
    'smc-robust': ControllerPreset('smc', SmcGains(
        surface_slope=24.4051, switching_gain=5.89413, boundary_layer=8.30777,
        equivalent_control=True, torque_limit=5.0), 1e-3,
        'SMC tuned as rise-robust with the same budget, from smc-well-tuned: mean + worst '
        'decile of the tracking IAE 0.096 on 100 fresh plants (smc-well-tuned falls on 9 of '
        'them); the wide boundary layer makes it a saturated PD with equivalent control.'),
    'adaptive-rise-nominal': ControllerPreset(
        'adaptive_rise', AdaptiveRiseGains(), 1e-3,
        'Adaptive RISE (docs/adaptive-rise.md) on the table2-theta0 reading (tau = Theta0 u, '
        'e2(0) term, 5 N m limit, alpha1, alpha2 of Table 2): beta_hat from 1 in [0, 60], '
        'ks_hat from 60 in [60, 400], dead zone 0.5 rad/s, leakage 0.5 1/s. Not tuned.'),
    'adaptive-rise-robust': ControllerPreset('adaptive_rise', AdaptiveRiseGains(
        alpha1=3.47195, alpha2=95.2581, torque_scale=0.027316, beta_max=37.9296,
        beta_rate=8.79317, ks_max=60.1313, ks_rate=0.0100863, dead_zone=1.95446), 1e-3,
        'Adaptive RISE tuned as rise-robust was before issue 18 (`iwip tune --robust '
        '--controller adaptive_rise --preset adaptive-rise-nominal --plants 24 --budget 160 '
        '--search-duration 5`): mean + worst decile of the tracking IAE 0.573 -> 0.219 on 24 '
        'fresh plants, no fall. The search kept ks_hat at its floor (ks_max 60.13, ks_rate '
        '0.01): only beta_hat adapts.'),
    'tora-rise': ControllerPreset('rise', RiseGains(
        alpha1=20.0, alpha2=2.0, beta=0.5, ks=19.0, torque_scale=2e-3, use_initial_e2=True,
        torque_limit=0.1), 1e-3,
        "RISE on the TORA's rotor angle (route A, docs/class-one.md) with theta_d = "
        '-atan(4 z2), 0.1 N m limit: torque_scale (ks+1) = 0.04 N m s/rad, alpha1 20 1/s, '
        "about 5 x the cart's 11.3 rad/s. Chosen by hand on a small grid, not tuned.",
        'tora'),
    'acrobot-rise': ControllerPreset('rise', RiseGains(
        alpha1=5.0, alpha2=1.0, beta=0.5, ks=49.0, torque_scale=0.1, use_initial_e2=True,
        torque_limit=20.0), 1e-3,
        "RISE on the acrobot's elbow (route A) with q2d = K1 z1 + K2 z2, core poles at -3 "
        'rad/s, 20 N m limit; chosen by hand on a small grid, not tuned. Local and '
        'noise-fragile (docs/class-one.md, section 4.3).', 'acrobot'),
    'tora-smc': ControllerPreset('smc', SmcGains(
        surface_slope=20.0, switching_gain=0.02, boundary_layer=8.0, equivalent_control=True,
        torque_limit=0.1), 1e-3,
        "SMC on the TORA's rotor angle (route A) with the collocated equivalent control "
        'Theta (theta_d acceleration + lambda e1 rate) + Upsilon (eqs. 12-14), 0.1 N m limit; the '
        'best of a 36-point grid (lambda, K, phi), not tuned.', 'tora'),
    'tora-rise-robust': ControllerPreset('rise', RiseGains(
        alpha1=3.13141, alpha2=9.62314, beta=0.135608, ks=640.183, torque_scale=0.765925,
        use_initial_e2=True, torque_limit=0.1), 1e-3,
        '`iwip tune --robust --system tora --controller rise --budget 600 --plants 50` (k and '
        'm 0.7-1.4 x, q1(0) within 0.04 m, 10 s): mean + worst decile of the q1 IAE 0.384 -> '
        '0.071 on 50 fresh plants, no fall. A high gain at the 0.1 N m limit: (ks+1) '
        'torque_scale 491 N m s/rad, so the torque is saturated most of a swing.', 'tora'),
    'tora-smc-robust': ControllerPreset('smc', SmcGains(
        surface_slope=64.7812, switching_gain=0.24638, boundary_layer=6.35519,
        equivalent_control=True, torque_limit=0.1), 1e-3,
        '`iwip tune --robust --system tora --controller smc --budget 600 --plants 50`: 0.055 '
        '-> 0.049 on 50 fresh plants, no fall.', 'tora'),
    'acrobot-rise-robust': ControllerPreset('rise', RiseGains(
        alpha1=3.78838, alpha2=7.16137, beta=0.0226819, ks=164.921, torque_scale=0.0532196,
        use_initial_e2=True, torque_limit=20.0), 1e-3,
        '`iwip tune --robust --system acrobot --controller rise --budget 600 --plants 50` '
        '(lc2 within 5 %, m2 within 20 %, q1(0) within 0.04 rad, 10 s): falls on 1 of 50 fresh '
        'plants (acrobot-rise: 3), mean q1 IAE of the others 0.278 -> 0.126.', 'acrobot'),
    'acrobot-smc-robust': ControllerPreset('smc', SmcGains(
        surface_slope=10.2506, switching_gain=13.7759, boundary_layer=4.66779,
        equivalent_control=True, torque_limit=20.0), 1e-3,
        '`iwip tune --robust --system acrobot --controller smc --budget 600 --plants 50`: '
        '0.757 -> 0.304 on 50 fresh plants, no fall.', 'acrobot'),
    'acrobot-smc': ControllerPreset('smc', SmcGains(
        surface_slope=5.0, switching_gain=1.0, boundary_layer=2.0, equivalent_control=True,
        torque_limit=20.0), 1e-3,
        "SMC on the acrobot's elbow (route A) with the collocated equivalent control, 20 N m "
        'limit; the best of a 36-point grid, not tuned.', 'acrobot'),
}

LEVANT_PRESETS = {
    'standard': LevantPreset(
        1e4, (1.1, 1.5, 2.0),
        'Levant (2003) gains for n = 2 with L = 1e4 rad/s^3: bounds the closed-loop jerk of '
        'theta1 under the default RISE and converges fast enough from theta1_hat(0) = 0.16 '
        '(L = 1000 lets the pendulum fall from that initial estimate error).'),
    'low-noise': LevantPreset(
        1000.0, (1.1, 1.5, 2.0),
        'Standard gains with L = 1000: less noise in the estimate, but only for a correct '
        'initial estimate (smaller L loses the closed-loop transient).'),
    'standard-3': LevantPreset(
        1e4, (1.1, 1.5, 3.0), 'The other standard n = 2 set, lambda2 = 3, L = 1e4.'),
    'table5': LevantPreset(
        1.0, (110.0, 80.0, 50.0),
        'Table 5 lambdas with L = 1: the constants absorb L; they imply no single L.'),
}


def controller_preset(name: str) -> ControllerPreset:
    """Look up a controller preset; unknown names raise ValueError listing the known ones."""
    if name not in CONTROLLER_PRESETS:
        raise ValueError(f'unknown preset {name!r}; choose one of {sorted(CONTROLLER_PRESETS)}')
    return CONTROLLER_PRESETS[name]


def levant_preset(name: str) -> LevantPreset:
    """Look up a Levant preset; unknown names raise ValueError listing the known ones."""
    if name not in LEVANT_PRESETS:
        raise ValueError(f'unknown Levant preset {name!r}; choose one of {sorted(LEVANT_PRESETS)}')
    return LEVANT_PRESETS[name]
