"""
Every equation of the closed loop, written once, as plain scalar functions on floats; no ROS.

The scalar classes (model, plant, sensor, differentiators, controllers, disturbances,
metrics) are thin wrappers around these functions; core.batch compiles the same function
objects with numba. Only float arithmetic, ``math``, tuples and indexable sequences are
used (no numpy dispatch), so that both engines compute the same bits.

Vocabulary: a disturbance is a sequence of *terms*, rows ``(kind, p1, ..., p5)`` with kind
:data:`SAWTOOTH` or :data:`BIASED_SINE`; added-mass intervals are rows ``(start, end)``;
the delay line is a sequence of ``delay + 1`` past commands; metric accumulators are a
mutable sequence of :data:`N_ACC` floats (indices ``ACC_*``).
"""
import math

SAWTOOTH = 1.0
"""Term kind: rising sawtooth (amplitude, start, duration, period, unused)."""
BIASED_SINE = 2.0
"""Term kind: offset + amplitude sin(omega t) (offset, amplitude, omega, start, end)."""
TERM_WIDTH = 6


# -- Disturbances (simulation and experiment scenario 2) --------------------------------------

def sawtooth(t, amplitude, start, duration, period):
    """Rising sawtooth 0..amplitude with ``period`` on [start, start + duration)."""
    if not start <= t < start + duration:
        return 0.0
    return amplitude * (((t - start) / period) % 1.0)


def biased_sine(t, offset, amplitude, omega, start, end):
    """D = offset + amplitude sin(omega t) on [start, end)."""
    if not start <= t < end:
        return 0.0
    return offset + amplitude * math.sin(omega * t)


def disturbance(t, terms):
    """Sum of the disturbance ``terms`` at time ``t`` [N m on the pendulum joint]."""
    d = 0.0
    for row in terms:
        if row[0] == SAWTOOTH:
            d += sawtooth(t, row[1], row[2], row[3], row[4])
        elif row[0] == BIASED_SINE:
            d += biased_sine(t, row[1], row[2], row[3], row[4], row[5])
    return d


def vanishes(row):
    """
    Whether term ``row`` is 0 at every t (zero amplitude, and zero offset for a sine).

    Leaving it out of a sum changes no bit (the sum starts at +0.0 and adds +-0.0 for it);
    core.batch drops such terms (the plant node describes both kinds, set or not).
    """
    if row[0] == SAWTOOTH:
        return row[1] == 0.0
    return row[0] == BIASED_SINE and row[1] == 0.0 and row[2] == 0.0


def mass_on(t, mass, intervals):
    """Whether a non-zero added mass is on the body at ``t`` (rows (start, end))."""
    if mass > 0.0:
        for row in intervals:
            if row[0] <= t < row[1]:
                return True
    return False


def with_added_mass(I0, m0, mass, arm):  # noqa: N803 (paper's symbols)
    """I0 += mass arm^2, m0 += mass arm: a point mass on the body (experiment scenario 2)."""
    return I0 + mass * (arm * arm), m0 + mass * arm


def class_one_with_added_mass(system, params, mass, arm):
    """
    Return a TORA's or an acrobot's ``params`` with a point mass on its unactuated body.

    The TORA: on the cart, M + mass (``arm`` unused). The acrobot: on link 1 at ``arm``
    from the shoulder; link 1 with it has m1 + mass, its centre of mass lc1 and inertia I1
    (parallel axes), so that m1 lc1 and I1 + m1 lc1^2 grow by mass arm and mass arm^2.
    """
    if system == TORA:
        return (params[0] + mass, params[1], params[2], params[3], params[4], params[5],
                params[6], params[7])
    m1 = params[0] + mass
    lc1 = (params[0] * params[3] + mass * arm) / m1
    i1 = params[5] + params[0] * (params[3] * params[3]) + mass * (arm * arm) - m1 * (lc1 * lc1)
    return (m1, params[1], params[2], lc1, params[4], i1, params[6], params[7])


# -- Plants: class-I 2-DOF systems (eqs. 2, 7-14; docs/class-one.md) ------------------------
#
# State x = (q1, q1', q2, q2'): q1 unactuated (the IWIP's pendulum, the TORA's cart, the
# acrobot's shoulder), q2 actuated (wheel relative to the body, rotor, elbow). ``params`` is
# a tuple of PARAMS_WIDTH floats, each system's own (core.systems names them); ``d`` is a
# disturbance force or torque on q1.

IWIP, TORA, ACROBOT = 0, 1, 2
"""System codes (core.systems.SYSTEMS order)."""
PARAMS_WIDTH = 8
"""Floats in a system's ``params``: IWIP (I0, m0, i2, g), TORA (M, m, e, I, k), acrobot
(m1, m2, l1, lc1, lc2, I1, I2, g); the unused tail is 0."""


def system_params(*values):
    """Return ``values`` as a system's ``params``: floats padded with zeros to PARAMS_WIDTH."""
    return tuple(float(v) for v in values) + (0.0,) * (PARAMS_WIDTH - len(values))


def derivatives(x0, x1, x3, tau, d, I0, m0, i2, g):  # noqa: N803
    """
    Right-hand side of eq. 28 for x = (theta1, theta1', theta2, theta2').

    ::

        I0 theta1'' = m0 g sin(theta1) + d - tau,   i2 (theta1'' + theta2'') = tau

    This is eq. 2 solved for the IWIP's constant inertia matrix (:func:`inertia`):
    test_class_one checks it against :func:`class_one_accelerations`.
    """
    th1_dd = (m0 * g * math.sin(x0) + d - tau) / I0
    return x1, th1_dd, x3, tau / i2 - th1_dd


def acrobot_constants(params):
    """
    Return the acrobot's a, b, c: m11 = a + b cos q2, m12 = c + b/2 cos q2, m22 = c (Spong).

    a = I1 + I2 + m1 lc1^2 + m2 (l1^2 + lc2^2), b = 2 m2 l1 lc2, c = I2 + m2 lc2^2.
    """
    m1, m2, l1, lc1, lc2, i1, i2 = params[0], params[1], params[2], params[3], params[4], \
        params[5], params[6]
    return i1 + i2 + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2), 2.0 * m2 * l1 * lc2, \
        i2 + m2 * lc2 * lc2


def acrobot_gravity(params):
    """Return the acrobot's (m1 lc1 + m2 l1) g and m2 lc2 g: V = g1 cos q1 + g2 cos(q1 + q2)."""
    return (params[0] * params[3] + params[1] * params[2]) * params[7], \
        params[1] * params[4] * params[7]


def inertia(system, q2, params):
    """
    Return m11(q2), m12(q2), m22(q2) of eq. 2 and dm11/dq2, dm12/dq2 (dm22/dq2 = 0 here).

    IWIP: [[I0 + i2, i2], [i2, i2]]; TORA: [[M + m, m e cos q2], ., I + m e^2]; acrobot
    (Spong): m11 = a + b cos q2, m12 = c + b/2 cos q2, m22 = c (:func:`acrobot_constants`).
    """
    if system == IWIP:
        return params[0] + params[2], params[2], params[2], 0.0, 0.0
    if system == TORA:
        me = params[1] * params[2]
        return (params[0] + params[1], me * math.cos(q2), params[3] + me * params[2], 0.0,
                -me * math.sin(q2))
    a, b, c = acrobot_constants(params)
    cos2, sin2 = math.cos(q2), math.sin(q2)
    return a + b * cos2, c + 0.5 * b * cos2, c, -b * sin2, -0.5 * b * sin2


def potential(system, q1, q2, params):
    """
    Return V(q1, q2), dV/dq1 and dV/dq2.

    IWIP: m0 g cos q1 (eq. 27); TORA: k q1^2 / 2 (the spring; a horizontal plane); acrobot:
    g [(m1 lc1 + m2 l1) cos q1 + m2 lc2 cos(q1 + q2)], q1 from the upward vertical.
    """
    if system == IWIP:
        mg = params[1] * params[3]
        return mg * math.cos(q1), -mg * math.sin(q1), 0.0
    if system == TORA:
        return 0.5 * params[4] * q1 * q1, params[4] * q1, 0.0
    g1, g2 = acrobot_gravity(params)
    return (g1 * math.cos(q1) + g2 * math.cos(q1 + q2), -g1 * math.sin(q1)
            - g2 * math.sin(q1 + q2), -g2 * math.sin(q1 + q2))


def potential_curvature(system, q1, q2, params):
    """Return d2V/dq1^2 and d2V/dq1dq2 (the rate of dV/dq1 is their sum with q1', q2')."""
    if system == IWIP:
        return -params[1] * params[3] * math.cos(q1), 0.0
    if system == TORA:
        return params[4], 0.0
    g1, g2 = acrobot_gravity(params)
    g2 *= math.cos(q1 + q2)
    return -g1 * math.cos(q1) - g2, -g2


def class_one_terms(system, x0, x1, x2, x3, d, params):
    """
    Return m11, m12, m22, h1, h2 of eq. 2 at state x with disturbance ``d`` on q1.

    h1 = m11' q1' q2' + m12' q2'^2 + dV/dq1 - d, h2 = -m11' q1'^2 / 2 + dV/dq2 (the
    Euler-Lagrange equations of T = p^T M(q2) p / 2 and V; ' on m_ij is d/dq2).
    """
    m11, m12, m22, dm11, dm12 = inertia(system, x2, params)
    _, dv1, dv2 = potential(system, x0, x2, params)
    return (m11, m12, m22, dm11 * x1 * x3 + dm12 * x3 * x3 + dv1 - d,
            -0.5 * dm11 * x1 * x1 + dv2)


def collocated_terms(m11, m12, m22, h1, h2):
    """Theta = m22 - m12^2 / m11 (eq. 13) and Upsilon = h2 - m12 h1 / m11 (eq. 14)."""
    return m22 - m12 * m12 / m11, h2 - m12 * h1 / m11


def class_one_accelerations(m11, m12, m22, h1, h2, tau):
    """q1'', q2'' of eq. 2: q2'' from tau = Theta q2'' + Upsilon (eq. 12), then row 1."""
    theta, upsilon = collocated_terms(m11, m12, m22, h1, h2)
    q2_dd = (tau - upsilon) / theta
    return -(m12 * q2_dd + h1) / m11, q2_dd


def system_derivatives(system, x0, x1, x2, x3, tau, d, params):
    """Right-hand side of eq. 2 for ``system``; the IWIP's is eq. 28 (:func:`derivatives`)."""
    if system == IWIP:
        return derivatives(x0, x1, x3, tau, d, params[0], params[1], params[2], params[3])
    m11, m12, m22, h1, h2 = class_one_terms(system, x0, x1, x2, x3, d, params)
    q1_dd, q2_dd = class_one_accelerations(m11, m12, m22, h1, h2, tau)
    return x1, q1_dd, x3, q2_dd


def energy(system, x0, x1, x2, x3, params):
    """Total energy T + V: p^T M(q2) p / 2 plus the potential (eq. 27 for the IWIP)."""
    m11, m12, m22, _, _ = inertia(system, x2, params)
    kinetic = 0.5 * (m11 * x1 * x1 + 2.0 * m12 * x1 * x3 + m22 * x3 * x3)
    return kinetic + potential(system, x0, x2, params)[0]


def gamma(system, q2, params):
    """
    Return eq. 7's gamma = int_0^q2 m12(s) / m11(s) ds (Assumption 1).

    IWIP: i2 q2 / (I0 + i2); TORA: m e sin q2 / (M + m); acrobot: q2 / 2 + (c - a/2) 2 /
    sqrt(a^2 - b^2) [atan(sqrt((a - b)/(a + b)) tan(r/2)) + pi n], q2 = r + 2 pi n, r in
    [-pi, pi): unwrapped, not 2 pi-periodic (z1 needs the multi-turn elbow angle).
    """
    if system == IWIP:
        return params[2] / (params[0] + params[2]) * q2
    if system == TORA:
        return params[1] * params[2] * math.sin(q2) / (params[0] + params[1])
    a, b, c = acrobot_constants(params)
    turns = math.floor(q2 / (2.0 * math.pi) + 0.5)
    half = 0.5 * (q2 - 2.0 * math.pi * turns)
    angle = math.atan(math.sqrt((a - b) / (a + b)) * math.tan(half)) + math.pi * turns
    root = math.sqrt(a * a - b * b)
    return 0.5 * q2 + (c - 0.5 * a) * 2.0 / root * angle


def normal_form(system, x0, x1, x2, x3, params):
    """
    Return (z1, z2, xi1, xi2) of eq. 7 at state x.

    z1 = q1 + gamma(q2), z2 = m11 q1' + m12 q2' (the momentum conjugate to q1), xi = (q2,
    q2'). Eqs. 8-11: z1' = z2 / m11, z2' = -dV/dq1 + d, xi1' = xi2, xi2' = q2''.
    """
    m11, m12, _, _, _ = inertia(system, x2, params)
    return x0 + gamma(system, x2, params), m11 * x1 + m12 * x3, x2, x3


def from_normal_form(system, z1, z2, xi1, xi2, params):
    """Invert eq. 7: q1 = z1 - gamma(xi1), q1' = (z2 - m12 xi2) / m11, q2 = xi1, q2' = xi2."""
    m11, m12, _, _, _ = inertia(system, xi1, params)
    return z1 - gamma(system, xi1, params), (z2 - m12 * xi2) / m11, xi1, xi2


def class_one_reference(system, x0, x1, x2, x3, params, gain1, gain2):
    """
    Return q2d, q2d', q2d'', z1, z2: the desired actuated angle of route A (docs/class-one.md).

    It stabilises the core of eqs. 8-9 (d = 0: what the controller knows; z2' = -dV/dq1).
    TORA: q2d = -atan(gain1 z2), q2d' = gain1 k q1 / (1 + (gain1 z2)^2) (section 3.3);
    acrobot: q2d = gain1 z1 + gain2 z2, q2d' = gain1 z2 / m11 - gain2 dV/dq1 (section 4.3).
    q2d'' holds no acceleration either.
    """
    z1, z2, _, _ = normal_form(system, x0, x1, x2, x3, params)
    dv1 = potential(system, x0, x2, params)[1]
    v11, v12 = potential_curvature(system, x0, x2, params)
    dv1_rate = v11 * x1 + v12 * x3
    if system == TORA:
        q = 1.0 + gain1 * gain1 * z2 * z2
        cube = gain1 * gain1 * gain1        # not ** 3: numba multiplies, libm's pow rounds
        return (-math.atan(gain1 * z2), gain1 * dv1 / q,
                gain1 * dv1_rate / q + 2.0 * cube * z2 * dv1 * dv1 / (q * q), z1, z2)
    m11, _, _, dm11, _ = inertia(system, x2, params)
    return (gain1 * z1 + gain2 * z2, gain1 * z2 / m11 - gain2 * dv1,
            gain1 * (-dv1 / m11 - z2 * dm11 * x3 / (m11 * m11)) - gain2 * dv1_rate, z1, z2)


def collocated_equivalent_control(system, x0, x1, x2, x3, params, slope, e1_dot, q2d_ddot):
    """
    Return Theta (q2d'' + slope e1') + Upsilon at x, d = 0 (eqs. 12-14).

    The torque that makes s = e1' + slope e1, e1 = q2d - q2, constant: the SMC's bracket
    on route A.
    """
    theta, upsilon = collocated_terms(*class_one_terms(system, x0, x1, x2, x3, 0.0, params))
    return theta * (q2d_ddot + slope * e1_dot) + upsilon


def iwip_equivalent_control(theta1, slope, e1_dot, theta1d_ddot, I0, m0, g):  # noqa: N803
    """Return m0 g sin(theta1) + I0 (slope e1' - theta1d''): the SMC's bracket on the IWIP."""
    return m0 * g * math.sin(theta1) + I0 * (slope * e1_dot - theta1d_ddot)


def rk4_period(x0, x1, x2, x3, tau, t, h, substeps, system, params, terms):
    """Advance eq. 2 of ``system`` by ``h`` with a held torque: fixed-step RK4 in ``substeps``."""
    dt = h / substeps
    for k in range(substeps):
        tk = t + k * dt
        dm = disturbance(tk + 0.5 * dt, terms)
        a0, a1, a2, a3 = system_derivatives(system, x0, x1, x2, x3, tau,
                                            disturbance(tk, terms), params)
        b0, b1, b2, b3 = system_derivatives(system, x0 + 0.5 * dt * a0, x1 + 0.5 * dt * a1,
                                            x2 + 0.5 * dt * a2, x3 + 0.5 * dt * a3, tau, dm,
                                            params)
        c0, c1, c2, c3 = system_derivatives(system, x0 + 0.5 * dt * b0, x1 + 0.5 * dt * b1,
                                            x2 + 0.5 * dt * b2, x3 + 0.5 * dt * b3, tau, dm,
                                            params)
        d0, d1, d2, d3 = system_derivatives(system, x0 + dt * c0, x1 + dt * c1, x2 + dt * c2,
                                            x3 + dt * c3, tau, disturbance(tk + dt, terms),
                                            params)
        x0 = x0 + dt / 6.0 * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
        x1 = x1 + dt / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        x2 = x2 + dt / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        x3 = x3 + dt / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
    return x0, x1, x2, x3


def has_fallen(x0, x1, x2, x3, fall_limit):
    """Whether the state left |theta1| <= fall_limit or is not finite (the plant stops)."""
    finite = (math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2)
              and math.isfinite(x3))
    return abs(x0) > fall_limit or not finite


def saturate(value, limit):
    """Clamp ``value`` to [-limit, limit] (max(-limit, min(limit, value)))."""
    value = value if value < limit else limit
    return value if value > -limit else -limit


def clamp_torque(torque, limit):
    """Return the torque the plant applies: 0 for a non-finite command, else saturated."""
    if not math.isfinite(torque):
        return 0.0
    return saturate(torque, limit)


def delay_line(ring, k, command):
    """
    Store command ``k`` in ``ring`` (delay + 1 slots) and return command k - delay.

    The slots start at 0, so the first ``delay`` commands applied are 0 (transport delay).
    """
    n = len(ring)
    ring[k % n] = command
    return ring[(k + 1) % n]


# -- Sensor ---------------------------------------------------------------------------------

def quantise(angle, encoder_cpr):
    """Round ``angle`` to the resolution of an encoder of ``encoder_cpr`` counts (0: none)."""
    if encoder_cpr == 0:
        return angle
    step = 2.0 * math.pi / encoder_cpr
    return step * round(angle / step)


def measure(x0, x2, x3, noise0, noise1, encoder_cpr):
    """Measured (theta1, theta2, wheel speed): noisy, quantised angles, the speed as is."""
    return quantise(x0 + noise0, encoder_cpr), quantise(x2 + noise1, encoder_cpr), x3


# -- Estimators (eqs. 22-26, corrected) ---------------------------------------------------------

EULER, TAYLOR, IMPLICIT = 0, 1, 2
"""Levant discretisation codes (differentiators.LEVANT_SCHEMES order)."""


def power(x, p):
    """x^p, x >= 0; p = 1/2 is a square root (what numpy's power and LLVM compute)."""
    return math.sqrt(x) if p == 0.5 else x ** p


def signed_power(x, p):
    """Signed power |x|^p sgn(x)."""
    return math.copysign(power(abs(x), p), x) if x != 0.0 else 0.0


def sign(x):
    """sgn(x) in {-1, 0, 1} (0 for NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


def positive_cubic_root(a, b, c):
    """
    Return the root x >= 0 of x^3 + a x^2 + b x = c, a, b >= 0, c > 0.

    Newton from an upper bound, monotone. The error after a step is at most step^2 / x
    (f'' / 2f' <= 1 / x), so a step below 1e-8 x leaves less than an ulp: stop there.
    """
    x = c ** (1 / 3)
    if b > 0.0:
        x = min(x, c / b)
    if a > 0.0:
        x = min(x, math.sqrt(c / a))
    for _ in range(60):
        f = ((x + a) * x + b) * x - c
        step = f / ((3.0 * x + 2.0 * a) * x + b)
        x -= step
        if abs(step) <= 1e-8 * max(x, 1e-300):
            break
    return x


def levant_constants(lipschitz, lam0, lam1, lam2, h):
    """
    Return the constants of one Levant step of length ``h`` (computed once per L, lambdas, h).

    Explicit form: lambda2 L^(1/3), lambda1 L^(1/2), -lambda0 L, h^2/2. Implicit form with
    k0 = lambda2, k1 = lambda1 lambda2^(1/2), k2 = lambda0: h^2, h^3 k2 L, h k0 L^(1/3),
    h^2 k1 L^(2/3), h k2 L, k1 L^(2/3). Evaluated in Python for both engines.
    """
    k1 = lam1 * lam2 ** 0.5
    return (lam2 * lipschitz ** (1 / 3), lam1 * lipschitz ** 0.5, -lam0 * lipschitz,
            0.5 * h * h, h * h, h ** 3 * lam0 * lipschitz, h * lam2 * lipschitz ** (1 / 3),
            h * h * k1 * lipschitz ** (2 / 3), h * lam0 * lipschitz, k1 * lipschitz ** (2 / 3))


def levant_step(z0, z1, z2, f, h, scheme, c):
    """
    One step of the second-order Levant differentiator; ``c``: :func:`levant_constants`.

    z0' = z1 - lambda2 L^(1/3) |z0 - f|^(2/3) sgn(z0 - f) = v0,
    z1' = z2 - lambda1 L^(1/2) |z1 - v0|^(1/2) sgn(z1 - v0) = v1,
    z2' = -lambda0 L sgn(z2 - v1). ``scheme``: EULER (explicit), TAYLOR (explicit plus
    h^2/2 z2 in z0, Livne and Levant 2014) or IMPLICIT (backward Euler of the non-recursive
    form, Mojallizadeh, Brogliato and Acary 2021: sigma = z0(k+1) - f(k+1) solves a cubic
    in |sigma|^(1/3), which is used as it is, sigma as its cube).
    """
    if scheme != IMPLICIT:
        v0 = z1 - c[0] * signed_power(z0 - f, 2 / 3)
        v1 = z2 - c[1] * signed_power(z1 - v0, 0.5)
        v2 = c[2] * sign(z2 - v1)
        z0n = z0 + h * v0 + (c[3] * z2 if scheme == TAYLOR else 0.0)
        return z0n, z1 + h * v1, z2 + h * v2
    p = z0 + h * z1 + c[4] * z2 - f
    if abs(p) <= c[5]:
        cube_root, s = 0.0, p / c[5]
    else:
        s = sign(p)
        cube_root = s * positive_cubic_root(c[6], c[7], abs(p) - c[5])
    z2n = z2 - c[8] * s
    z1n = z1 + h * (z2n - c[9] * cube_root)
    return f + cube_root * cube_root * cube_root, z1n, z2n


def first_estimate(sample, initial, has_initial):
    """Return the first position estimate: ``initial`` if given, else the sample."""
    return initial if has_initial else sample


def finite_difference(sample, previous, previous_rate, dt):
    """Backward differences: (sample, (y_k - y_k-1)/dt, (v_k - v_k-1)/dt)."""
    v = (sample - previous) / dt
    return sample, v, (v - previous_rate) / dt


# -- Outer loop, RISE, adaptive RISE and SMC (eqs. 31-48) ------------------------------------

def angular_momentum(theta1_dot, wheel_speed, I0, i2):  # noqa: N803
    """z1 = (I0 + i2) theta1' + i2 theta2' of eq. 31 (also on numpy arrays, elementwise)."""
    return (I0 + i2) * theta1_dot + i2 * wheel_speed


def desired_angle(theta1_dot, wheel_speed, I0, i2):  # noqa: N803
    """theta1d = -atan(z1) (eq. 37) and z1."""
    z1 = angular_momentum(theta1_dot, wheel_speed, I0, i2)
    return -math.atan(z1), z1


def reference(theta1, theta1_dot, wheel_speed, I0, m0, i2, g):  # noqa: N803
    """
    Return theta1d, theta1d' and z1 of the outer loop (eqs. 31, 37, 38).

    theta1d' = -m0 g sin(theta1) / (1 + z1^2): eq. 38 lacks the minus sign.
    """
    theta1d, z1 = desired_angle(theta1_dot, wheel_speed, I0, i2)
    return theta1d, -(m0 * g) * math.sin(theta1) / (1.0 + z1 * z1), z1


def reference_acceleration(theta1, theta1_dot, z1, m0, g):
    """theta1d'' from z1' = m0 g sin(theta1) (eq. 34)."""
    q = 1.0 + z1 * z1
    mg = m0 * g
    s = math.sin(theta1)
    return -mg * math.cos(theta1) * theta1_dot / q + 2.0 * mg * mg * z1 * s * s / (q * q)


def rise_law(e1, e1_dot, dt, vf, e2_initial, has_e2_initial, hold, has_hold, alpha1, alpha2,
             beta, ks, torque_scale, use_initial_e2, torque_limit, anti_windup):
    """
    RISE, eqs. 46-48: e2 = e1' + alpha1 e1, u = (ks+1)(e2 - e2(0)) + v_f, tau = scale u.

    v_f' = (ks + 1) alpha2 e2 + beta sgn(e2), explicit Euler. A hold (``has_hold``) sets
    e2(0) = e2 and v_f so that the torque equals ``hold`` (bumpless); ``anti_windup`` stops
    v_f while |tau| > torque_limit and e2 drives it further. Returns (raw torque, e2, v_f,
    e2(0)).
    """
    k = ks + 1.0
    e2 = e1_dot + alpha1 * e1
    if not has_e2_initial or has_hold:
        e2_initial = e2
    offset = e2_initial if use_initial_e2 else 0.0
    if has_hold:
        return hold, e2, hold / torque_scale - k * (e2 - offset), e2_initial
    vf_rate = k * alpha2 * e2 + beta * math.copysign(1.0, e2) * (1.0 if e2 != 0.0 else 0.0)
    vf_next = vf + dt * vf_rate
    tau_raw = torque_scale * (k * (e2 - offset) + vf_next)
    if anti_windup and abs(tau_raw) > torque_limit and vf_rate * tau_raw > 0.0:
        vf_next = vf
    return tau_raw, e2, vf_next, e2_initial


def adapt_gain(gain, e2, dead_zone, rate, leakage, low, high, dt):
    """
    One explicit Euler step of an adapted gain, projected onto [low, high].

    gain' = rate max(|e2| - dead_zone, 0) - leakage (gain - low): grows only while |e2|
    is outside the dead zone, leaks back to ``low`` (sigma-modification); the projection
    is the clamp of the step (docs/adaptive-rise.md).
    """
    drive = abs(e2) - dead_zone
    step = gain + dt * (rate * (drive if drive > 0.0 else 0.0) - leakage * (gain - low))
    return project(step, low, high)


def project(value, low, high):
    """Clamp ``value`` to [low, high] (the projection of an adapted gain)."""
    value = value if value < high else high
    return value if value > low else low


def adaptive_rise_law(e1, e1_dot, dt, vf, e2_initial, has_e2_initial, hold, has_hold, beta,
                      ks, alpha1, alpha2, torque_scale, use_initial_e2, torque_limit,
                      anti_windup, beta_min, beta_max, beta_rate, beta_leakage, ks_min, ks_max,
                      ks_rate, ks_leakage, dead_zone):
    """
    RISE of eqs. 46-48 (:func:`rise_law`) with beta and ks adapted by :func:`adapt_gain`.

    The step's torque uses the gains adapted so far; e2 then adapts them for the next
    step. A hold step (bumpless) keeps the gains. Returns (raw torque, e2, v_f, e2(0),
    beta, ks).
    """
    tau_raw, e2, vf, e2_initial = rise_law(
        e1, e1_dot, dt, vf, e2_initial, has_e2_initial, hold, has_hold, alpha1, alpha2, beta,
        ks, torque_scale, use_initial_e2, torque_limit, anti_windup)
    if not has_hold:
        beta = adapt_gain(beta, e2, dead_zone, beta_rate, beta_leakage, beta_min, beta_max, dt)
        ks = adapt_gain(ks, e2, dead_zone, ks_rate, ks_leakage, ks_min, ks_max, dt)
    return tau_raw, e2, vf, e2_initial, beta, ks


def smc_law(e1, e1_dot, dt, blend_from, blend_elapsed, blending, hold, has_hold,
            surface_slope, switching_gain, boundary_layer, equivalent_control, equivalent,
            blend_time):
    """
    First-order SMC on the outer loop (the paper's baseline).

    s = e1' + lambda e1, tau = equivalent + K sat(s / phi), ``equivalent`` (the bracket:
    :func:`iwip_equivalent_control`, :func:`collocated_equivalent_control`) only with
    ``equivalent_control``. After a hold with blend_time > 0, the torque blends linearly
    from ``hold`` to the law. Returns (raw torque, s, blend weight, blending, blend_from,
    blend_elapsed).
    """
    s = e1_dot + surface_slope * e1
    tau = switching_gain * saturate(s / boundary_layer, 1.0)
    if equivalent_control:
        tau += equivalent
    if has_hold and blend_time > 0.0:
        blending, blend_from, blend_elapsed = True, hold, 0.0
    elif blending:
        blend_elapsed += dt
    weight = 0.0
    if blending:
        weight = max(0.0, 1.0 - blend_elapsed / blend_time)
        tau = weight * blend_from + (1.0 - weight) * tau
        blending = weight != 0.0
    return tau, s, weight, blending, blend_from, blend_elapsed


# -- Metrics (eqs. 73-76) ---------------------------------------------------------------------

(ACC_COUNT, ACC_T_FIRST, ACC_T_PREV, ACC_T_LAST, ACC_TR_E2, ACC_TR_AE, ACC_TH_E2, ACC_TH_AE,
 ACC_TR_ISE, ACC_TR_IAE, ACC_TR_SQ, ACC_TH_ISE, ACC_TH_IAE, ACC_TH_SQ, ACC_E_TAU, ACC_PEAK,
 ACC_TV, ACC_TAU_PREV, ACC_OUT_PENDING, ACC_SETTLE, ACC_EVER_OUT) = range(21)
N_ACC = 21


def accumulate(acc, t, theta1, e, torque, band):
    """
    Add sample (t, theta1, e = theta1 - theta1d, torque) to the accumulators ``acc``.

    Rectangle rule on the stamps: each sample's e^2 and |e| weigh the interval to the next
    sample (eqs. 73-74); sums of e^2 for the RMSE (eq. 75), of |tau| (eq. 76), of |tau_i -
    tau_i-1| (chattering) and the peak |tau|; the settling time is the stamp after the last
    sample with |theta1| > band.
    """
    if acc[ACC_COUNT] > 0.0:
        dt = t - acc[ACC_T_LAST]
        acc[ACC_TR_ISE] += acc[ACC_TR_E2] * dt
        acc[ACC_TR_IAE] += acc[ACC_TR_AE] * dt
        acc[ACC_TH_ISE] += acc[ACC_TH_E2] * dt
        acc[ACC_TH_IAE] += acc[ACC_TH_AE] * dt
        acc[ACC_TV] += abs(torque - acc[ACC_TAU_PREV])
        if acc[ACC_OUT_PENDING] != 0.0:
            acc[ACC_SETTLE] = t
            acc[ACC_OUT_PENDING] = 0.0
    else:
        acc[ACC_T_FIRST] = t
    acc[ACC_T_PREV] = acc[ACC_T_LAST]
    acc[ACC_T_LAST] = t
    acc[ACC_TR_E2] = e * e
    acc[ACC_TR_AE] = abs(e)
    acc[ACC_TH_E2] = theta1 * theta1
    acc[ACC_TH_AE] = abs(theta1)
    acc[ACC_TR_SQ] += e * e
    acc[ACC_TH_SQ] += theta1 * theta1
    acc[ACC_E_TAU] += abs(torque)
    acc[ACC_PEAK] = max(acc[ACC_PEAK], abs(torque))
    acc[ACC_TAU_PREV] = torque
    if abs(theta1) > band:
        acc[ACC_OUT_PENDING] = 1.0
        acc[ACC_EVER_OUT] = 1.0
    acc[ACC_COUNT] += 1.0


def indices(acc):
    """
    Finish the accumulators into the indices.

    Returns (tracking ISE, IAE, RMSE, theta1 ISE, IAE, RMSE, E_tau, peak, TV, settling
    time, samples). The last sample weighs (2 t_N - t_N-1) - t_N; fewer than two samples
    span no interval (ISE, IAE NaN); no sample: RMSE and peak NaN. Never outside the band:
    settled at the first stamp; outside at the last sample: NaN.
    """
    n = acc[ACC_COUNT]
    nan = math.nan
    if n < 2.0:
        tr_ise = tr_iae = th_ise = th_iae = nan
    else:
        dt = (2.0 * acc[ACC_T_LAST] - acc[ACC_T_PREV]) - acc[ACC_T_LAST]
        tr_ise = acc[ACC_TR_ISE] + acc[ACC_TR_E2] * dt
        tr_iae = acc[ACC_TR_IAE] + acc[ACC_TR_AE] * dt
        th_ise = acc[ACC_TH_ISE] + acc[ACC_TH_E2] * dt
        th_iae = acc[ACC_TH_IAE] + acc[ACC_TH_AE] * dt
    if n > 0.0:
        tr_rmse = math.sqrt(acc[ACC_TR_SQ] / n)
        th_rmse = math.sqrt(acc[ACC_TH_SQ] / n)
        peak = acc[ACC_PEAK]
        settle = acc[ACC_T_FIRST] if acc[ACC_EVER_OUT] == 0.0 else acc[ACC_SETTLE]
        if acc[ACC_OUT_PENDING] != 0.0:
            settle = nan
    else:
        tr_rmse = th_rmse = peak = settle = nan
    return (tr_ise, tr_iae, tr_rmse, th_ise, th_iae, th_rmse, acc[ACC_E_TAU], peak,
            acc[ACC_TV], settle, n)
