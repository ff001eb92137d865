import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from cko import (KINDS, Units, analyze_unit, energy_bar, energy_gradient, energy_hessian, folded_flat_stationary_points,
                 is_valid_unit, stable_states)
from common import brute_force_minima


def trapezoid(n, a, b, c):
    """Isosceles trapezoid cell: a = b - 2 c cos(beta) (remark 2.1)."""
    return Units(n, a, b, c, np.arccos((b - a) / (2 * c)))


def test_figure5_states_to_the_papers_digits():
    r = analyze_unit(6, 1.0, 2.0, 5.0, 1.5)
    (s1, s2) = r.stable_states
    # The paper prints 4 decimals; 1e-4 is one unit of its last digit (its
    # phi2 = 1.9153 is phi_s - 0.1791 rounded after subtracting the rounded phi1;
    # the exact phi2 = phi_s - phi1 = 1.915250 differs from it by 5.01e-5).
    assert (s1.kind, s2.kind) == ("zero-energy", "zero-energy")
    assert_allclose([s1.h, s1.phi], [4.8924, 0.1791], atol=1e-4)
    assert_allclose([s2.h, s2.phi], [4.3185, 1.9153], atol=1e-4)
    assert_allclose([r.saddle.h, r.saddle.phi], [4.6216, np.pi / 3], atol=1e-4)
    assert r.saddle.phi == pytest.approx(np.pi / 3, abs=1e-15)
    assert r.classification == "bistable: two zero-energy states" and r.case == "2"
    # phi1 + phi2 = phi_s (case 3 text) and the barrier is the saddle energy (figure 7 text)
    assert s1.phi + s2.phi == pytest.approx(2 * np.pi / 3, abs=1e-14)
    assert r.barrier == pytest.approx(r.saddle.energy, rel=1e-12)


def test_figure3_flat_foldable_and_non_flat_foldable_trapezoids():
    n, a, b = 6, 1.0, 2.0
    u7 = trapezoid(n, a, b, np.sqrt(7.0))
    assert_allclose(u7.c_fs, np.sqrt(7.0), rtol=1e-15)
    assert bool(u7.is_flat_foldable) and bool(u7.is_trapezoid)
    u4 = trapezoid(n, a, b, 4.0)
    assert not bool(u4.is_flat_foldable) and bool(u4.is_trapezoid)
    for c, case in ((np.sqrt(7.0), "1"), (4.0, "2")):
        r = analyze_unit(n, a, b, c, float(np.arccos((b - a) / (2 * c))))
        assert r.classification == "bistable: two zero-energy states"
        assert r.case == case
        assert r.flags["self_locking"] and r.flags["isosceles_trapezoid"]
        assert r.flags["flat_foldable"] == (case == "1")
        R, rr = b / (2 * np.sin(np.pi / n)), a / (2 * np.sin(np.pi / n))
        h1 = np.sqrt(c * c - rr * rr - R * R + 2 * rr * R)                           # (2.19)
        h2 = np.sqrt(max(c * c - rr * rr - R * R - 2 * rr * R * np.cos(2 * np.pi / n), 0))  # (2.20)
        s1, s2 = r.stable_states
        assert_allclose([s1.h, s1.phi], [h1, 0.0], atol=1e-13)
        assert_allclose([s2.h, s2.phi], [h2, np.pi - 2 * np.pi / n], atol=1e-13)
    assert analyze_unit(n, a, b, np.sqrt(7.0), float(np.arccos(1 / (2 * np.sqrt(7.0))))).stable_states[1].h == 0.0


@pytest.mark.parametrize("c, kinds, case", [
    (1.6, ["zero-energy"], "3(iii)"),                  # AB part of the ABCD boundary: monostable
    (2.2, ["zero-energy", "folded-flat"], "3(ii)"),    # BC part: bistable with a folded-flat state
])
def test_trapezoid_below_c_fs_has_only_the_zero_energy_state_2_19(c, kinds, case):
    # Remark 2.1: for R - r < c < c_fs the zero-energy state (2.20) does not
    # exist; figure 4 puts the BC part of that boundary in the region with a
    # folded-flat non-zero-energy state, which the model finds (and the brute
    # force of the property test confirms).
    r = analyze_unit(6, 1.0, 2.0, c, float(np.arccos(1 / (2 * c))))
    assert [s.kind for s in r.stable_states] == kinds
    assert r.stable_states[0].phi == 0.0 and r.case == case
    assert r.stable_states[0].h == pytest.approx(np.sqrt(c * c - 1.0), rel=1e-14)   # (2.19): r^2+R^2-2rR = 1


def test_lambda_above_one_rests_prestressed_at_h0_phi0():
    u = Units(6, 1.0, 2.0, 5.0, 1.75)            # lambda > 1: no zero-energy state
    assert float(u.lam) > 1
    r = analyze_unit(6, 1.0, 2.0, 5.0, 1.75)
    assert [s.kind for s in r.stable_states] == ["prestressed"]
    s = r.stable_states[0]
    assert s.phi == pytest.approx(np.pi / 2 - np.pi / 6, abs=1e-15) and s.energy > 0
    assert r.saddle is None and r.case is None
    assert "paper's cases do not apply" in r.classification
    hh, hp, pp = energy_hessian(u, s.h, s.phi)
    assert hh > 0 and hh * pp - hp * hp > 0


def test_vectorised_result_equals_one_unit_at_a_time():
    rng = np.random.default_rng(3)
    N = 400
    n = rng.integers(3, 30, N)
    c = rng.uniform(0.5, 6.0, N)
    beta = rng.uniform(0.2, 2.9, N)
    a = rng.uniform(0.3, 3.0, N)
    ok = is_valid_unit(n, a, 2.0, c, beta)
    units = Units(n[ok], a[ok], 2.0, c[ok], beta[ok])
    s = stable_states(units)
    for i in range(0, int(ok.sum()), 7):
        one = stable_states(Units(int(units.n[i]), float(units.a[i]), 2.0, float(units.c[i]), float(units.beta[i])))
        k = int(one.count)
        assert int(s.count[i]) == k
        assert_allclose(s.h[i, :k], one.h[:k], rtol=1e-12, atol=1e-13)
        assert_allclose(s.phi[i, :k], one.phi[:k], rtol=1e-12, atol=1e-13)
        assert list(s.kind[i, :k]) == list(one.kind[:k])


def test_every_reported_state_is_stationary_or_pushes_on_a_wall():
    rng = np.random.default_rng(11)
    N = 3000
    n, a, c, beta = rng.integers(3, 40, N), rng.uniform(0.3, 3, N), rng.uniform(0.3, 6, N), rng.uniform(0.1, 3.0, N)
    ok = is_valid_unit(n, a, 2.0, c, beta)
    u = Units(n[ok], a[ok], 2.0, c[ok], beta[ok])
    s = stable_states(u)
    gh, gp = energy_gradient(u.expand(), np.nan_to_num(s.h), np.nan_to_num(s.phi))
    scale = (u.n * u.rR / u.c * (1 / u.c + 1 / u.d))[:, None]
    present = s.kind >= 0
    contact = s.kind == KINDS.index("contact")
    assert np.all(np.abs(gh[present]) * u.c[:, None].repeat(s.h.shape[1], 1)[present] <= 1e-9 * scale.repeat(s.h.shape[1], 1)[present])
    assert np.all(np.abs(gp[present & ~contact]) <= 1e-9 * scale.repeat(s.h.shape[1], 1)[present & ~contact])


# --------------------------------------------------------------------------- property test

@st.composite
def valid_units(draw):
    """Random valid units: n 3..60, length scale 1e-3..1e3, beta across (0, pi).

    The cell is built from its two base angles (beta at B1, alpha at B2), so
    almost every draw is a convex cell; the rest are filtered out.
    """
    n = draw(st.integers(3, 60))
    scale = 10.0 ** draw(st.floats(-3.0, 3.0))
    c_over_b = 10.0 ** draw(st.floats(-1.3, 1.3))
    beta = draw(st.floats(1e-3, np.pi - 1e-3))
    alpha = draw(st.floats(1e-3, np.pi - 1e-3))
    b = scale
    c = c_over_b * b
    A1 = c * np.array([np.cos(beta), np.sin(beta)])
    A2 = np.array([b - c * np.cos(alpha), c * np.sin(alpha)])
    a = float(np.linalg.norm(A2 - A1))
    assume(is_valid_unit(n, a, b, c, beta))
    return n, a, b, c, beta


def _well_separated(u, s, grid=241):
    """Dense sampling resolves features a few grid cells apart: skip the rest."""
    hmax = 1.05 * max(float(u.c), float(u.d))
    pts = [(h, p) for h, p, k in zip(s.h, s.phi, s.kind) if k >= 0]
    if not np.isnan(s.h0):
        pts.append((float(s.h0), float(u.phi0)))
    # every stationary point on the folded-flat plane (maxima and saddles too)
    pts += [(0.0, float(p)) for p in np.ravel(folded_flat_stationary_points(u)) if not np.isnan(p)]
    dh, dp = 3 * hmax / (grid - 1), 3 * float(u.phi_s) / (grid - 1)
    for i in range(len(pts)):
        for j in range(i):
            if abs(pts[i][0] - pts[j][0]) < dh and abs(pts[i][1] - pts[j][1]) < dp:
                return False
    # ... and barriers above the energy step between neighbouring grid nodes
    # across a valley (below it the sampled minima are noise)
    k = int(s.count)
    if k >= 2:
        h, p = s.h[:k], s.phi[:k]
        step = np.max(energy_bar(u, h + dh / 3, p) - s.energy[:k])
        rise = s.pass_energy[:k - 1] - np.maximum(s.energy[:k - 1], s.energy[1:k])
        if np.any(~(rise > step)):
            return False
    return True


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(valid_units())
@example((4, 1.0, 1.0, 1.0, 0.001))      # a = b and a near-zero valley: c~ = 0 at phi = 0 (found by hypothesis)
def test_stable_states_equal_independently_found_local_minima(args):
    n, a, b, c, beta = args
    u = Units(*args)
    s = stable_states(u)
    assume(_well_separated(u, s))
    ref = brute_force_minima(*args)
    ours = [(float(h), float(p), float(e), KINDS[k]) for h, p, e, k in zip(s.h, s.phi, s.energy, s.kind) if k >= 0]
    assert len(ours) == len(ref), (ours, ref)
    for (h, p, e, k), (hr, pr, er, kr) in zip(ours, ref):
        assert abs(h - hr) <= 1e-6 * c and abs(p - pr) <= 1e-6, (ours, ref)
        assert abs(e - er) <= 1e-9 * max(e, er) + 1e-14
        assert k == kr
