"""Numerically hard units, one test each, with the expected behaviour written down.

Every test here also runs under ``filterwarnings = error::RuntimeWarning``
(pyproject), so a NaN-producing division or an overflow fails it; the tests
that add cases also turn every other warning into an error.

The independent reference, :func:`mp_unit`, re-evaluates the paper's own
formulas -- (2.1), (2.3), (2.15)-(2.17) for the zero-energy states, (2.9) for
the saddle height and (2.2) for the energy -- in 50-digit arithmetic
(mpmath) from the very same double inputs, so it measures the error of the
code, not the rounding of the inputs.
"""

import warnings

import mpmath
import numpy as np
import pytest
from numpy.testing import assert_allclose

from cko import Units, analyze_unit, energy_bar, stable_states, zero_energy_states
from cko import tolerances as tol
from common import assert_matches_brute_force

DIGITS = 50


def mp_unit(n, a, b, c, beta):
    """The paper's closed forms at 50 digits, from the double inputs.

    Returns a dict: ``lam``, ``lam_minus_sn`` (``lambda - sin(pi/n)``),
    ``states``: ``[(phi_k, h_k^2)]`` from (2.15)-(2.17) (``asin(lambda) -
    pi/n`` and ``pi - asin(lambda) - pi/n``, whatever their domain),
    ``h0`` (the root of (2.9) on ``phi0``, None if none), ``barrier``
    (``Ubar(h0, phi0)``, (2.2) with ``k = EA / L``) and ``ubar(h, phi)``.
    All values are mpf.
    """
    with mpmath.workdps(DIGITS):
        N = mpmath.mpf(int(n))
        a, b, c, beta = (mpmath.mpf(float(x)) for x in (a, b, c, beta))
        sn = mpmath.sin(mpmath.pi / N)
        R, r = b / (2 * sn), a / (2 * sn)                                  # (2.3)
        d = mpmath.sqrt(b * b + c * c - 2 * b * c * mpmath.cos(beta))      # (2.1)
        lam = (b - 2 * c * mpmath.cos(beta)) * sn / a                      # below (2.15)
        states = []
        if lam <= 1:
            for phi in (mpmath.asin(lam) - mpmath.pi / N, mpmath.pi - mpmath.asin(lam) - mpmath.pi / N):
                states.append((phi, c * c - r * r - R * R + 2 * r * R * mpmath.cos(phi)))   # (2.16), (2.17)

        def lengths(h, phi):                                               # (2.4), (2.5)
            base = h * h + r * r + R * R
            return (mpmath.sqrt(base - 2 * r * R * mpmath.cos(phi)),
                    mpmath.sqrt(base - 2 * r * R * mpmath.cos(phi + 2 * mpmath.pi / N)))

        def ubar(h, phi):                                                  # (2.2) / (EA c)
            with mpmath.workdps(DIGITS):
                ct, dt = lengths(mpmath.mpf(h), mpmath.mpf(phi))
                return N / 2 * ((ct - c) ** 2 / c ** 2 + (dt - d) ** 2 / (c * d))

        phi0 = mpmath.pi / 2 - mpmath.pi / N

        def balance(h):                                                    # (2.9) / (EA h)
            ct, dt = lengths(h, phi0)
            return 1 / c - 1 / ct + 1 / d - 1 / dt

        h0 = barrier = None
        if balance(mpmath.mpf(0)) < 0:
            lo, hi = mpmath.mpf(0), c + d
            while balance(hi) < 0:
                hi *= 2
            for _ in range(4 * DIGITS):                                    # bisection: 2^-200 of the bracket
                mid = (lo + hi) / 2
                lo, hi = (mid, hi) if balance(mid) < 0 else (lo, mid)
            h0 = (lo + hi) / 2
            barrier = ubar(h0, phi0)
        return {"lam": lam, "lam_minus_sn": lam - sn, "states": states, "h0": h0, "barrier": barrier,
                "ubar": ubar, "phi_s": mpmath.pi - 2 * mpmath.pi / N}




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


@pytest.mark.slow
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


# ---------------------------------------------------------------------- a side nearly zero
@pytest.mark.parametrize("a, b", [(1e-8, 2.0), (2.0, 1e-8)])
def test_a_or_b_nearly_zero_cone_tip_unit(a, b):
    """A ring of radius ~1e-8 (the cell is nearly a triangle, a cone tip).

    Expected: bistable, two zero-energy states at the closed form (2.15)-(2.17)
    -- twists to their conditioning: ``lambda`` is ``(b - 2 c cos beta)
    sin(pi/n) / a``, and with a = 1e-8 the numerator cancels to 1e-8, so the
    rounding of ``cos beta`` (half an ulp) moves phi by up to
    ``(2 c |cos beta| sin(pi/n) / a) eps / cos(phi + pi/n)`` ~ 3e-8 (observed
    6e-10); with b = 1e-8 there is no cancellation and the bound is ~1e-15 --
    heights to 1e-12 relative -- and the barrier,
    tiny (~1e-19: the twist only acts through r R ~ 1e-8), to 1e-6 relative
    (the strain of a crease is a difference of squared lengths ~ c^2 against
    a change ~ r R, so ~ eps c^2 / (r R) ~ 1e-7 of it is rounding).  No NaN,
    no warning.
    """
    n, c, lam = 6, 5.0, 0.7
    sn = np.sin(np.pi / n)
    beta = float(np.arccos((b - lam * a / sn) / (2 * c)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = analyze_unit(n, a, b, c, beta)
    ref = mp_unit(n, a, b, c, beta)
    assert _finite(r) and r.classification == "bistable: two zero-energy states"
    eps = np.finfo(float).eps
    kappa = np.sqrt(1 - lam * lam)
    phi_tol = 4 * eps * (2 * c * abs(np.cos(beta)) * sn / a + 1) / kappa
    for s, (phi, h2) in zip(r.stable_states, ref["states"], strict=True):
        assert abs(s.phi - float(phi)) <= phi_tol
        assert s.h == pytest.approx(float(mpmath.sqrt(h2)), rel=1e-12)
        assert s.energy <= tol.ENERGY_ATOL
    assert 0 < r.barrier == pytest.approx(float(ref["barrier"]), rel=1e-6)
    assert r.saddle.h == pytest.approx(float(ref["h0"]), rel=1e-12)


@pytest.mark.parametrize("c", [1e-3, 1e-5, 1e-7])
def test_short_mountain_crease_on_wide_rings_keeps_its_height(c):
    """c << R (a = b = 1, R = r = 1, beta = 2): the layer is a sliver.

    Expected: one zero-energy state at the closed form, h1 ~ 0.88 c and
    phi1 ~ 0.48 c to 1e-12 relative (each), energy below ENERGY_ATOL.  (Before
    the fix the ``h^2 = 0`` tolerance was relative to ``c^2 + r^2 + R^2``, so
    at c = 1e-7 the state was flattened onto h = 0 and reported as
    'zero-energy' with Ubar = 0.81: a silently wrong number.)
    """
    n, a, b, beta = 6, 1.0, 1.0, 2.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = analyze_unit(n, a, b, c, beta)
    ref = mp_unit(n, a, b, c, beta)
    assert _finite(r)
    zero = [s for s in r.stable_states if s.kind == "zero-energy"]
    assert len(zero) == 1
    phi, h2 = ref["states"][0]
    assert zero[0].phi == pytest.approx(float(phi), rel=1e-12)
    assert zero[0].h == pytest.approx(float(mpmath.sqrt(h2)), rel=1e-12)
    assert zero[0].energy <= tol.ENERGY_ATOL
    assert ref["states"][1][1] < 0          # state 2 of (2.17) has h^2 < 0: rightly absent


# -------------------------------------------------- lambda within 1e-12 of sin(pi/n): remark 2.1
def _beta_for_lam_minus_sn(n, a, b, c, offset):
    """beta with lambda - sin(pi/n) = offset: cos(beta) = (b - a - offset a / sin(pi/n)) / (2 c)."""
    return float(np.arccos((b - a - offset * a / np.sin(np.pi / n)) / (2 * c)))


@pytest.mark.parametrize("offset", [-1e-12, 0.0, 1e-12])
def test_lambda_within_1e_12_of_sin_pi_n_is_the_isosceles_trapezoid(offset):
    """|lambda - sin(pi/n)| <= 1e-12 < LAMBDA_ATOL: an isosceles trapezoid (remark 2.1).

    Expected: flagged isosceles trapezoid and self-locking; two zero-energy
    states exactly at phi1 = 0 and phi2 = phi_s with the heights of (2.19)
    and (2.20) to 1e-12 relative (moving a twist by <= 1.2e-12 rad onto the
    wall changes h^2 by <= 2 r R sin(phi_s) 1.2e-12).
    """
    n, a, b, c = 6, 1.0, 2.0, 5.0
    beta = _beta_for_lam_minus_sn(n, a, b, c, offset)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = analyze_unit(n, a, b, c, beta)
    assert _finite(r) and r.flags["isosceles_trapezoid"] and r.flags["self_locking"]
    assert r.classification == "bistable: two zero-energy states"
    s1, s2 = r.stable_states
    R, rr = b / (2 * np.sin(np.pi / n)), a / (2 * np.sin(np.pi / n))
    assert s1.phi == 0.0 and s2.phi == pytest.approx(np.pi - 2 * np.pi / n, abs=1e-15)
    h1_219 = np.sqrt(c * c - rr * rr - R * R + 2 * rr * R)                                  # (2.19)
    h2_220 = np.sqrt(c * c - rr * rr - R * R - 2 * rr * R * np.cos(2 * np.pi / n))          # (2.20)
    assert s1.h == pytest.approx(h1_219, rel=1e-12) and s2.h == pytest.approx(h2_220, rel=1e-12)


@pytest.mark.parametrize("t", [1e-5, 1e-8, 1e-10])
def test_near_rectangle_twist_keeps_full_relative_accuracy(t):
    """a = b, beta = pi/2 + t: lambda - sin(pi/n) = 2 c sin(t) sin(pi/n) -> 0.

    Expected: phi1 (the distance of state 1 from the wall phi = 0) to 1e-13
    relative against the 50-digit closed form.  The textbook
    ``asin(lambda) - pi/n`` (and the previous ``phi0 - acos(lambda)``) lose
    ``log10(1 / t)`` digits: 1.3e-8 relative at t = 1e-8; the code forms
    ``lambda - sin(pi/n) = (b - a - 2 c cos beta) sin(pi/n) / a`` from the
    inputs (``Units.lam_minus_sin_pn``) and uses an ``atan2`` form of phi1.
    """
    n, a, b, c = 6, 1.0, 1.0, 1.0
    beta = np.pi / 2 + t
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        h, phi = zero_energy_states(Units(n, a, b, c, beta))
    ref = mp_unit(n, a, b, c, beta)
    phi1, h1sq = ref["states"][0]
    assert float(phi[0]) == pytest.approx(float(phi1), rel=1e-13)
    assert float(h[0]) == pytest.approx(float(mpmath.sqrt(h1sq)), rel=1e-13)
    naive = np.arcsin(float(Units(n, a, b, c, beta).lam)) - np.pi / n
    if t <= 1e-8:                                   # the gain is real: the naive form is far off
        assert abs(naive - float(phi1)) > 1e3 * abs(float(phi[0]) - float(phi1))


# ----------------------------------------------------------------------------- near the lock
@pytest.mark.parametrize("gap", [1e-4, 1e-7, 1e-10])
def test_second_state_just_short_of_the_lock_phi_s(gap):
    """phi2 = phi_s - gap (lambda = sin(pi/n + gap)), gap >> ANGLE_ATOL.

    Expected: bistable with two zero-energy states; phi2 within 4 ulps of
    the 50-digit phi2 (so phi_s - phi2 is right to ~1e-15 rad: gap = 1e-10
    keeps 5 digits), strictly below phi_s, not flagged self-locking (the
    lock needs phi_s - phi2 <= ANGLE_ATOL), no extra contact state on the
    wall, h2 to 1e-12 relative.
    """
    n, a, b, c = 6, 1.0, 2.0, 5.0
    sn = np.sin(np.pi / n)
    lam_minus_sn = np.sin(np.pi / n + gap) - sn
    beta = _beta_for_lam_minus_sn(n, a, b, c, lam_minus_sn)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = analyze_unit(n, a, b, c, beta)
    ref = mp_unit(n, a, b, c, beta)
    phi_s = np.pi - 2 * np.pi / n
    assert _finite(r) and r.classification == "bistable: two zero-energy states"
    assert not r.flags["self_locking"] and not r.flags["isosceles_trapezoid"]
    s1, s2 = r.stable_states
    ref_phi2, ref_h2 = ref["states"][1]
    assert abs(s2.phi - float(ref_phi2)) <= 4 * np.spacing(phi_s)
    assert s2.phi < phi_s
    assert float(ref["phi_s"] - ref_phi2) == pytest.approx(gap, rel=1e-3)     # the case is what it claims
    assert s2.h == pytest.approx(float(mpmath.sqrt(ref_h2)), rel=1e-12)
    assert s1.phi == pytest.approx(float(ref["states"][0][0]), rel=1e-12)     # = gap too: near the wall phi = 0


# ------------------------------------------------------------------------ extreme aspect ratios
@pytest.mark.parametrize("args", [
    (6, 1.0, 2.0, 1e4, 0.8),          # slender: c = 5e3 R, creases nearly vertical
    (8, 1.0, 1.0 + 1e-5, 1e-4, None),  # squat: c = 1e-4 R, rings nearly equal (|R - r| < c)
    (6, 1e-4, 1.0, 3.0, 0.6),          # a / b = 1e-4: a cone far from a cylinder
])
def test_extreme_aspect_ratios(args):
    """Slender (c / R = 5e3), squat (c / R = 1e-4) and a / b = 1e-4 units.

    Expected: every zero-energy state of (2.15)-(2.17) that lies in the
    domain with h^2 > 0 is found, twists to 1e-12 rad and heights to 1e-12
    relative; the saddle height (2.9) to 1e-11 relative and the barrier to
    1e-6 relative when the unit is bistable (rounding of the strains, see the
    cone-tip test).  No NaN, no warning.
    """
    n, a, b, c, lam = args
    beta = 2.0 if lam is None else float(np.arccos((b - lam * a / np.sin(np.pi / n)) / (2 * c)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = analyze_unit(n, a, b, c, beta)
    ref = mp_unit(n, a, b, c, beta)
    assert _finite(r)
    phi_s = float(ref["phi_s"])
    expected = [(float(p), float(mpmath.sqrt(h2))) for p, h2 in ref["states"] if h2 > 0 and 0 <= p <= phi_s]
    found = [(s.phi, s.h) for s in r.stable_states if s.kind == "zero-energy"]
    assert len(found) == len(expected) >= 1
    for (p, h), (pe, he) in zip(found, expected):
        assert abs(p - pe) <= 1e-12 and h == pytest.approx(he, rel=1e-12)
    if r.barrier is not None and len(found) == 2:
        assert r.saddle.h == pytest.approx(float(ref["h0"]), rel=1e-11)
        assert r.barrier == pytest.approx(float(ref["barrier"]), rel=1e-6)
