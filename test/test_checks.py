"""The finite checks shared by the core modules and the nodes (core.checks)."""
import math

from iwip_rise_ros.core.checks import at_least, finite, finite_output, positive
import pytest


def test_good_values_come_back_as_floats():
    assert finite('x', -3) == -3.0 and isinstance(finite('x', -3), float)
    assert positive('dt', 1e-3) == 1e-3
    assert at_least('noise_std', 0) == 0.0 and at_least('mass', 2.0, 1.5) == 2.0
    finite_output(0.0, -1e300, 5)


@pytest.mark.parametrize('check,args,message', [
    (finite, ('sample', math.nan), 'sample must be finite, got nan'),
    (finite, ('sample', -math.inf), 'sample must be finite, got -inf'),
    (positive, ('dt', 0.0), r'dt must be finite and > 0, got 0.0'),
    (positive, ('dt', -1e-3), r'dt must be finite and > 0, got -0.001'),
    (positive, ('dt', math.inf), r'dt must be finite and > 0, got inf'),
    (at_least, ('noise_std', -1e-9), r'noise_std must be finite and >= 0, got -1e-09'),
    (at_least, ('arm', math.nan, 0.5), r'arm must be finite and >= 0.5, got nan')])
def test_bad_values_raise_value_error_naming_them(check, args, message):
    with pytest.raises(ValueError, match=f'^{message}$'):
        check(*args)


@pytest.mark.parametrize('values', [(math.nan,), (1.0, math.inf), (-math.inf, 0.0)])
def test_a_non_finite_output_is_an_arithmetic_error(values):
    with pytest.raises(ArithmeticError, match='non-finite output'):
        finite_output(*values)
