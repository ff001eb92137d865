import numpy as np
import pytest
from numpy.testing import assert_allclose

from cko import Units, crease_lengths, energy, energy_bar, energy_gradient, energy_hessian


def paper_energy(n, a, b, c, beta, h, phi, EA=1.0):
    """(2.1)-(2.5) exactly as printed."""
    d = np.sqrt(b * b + c * c - 2 * b * c * np.cos(beta))
    r, R = a / (2 * np.sin(np.pi / n)), b / (2 * np.sin(np.pi / n))
    ct = np.sqrt(h * h + r * r + R * R - 2 * r * R * np.cos(phi))
    dt = np.sqrt(h * h + r * r + R * R - 2 * r * R * np.cos(phi + 2 * np.pi / n))
    return n * EA / c / 2 * (ct - c) ** 2 + n * EA / d / 2 * (dt - d) ** 2


UNITS = [(6, 1.0, 2.0, 5.0, 1.5), (3, 0.7, 1.0, 1.2, 1.9), (40, 2.0, 1.5, 3.0, 1.4), (8, 1.0, 1.0, 2.0, 1.0)]


@pytest.mark.parametrize("args", UNITS)
def test_energy_is_equation_2_2(args):
    u = Units(*args)
    h = np.linspace(0, 6, 7)[:, None]
    phi = np.linspace(0, float(u.phi_s), 9)[None, :]
    assert_allclose(energy(u, h, phi, EA=3.0), paper_energy(*args, h, phi, EA=3.0), rtol=1e-12, atol=1e-14)
    assert_allclose(energy_bar(u, h, phi) * 3.0 * args[3], energy(u, h, phi, EA=3.0), rtol=1e-14)


@pytest.mark.parametrize("args", UNITS)
def test_gradient_and_hessian_match_finite_differences(args):
    u = Units(*args)
    rng = np.random.default_rng(0)
    h = rng.uniform(0.2, 5.0, 50)
    phi = rng.uniform(0.05, float(u.phi_s) - 0.05, 50)
    e = 1e-6
    gh, gp = energy_gradient(u, h, phi)
    assert_allclose(gh, (energy_bar(u, h + e, phi) - energy_bar(u, h - e, phi)) / (2 * e), rtol=1e-6, atol=1e-9)
    assert_allclose(gp, (energy_bar(u, h, phi + e) - energy_bar(u, h, phi - e)) / (2 * e), rtol=1e-6, atol=1e-9)
    hh, hp, pp = energy_hessian(u, h, phi)
    assert_allclose(hh, (energy_gradient(u, h + e, phi)[0] - energy_gradient(u, h - e, phi)[0]) / (2 * e), rtol=1e-5, atol=1e-8)
    assert_allclose(hp, (energy_gradient(u, h, phi + e)[0] - energy_gradient(u, h, phi - e)[0]) / (2 * e), rtol=1e-5, atol=1e-8)
    assert_allclose(pp, (energy_gradient(u, h, phi + e)[1] - energy_gradient(u, h, phi - e)[1]) / (2 * e), rtol=1e-5, atol=1e-8)


def test_vectorised_over_units_and_states():
    u = Units([6, 8, 10], 1.0, 2.0, [5.0, 3.1, 3.1], 1.5)
    h = np.linspace(0.5, 5, 4)[:, None]
    E = energy_bar(u, h, 0.3)
    assert E.shape == (4, 3)
    for j, n in enumerate([6, 8, 10]):
        assert_allclose(E[:, j], energy_bar(Units(n, 1.0, 2.0, [5.0, 3.1, 3.1][j], 1.5), h[:, 0], 0.3))


def test_dimensionless_energy_is_scale_invariant():
    for s in (1e-6, 1e6):
        u, v = Units(6, 1.0, 2.0, 5.0, 1.5), Units(6, s, 2 * s, 5 * s, 1.5)
        assert_allclose(energy_bar(v, 4.0 * s, 0.7), energy_bar(u, 4.0, 0.7), rtol=1e-13)


def test_crease_lengths_keep_accuracy_at_zero_twist_of_parallelogram_cells():
    u = Units(6, 1.0, 1.0, 2.0, 1.2)          # R = r: c~(0, phi) = 2 R sin(phi/2)
    ct, _ = crease_lengths(u, 0.0, 1e-10)
    assert_allclose(ct, 2 * float(u.R) * np.sin(5e-11), rtol=1e-14)


def test_cone_point_derivatives_are_the_limits_along_the_folded_flat_edge():
    # R = r, h = 0, phi = 0: the mountain crease has zero length (0/0 in dc~/dh)
    u = Units(6, 1.0, 1.0, 1.5, 1.2)
    gh, gp = energy_gradient(u, 0.0, 0.0)
    hh, hp, pp = energy_hessian(u, 0.0, 0.0)
    e = 1e-7
    assert gh == 0.0 and hp == 0.0 and hh == -np.inf
    assert_allclose(gp, (energy_bar(u, 0.0, e) - energy_bar(u, 0.0, 0.0)) / e, rtol=1e-5)
    assert_allclose(pp, (energy_gradient(u, 0.0, 2 * e)[1] - energy_gradient(u, 0.0, e)[1]) / e, rtol=1e-5)
