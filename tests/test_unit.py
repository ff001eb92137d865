import numpy as np
import pytest
from numpy.testing import assert_allclose

from cko import CkoError, InvalidUnitError, Units, flat_cell, is_valid_unit, valley_length


def test_derived_quantities_figure5():
    u = Units(6, 1.0, 2.0, 5.0, 1.5)
    assert_allclose(u.d, np.sqrt(4 + 25 - 20 * np.cos(1.5)), rtol=1e-15)        # (2.1)
    assert_allclose(u.R, 2.0 / (2 * np.sin(np.pi / 6)), rtol=1e-15)            # (2.3)
    assert_allclose(u.r, 1.0 / (2 * np.sin(np.pi / 6)), rtol=1e-15)
    assert_allclose(u.lam, (2 - 10 * np.cos(1.5)) * np.sin(np.pi / 6), rtol=1e-15)
    assert_allclose(u.one_minus_lam, 1 - u.lam, atol=1e-15)
    assert_allclose(u.phi_s, 2 * np.pi / 3)
    assert_allclose(u.phi0, np.pi / 3)


def test_flat_cell_has_the_prescribed_edges_and_alpha_of_3_10():
    a, b, c, beta = 1.3, 2.0, 2.5, 1.2
    P = flat_cell(a, b, c, beta)
    B1, B2, A2, A1 = P
    assert_allclose(np.linalg.norm(B2 - B1), b)
    assert_allclose(np.linalg.norm(A1 - B1), c)
    assert_allclose(np.linalg.norm(A2 - B2), c)
    assert_allclose(np.linalg.norm(A2 - A1), a)
    d = valley_length(b, c, beta)
    alpha = np.arccos((b * b + d * d - c * c) / (2 * b * d)) + np.arccos((c * c + d * d - a * a) / (2 * c * d))
    assert_allclose(Units(6, a, b, c, beta).alpha, alpha, rtol=1e-13)
    assert_allclose(np.sum(Units(6, a, b, c, beta).cell_angles), 2 * np.pi)


def test_valley_length_is_accurate_for_tiny_beta():
    # the textbook form cancels catastrophically; ours keeps the digits
    assert_allclose(valley_length(1.0, 1.0, 1e-9), 1e-9, rtol=1e-12)


@pytest.mark.parametrize("args, name, condition", [
    ((2, 1, 2, 5, 1.5), "n = 2", "n >= 3"),
    ((6.5, 1, 2, 5, 1.5), "n = 6.5", "integer"),
    ((6, -1, 2, 5, 1.5), "a = -1", "a > 0"),
    ((6, 1, 0, 5, 1.5), "b = 0", "b > 0"),
    ((6, 1, 2, np.inf, 1.5), "c = inf", "c > 0"),
    ((6, 1, 2, 5, 0.0), "beta = 0", "0 < beta < pi"),
    ((6, 1, 2, 5, np.pi), "beta = 3.14159", "0 < beta < pi"),
    ((6, 1, 2, 5, np.nan), "beta = nan", "0 < beta < pi"),
    ((6, 20, 2, 5, 1.5), "a = 20", "|c - a| < d < c + a"),
    ((6, 10, 2, 5, 1.5), "a = 10", "convex"),
    ((6, 1, 2, 1, 0.1), "a = 1", "convex"),
])
def test_invalid_units_are_refused_naming_parameter_value_and_condition(args, name, condition):
    with pytest.raises(InvalidUnitError) as info:
        Units(*args)
    msg = str(info.value)
    assert name in msg and condition in msg
    assert isinstance(info.value, ValueError) and isinstance(info.value, CkoError)
    assert not is_valid_unit(*args)


def test_array_errors_name_the_unit_index():
    with pytest.raises(ValueError, match=r"beta = 4 \(unit 2\)"):
        Units(6, 1.0, 2.0, 5.0, [1.5, 1.4, 4.0])


def test_is_valid_unit_agrees_with_construction_on_a_grid():
    c, beta = np.meshgrid(np.linspace(0.1, 6, 60), np.linspace(0.01, 3.13, 60))
    mask = is_valid_unit(6, 1.0, 2.0, c, beta)
    assert 0 < mask.sum() < mask.size
    Units(6, 1.0, 2.0, c[mask], beta[mask])          # all valid: no error
    for ci, bi in zip(c[~mask][::97], beta[~mask][::97]):
        with pytest.raises(InvalidUnitError):
            Units(6, 1.0, 2.0, ci, bi)


def test_closed_form_alpha_equals_the_vertex_construction():
    rng = np.random.default_rng(5)
    a, c = rng.uniform(0.2, 3, 20000), rng.uniform(0.2, 3, 20000)
    beta = rng.uniform(0.01, np.pi - 0.01, 20000)
    from cko.model.unit import alpha_and_convexity
    alpha, convex = alpha_and_convexity(a, 1.0, c, beta)
    valid = is_valid_unit(6, a, 1.0, c, beta)
    assert np.array_equal(convex, valid)
    u = Units(6, a[valid], 1.0, c[valid], beta[valid])
    assert_allclose(alpha[valid], u.alpha, rtol=0, atol=1e-13)
