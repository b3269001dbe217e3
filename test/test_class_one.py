"""
The class-I systems (core.systems, core.equations eqs. 2, 7, 12-14) against independent work.

The TORA's and the acrobot's equations of motion are derived here with sympy from their
geometry (positions of the masses, not the inertia matrix of the code); energy is kept by
the unforced RK4 plant; the normal-form map (eq. 7) round-trips and its gamma is the
integral of m12 / m11; eqs. 8-9 hold along the model; the IWIP's class-I description
reproduces eq. 28 and today's closed-loop trajectories.
"""
import json
import math
import subprocess
import sys

from iwip_rise_ros.core import equations, simulation
from iwip_rise_ros.core.controllers import RouteA
from iwip_rise_ros.core.model import NOMINAL
from iwip_rise_ros.core.plant import Plant, plant_from_parameters
from iwip_rise_ros.core.run_description import build_controller, class_one_loop
from iwip_rise_ros.core.systems import loop_parameters, node_table, SYSTEMS, unforced_run
from lagrange import accelerations
import numpy as np
import pytest
from scipy.integrate import quad
import sympy as sp

q1, q2, w1, w2, tau, d = sp.symbols('q1 q2 w1 w2 tau d', real=True)


ADDED = sp.symbols('added arm', nonnegative=True)
"""A point mass ``added`` on the unactuated body, at ``arm`` along the acrobot's link 1."""


def _tora_lagrangian(added_mass=False):
    """Cart (M) at x = q1 on a spring k; proof mass m at (x + e sin q2, e cos q2); rotor I."""
    cart_mass, m, e, inertia, k = sp.symbols('M m e I k', positive=True)
    t = sp.Symbol('t')
    x, theta = sp.Function('x')(t), sp.Function('theta')(t)
    px, py = x + e * sp.sin(theta), e * sp.cos(theta)
    kinetic = (cart_mass * sp.diff(x, t) ** 2 + m * (sp.diff(px, t) ** 2 + sp.diff(py, t) ** 2)
               + inertia * sp.diff(theta, t) ** 2) / 2
    potential = k * x ** 2 / 2
    symbols = (cart_mass, m, e, inertia, k)
    if added_mass:
        kinetic += ADDED[0] * sp.diff(x, t) ** 2 / 2       # on the cart
        symbols += ADDED
    return _in_symbols(kinetic, potential, x, theta, t), symbols


def _acrobot_lagrangian(added_mass=False):
    """Two links; q1 from the upward vertical, q2 the elbow; centres at lc1, l1 + lc2."""
    m1, m2, l1, lc1, lc2, i1, i2, g = sp.symbols('m1 m2 l1 lc1 lc2 I1 I2 g', positive=True)
    t = sp.Symbol('t')
    a, b = sp.Function('a')(t), sp.Function('b')(t)
    c1 = (-lc1 * sp.sin(a), lc1 * sp.cos(a))
    c2 = (-l1 * sp.sin(a) - lc2 * sp.sin(a + b), l1 * sp.cos(a) + lc2 * sp.cos(a + b))
    speed2 = [sum(sp.diff(u, t) ** 2 for u in c) for c in (c1, c2)]
    kinetic = (m1 * speed2[0] + i1 * sp.diff(a, t) ** 2 + m2 * speed2[1]
               + i2 * (sp.diff(a, t) + sp.diff(b, t)) ** 2) / 2
    potential = g * (m1 * c1[1] + m2 * c2[1])
    symbols = (m1, m2, l1, lc1, lc2, i1, i2, g)
    if added_mass:                          # at (-arm sin q1, arm cos q1) on link 1
        kinetic += ADDED[0] * ADDED[1] ** 2 * sp.diff(a, t) ** 2 / 2
        potential += g * ADDED[0] * ADDED[1] * sp.cos(a)
        symbols += ADDED
    return _in_symbols(kinetic, potential, a, b, t), symbols


def _iwip_lagrangian():
    """Eq. 27: T = I0 q1'^2 / 2 + i2 (q1' + q2')^2 / 2, V = m0 g cos q1."""
    i0, m0, i2, g = sp.symbols('I0 m0 i2 g', positive=True)
    kinetic = i0 * w1 ** 2 / 2 + i2 * (w1 + w2) ** 2 / 2
    return (kinetic, m0 * g * sp.cos(q1)), (i0, m0, i2, g)


def _in_symbols(kinetic, potential, f1, f2, t):
    """Replace the time functions and their rates by q1, q2, w1, w2."""
    rates = {sp.diff(f1, t): w1, sp.diff(f2, t): w2}
    names = {f1: q1, f2: q2}
    return tuple(sp.expand(expr.subs(rates).subs(names)) for expr in (kinetic, potential))


def _derived(lagrangian):
    """(q1'', q2'', T + V) of the Euler-Lagrange equations with forces (d, tau), lambdified."""
    (kinetic, potential), symbols = lagrangian
    acc1, acc2 = accelerations(kinetic - potential, (q1, q2), (w1, w2), (d, tau))
    return sp.lambdify((q1, w1, q2, w2, tau, d, *symbols), (acc1, acc2, kinetic + potential),
                       'math')


LAGRANGIANS = {'iwip': _iwip_lagrangian, 'tora': _tora_lagrangian,
               'acrobot': _acrobot_lagrangian}
SCALES = {'iwip': (1.0, 3.0, 10.0, 100.0), 'tora': (0.05, 0.5, 3.0, 20.0),
          'acrobot': (1.5, 3.0, 3.0, 5.0)}
"""Spread of the random states (q1, q1', q2, q2') of each system."""


def _cases(name, n=100, seed=3):
    """Random states, torques, disturbances and parameter sets (+-50 % around nominal)."""
    rng = np.random.default_rng(seed)
    plant = SYSTEMS[name]
    for _ in range(n):
        x = tuple(float(v) for v in rng.uniform(-1.0, 1.0, 4) * SCALES[name])
        values = {spec.name: spec.default * rng.uniform(0.5, 1.5) for spec in plant.physical}
        yield x, float(rng.normal()), float(rng.normal()), values


def _close(code, derived, rel=1e-12):
    return abs(code - derived) <= rel * max(1.0, abs(derived))


@pytest.mark.parametrize('name', list(SYSTEMS))
def test_equations_of_motion_are_those_of_the_lagrangian(name):
    """equations.system_derivatives and energy = Euler-Lagrange of the geometry's T - V."""
    lagrangian = LAGRANGIANS[name]()
    derived, count = _derived(lagrangian), len(lagrangian[1])
    plant = SYSTEMS[name]
    for x, u, dist, values in _cases(name):
        params = plant.params(values)
        a1, a2, total = derived(*x, u, dist, *params[:count])
        code = plant.derivatives(x, u, dist, params)
        assert code[0] == x[1] and code[2] == x[3]
        assert _close(code[1], a1, 1e-10) and _close(code[3], a2, 1e-10), (x, values)
        assert _close(plant.energy(x, params), total), (x, values)
        theta, upsilon = plant.collocated_terms(x, dist, params)
        assert theta > 0.0 and _close(theta * a2 + upsilon, u, 1e-9)   # eqs. 12-14


@pytest.mark.parametrize('name', ['tora', 'acrobot'])
def test_the_added_mass_is_a_point_mass_of_the_lagrangian(name):
    """
    equations.class_one_with_added_mass is eq. 2 with a point mass on the unactuated body.

    The TORA's on its cart, the acrobot's on link 1 at the arm: derived with the point mass
    added to the geometry's T - V, against the code's equations on the changed params.
    """
    lagrangian = LAGRANGIANS[name](added_mass=True)
    derived = _derived(lagrangian)
    plant = SYSTEMS[name]
    rng = np.random.default_rng(5)
    for x, u, dist, values in _cases(name, n=40):
        mass, arm = float(rng.uniform(0.05, 2.0)), float(rng.uniform(0.0, 1.5))
        rows = plant.params(values)
        params = equations.class_one_with_added_mass(plant.code, rows, mass, arm)
        a1, a2, total = derived(*x, u, dist, *rows[:len(lagrangian[1]) - 2], mass, arm)
        code = plant.derivatives(x, u, dist, params)
        assert _close(code[1], a1, 1e-10) and _close(code[3], a2, 1e-10), (x, values, mass)
        assert _close(plant.energy(x, params), total, 1e-10), (x, values, mass)


def test_a_class_one_plant_carries_its_added_mass_during_its_intervals():
    """The TORA: M + mass during [0.5, 1) s only; always on, the plant of M + mass."""
    values = {**node_table('plant', 'tora').defaults(), 'added_mass': 0.4,
              'added_mass_intervals': (0.5, 1.0)}

    def run(**changes):
        plant = plant_from_parameters({**values, **changes})
        return np.array([plant.step(0.05 * math.sin(3.0 * k * 1e-3), 1e-3).copy()
                         for k in range(1500)])

    heavy, light = run(), run(added_mass=0.0)
    assert np.array_equal(heavy[:500], light[:500]) and not np.allclose(heavy[-1], light[-1])
    always = run(added_mass_intervals=(0.0, 10.0))
    assert np.array_equal(always, run(added_mass=0.0, M=values['M'] + 0.4))


@pytest.mark.parametrize('name, initial', [
    ('iwip', (0.2, 0.0, 0.0, 0.0)),             # falls and swings through the bottom
    ('tora', (0.02, 0.0, 0.0, 30.0)),           # a spinning rotor shakes the cart
    ('acrobot', (0.5, 0.0, 0.3, 0.0)),          # chaotic swinging
])
def test_energy_is_kept_by_the_unforced_plant(name, initial):
    """No input, friction or disturbance: |E - E0| / |E0| <= 1e-9 over 10 s, RK4 at 0.1 ms."""
    plant = SYSTEMS[name]
    params = plant.params()
    x = initial
    e0 = plant.energy(x, params)
    worst, travel = 0.0, 0.0
    for k in range(1000):
        x = equations.rk4_period(*x, 0.0, k * 1e-2, 1e-2, 100, plant.code, params, ())
        worst = max(worst, abs(plant.energy(x, params) - e0))
        travel = max(travel, abs(x[0] - initial[0]))
    assert worst <= 1e-9 * abs(e0)
    assert travel > 0.01 * SCALES[name][0]        # the state did move


@pytest.mark.parametrize('name', list(SYSTEMS))
def test_the_normal_form_map_round_trips(name):
    """Eq. 7 and its inverse, both ways, to 1e-12 (multi-turn q2 included)."""
    plant = SYSTEMS[name]
    for x, _, _, values in _cases(name, 200):
        params = plant.params(values)
        x = (x[0], x[1], 4.0 * x[2], x[3])
        back = plant.from_normal_form(plant.normal_form(x, params), params)
        assert all(_close(a, b) for a, b in zip(back, x)), (x, back)
        z = plant.normal_form(x, params)
        assert all(_close(a, b) for a, b in zip(plant.normal_form(back, params), z))


@pytest.mark.parametrize('name', list(SYSTEMS))
def test_gamma_is_the_integral_of_m12_over_m11(name):
    """Assumption 1: gamma(q2) = int_0^q2 m12/m11, continuous across odd multiples of pi."""
    plant = SYSTEMS[name]
    params = plant.params()

    def ratio(s):
        m11, m12, _, _, _ = equations.inertia(plant.code, s, params)
        return m12 / m11
    for q in (0.3, -1.0, math.pi, -math.pi, 3.0 * math.pi, 2.5, 7.0, -9.5):
        integral = quad(ratio, 0.0, q, limit=200, epsabs=1e-13, epsrel=1e-13)[0]
        assert equations.gamma(plant.code, q, params) == pytest.approx(integral, abs=1e-10)
        jump = (equations.gamma(plant.code, q + 1e-9, params)
                - equations.gamma(plant.code, q - 1e-9, params))
        assert abs(jump) < 1e-8


@pytest.mark.parametrize('name', list(SYSTEMS))
def test_the_core_follows_eqs_8_and_9(name):
    """Along eq. 2: z1' = z2 / m11(xi1) (eq. 8), z2' = -dV/dq1 + d (eq. 9), xi1' = xi2."""
    plant = SYSTEMS[name]
    eps = 1e-6
    for x, u, dist, values in _cases(name, 40):
        params = plant.params(values)
        f = plant.derivatives(x, u, dist, params)
        ahead = plant.normal_form([a + eps * b for a, b in zip(x, f)], params)
        behind = plant.normal_form([a - eps * b for a, b in zip(x, f)], params)
        rate = [(a - b) / (2.0 * eps) for a, b in zip(ahead, behind)]
        m11 = equations.inertia(plant.code, x[2], params)[0]
        dv1 = equations.potential(plant.code, x[0], x[2], params)[1]
        z2 = plant.normal_form(x, params)[1]
        scale = max(1.0, abs(z2 / m11), abs(dv1))
        assert abs(rate[0] - z2 / m11) <= 1e-6 * scale
        assert abs(rate[1] - (-dv1 + dist)) <= 1e-6 * scale
        assert abs(rate[2] - x[3]) <= 1e-6 * max(1.0, abs(x[3]))


def _class_one_iwip(system, x0, x1, x2, x3, tau_, d_, params):
    """Return the IWIP's rates through eq. 2's entries and eq. 12 instead of eq. 28."""
    terms = equations.class_one_terms(system, x0, x1, x2, x3, d_, params)
    q1_dd, q2_dd = equations.class_one_accelerations(*terms, tau_)
    return x1, q1_dd, x3, q2_dd


def test_the_iwip_as_a_class_one_system_is_eq_28():
    """Eq. 2 with M = [[I0 + i2, i2], [i2, i2]] solved through eq. 12 = eq. 28, to 1e-12."""
    params = NOMINAL.system_params
    for x, u, dist, _ in _cases('iwip'):
        general = _class_one_iwip(equations.IWIP, *x, u, dist, params)
        eq28 = equations.derivatives(x[0], x[1], x[3], u, dist, *params[:4])
        assert all(_close(a, b) for a, b in zip(general, eq28)), (x, general, eq28)


@pytest.mark.parametrize('controller', ['rise', 'smc'])
def test_the_iwip_as_a_class_one_system_reproduces_todays_runs(monkeypatch, controller):
    """A closed loop (Levant, 3 s) on the class-I IWIP: today's trajectory to 1e-12."""
    today = simulation.simulate_with_result(_run(controller))[0].columns
    calls = []

    def general_form(*args):
        calls.append(1)
        return _class_one_iwip(*args)
    monkeypatch.setattr(equations, 'system_derivatives', general_form)
    general = simulation.simulate_with_result(_run(controller))[0].columns
    assert len(calls) == 4 * 4 * 3000                   # RK4 stages x substeps x periods
    for name in ('theta1', 'theta1_dot', 'theta2', 'theta2_dot', 'torque'):
        scale = max(1.0, float(np.max(np.abs(today[name]))))
        assert np.max(np.abs(general[name] - today[name])) <= 1e-12 * scale, name
    assert abs(today['theta1'][-1]) < 0.02 and not np.array_equal(today['torque'], 0.0)


def _run(controller):
    from iwip_rise_ros.core.run_description import describe_run
    return describe_run(controller=controller, duration=3.0)


def _sim(*args):
    proc = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'sim', '--json', *args],
                          capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


@pytest.mark.parametrize('name, falls', [('iwip', True), ('tora', False), ('acrobot', True)])
def test_iwip_sim_controller_none_is_a_drop_test(name, falls):
    """``iwip sim --system S --controller none``: the unforced plant, its joints, its fall."""
    code, out, err = _sim('--system', name, '--controller', 'none', '--duration', '5')
    assert code == 0, err
    out = json.loads(out)
    plant = SYSTEMS[name]
    assert out['joints'] == list(plant.joints) and out['fell'] is falls
    assert out['energy_drift'] < 1e-9
    if falls:                     # the IWIP from 0.2 rad at 0.33 s, the acrobot at 0.91 s
        assert out['fall_time'] == pytest.approx({'iwip': 0.326, 'acrobot': 0.906}[name],
                                                 abs=0.01)
    else:
        assert out['fall_time'] is None
    assert 0.5 * plant.fall_limit < abs(out['final']['q1']) <= plant.fall_limit or not falls
    direct = unforced_run(plant, plant.params(), plant.initial, 5.0, 1e-3)
    assert out['final']['q1'] == direct['columns']['q1'][-1]


@pytest.mark.parametrize('args, names', [
    (['--initial', '0', '0', '0', '0'], '--initial: only with --controller none'),
    (['--controller', 'none', '--preset', 'table2-theta0'], 'not with --preset'),
    (['--controller', 'none', '--system', 'tora', '-p', 'k:=-1'], 'k must be in'),
    (['--controller', 'none', '--system', 'tora', '-p', 'i2:=1'], 'the tora has no '
     'parameter i2'),
    (['--controller', 'none', '-p', 'rise_controller.ks:=1'], "only the plant's physical"),
    (['--controller', 'none', '--initial', '0', 'nan', '0', '0'],
     'initial state must be 4 finite floats'),
    (['--controller', 'none', '--system', 'nonsense'], "invalid choice: 'nonsense'"),
    (['--controller', 'none', '--system', 'acrobot', '-p', 'I2:=0', '-p', 'lc2:=0'],
     'inertia matrix singular'),
    (['--system', 'tora', '--controller', 'adaptive_rise'], 'has the rise and smc '
     'controllers so far'),
    (['--system', 'acrobot', '--uncertainty', '0.1'], 'not with --uncertainty'),
    (['--system', 'tora', '-p', 'rise_controller.nonsense:=1'], 'rise_controller has no '
     'parameter nonsense'),
    (['--system', 'tora', '-p', 'ks:=-1'], 'ks must be in'),
    (['--system', 'tora', '-p', 'smc_controller.ks:=1'], 'no node smc_controller in this '
     'loop'),
    (['--preset', 'tora-rise'], 'use it with iwip sim --system tora'),
    (['--system', 'tora', '--preset', 'acrobot-rise'], "preset 'acrobot-rise' is for the "
     'acrobot rise controller'),
    (['--system', 'tora', '--controller', 'smc', '--preset', 'tora-rise'], 'is for the tora '
     'rise controller'),
])
def test_bad_class_one_runs_exit_two_naming_the_fault(args, names):
    code, out, err = _sim(*args)
    assert code == 2 and out == '' and names in err, err


def test_tora_core_energy_decreases_with_theta_d():
    """Section 3.3: along eqs. 8-9 with theta = q2d of class_one_reference, W' <= 0."""
    plant = SYSTEMS['tora']
    params = plant.params()
    big_m, m, e, _, k = params[:5]
    c = plant.regulation.outer_gains[0]
    rng = np.random.default_rng(11)
    for _ in range(50):
        z1, z2, rate = rng.uniform(-1.0, 1.0, 3) * (0.05, 0.5, 30.0)
        theta = equations.class_one_reference(
            plant.code, *plant.from_normal_form((z1, z2, 0.0, rate), params), params, c,
            0.0)[0]
        x = plant.from_normal_form((z1, z2, theta, rate), params)
        assert equations.class_one_reference(plant.code, *x, params, c, 0.0)[0] == \
            pytest.approx(theta, abs=1e-15)                       # q2d depends on z2 only
        f = plant.derivatives(x, 0.0, 0.0, params)
        z_rate = [(a - b) / 2e-7 for a, b in zip(
            plant.normal_form([u + 1e-7 * v for u, v in zip(x, f)], params),
            plant.normal_form([u - 1e-7 * v for u, v in zip(x, f)], params))]
        w_dot = k * z1 * z_rate[0] + z2 * z_rate[1] / (big_m + m)
        expected = -(k * m * e * c / (big_m + m) ** 2) * z2 * z2 / math.sqrt(1 + (c * z2) ** 2)
        assert w_dot == pytest.approx(expected, rel=1e-5, abs=1e-9) and expected <= 0.0


def test_acrobot_linearised_core_has_the_weak_lever():
    """Section 4.3: dg1/dz1 = G = 24.5 N m, dg1/dxi1 = beta = -2.442 N m at upright."""
    plant = SYSTEMS['acrobot']
    params = plant.params()

    def g1(z1, xi1):
        q1 = z1 - equations.gamma(plant.code, xi1, params)
        return -equations.potential(plant.code, q1, xi1, params)[1]
    h = 1e-6
    assert (g1(h, 0.0) - g1(-h, 0.0)) / (2 * h) == pytest.approx(24.5, rel=1e-6)
    assert (g1(0.0, h) - g1(0.0, -h)) / (2 * h) == pytest.approx(-2.442, abs=1e-3)
    assert equations.inertia(plant.code, 0.0, params)[0] == pytest.approx(4.663)


@pytest.mark.parametrize('name', ['tora', 'acrobot'])
def test_route_a_reference_rates_are_its_derivatives_along_the_model(name):
    """class_one_reference: q2d' and q2d'' = d/dt along eq. 2 with d = 0, any torque."""
    plant = SYSTEMS[name]
    params = plant.params()
    gains = plant.regulation.outer_gains
    eps = 1e-6

    def reference(state):
        return equations.class_one_reference(plant.code, *state, params, *gains)
    for x, u, _, _ in _cases(name, 40):
        x = tuple(v * 0.1 for v in x)
        f = plant.derivatives(x, u, 0.0, params)
        ahead = reference([a + eps * b for a, b in zip(x, f)])
        behind = reference([a - eps * b for a, b in zip(x, f)])
        now = reference(x)
        for k in (0, 1):
            rate = (ahead[k] - behind[k]) / (2 * eps)
            assert rate == pytest.approx(now[k + 1], rel=1e-5, abs=1e-6), (k, x)


def test_the_collocated_equivalent_control_holds_the_surface():
    """Route A's SMC bracket Theta (q2d'' + lambda e1') + Upsilon: s' = 0 along eq. 2."""
    for name in ('tora', 'acrobot'):
        plant = SYSTEMS[name]
        params = plant.params()
        outer = RouteA(plant.code, params, plant.regulation.outer_gains)
        for x, _, _, _ in _cases(name, 40):
            x = tuple(v * 0.1 for v in x)
            e1, e1_dot, ref = outer.errors(*x)
            tau = outer.equivalent_control(x, 7.0, e1_dot, ref['q2d_ddot'])
            q2_dd = plant.derivatives(x, tau, 0.0, params)[3]
            e1_ddot = ref['q2d_ddot'] - q2_dd
            assert e1_ddot + 7.0 * e1_dot == pytest.approx(0.0, abs=1e-9 * max(1.0, abs(
                ref['q2d_ddot']))), (name, x)


def test_acrobot_outer_gains_place_the_core_poles_at_minus_three():
    """Section 4.3: K1 = 27.22, K2 = 2.457 give the linearised core a double pole at -3."""
    plant = SYSTEMS['acrobot']
    params = plant.params()
    k1, k2 = plant.regulation.outer_gains
    h = 1e-7

    def core(z1, z2):
        """(z1', z2') of eqs. 8-9 with xi1 = q2d(z1, z2)."""
        xi1 = k1 * z1 + k2 * z2
        q1 = z1 - equations.gamma(plant.code, xi1, params)
        m11 = equations.inertia(plant.code, xi1, params)[0]
        return z2 / m11, -equations.potential(plant.code, q1, xi1, params)[1]
    jacobian = np.array([[(a - b) / (2 * h) for a, b in zip(core(h, 0.0), core(-h, 0.0))],
                         [(a - b) / (2 * h) for a, b in zip(core(0.0, h), core(0.0, -h))]]).T
    assert np.allclose(np.linalg.eigvals(jacobian), -3.0, atol=0.05)


@pytest.mark.parametrize('name, kind, tail_bound', [
    ('tora', 'rise', 1e-4),         # 0.02 m to about 1.3e-5 m (the noise)
    ('tora', 'smc', 1e-4),
    ('acrobot', 'rise', 2e-3),      # 0.02 rad to about 2e-4 rad
    ('acrobot', 'smc', 2e-3),
])
def test_rise_smc_and_levant_regulate_each_system_offline(name, kind, tail_bound):
    """Route A + Levant, with the stated sensor noise, from the stated start; in the limit."""
    plant_system = SYSTEMS[name]
    plant, estimator, controller = class_one_loop(name, kind, seed=3)
    result = simulation.run_closed_loop(plant, estimator, controller, 10.0, 1e-3)
    c = result.columns
    limit = controller.gains.torque_limit
    assert not result.fell and len(c['t']) == 10000
    assert abs(c['theta1'][0]) == plant_system.regulation.start[0]
    assert np.max(np.abs(c['theta1'][-1000:])) < tail_bound
    assert np.max(np.abs(c['torque'])) <= limit and np.max(np.abs(c['torque'])) > 0.1 * limit


@pytest.mark.parametrize('name', ['tora', 'acrobot'])
def test_route_a_regulation_needs_its_controller(name):
    """Unforced, the same start falls (acrobot) or keeps oscillating (TORA, 100x the bound)."""
    plant_system = SYSTEMS[name]
    run = unforced_run(plant_system, plant_system.params(), plant_system.regulation.start,
                       10.0, 1e-3)
    tail = np.max(np.abs(run['columns']['q1'][-1000:]))
    assert run['fell'] if name == 'acrobot' else tail > 100 * 1e-4


@pytest.mark.parametrize('name, kind, bound', [('tora', 'rise', 1e-6), ('tora', 'smc', 1e-6),
                                               ('acrobot', 'rise', 1e-4),
                                               ('acrobot', 'smc', 1e-4)])
def test_route_a_with_the_true_state_converges(name, kind, bound):
    """``estimator`` true: the true (q1, q1', q2, q2') drives route A; it converges."""
    plant, _, controller = class_one_loop(name, kind, 'true', noise_std=0.0)
    result = simulation.run_closed_loop(plant, None, controller, 10.0, 1e-3)
    assert not result.fell and np.max(np.abs(result.columns['theta1'][-1000:])) < bound


@pytest.mark.parametrize('make, names', [
    (lambda: SYSTEMS['acrobot'].params({'I2': 0.0, 'lc2': 0.0}), 'singular at q2 = 0'),
    (lambda: SYSTEMS['acrobot'].params({'I1': 0.0, 'I2': 0.0, 'lc1': 0.0, 'lc2': 1.0}),
     'singular at q2'),
    (lambda: Plant(code=7, params=SYSTEMS['tora'].params(), initial=(0, 0, 0, 0)),
     'unknown system code 7'),
    (lambda: Plant(code=equations.TORA, params=SYSTEMS['tora'].params()),
     'takes its initial state'),
    (lambda: Plant(code=equations.TORA, params=(math.nan,) * 8, initial=(0, 0, 0, 0)),
     'params must be 8 finite floats'),
    (lambda: Plant(params=SYSTEMS['tora'].params()), "the IWIP's model is"),
    (lambda: Plant(code=equations.TORA, params=SYSTEMS['tora'].params(),
                   initial=('a', 0, 0, 0)), 'initial state must be 4 finite floats'),
    (lambda: RouteA(equations.IWIP, SYSTEMS['iwip'].params(), (1.0, 0.0)), 'route A is'),
    (lambda: RouteA(equations.TORA, SYSTEMS['tora'].params(), (1.0,)), 'gain1, gain2'),
    (lambda: RouteA(equations.TORA, SYSTEMS['tora'].params(), (math.inf, 0.0)), 'finite'),
])
def test_bad_class_one_models_are_refused_with_a_reason(make, names):
    with pytest.raises(ValueError, match=names):
        make()


def test_iwip_sim_system_tora_runs_its_loop():
    """``iwip sim --system tora --json``: regulated, its joints and preset named; exit 0."""
    code, out, err = _sim('--system', 'tora', '--duration', '5', '-p', 'k:=200.0')
    assert code == 0, err
    out = json.loads(out)
    assert out['joints'] == ['cart_joint', 'rotor_joint'] and out['preset'] == 'tora-rise'
    assert out['fell'] is False and out['q1_max_last_second'] < 1e-4
    assert out['peak_torque'] <= 0.1 and out['initial']['q1'] == 0.02


def test_iwip_sim_system_tora_takes_its_smc_preset():
    """``--system tora --preset tora-smc``: the preset names the kind (smc)."""
    code, out, err = _sim('--system', 'tora', '--preset', 'tora-smc', '--duration', '5')
    assert code == 0, err
    out = json.loads(out)
    assert out['controller'] == 'smc' and out['preset'] == 'tora-smc'
    assert out['fell'] is False and out['q1_max_last_second'] < 1e-4


# --- The nodes' parameters on each system (core.systems.node_table) -------------------------

@pytest.mark.parametrize('node,system,name,default', [
    ('plant', 'tora', 'M', 1.3608),                 # the TORA's rows replace Table 1's
    ('plant', 'tora', 'theta0', 0.02),              # its stated start, q1 in m
    ('plant', 'tora', 'fall_limit', 0.1),
    ('plant', 'tora', 'torque_limit', 0.1),
    ('plant', 'tora', 'max_torque', 0.2),
    ('plant', 'tora', 'unactuated_joint', 'cart_joint'),
    ('plant', 'acrobot', 'lc2', 1.0),
    ('plant', 'acrobot', 'torque_limit', 20.0),
    ('plant', 'iwip', 'M', 0.86422),                # the IWIP's: the contract's table
    ('levant_differentiator', 'tora', 'lipschitz', 100.0),
    ('levant_differentiator', 'acrobot', 'lipschitz', 1e5),
    ('levant_differentiator', 'tora', 'max_angle', 0.2),
    ('levant_differentiator', 'acrobot', 'actuated_joint', 'elbow_joint'),
    ('rise_controller', 'tora', 'model_k', 186.3),
    ('rise_controller', 'tora', 'outer_gain1', 4.0),
    ('rise_controller', 'tora', 'ks', 19.0),        # the tora-rise preset
    ('smc_controller', 'acrobot', 'outer_gain2', 2.457),
    ('smc_controller', 'acrobot', 'switching_gain', 1.0),   # acrobot-smc
    ('smc_controller', 'acrobot', 'system', 'acrobot'),
])
def test_each_node_has_its_systems_defaults(node, system, name, default):
    assert node_table(node, system)[name].default == default


@pytest.mark.parametrize('node,system,name', [
    ('plant', 'tora', 'i1'), ('plant', 'tora', 'uncertainty'),
    ('plant', 'acrobot', 'uncertainty_m0'),
    ('rise_controller', 'tora', 'model_I0'), ('smc_controller', 'acrobot', 'model_m0'),
    ('rise_controller', 'iwip', 'outer_gain1'), ('plant', 'iwip', 'k'),
])
def test_rows_of_another_system_are_not_declared(node, system, name):
    assert name not in node_table(node, system)


def test_every_rows_value_is_checked_on_each_system():
    table = node_table('plant', 'tora')
    with pytest.raises(ValueError, match=r'k must be in \[1e-06, 100000\]'):
        table.check({'k': -1.0})
    assert [spec.name for spec in table][:6] == ['system', 'M', 'm', 'e', 'I', 'k']
    assert all(spec.read_only for spec in table if spec.name.startswith(('model_', 'outer_')))


@pytest.mark.parametrize('node,system,message', [
    ('plant', 'cartpole', 'system must be one of iwip, tora, acrobot'),
    ('adaptive_rise_controller', 'tora', 'system must be one of iwip'),
])
def test_an_unknown_or_unsupported_system_is_refused(node, system, message):
    with pytest.raises(ValueError, match=message):
        node_table(node, system)


@pytest.mark.parametrize('overrides,message', [
    ((('', 'k', 200.0),), None),
    ((('', 'torque_limit', 0.2),), 'give the node; several'),
    ((('', 'i1', 0.1),), 'give the node; none'),
    ((('composed', 'ks', 1.0),), 'no node composed in this loop'),
    ((('plant', 'k', -1.0),), r'k must be in'),
])
def test_loop_parameters_resolve_overrides_or_say_why_not(overrides, message):
    if message is None:
        assert loop_parameters(SYSTEMS['tora'], overrides=overrides)['plant']['k'] == 200.0
    else:
        with pytest.raises(ValueError, match=message):
            loop_parameters(SYSTEMS['tora'], overrides=overrides)


def test_loop_parameters_refuse_a_start_the_plant_node_cannot_take():
    with pytest.raises(ValueError, match='starts with q2 and its rate at 0'):
        loop_parameters(SYSTEMS['tora'], initial=(0.02, 0.0, 0.1, 0.0))
    with pytest.raises(ValueError, match="preset 'rise-tuned' is for the iwip rise"):
        loop_parameters(SYSTEMS['tora'], preset='rise-tuned')


def test_the_offline_loop_starts_where_it_is_told_once():
    """class_one_loop: -p theta0 or --initial (with q2), not both; not the IWIP's loop."""
    plant, _, _ = class_one_loop('tora', overrides=[('plant', 'theta0', 0.05)])
    assert tuple(plant.x) == (0.05, 0.0, 0.0, 0.0)
    plant, _, _ = class_one_loop('acrobot', 'smc', initial=(0.03, 0.1, 0.2, -0.1))
    assert tuple(plant.x) == (0.03, 0.1, 0.2, -0.1)
    with pytest.raises(ValueError, match='--initial and -p theta0 both set the start'):
        class_one_loop('tora', initial=(0.03, 0.0, 0.0, 0.0),
                       overrides=[('', 'theta0', 0.05)])
    with pytest.raises(ValueError, match="the iwip's runs are run_description's"):
        class_one_loop('iwip')


@pytest.mark.parametrize('values,message', [
    ({'kss': 3.0}, 'rise_controller has no parameter kss'),
    ({'model_I0': 0.1}, 'rise_controller has no parameter model_I0'),   # the IWIP's row
])
def test_a_controller_refuses_rows_its_node_does_not_have(values, message):
    defaults = node_table('rise_controller', 'tora').defaults()
    with pytest.raises(ValueError, match=message):
        build_controller('rise', {**defaults, **values}, 'tora')


def test_the_acrobots_added_mass_sits_on_link_1():
    values = {**node_table('plant', 'acrobot').defaults(), 'added_mass': 0.2}
    assert plant_from_parameters({**values, 'added_mass_arm': 1.0}).added_mass.arm == 1.0
    with pytest.raises(ValueError, match="beyond the acrobot's link 1"):
        plant_from_parameters({**values, 'added_mass_arm': 1.5})


@pytest.mark.parametrize('text,run_system,message', [
    ('plant:\n  ros__parameters:\n    system: acrobot\n', 'tora',
     "plant is for the system 'acrobot'; this run is the tora's"),
    ('plant:\n  ros__parameters:\n    system: [tora]\n', 'iwip', "system \\['tora'\\]"),
    ('rise_controller:\n  ros__parameters:\n    model_I0: 0.1\n', 'tora',
     'rise_controller has no parameter model_I0'),
    ('plant:\n  ros__parameters:\n    k: 200.0\n', 'tora', None),
])
def test_a_params_file_is_checked_on_the_runs_system(tmp_path, text, run_system, message):
    from iwip_rise_ros.tools.workflows.experiment import check_params_file
    path = tmp_path / 'p.yaml'
    path.write_text(text)
    if message is None:
        check_params_file(path, run_system)
    else:
        with pytest.raises(ValueError, match=message):
            check_params_file(path, run_system)


def test_the_system_is_not_an_override():
    from iwip_rise_ros.core.run_description import describe_run
    with pytest.raises(ValueError, match="the loop is the tora's"):
        loop_parameters(SYSTEMS['tora'], overrides=(('plant', 'system', 'acrobot'),))
    with pytest.raises(ValueError, match='another system is --system'):
        describe_run(overrides=('plant.system:=tora',))
