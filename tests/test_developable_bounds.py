"""The least-squares fallback of developable design: the previous implementation's designs, bounded by
evaluation counts.

The batched march (:func:`cko.design.developable._march_rings`) replaced a
march of one parameter vector at a time with a 400-point scan and a
bracketed root per layer, and a finite-difference Jacobian of ``m + 1`` such
marches.  The previous implementation is kept here as the reference.
"""

import numpy as np
import pytest

from cko import SpecError, solve
from cko.design import developable as D
from cko.design.nondevelopable import (_solve_nondevelopable, layer_geometry, natural_exponent, scaled_surface)
from cko.model.roots import bracketed_root
from cko.design.surface import TargetSurface
from cko.model.unit import alpha_and_convexity

STEEP = {"radius": "9 - 8*(z/12)**0.3", "z": [0, 12]}     # no exact developable design (test_developable.py)
CONE = {"radius": "(18 - z)/2", "z": [0, 12]}             # an exact one, which the least squares recovers
HALF = {"radius": "9 - 6*(z/12)**0.5", "z": [0, 12]}      # the least squares finds an exact one too (fit 1e-22)


# ----------------------------------------------------------------- the previous implementation, verbatim
def ref_top_radius(n, R0, h, S):
    s = np.sin(np.pi / n)
    grid = R0 * np.geomspace(0.02, 50.0, 400)

    def f(R1):
        g = layer_geometry(n, np.full_like(R1, R0), R1, np.full_like(R1, h), np.zeros_like(R1))
        alpha, convex = alpha_and_convexity(2 * R1 * s, 2 * R0 * s, g["c"], g["beta"])
        ok = (g["phi1"] >= 0.0) & (np.abs(g["cosb"]) < 1) & convex
        return np.where(ok, alpha + g["beta"] - S, np.nan)

    v = f(grid)
    br = np.nonzero(np.isfinite(v[:-1]) & np.isfinite(v[1:]) & (v[:-1] * v[1:] <= 0))[0]
    if br.size == 0:
        return np.nan
    j = br[np.argmin(np.abs(np.log(grid[br] / R0)))]
    return float(bracketed_root(f, np.array([grid[j]]), np.array([grid[j + 1]]))[0])


def ref_rings(n, surface, m, p):
    span = surface.z2 - surface.z1
    h = np.concatenate([p[2:], [span - np.sum(p[2:])]])
    if np.any(h <= 0):
        return None, None
    R = [p[0]]
    for i in range(m):
        r = ref_top_radius(n, R[-1], h[i], p[1])
        if not np.isfinite(r):
            return None, None
        R.append(r)
    return np.array(R), h


def ref_least_squares(surface, n, m, e=0):
    """Rings, heights and scipy result of the previous least_squares_developable (jac='2-point')."""
    from scipy.optimize import least_squares
    start = _solve_nondevelopable(surface, n, m, None, np.zeros(m), e)
    S0 = float(np.mean(start.units.alpha + start.beta))
    p0 = np.concatenate([[start.radii[0], S0], start.h1[:-1]])
    scale = float(np.max(start.radii))
    dz = 1e-6 * (surface.z2 - surface.z1)

    def residual(p):
        R, h = ref_rings(n, surface, m, p)
        if R is None:
            return np.full(m + 1, 1e3)
        z = surface.z1 + np.concatenate([[0.0], np.cumsum(h)])
        zc = np.clip(z, surface.z1, surface.z2)
        slope = (surface.radius(np.minimum(zc + dz, surface.z2)) - surface.radius(np.maximum(zc - dz, surface.z1))) \
            / (np.minimum(zc + dz, surface.z2) - np.maximum(zc - dz, surface.z1))
        return (R - surface.radius(zc)) / np.sqrt(1.0 + slope ** 2) / scale

    res = least_squares(residual, p0, method="trf", x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=400)
    R, h = ref_rings(n, surface, m, res.x)
    return R, h, res


def unit_surface(spec):
    s = TargetSurface.from_spec(spec)
    e = natural_exponent(s)
    return scaled_surface(s, e), e


def fit(surface, R, h):
    z = surface.z1 + np.concatenate([[0.0], np.cumsum(h)])
    return float(np.sum(surface.distance(R, z, refine=True) ** 2))


# ----------------------------------------------------------------- same results
def same(a, b):
    return (a == b) | (np.isnan(a) & np.isnan(b))


@pytest.mark.parametrize("n", [4, 10, 200])
def test_top_radius_is_the_full_scans_nearest_root(n):
    """Windowed scan + one bracketed_root for all layers against the previous full scan + one bracketed_root per
    layer, including layers far from R0 (scanned past the window) and layers without a root: the same root, to
    rounding (the angle sum can be flat in R, 0.01 rad per unit log R: 4e-16 in S is 4e-14 in R)."""
    rng = np.random.default_rng(10 + n)
    k = 300
    R0 = rng.uniform(0.2, 1.0, k)
    h, S = R0 * np.exp(rng.uniform(-6, 1, k)), rng.uniform(1.5, 4.5, k)
    # half of them the angle sum of a layer with a top ring 0.3 to 3 times R0: a root, often far from R0
    half = np.arange(k // 2)
    S[half] = D._top_residual(n, R0[half] * np.exp(rng.uniform(-1.2, 1.1, half.size)), R0[half], h[half], 0.0)
    S[half] = np.where(np.isfinite(S[half]), S[half], 3.0)
    new = D._top_radii(n, R0, h, S)
    ref = np.array([ref_top_radius(n, *x) for x in zip(R0, h, S)])
    np.testing.assert_allclose(new, ref, rtol=1e-12)
    assert same(np.isnan(new), np.isnan(ref)).all()
    found = np.isfinite(new)
    assert np.all(np.abs(D._top_residual(n, new[found], R0[found], h[found], S[found])) <= 8 * np.finfo(float).eps)
    far = np.abs(np.log(ref / R0)) > (D.R_WINDOW + 1) * D._R_DLOG
    assert far.sum() >= 10 and np.isfinite(ref).sum() >= 30 and np.isnan(ref).sum() >= 10


def test_nearest_sign_change_rule_with_several_roots(monkeypatch):
    """Several sign changes per layer (a synthetic angle sum): the one nearest R0 in log R, as the full scan,
    wherever it lies relative to the first window."""
    def synthetic(n, R1, R0, h, S):
        x = np.log(R1 / R0)
        return np.where(np.abs(x + 0.7 * S) < 2.5, np.cos(h * x + S) - 0.3, np.nan)

    monkeypatch.setattr(D, "_top_residual", synthetic)
    rng = np.random.default_rng(5)
    k = 400
    R0, h, S = rng.uniform(0.5, 2.0, k), rng.uniform(1.0, 40.0, k), rng.uniform(-1.0, 1.0, k)
    new = D._top_radii(10, R0, h, S)
    g = D._R_RATIOS
    several = outside = 0
    for i in range(k):
        grid = R0[i] * g
        v = synthetic(10, grid, R0[i], h[i], S[i])
        br = np.nonzero(np.isfinite(v[:-1]) & np.isfinite(v[1:]) & (v[:-1] * v[1:] <= 0))[0]
        if br.size == 0:
            assert np.isnan(new[i])
            continue
        j = br[np.argmin(np.abs(np.log(grid[br] / R0[i])))]
        several += br.size > 1
        outside += abs(j - (D._R_MID - 0.5)) > D.R_WINDOW + 1
        assert grid[j] <= new[i] <= grid[j + 1]
        assert abs(synthetic(10, np.array([new[i]]), R0[i], h[i], S[i])[0]) < 1e-12
    assert several >= 100 and outside >= 20


@pytest.mark.parametrize("spec, n, m", [(STEEP, 10, 6), (STEEP, 6, 9), (CONE, 10, 6)])
def test_batched_march_equals_one_vector_at_a_time(spec, n, m):
    """Rings of many parameter vectors marched at once = the previous march of each, feasible or not (to
    rounding: the roots of a batch of more than 8 are polished by the array solver, Chandrupatla's, those of a
    single row by Brent's)."""
    surface, e = unit_surface(spec)
    start = _solve_nondevelopable(surface, n, m, None, np.zeros(m), e)
    p0 = np.concatenate([[start.radii[0], float(np.mean(start.units.alpha + start.beta))], start.h1[:-1]])
    P = p0 * (1 + 0.05 * np.random.default_rng(m).standard_normal((30, p0.size)))
    P[0] = p0
    stats = {}
    R, h, ok = D._march_rings(n, surface, m, P, stats)
    assert stats["marches"] == 1 and stats["layers"] <= 30 * m
    feasible = 0
    for k, p in enumerate(P):
        Rr, hr = ref_rings(n, surface, m, p)
        assert ok[k] == (Rr is not None)
        if Rr is not None:
            feasible += 1
            np.testing.assert_allclose(R[k], Rr, rtol=1e-12)
            np.testing.assert_array_equal(h[k], hr)
            R1, h1 = D._rings_from_parameters(n, surface, m, p)
            np.testing.assert_allclose(R1, R[k], rtol=1e-12)     # one row or a batch: the same rings
    assert feasible >= 5


@pytest.mark.parametrize("spec, n, m", [(STEEP, 6, 9), (CONE, 10, 12)])
def test_a_jacobian_batch_leaves_the_layers_below_a_step_unchanged(spec, n, m):
    """The Jacobian's march: the point and its m + 1 forward steps in one batch.  A step in the height of
    layer j changes no ring below that layer's top: those are the point's rings bit for bit (one solver for the
    whole batch), so the Jacobian's entries there are exactly 0, as with one march per column before."""
    surface, e = unit_surface(spec)
    start = _solve_nondevelopable(surface, n, m, None, np.zeros(m), e)
    p = np.concatenate([[start.radii[0], float(np.mean(start.units.alpha + start.beta))], start.h1[:-1]])
    step = np.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(p))
    R, h, ok = D._march_rings(n, surface, m, np.vstack([p, p + np.diag(step)]))
    assert ok.all() and R.shape[0] > 8                          # more roots than bracketed_root solves one by one
    for j in range(m - 1):                                      # row 3 + j: the step in h_(j+1)
        np.testing.assert_array_equal(R[3 + j, :j + 1], R[0, :j + 1])
        assert np.all(R[3 + j, j + 1:] != R[0, j + 1:])


def _compare_with_the_previous(spec, n, m):
    surface, e = unit_surface(spec)
    rec = {}
    t = D.least_squares_developable(surface, n, m, e, rec)
    R, h, res = ref_least_squares(surface, n, m, e)
    assert rec["converged"] and rec["budget"] == 400
    # one march per evaluation and per Jacobian (the point and its m + 1 columns in one batch)
    assert rec["marches"] == rec["evaluations"] + rec["jacobians"]
    return surface, t, R, h, res, rec


@pytest.mark.parametrize("spec, n, m", [(CONE, 10, 6), (HALF, 10, 5)])
def test_least_squares_recovers_the_previous_exact_design(spec, n, m):
    """Where the least squares finds an exact developable design (a fit at rounding level), it is the one the
    previous implementation (finite differences by scipy, one march per column) found, to 1e-9, in as many
    evaluations."""
    surface, t, R, h, res, rec = _compare_with_the_previous(spec, n, m)
    np.testing.assert_allclose(t.radii, R, rtol=1e-9)
    np.testing.assert_allclose(t.h1, h, rtol=1e-9)
    assert fit(surface, R, h) <= 1e-20 and fit(surface, t.radii, t.h1) <= fit(surface, R, h) * (1 + 1e-9) + 1e-20
    assert rec["evaluations"] <= res.nfev + 2


@pytest.mark.slow
@pytest.mark.parametrize("spec, n, m", [(STEEP, 10, 6), (STEEP, 4, 8)])
def test_least_squares_best_fit_is_the_previous_one(spec, n, m):
    """No exact design: the best fit lies in a flat valley along the edge of the feasible parameters, and the
    search stops on it where rounding leads it.  The previous implementation itself, started 1e-13 (relative)
    away, ends up to 2e-6 (rings), 1e-5 (heights) and 1e-5 (fit, relative) away; the fallback's design is the
    previous one to 5 times that, with a fit as good to 2e-5, in about as many evaluations."""
    surface, t, R, h, res, rec = _compare_with_the_previous(spec, n, m)
    np.testing.assert_allclose(t.radii, R, rtol=1e-5)
    np.testing.assert_allclose(t.h1, h, rtol=5e-5)
    assert fit(surface, t.radii, t.h1) <= fit(surface, R, h) * (1 + 2e-5)
    assert rec["evaluations"] <= 1.25 * res.nfev


# ----------------------------------------------------------------- bounded by evaluation counts
def test_the_budget_is_evaluations_and_sequential_layers():
    for m in (1, 6, 24, 100, 200):
        budget = min(D.LSQ_MAX_NFEV, D.LSQ_LAYER_BUDGET // m)
        assert budget * m <= D.LSQ_LAYER_BUDGET and budget >= 48
    assert D.LSQ_LAYER_BUDGET // 24 >= D.LSQ_MAX_NFEV              # m <= 24: the previous 400 evaluations


def test_a_search_stopped_at_its_budget_says_so(monkeypatch):
    """Budget cut to 10 evaluations (m = 6): the search stops there, returns its best design so far (still
    exactly developable), and the solver record and the fit check report it."""
    monkeypatch.setattr(D, "LSQ_LAYER_BUDGET", 60)
    r = solve({"name": "steep", "kind": "surface", "n": 10, "layers": 6, "developable": True, "surface": STEEP})
    ls = r.solver["least_squares"]
    assert ls["budget"] == 10 and ls["evaluations"] <= 10 and not ls["converged"]
    assert "stopped at its budget of 10 evaluations" in r.solver["method"]
    t = r.tessellation
    assert np.ptp(t.units.alpha + t.beta) <= 1e-12 and t.h1.sum() == pytest.approx(12.0, rel=1e-12)
    fitcheck = [c for c in r.checks if c.name.startswith("surface fit")][0]
    assert not fitcheck.passed and fitcheck.value == pytest.approx(r.fit["max_ring_error"] / np.max(t.radii))
    assert r.to_dict()["solver"]["least_squares"]["converged"] is False


@pytest.mark.slow
def test_the_worst_accepted_developable_spec_is_bounded_in_evaluations():
    """n = layers = 200 (the schema's maxima), no exact developable design: the search stops at its budget,
    min(400, 9600 // 200) = 48 evaluations, one march of the 200 layers per evaluation and per Jacobian."""
    spec = {"name": "worst", "kind": "surface", "n": 200, "layers": 200, "developable": True,
            "surface": {"radius": "9 - 8*(z/240)**0.3", "z": [0, 240]}}
    surface, e = unit_surface(spec["surface"])
    rec = {}
    t = D.least_squares_developable(surface, 200, 200, e, rec)
    assert rec["budget"] == 48 and rec["evaluations"] <= 48 and rec["jacobians"] <= rec["evaluations"]
    assert rec["marches"] == rec["evaluations"] + rec["jacobians"] <= 96
    assert rec["layer_solves"] <= (rec["evaluations"] + 202 * rec["jacobians"]) * 200
    assert np.ptp(t.units.alpha + t.beta) <= 1e-12


def test_baseline_refuses_sizes_beyond_the_benchmarks():
    from cko.bench.solvers import LAYERS
    from cko.design.solve import BASELINE_MAX_LAYERS
    assert BASELINE_MAX_LAYERS >= max(LAYERS)
    spec = {"name": "big", "kind": "surface", "n": 10, "layers": BASELINE_MAX_LAYERS + 1, "developable": True,
            "surface": CONE}
    with pytest.raises(SpecError, match=r"design 'big': field 'layers': 101 is more than the baseline"):
        solve(spec, method="baseline")
    energy = {"name": "many", "kind": "energy", "n": 10,
              "targets": [{"h1": 0.8, "h2": 0.2, "barrier": 1e-3}] * (BASELINE_MAX_LAYERS + 1)}
    with pytest.raises(SpecError, match=r"design 'many': field 'targets': 101 is more than the baseline"):
        solve(energy, method="baseline")
