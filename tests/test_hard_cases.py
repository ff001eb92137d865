"""Numerically hard units, one test each, with the expected behaviour written down.

Every test here also runs under ``filterwarnings = error::RuntimeWarning``
(pyproject), so a NaN-producing division or an overflow fails it.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cko import Units, analyze_unit, energy_bar, stable_states, zero_energy_states
from common import assert_matches_brute_force


def _finite(r):
    vals = [r.d, r.lam] + [x for s in r.stable_states for x in (s.h, s.phi, s.energy)]
    if r.saddle:
        vals += [r.saddle.h, r.saddle.phi, r.saddle.energy]
    if r.barrier is not None:
        vals.append(r.barrier)
    return np.all(np.isfinite(vals))


def _beta_for_lambda(n, a, b, c, lam):
    """beta such that (b - 2 c cos beta) sin(pi/n) / a = lam."""
    return float(np.arccos((b - lam * a / np.sin(np.pi / n)) / (2 * c)))


@pytest.mark.parametrize("offset", [-1e-12, 0.0, 1e-12])
def test_lambda_within_1e_12_of_one_is_one_merged_state_2_18(offset):
    # Expected: the two zero-energy states (and the saddle) have merged into
    # (h*, phi*) of (2.18): monostable, phi* = pi/2 - pi/n, no saddle, no barrier.
    n, a, b, c = 6, 1.0, 2.0, 5.0
    r = analyze_unit(n, a, b, c, _beta_for_lambda(n, a, b, c, 1.0 + offset))
    assert _finite(r)
    assert r.classification == "monostable: one zero-energy state"
    (s,) = r.stable_states
    R, rr = b / (2 * np.sin(np.pi / n)), a / (2 * np.sin(np.pi / n))
    assert s.phi == pytest.approx(np.pi / 2 - np.pi / n, abs=1e-15)
    assert s.h == pytest.approx(np.sqrt(c * c - rr * rr - R * R + 2 * rr * R * np.sin(np.pi / n)), rel=1e-12)
    assert r.saddle is None and r.barrier is None


def test_lambda_just_below_one_splits_symmetrically_to_full_accuracy():
    # 1 - lambda = 1e-8: phi_{1,2} = phi0 -+ delta with delta = acos(lambda)
    # ~ sqrt(2 (1 - lambda)).  The closed form works from 1 - lambda formed
    # from the inputs (never from lambda rounded near 1), and the split must
    # match the series of acos(1 - eps) to 1e-9, far beyond the 1e-4 that the
    # states' separation needs.
    n, a, b, c = 6, 1.0, 2.0, 5.0
    u = Units(n, a, b, c, _beta_for_lambda(n, a, b, c, 1.0 - 1e-8))
    eps = float(u.one_minus_lam)
    delta_exact = np.sqrt(2 * eps) * (1 + eps / 12 + 3 * eps ** 2 / 160)       # acos(1 - eps) series
    _, phi = zero_energy_states(u)
    assert_allclose(u.phi0 - phi[0], delta_exact, rtol=1e-9)
    assert_allclose(phi[1] - u.phi0, delta_exact, rtol=1e-9)
    r = analyze_unit(n, a, b, c, float(u.beta))
    assert r.classification == "bistable: two zero-energy states" and r.barrier > 0
    # the barrier of two nearly merged states is tiny but resolved: ~ delta^4
    assert 0 < r.barrier < 1e-12


@pytest.mark.parametrize("rel", [-1e-12, 0.0, 1e-12])
def test_c_within_1e_12_of_c_fs_is_flat_foldable_case_1(rel):
    # Expected: case 1, flat-foldable, the second state folded flat and locked at (0, phi_s).
    n, a, b = 6, 1.0, 2.0
    c = np.sqrt(7.0) * (1 + rel)
    r = analyze_unit(n, a, b, c, float(np.arccos((b - a) / (2 * c))))
    assert _finite(r)
    assert r.case == "1" and r.flags["flat_foldable"] and r.flags["self_locking"]
    assert r.classification == "bistable: two zero-energy states"
    s2 = r.stable_states[1]
    assert s2.h == 0.0 and s2.phi == pytest.approx(2 * np.pi / 3, abs=1e-15)


@pytest.mark.parametrize("args", [
    (6, 1.0, 1.0, 2.0, 1e-6),             # parallelogram sliver, beta -> 0
    (6, 1.0, 1.0, 0.2, np.pi - 1e-6),     # parallelogram sliver, beta -> pi
    (8, 1.0, 1.0, 0.3, np.pi - 1e-6),
    (6, 1.0, 1.0, 3.0, 1e-4),
])
def test_beta_near_0_and_near_pi(args):
    # Expected: no NaN, no warning, the same minima as dense sampling.
    r = analyze_unit(*args)
    assert _finite(r)
    assert_matches_brute_force(r, args)


@pytest.mark.parametrize("args, classification", [
    ((3, 0.8, 1.0, 1.5, 1.2), None),
    ((3, 1.0, 2.0, 3.0, 1.3), None),
    ((200, 1.0, 1.02, 5.0, 1.5695), None),
    ((200, 1.0, 2.0, 60.0, 1.556), None),
])
def test_extreme_n(args, classification):
    # Expected: no NaN, no warning, the same minima as dense sampling.
    r = analyze_unit(*args)
    assert _finite(r)
    assert_matches_brute_force(r, args, grid=401)


def test_n_200_bistable_unit_has_its_closed_form_states():
    n, a, b, c = 200, 1.0, 1.01, 70.0
    beta = _beta_for_lambda(n, a, b, c, 0.5)
    r = analyze_unit(n, a, b, c, beta)
    assert r.classification == "bistable: two zero-energy states"
    for s in r.stable_states:
        assert energy_bar(Units(n, a, b, c, beta), s.h, s.phi) < 1e-25


@pytest.mark.parametrize("args", [
    (6, 1.0, 1.0, 1.5, 1.2),                        # R = r: c~(0, 0) = 0, cone point in the domain
    (6, 1.0, 1.0, 1.0, np.pi / 3),                  # parallelogram, c = b
    (6, 1.0, 1.0 + 1e-13, 1.5, 1.2),                # almost a parallelogram
])
def test_states_near_h_0_where_dc_dh_is_0_over_0(args):
    # Expected: no NaN, no warning; the same minima as dense sampling.
    r = analyze_unit(*args)
    assert _finite(r)
    assert_matches_brute_force(r, args)


def test_folded_flat_zero_energy_state_at_h_0():
    # AFC boundary of figure 4: lambda = sin(pi/n + theta), the state (0, theta) is zero-energy
    n, a, b, c = 6, 1.0, 2.0, 2.0
    R, rr = b / (2 * np.sin(np.pi / n)), a / (2 * np.sin(np.pi / n))
    theta = np.arccos((rr * rr + R * R - c * c) / (2 * rr * R))
    beta = _beta_for_lambda(n, a, b, c, np.sin(np.pi / n + theta))
    r = analyze_unit(n, a, b, c, beta)
    assert _finite(r)
    flat = [s for s in r.stable_states if s.h == 0.0]
    assert len(flat) == 1 and flat[0].kind == "zero-energy"
    assert flat[0].phi == pytest.approx(theta, abs=1e-10)


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_all_lengths_scaled_by_1e_6_and_1e6(scale):
    # Expected: angles unchanged, heights scaled, Ubar unchanged, same classes.
    cases = [(6, 1.0, 2.0, 5.0, 1.5), (8, 1.0, 2.0, 3.1, 1.5), (6, 1.0, 2.0, 5.0, 1.75), (13, 1.27, 1.0, 3.94, 1.545)]
    for n, a, b, c, beta in cases:
        r0 = analyze_unit(n, a, b, c, beta)
        r1 = analyze_unit(n, a * scale, b * scale, c * scale, beta)
        assert r1.classification == r0.classification and r1.case == r0.case
        for s0, s1 in zip(r0.stable_states, r1.stable_states, strict=True):
            assert s1.kind == s0.kind
            assert_allclose(s1.h, s0.h * scale, rtol=1e-10, atol=1e-12 * scale)
            assert_allclose(s1.phi, s0.phi, rtol=1e-10, atol=1e-12)
            assert_allclose(s1.energy, s0.energy, rtol=1e-9, atol=1e-20)
        if r0.barrier is not None:
            assert_allclose(r1.barrier, r0.barrier, rtol=1e-9)


def test_vectorised_analysis_has_no_nan_on_a_hard_mix():
    n = np.array([3, 200, 6, 6, 6, 6])
    a = np.array([0.8, 1.0, 1.0, 1.0, 1.0, 1e-6])
    b = np.array([1.0, 1.02, 1.0, 2.0, 2.0, 2e-6])
    c = np.array([1.5, 5.0, 1.5, np.sqrt(7.0), 5.0, 5e-6])
    beta = np.array([1.2, 1.5695, 1.2, np.arccos(1 / (2 * np.sqrt(7.0))), np.pi / 2, 1.5])
    s = stable_states(Units(n, a, b, c, beta))
    present = s.kind >= 0
    assert np.all(present.sum(axis=1) >= 1)
    assert np.all(np.isfinite(s.h[present])) and np.all(np.isfinite(s.energy[present]))
