"""Numerically hard designs through ``cko.solve``, one test each, expected behaviour written down.

Each test either gets a correct design -- checked against an independent
reference: the paper's equations (3.2)-(3.5), (3.6), (3.7) and (3.9)-(3.10)
re-evaluated from the returned tessellation in 50-digit arithmetic (mpmath),
and the barrier (2.2) at the saddle (2.9) from :func:`test_hard_cases.mp_unit`
-- or a refusal whose message names the layer (or field) and the condition.
Every solve runs with all warnings turned into errors.
"""

import re
import warnings

import mpmath
import numpy as np
import pytest

from cko import InfeasibleDesignError, SpecError, solve, stable_states
from cko import tolerances as tol
from cko.design.energy_programming import first_layer_branches
from test_hard_cases import DIGITS, mp_unit

#: Residual bound of (3.2)-(3.5), (3.6), (3.7), (3.9) re-evaluated at 50
#: digits from the stored doubles: every stored value is rounded once
#: (~1e-16 relative) and the equations have condition numbers of a few tens
#: at most for these designs, so 1e-12 leaves two orders of margin while any
#: real error of a solver (>= DESIGN_RTOL = 1e-9) is caught.
RESIDUAL_TOL = 1e-12


def _solve(spec):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return solve(spec)


def surface_spec(name, n, m, surface, developable=False, **extra):
    return {"name": name, "kind": "surface", "n": n, "layers": m, "developable": developable,
            "surface": surface, **extra}


def mp_residuals(t):
    """Worst residuals of the paper's design equations at 50 digits, from the tessellation's doubles.

    Returns a dict: ``3.2`` and ``3.4`` relative to ``c_i``; ``3.3``, ``3.5``
    (sines, dimensionless); ``3.9``: spread of ``alpha_i + beta_i`` with
    ``alpha`` by (3.10) (radians); ``S``: the angle sums.
    """
    with mpmath.workdps(DIGITS):
        N = mpmath.mpf(int(t.n))
        sn = mpmath.sin(mpmath.pi / N)
        worst = {"3.2": 0, "3.3": 0, "3.4": 0, "3.5": 0}
        S = []
        for i in range(t.m):
            b, a, c, beta = (mpmath.mpf(float(x)) for x in (t.b[i], t.b[i + 1], t.c[i], t.beta[i]))
            Ri, Rj = b / (2 * sn), a / (2 * sn)
            rhs = (b - 2 * c * mpmath.cos(beta)) / a * sn
            for key_c, key_s, h, phi in (("3.2", "3.3", t.h1[i], t.phi1[i]), ("3.4", "3.5", t.h2[i], t.phi2[i])):
                h, phi = mpmath.mpf(float(h)), mpmath.mpf(float(phi))
                res_c = abs(mpmath.sqrt(h * h + Ri * Ri + Rj * Rj - 2 * Ri * Rj * mpmath.cos(phi)) - c) / c
                res_s = abs(mpmath.sin(phi + mpmath.pi / N) - rhs)
                worst[key_c] = max(worst[key_c], res_c)
                worst[key_s] = max(worst[key_s], res_s)
            d = mpmath.sqrt(b * b + c * c - 2 * b * c * mpmath.cos(beta))
            alpha = (mpmath.acos((b * b + d * d - c * c) / (2 * b * d))
                     + mpmath.acos((c * c + d * d - a * a) / (2 * c * d)))          # (3.10)
            S.append(alpha + beta)
        out = {k: float(v) for k, v in worst.items()}
        out["3.9"] = float(max(S) - min(S))
        out["S"] = [float(x) for x in S]
        return out


def assert_exact_design(r, radius_mp=None, developable=False):
    """Every check passed, and (3.2)-(3.7), (3.9) hold at 50 digits to RESIDUAL_TOL.

    ``radius_mp(z)``: the generator in mpmath, for (3.7) at the ring heights.
    """
    assert r.passed, [c for c in r.checks if not c.passed]
    t = r.tessellation
    for x in (t.c, t.beta, t.phi1, t.phi2, t.h0, t.barrier, t.radii):
        assert np.all(np.isfinite(x))
    res = mp_residuals(t)
    for key in ("3.2", "3.3", "3.4", "3.5"):
        assert res[key] <= RESIDUAL_TOL, (key, res[key])
    if developable:
        assert res["3.9"] <= RESIDUAL_TOL
    z = t.ring_heights(1)
    span = float(r.spec["surface"]["z"][1]) - float(r.spec["surface"]["z"][0])
    assert abs(float(np.sum(t.h1)) - span) <= RESIDUAL_TOL * span                          # (3.6)
    if radius_mp is not None:
        with mpmath.workdps(DIGITS):
            for zi, Ri in zip(z, t.radii):                                                  # (3.7)
                assert abs(float(radius_mp(mpmath.mpf(float(zi)))) / Ri - 1) <= RESIDUAL_TOL
    # the unit model finds exactly the two designed zero-energy states in every layer
    s = stable_states(t.units)
    assert np.all(s.count == 2) and np.all(s.kind == 0)
    return res


HYPERBOLOID = {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}                     # figure 8a


def mp_hyperboloid(z):
    return 3 * mpmath.sqrt(1 + 3 * z ** 2 / 25)


CONE = {"radius": "(18 - z)/2", "z": [0, 12]}                                       # figure 10c, 2 rho + z = 18


def mp_cone(z):
    return (18 - z) / 2


# --------------------------------------------------------------------------------- n = 3, 200
@pytest.mark.slow
@pytest.mark.parametrize("n", [3, 200])
@pytest.mark.parametrize("developable", [False, True])
def test_n_3_and_n_200_designs_are_exact(n, developable):
    """n = 3 (triangular rings) and n = 200 (pi/n = 0.0157: phi_s -> pi, cells ~ 0.1 wide).

    Expected: the figure 8a hyperboloid (non-developable) and the figure 10c
    cone (developable) are designed exactly: every check passes and
    (3.2)-(3.7), (3.9) hold at 50 digits to 1e-12.
    """
    if developable:
        r = _solve(surface_spec("cone", n, 6, CONE, developable=True))
        assert_exact_design(r, mp_cone, developable=True)
    else:
        r = _solve(surface_spec("hyperboloid", n, 6, HYPERBOLOID))
        assert_exact_design(r, mp_hyperboloid)


# ---------------------------------------------------------------------------- scales 1e-6, 1e6
@pytest.mark.parametrize("scale", [1e-6, 1e6])
@pytest.mark.parametrize("developable", [False, True])
def test_design_lengths_scaled_by_1e_6_and_1e6_scale_the_results(scale, developable):
    """All lengths of the spec times 1e-6 or 1e6.

    Expected: the same design scaled: radii, heights, creases and saddle
    heights times ``scale`` to 1e-12 relative, angles equal to 1e-12 rad,
    dimensionless barriers U/(EA c_1) equal to 1e-10 relative (a barrier is a
    squared strain, ~1e-6 of c, so the rounding of the lengths enters
    squared), every check still passing.  (Every tolerance is relative.)
    """
    if developable:
        base, scaled = CONE, {"radius": f"(18*{scale!r} - z)/2", "z": [0, 12 * scale]}
    else:
        base = HYPERBOLOID
        scaled = {"radius": f"{scale!r}*3*sqrt(1 + 3*(z/{scale!r})**2/25)", "z": [-5 * scale, 5 * scale]}
    r0 = _solve(surface_spec("base", 10, 6, base, developable=developable))
    r1 = _solve(surface_spec("scaled", 10, 6, scaled, developable=developable))
    assert r1.passed, [c for c in r1.checks if not c.passed]
    t0, t1 = r0.tessellation, r1.tessellation
    for name in ("radii", "h1", "h2", "c", "h0", "d"):
        a0, a1 = np.asarray(getattr(t0, name)), np.asarray(getattr(t1, name))
        np.testing.assert_allclose(a1, scale * a0, rtol=1e-12, atol=0, err_msg=name)
    for name in ("beta", "phi1", "phi2", "phi0"):
        np.testing.assert_allclose(getattr(t1, name), getattr(t0, name), rtol=0, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(t1.barrier, t0.barrier, rtol=1e-10)


# --------------------------------------------------------------------------------- thin layers
def test_thin_layers_h1_over_R_0_03_are_exact_and_bistable():
    """m = 10 layers of h1 = 0.1 on rings of radius ~3 (h1 / R = 0.033).

    Expected: exact design (checks pass, (3.2)-(3.7) at 50 digits to 1e-12);
    1 - lambda ~ 4e-8, so the two states are only 2 delta ~ 6e-4 rad apart:
    their separation ``phi2 - phi1`` must equal the 50-digit
    ``pi - 2 pi/n - 2 (acos(x) - pi/n)``, ``x = (h1^2 - h2^2) / (4 R_i R_(i+1) cos(pi/n))``
    (reduction 1), to 1e-9 relative, and the barriers must be positive.
    """
    surface = {"radius": "3 + 0.1*z", "z": [0, 1]}
    r = _solve(surface_spec("thin", 10, 10, surface))
    assert_exact_design(r, lambda z: 3 + z / 10)
    t = r.tessellation
    with mpmath.workdps(DIGITS):
        cn = mpmath.cos(mpmath.pi / 10)
        for i in range(t.m):
            Ri, Rj = (mpmath.mpf(float(x)) for x in t.radii[i:i + 2])
            x = (mpmath.mpf(float(t.h1[i])) ** 2 - mpmath.mpf(float(t.h2[i])) ** 2) / (4 * Ri * Rj * cn)
            sep = mpmath.pi - 2 * mpmath.acos(x)                    # phi2 - phi1 = phi_s - 2 phi1
            assert float(t.phi2[i] - t.phi1[i]) == pytest.approx(float(sep), rel=1e-9)
    assert np.all(t.barrier > 0)


def test_layers_too_thin_to_be_bistable_are_refused_naming_layer_and_condition():
    """m = 100 layers of h1 = 0.01 on radius ~3 (h1 / R = 3e-3).

    Expected: InfeasibleDesignError: 'layer 1: too thin to be bistable',
    1 - lambda ~ 4e-12 <= LAMBDA_ATOL (the two states 6e-6 rad apart are one
    state of the model, (2.18)), with the smallest h1^2 - h2^2 that works.
    (Before the fix the design was returned with a failed check of value inf.)
    """
    with pytest.raises(InfeasibleDesignError) as info:
        _solve(surface_spec("too-thin", 10, 100, {"radius": "3 + 0.1*z", "z": [0, 1]}))
    msg = str(info.value)
    assert msg.startswith("design 'too-thin': layer 1: too thin to be bistable")
    assert "1 - lambda = 4.26e-12 <= 1e-11" in msg and "h1^2 - h2^2 must exceed" in msg


@pytest.mark.parametrize("side", [+1, -1])
def test_thin_layer_at_the_merging_threshold(side):
    """One layer on a cylinder of radius 3 with 1 - lambda = LAMBDA_ATOL (1 +- 0.4 %).

    Expected: just above the threshold an exact, bistable design (checks
    pass); just below, the refusal of the previous test.  The threshold is
    computed here independently: 1 - sqrt(1 - x^2) = LAMBDA_ATOL,
    x = h1^2 / (4 R^2 cos(pi/n)).
    """
    n, R = 10, 3.0
    x_min = np.sqrt(1 - (1 - tol.LAMBDA_ATOL) ** 2)
    H = float(np.sqrt(x_min * 4 * R * R * np.cos(np.pi / n)) * (1 + side * 1e-3))
    spec = surface_spec("threshold", n, 1, {"radius": 3, "z": [0, H]})
    if side > 0:
        r = _solve(spec)
        assert_exact_design(r, lambda z: mpmath.mpf(3))
        assert float(r.tessellation.units.one_minus_lam[0]) > tol.LAMBDA_ATOL
    else:
        with pytest.raises(InfeasibleDesignError, match="layer 1: too thin to be bistable"):
            _solve(spec)


def test_developable_design_with_a_layer_too_thin_is_refused():
    """Developable cone, 30 layers on z in [0, 1] at radius ~9 (h1 / R ~ 4e-3).

    Expected: the exact developable design exists but its layers have
    1 - lambda ~ 7e-12: refused, naming the layer and the condition (before:
    returned with a failed 'bistable as designed' check of value inf).
    """
    with pytest.raises(InfeasibleDesignError, match=r"not bistable: layer \d+: too thin to be bistable"):
        _solve(surface_spec("thin-dev", 10, 30, {"radius": "(18 - z)/2", "z": [0, 1]}, developable=True))


# --------------------------------------------------------------------------------- tall layers
N_TALL = 6
CN = np.cos(np.pi / N_TALL)
H_LIMIT = float(np.sqrt(4 * 2.0 * 1.0) * CN)            # h1^2 = 4 R_1 R_2 cos^2(pi/n), R = 2 -> 1, h2 = 0


def tall_spec(H):
    H = float(H)
    return surface_spec("tall", N_TALL, 1, {"radius": f"2 - z/{H!r}", "z": [0.0, H]})


@pytest.mark.parametrize("inside", [0.0, 1e-9, 1e-6])
def test_tall_layer_at_and_just_inside_the_limit(inside):
    """h1^2 = 4 R_1 R_2 cos^2(pi/n) (1 - 2 inside): phi1 -> 0, at the limit an isosceles trapezoid.

    Expected: exact design; phi1 equals the 50-digit ``acos(x) - pi/n`` of
    reduction 1 to ``8 eps cot(pi/n)`` absolute (the problem's own
    conditioning: dphi1/dx = -1/sin(phi1 + pi/n)); at the limit phi1 = 0
    exactly, c = c_fs (flat-foldable, case 1: the folded state h2 = 0 is the
    lock phi_s), every check passing.  (Before the fix, the limit itself came
    out as phi1 = -2e-16 and was refused as a negative twist, and the energy
    solver lost the top of its barrier range there.)
    """
    H = H_LIMIT * (1 - inside)
    r = _solve(tall_spec(H))
    assert_exact_design(r, lambda z: 2 - z / mpmath.mpf(H))
    t = r.tessellation
    with mpmath.workdps(DIGITS):
        x = mpmath.mpf(H) ** 2 / (4 * mpmath.mpf(float(t.radii[0])) * mpmath.mpf(float(t.radii[1]))
                                  * mpmath.cos(mpmath.pi / N_TALL))
        phi1 = mpmath.acos(x) - mpmath.pi / N_TALL if x <= 1 else mpmath.mpf(0)
    eps = np.finfo(float).eps
    assert abs(float(t.phi1[0]) - max(float(phi1), 0.0)) <= 8 * eps / np.tan(np.pi / N_TALL)
    if inside == 0.0:
        assert t.phi1[0] == 0.0 and bool(t.units.is_trapezoid[0]) and bool(t.units.is_flat_foldable[0])


def test_tall_layer_outside_by_rounding_only_is_the_limit():
    """h1 = limit (1 + 1e-14): phi1 = -3e-14, within ANGLE_ATOL of 0.

    Expected: the rounding of the limit: designed at phi1 = 0 (isosceles
    trapezoid), every check passing, not refused.
    """
    r = _solve(tall_spec(H_LIMIT * (1 + 1e-14)))
    assert r.passed and r.tessellation.phi1[0] == 0.0


@pytest.mark.parametrize("H, why", [
    (H_LIMIT * (1 + 1e-9), "the deployed twist phi1 would be negative"),
    (float(np.sqrt(8 * CN)) * 0.99, "the deployed twist phi1 would be negative"),   # between cos^2 and cos
    (float(np.sqrt(8 * CN)) * 1.01, "so (3.2)-(3.5) have no real twist"),           # beyond cos
])
def test_tall_layer_outside_the_limit_is_refused(H, why):
    """h1^2 > 4 R_1 R_2 cos^2(pi/n) by 2e-9 relative, and far beyond.

    Expected: InfeasibleDesignError naming layer 1 and the condition, with
    enough digits to tell the two sides apart (before: 'h1^2 - h2^2 = 6
    exceeds ... = 6'), and the relative excess.  Note: the issue's
    ``h1^2 <= 4 R_i R_(i+1) cos(pi/n)`` is where (3.3) has a real twist at all;
    the domain 0 <= phi (2.6) needs ``cos^2(pi/n)``, the condition enforced.
    """
    with pytest.raises(InfeasibleDesignError) as info:
        _solve(tall_spec(H))
    msg = str(info.value)
    assert msg.startswith("design 'tall': layer 1: h1^2 - h2^2 = ")
    assert "exceeds 4 R_i R_(i+1) cos^2(pi/n)" in msg and why in msg
    k, lim = (float(v) for v in re.search(r"h1\^2 - h2\^2 = (\S+) exceeds .* = (\S+) by", msg).groups())
    assert k > lim


def test_tall_middle_layer_is_named():
    """Cylinder R = 1, n = 6, heights [0.5, 1.8, 0.5]: layer 2 exceeds 2 cos(pi/6) = 1.732.

    Expected: InfeasibleDesignError naming layer 2.
    """
    spec = surface_spec("tall-middle", 6, 3, {"radius": 1, "z": [0, 2.8]}, heights={"deployed": [0.5, 1.8, 0.5]})
    with pytest.raises(InfeasibleDesignError, match=r"design 'tall-middle': layer 2: h1\^2 - h2\^2 = 3.24 exceeds"):
        _solve(spec)


# ------------------------------------------------------------------- vertical tangents, R -> 0
@pytest.mark.parametrize("developable", [False, True])
def test_sphere_cap_up_to_a_nearly_vertical_tangent(developable):
    """R = sqrt(1 - z^2) on [0, 0.999]: dR/dz = -22 at the top, R_top = 0.045.

    Expected: exact designs (checks pass; rings on the sphere, (3.7), at 50
    digits to 1e-12; (3.9) for the developable one).
    """
    r = _solve(surface_spec("cap", 10, 6, {"radius": "sqrt(1 - z**2)", "z": [0, 0.999]}, developable=developable))
    assert_exact_design(r, lambda z: mpmath.sqrt(1 - z * z), developable=developable)


def test_implicit_sphere_cap_matches_the_explicit_one():
    """The same cap as ``rho^2 + z^2 - 1 = 0``: the implicit root near the double root at z = 1.

    Expected: the same rings to 1e-12 relative (each is a root of f polished
    to ~1e-16; 1 - z^2 ~ 2e-3 at the top costs ~3 digits).
    """
    r0 = _solve(surface_spec("cap", 10, 6, {"radius": "sqrt(1 - z**2)", "z": [0, 0.999]}))
    r1 = _solve(surface_spec("cap", 10, 6, {"implicit": "rho**2 + z**2 - 1", "rho_range": [0, 2], "z": [0, 0.999]}))
    assert r1.passed
    np.testing.assert_allclose(r1.tessellation.radii, r0.tessellation.radii, rtol=1e-12)


def test_sphere_cap_to_the_pole_with_too_small_a_top_ring_is_refused():
    """R = sqrt(1 - z^2) on [0, 1 - 1e-9]: R_top = 4.5e-5, far too small for h1 = 1/6.

    Expected: InfeasibleDesignError naming layer 6 and the twist condition.
    """
    with pytest.raises(InfeasibleDesignError, match=r"design 'pole': layer 6: h1\^2 - h2\^2 = .* exceeds"):
        _solve(surface_spec("pole", 10, 6, {"radius": "sqrt(1 - z**2)", "z": [0, 1 - 1e-9]}))


def test_sphere_cap_reaching_radius_zero_is_a_spec_error():
    """R = sqrt(1 - z^2) on [0, 1]: R(1) = 0.

    Expected: SpecError naming the design and the field (surface), with the
    height where the radius is not positive.
    """
    with pytest.raises(SpecError, match=r"design 'pole': surface: the radius must be finite and > 0 .* z = 1 "):
        _solve(surface_spec("pole", 10, 6, {"radius": "sqrt(1 - z**2)", "z": [0, 1]}))


@pytest.mark.parametrize("developable", [False, True])
def test_radius_near_zero_at_the_bottom_is_refused(developable):
    """R = 1e-9 + z on [0, 1]: a cone tip of radius 1e-9.

    Expected: InfeasibleDesignError naming layer 1 and the twist condition
    (a ring of radius 1e-9 cannot carry a layer of height 1/6); the
    developable design says that no exact one exists and why the
    least-squares search has no start.
    """
    spec = surface_spec("tip", 10, 6, {"radius": "1e-9 + z", "z": [0, 1]}, developable=developable)
    with pytest.raises(InfeasibleDesignError) as info:
        _solve(spec)
    msg = str(info.value)
    assert "layer 1: h1^2 - h2^2 = 0.0277777777778 exceeds 4 R_i R_(i+1) cos^2(pi/n)" in msg
    if developable:
        assert "no exact developable design" in msg and "least-squares" in msg


# ------------------------------------------------------------------ energy targets at the edge
N_E, H1_E, H2_E = 10, 0.8, 0.0


def mp_layer1_range_ends(n, h1, h2, guess_R):
    """The ends of layer 1's barrier range (c_1 = 1), at 50 digits.

    Top: phi1 = 0 (isosceles trapezoid): R_1 R_2 = (h1^2 - h2^2) / (4 cos^2(pi/n)),
    R_1 - R_2 = sqrt(1 - h1^2) from (3.2).  Bottom: R_1 = R_2 = R (a cylinder)
    with c_1 = 1: 1 = h1^2 + 4 R^2 sin^2(phi1 / 2), cos(phi1 + pi/n) = (h1^2 - h2^2) / (4 R^2 cos(pi/n)),
    polished from ``guess_R``.  Each geometry then by reduction 1 and the
    barrier by :func:`mp_unit`.
    """
    with mpmath.workdps(DIGITS):
        N = mpmath.mpf(n)
        sn, cn = mpmath.sin(mpmath.pi / N), mpmath.cos(mpmath.pi / N)
        h1, h2 = mpmath.mpf(h1), mpmath.mpf(h2)

        def unit_of(R1, R2):
            x = (h1 ** 2 - h2 ** 2) / (4 * R1 * R2 * cn)
            phi1 = mpmath.acos(x) - mpmath.pi / N
            lam = mpmath.sin(phi1 + mpmath.pi / N)
            c = mpmath.sqrt(h1 ** 2 + R1 ** 2 + R2 ** 2 - 2 * R1 * R2 * mpmath.cos(phi1))
            beta = mpmath.acos((R1 * sn - lam * R2) / c)
            return (n, float(2 * R2 * sn), float(2 * R1 * sn), float(c), float(beta)), c

        P = (h1 ** 2 - h2 ** 2) / (4 * cn ** 2)
        D = mpmath.sqrt(1 - h1 ** 2)
        R1 = (D + mpmath.sqrt(D * D + 4 * P)) / 2
        top_args, _ = unit_of(R1, R1 - D)

        def c_minus_1(R):
            x = (h1 ** 2 - h2 ** 2) / (4 * R * R * cn)
            return h1 ** 2 + 4 * R * R * mpmath.sin((mpmath.acos(x) - mpmath.pi / N) / 2) ** 2 - 1

        R = mpmath.findroot(c_minus_1, mpmath.mpf(guess_R))
        bottom_args, _ = unit_of(R, R)
    return float(mp_unit(*bottom_args)["barrier"]), float(mp_unit(*top_args)["barrier"])


def energy_spec(name, targets, n=N_E):
    return {"name": name, "kind": "energy", "n": n,
            "targets": [{"h1": h1, "h2": h2, "barrier": b} for h1, h2, b in targets]}


def assert_targets_met_independently(r, targets, rtol):
    """Barriers from the 50-digit saddle of each returned layer (times c_i / c_1) and heights
    from the 50-digit zero-energy states equal the targets (c_1 = 1)."""
    assert r.passed, [c for c in r.checks if not c.passed]
    t = r.tessellation
    assert t.c[0] == pytest.approx(1.0, rel=1e-14)
    for i, (h1, h2, b) in enumerate(targets):
        ref = mp_unit(t.n, t.b[i + 1], t.b[i], t.c[i], t.beta[i])
        assert float(ref["barrier"]) * t.c[i] == pytest.approx(b, rel=rtol)
        hs = sorted((float(mpmath.sqrt(max(h, 0))) for _, h in ref["states"]), reverse=True)
        assert hs[0] == pytest.approx(h1, abs=1e-12) and hs[1] == pytest.approx(h2, abs=1e-6 if h2 == 0 else 1e-12)


@pytest.fixture(scope="module")
def layer1_range():
    """cko's reachable barrier range of layer 1 (n = 10, h1 = 0.8, h2 = 0) and the 50-digit ends."""
    _, (lo, hi) = first_layer_branches(N_E, H1_E, H2_E, 1e-3)
    roots, _ = first_layer_branches(N_E, H1_E, H2_E, lo * (1 + 1e-9))
    mp_lo, mp_hi = mp_layer1_range_ends(N_E, H1_E, H2_E, roots[0][0])
    return lo, hi, mp_lo, mp_hi


def test_layer1_reachable_range_ends_are_right(layer1_range):
    """Expected: the reported range [lo, hi] is the exact one: its ends (the cylinder
    R_1 = R_2 and the isosceles trapezoid phi1 = 0) equal the 50-digit barriers to 1e-10."""
    lo, hi, mp_lo, mp_hi = layer1_range
    assert lo == pytest.approx(mp_lo, rel=1e-10) and hi == pytest.approx(mp_hi, rel=1e-10)


@pytest.mark.parametrize("end, rel", [("lo", 1e-9), ("lo", 1e-6), ("hi", 1e-9), ("hi", 1e-6)])
def test_barrier_target_just_inside_the_reachable_range_is_met(layer1_range, end, rel):
    """Target = range end moved inside by 1e-9 or 1e-6 (relative).

    Expected: a design; its barrier, re-evaluated at 50 digits from the
    returned geometry (saddle (2.9), energy (2.2)), equals the target to
    1e-9 relative; its states are at h1 = 0.8 (to 1e-12) and h2 = 0 (to
    1e-6: a state on the folded-flat plane, sqrt of a rounded h^2 ~ 1e-16).
    """
    lo, hi, _, _ = layer1_range
    target = lo * (1 + rel) if end == "lo" else hi * (1 - rel)
    r = _solve(energy_spec("edge", [(H1_E, H2_E, target)]))
    assert_targets_met_independently(r, [(H1_E, H2_E, target)], rtol=1e-9)


@pytest.mark.parametrize("end", ["lo", "hi"])
def test_barrier_target_just_outside_the_reachable_range_is_refused(layer1_range, end):
    """Target = range end moved outside by 1e-6 (relative).

    Expected: InfeasibleDesignError naming layer 1, printing the target and
    the achievable range with 12 digits (before: 6, so a target 1e-6 outside
    printed as equal to the end of the range), the range's ends right to 1e-10.
    """
    lo, hi, mp_lo, mp_hi = layer1_range
    target = lo * (1 - 1e-6) if end == "lo" else hi * (1 + 1e-6)
    with pytest.raises(InfeasibleDesignError) as info:
        _solve(energy_spec("edge", [(H1_E, H2_E, target)]))
    msg = str(info.value)
    assert msg.startswith(f"design 'edge': layer 1: barrier {target:.12g} is not reachable")
    a, b = (float(v) for v in msg.split("[")[-1].rstrip("]").split(","))
    assert a == pytest.approx(mp_lo, rel=1e-10) and b == pytest.approx(mp_hi, rel=1e-10)
    assert not (a <= target <= b)


def test_second_layer_barrier_near_its_trapezoid_end_is_reachable():
    """n = 8, layer 1 (0.8, 0, 6e-4) as in figure 12b, layer 2 (0.6, 0, 8.5e-3).

    On the branch R_2 = 0.6837 the second layer's barrier rises to 8.977e-3
    at its smallest top ring (phi1 = 0).  Before the fix that end evaluated
    to phi1 = -2e-16, was dropped, and the range stopped at the next sample,
    7.84e-3: the target was refused as unreachable.  Expected: a design
    meeting both targets to 1e-9, checked at 50 digits; and a target above
    the 50-digit top end is refused with that end in the message to 1e-9.
    """
    targets = [(0.8, 0.0, 6e-4), (0.6, 0.0, 8.5e-3)]
    r = _solve(energy_spec("layer2", targets, n=8))
    assert_targets_met_independently(r, targets, rtol=1e-9)
    # the top end of layer 2's range, over the two branches of layer 1: phi1 = 0 on its smallest top ring
    roots, _ = first_layer_branches(8, 0.8, 0.0, 6e-4)
    tops = []
    with mpmath.workdps(DIGITS):
        sn, cn = mpmath.sin(mpmath.pi / 8), mpmath.cos(mpmath.pi / 8)
        h1 = mpmath.mpf(0.8)
        for R1, R2 in roots:
            R1, R2 = mpmath.mpf(R1), mpmath.mpf(R2)
            phi1 = mpmath.acos(h1 ** 2 / (4 * R1 * R2 * cn)) - mpmath.pi / 8          # reduction 1, h2 = 0
            c1 = mpmath.sqrt(h1 ** 2 + R1 ** 2 + R2 ** 2 - 2 * R1 * R2 * mpmath.cos(phi1))   # (3.2)
            assert float(c1) == pytest.approx(1.0, rel=1e-13)          # layer 1 really has c_1 = 1
            R3 = mpmath.mpf(0.36) / (4 * R2 * cn ** 2)               # phi1 = 0
            c = mpmath.sqrt(mpmath.mpf(0.36) + (R2 - R3) ** 2)
            beta = mpmath.acos((R2 - R3) * sn / c)
            tops.append(float(mp_unit(8, float(2 * R3 * sn), float(2 * R2 * sn), float(c), float(beta))["barrier"] * c))
    top = max(tops)
    assert 8.5e-3 < top
    with pytest.raises(InfeasibleDesignError) as info:
        _solve(energy_spec("layer2", [targets[0], (0.6, 0.0, top * (1 + 1e-6))], n=8))
    hi = float(str(info.value).split("[")[-1].split("]")[0].split(",")[1])
    assert "layer 2: barrier" in str(info.value) and hi == pytest.approx(top, rel=1e-9)


# ---------------------------------------------------------------------------------- m = 200
@pytest.mark.slow
def test_200_layer_non_developable_hyperboloid_is_exact():
    """Figure 8a with m = 200 layers (h1 = 0.05, 1 - lambda ~ 3e-9).

    Expected: exact design, (3.2)-(3.7) at 50 digits to 1e-12 in all 200
    layers, every check passing (the unit model separates all 400 states),
    the barriers positive and those of the first, middle and last layer
    equal to the 50-digit saddle energy to 1e-6 (a barrier ~1e-20 is a
    squared strain ~1e-10 of c: its last 6 digits are rounding).
    """
    r = _solve(surface_spec("hyperboloid-200", 10, 200, HYPERBOLOID))
    assert_exact_design(r, mp_hyperboloid)
    t = r.tessellation
    assert t.m == 200 and np.all(t.barrier > 0)
    for i in (0, 100, 199):
        ref = mp_unit(t.n, t.b[i + 1], t.b[i], t.c[i], t.beta[i])
        assert t.barrier[i] == pytest.approx(float(ref["barrier"]) * t.c[i] / t.c[0], rel=1e-6)


@pytest.mark.slow
def test_200_layer_developable_cone_is_exact():
    """Figure 10c cone with m = 200 layers, developable.

    Expected: an exact developable design: (3.9) with alpha from (3.10)
    holds at 50 digits to 1e-12 across all 200 layers, (3.2)-(3.7) to 1e-12,
    every check passing.
    """
    r = _solve(surface_spec("cone-200", 10, 200, CONE, developable=True))
    assert r.solver["method"].startswith("shooting")
    res = assert_exact_design(r, mp_cone, developable=True)
    assert len(res["S"]) == 200
