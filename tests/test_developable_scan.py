"""The developable solver's scans and polish (:mod:`cko.design.developable`), each against a reference.

The scans read the generator off :class:`ScanGenerator` and the angle sums
off :func:`_flat_angle_sum`; the edges of the feasible windows are halved on
one layer where they can be; the polish is Newton's method in the ring
heights with a bidiagonal Jacobian.  Each is checked here against the plain
computation it replaces: the model's angle sum (:func:`_layer_angle_sum`),
the surface's exact radius, a dense linear solve, one halving per march, a
scan of every column; and the designs against the previous implementation,
kept here verbatim (its exact radius everywhere, one halving per march, a
dense Newton step in the layer heights).
"""

import math

import numpy as np
import pytest

from cko import InfeasibleDesignError, solve
from cko import tolerances as tol
from cko.design import developable as D
from cko.design.nondevelopable import natural_exponent, scaled_surface
from cko.design.surface import TargetSurface
from cko.errors import CkoError

FIG10B = {"implicit": "rho**2 + 6*z - 81", "rho_range": [0.1, 50], "z": [0, 12]}
HYPERBOLOID = {"radius": "54/(z + 6)", "z": [0, 12]}
CONE = {"radius": "(18 - z)/2", "z": [0, 12]}
WIDENING = {"radius": "0.0010783479173877401 + 0.52420272154899672*z", "z": [0, 0.0009329650884167629]}


def unit(spec):
    """The surface in its natural length unit, its scan generator and the exponent."""
    s = TargetSurface.from_spec(spec)
    e = natural_exponent(s)
    return scaled_surface(s, e), D._scan_generator(s, e), e


def trial_sums():
    gap = np.geomspace(1e-7, 1.5, D.S_SCAN // 2)
    return np.unique(np.concatenate([np.pi - gap, np.pi + gap, np.linspace(np.pi - 1.5, np.pi + 1.5, D.S_SCAN)]))


# ----------------------------------------------------------------- the angle sum
@pytest.mark.parametrize("n", [3, 4, 6, 10, 40, 200])
def test_flat_angle_sum_is_the_models_angle_sum(n):
    """Random layers (rings 1/3 to 3 apart, heights from thin to past the tallest twist-free one): the scans'
    angle sum equals :func:`_layer_angle_sum` (layer_geometry + alpha_and_convexity) to rounding, and both
    refuse the same layers (no cell, a non-convex cell, a negative twist)."""
    rng = np.random.default_rng(n)
    k = 40000
    R0 = rng.uniform(0.1, 1.0, k)
    R1 = R0 * np.exp(rng.uniform(-1.1, 1.1, k))
    tallest = np.sqrt(4 * R0 * R1) * np.cos(np.pi / n)
    h = tallest * rng.uniform(0.0, 1.05, k) ** rng.choice([1, 3], k)
    ref, new = D._layer_angle_sum(n, R0, R1, h), D._flat_angle_sum(n, R0, R1, h)
    np.testing.assert_array_equal(np.isnan(new), np.isnan(ref))
    both = np.isfinite(ref)
    assert both.sum() > k / 2 and (~both).sum() > k / 100       # both kinds met
    assert np.max(np.abs(new[both] - ref[both])) <= 16 * np.finfo(float).eps


@pytest.mark.parametrize("n", [4, 10, 37])
def test_flat_angle_sum_on_the_wall_of_the_twist(n):
    """The tallest layer, ``h^2 = 4 R0 R1 cos^2(pi/n)``, and layers within rounding of it on either side:
    ``phi1 = 0`` within ANGLE_ATOL (the wall, taken as 0), refused beyond, as the model does."""
    R0, R1 = 0.8, 0.62
    tallest = math.sqrt(4 * R0 * R1) * math.cos(math.pi / n)
    rel = np.array([-1e-6, -1e-12, -1e-15, 0.0, 1e-15, 1e-13, 2e-12, 1e-9])
    h = tallest * (1 + rel)
    ref = D._layer_angle_sum(n, np.full(h.size, R0), np.full(h.size, R1), h)
    new = D._flat_angle_sum(n, np.full(h.size, R0), np.full(h.size, R1), h)
    np.testing.assert_array_equal(np.isnan(new), np.isnan(ref))
    assert np.isnan(ref[-1]) and np.isfinite(ref[:4]).all()       # beyond the wall: refused; on it: a layer
    np.testing.assert_allclose(new[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=0, atol=1e-14)


def test_flat_angle_sum_of_a_parallelogram_is_pi():
    """Equal rings: every feasible layer is a parallelogram, ``alpha + beta = pi`` (3.10), slender or not."""
    h = np.geomspace(1e-6, 1.5, 50)
    S = D._flat_angle_sum(6, np.ones(h.size), np.ones(h.size), h)
    ok = np.isfinite(S)
    assert ok.sum() >= 45
    np.testing.assert_allclose(S[ok], np.pi, rtol=0, atol=1e-12)


# ----------------------------------------------------------------- the scan generator
@pytest.mark.parametrize("spec, rtol", [(FIG10B, 1e-14), (HYPERBOLOID, 1e-14), (CONE, 1e-15),
                                        ({"radius": "sqrt(1 - z**2)", "z": [0, 0.999]}, 1e-7)])
def test_scan_generator_is_the_surface_between_its_samples(spec, rtol):
    """The cubic interpolation of the surface's samples against the exact radius (an implicit root, an
    expression): within the cubic's error (rtol), down to the nearly vertical tangent of a sphere cap."""
    surface, gen, _ = unit(spec)
    z = np.concatenate([np.random.default_rng(1).uniform(surface.z1, surface.z2, 4000), [surface.z1, surface.z2]])
    np.testing.assert_allclose(gen.radius(z), surface.radius(z), rtol=rtol)


def test_scan_generator_is_exact_at_its_samples_and_nan_at_nan():
    R = np.cos(np.linspace(0.0, 1.0, 41)) + 2.0
    gen = D.ScanGenerator(0.0, 4.0, R)
    z = np.linspace(0.0, 4.0, 41)
    np.testing.assert_allclose(gen.radius(z), R, rtol=2 * np.finfo(float).eps)
    # a cubic is reproduced exactly by its four-point interpolation, end cells included
    cubic = lambda z: 1.0 + 0.3 * z - 0.2 * z ** 2 + 0.05 * z ** 3  # noqa: E731
    gen = D.ScanGenerator(0.0, 4.0, cubic(z))
    x = np.linspace(0.0, 4.0, 1001)
    np.testing.assert_allclose(gen.radius(x), cubic(x), rtol=1e-13)
    out = gen.radius(np.array([np.nan, 2.0]))
    assert np.isnan(out[0]) and np.isfinite(out[1])


# ----------------------------------------------------------------- the scans
def test_lazy_and_shared_scans_are_the_full_scan():
    """The scan of each layer from its first columns (guided by the layer below) and, for rows sharing a
    bottom ring, once for all: the same first roots, overshoots and cells as scanning every column of
    every row."""
    _, gen, _ = unit(FIG10B)
    rng = np.random.default_rng(3)
    k = 300
    z0 = rng.uniform(gen.z1, gen.z1 + 0.7 * (gen.z2 - gen.z1), k)
    S = np.pi - np.exp(rng.uniform(np.log(1e-6), np.log(1.2), k))
    below = (gen.z2 - z0) * np.exp(rng.uniform(np.log(1e-4), np.log(0.6), k))
    full = D._first_height(10, gen, z0, S, approx=True)
    lazy = D._first_height(10, gen, z0, S, approx=True, previous=below)
    for a, b in zip(full, lazy):
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(full[0]).sum() >= 50 and (full[2] > 2 * np.ceil(np.sqrt(below / (gen.z2 - z0)))).sum() >= 10
    one = np.full(k, gen.z1)
    shared = D._first_height(10, gen, one, S, approx=True)
    rows = [D._first_height(10, gen, one[i:i + 1] + 0.0, S[i:i + 1], approx=True) for i in range(0, k, 37)]
    for i, row in zip(range(0, k, 37), rows):
        for a, b in zip(shared, row):
            np.testing.assert_array_equal(a[i:i + 1], b)


@pytest.mark.parametrize("spec", [FIG10B, CONE, {"radius": "3 + z/4", "z": [0, 12]}])
@pytest.mark.parametrize("by_row", [0, 10 ** 9])
def test_scans_guided_row_by_row_are_the_full_scan(spec, by_row, monkeypatch):
    """Each row scanned to twice its own layer below (``H_SCAN_BY_ROW = 0``) or all rows to twice the
    tallest (never by row), the rest only where that finds no sign change: bit for bit the first roots,
    overshoots and cells of scanning every column (no guide), with rows whose root lies beyond their guide
    and rows without any root among them."""
    _, gen, _ = unit(spec)
    rng = np.random.default_rng(7)
    k = 400
    z0 = rng.uniform(gen.z1, gen.z1 + 0.8 * (gen.z2 - gen.z1), k)
    S = np.pi + rng.choice([-1, 1], k) * np.exp(rng.uniform(np.log(1e-6), np.log(1.4), k))
    below = (gen.z2 - z0) * np.exp(rng.uniform(np.log(1e-4), np.log(0.3), k))    # the tallest guides short of the top
    full = D._first_height(10, gen, z0, S, approx=True)
    monkeypatch.setattr(D, "H_SCAN_BY_ROW", by_row)
    guided = D._first_height(10, gen, z0, S, approx=True, previous=below)
    for a, b in zip(full, guided):
        np.testing.assert_array_equal(a, b)
    own = np.minimum(np.ceil(D.H_SCAN * np.sqrt(2 * below / (gen.z2 - z0))) + 1, D.H_SCAN)
    assert (full[2] + 2 > own).sum() >= 10 and (full[2] < 0).sum() >= 10 and np.isfinite(full[0]).sum() >= 50


def test_replayed_halvings_are_successive_halvings():
    """The bracket left by ``b`` halvings replayed on the judgements of all ``2**b - 1`` inner points is the one
    halving them one at a time (each midpoint judged when it is reached)."""
    rng = np.random.default_rng(8)
    for b in range(1, 9):
        same = rng.random((6, 2 ** b - 1)) < rng.uniform(0.2, 0.8)
        a, c = D._replay_halvings(same, b)
        for r in range(6):
            lo, hi = 0, 2 ** b
            while hi - lo > 1:
                mid = (lo + hi) // 2
                lo, hi = (mid, hi) if same[r, mid - 1] else (lo, mid)
            assert (a[r], c[r]) == (lo, hi)


def test_halving_points_are_the_midpoints_of_successive_halvings():
    rng = np.random.default_rng(4)
    lo, hi = rng.uniform(0, 1, 20), rng.uniform(1, 2, 20)
    pts = D._halving_points(lo, hi, 5)
    a, b = lo.copy(), hi.copy()
    for _ in range(5):                                  # one path: always left
        mid = 0.5 * (a + b)
        b = mid
    np.testing.assert_array_equal(pts[:, 1], b)
    a, b = lo.copy(), hi.copy()
    for _ in range(5):                                  # always right
        mid = 0.5 * (a + b)
        a = mid
    np.testing.assert_array_equal(pts[:, -2], a)
    assert np.all(np.diff(pts, axis=1) > 0)


def bisected_edges(n, gen, m, S, G):
    """The previous edge search: one march per halving, EDGE_BISECTIONS of them, the finite end kept."""
    fin = np.isfinite(G)
    k = np.nonzero(fin[:-1] != fin[1:])[0]
    lo, hi, fin_lo = S[k].copy(), S[k + 1].copy(), fin[k]
    for _ in range(D.EDGE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        same = np.isfinite(D.shooting_residual(n, gen, m, mid, approx=True)) == fin_lo
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    return np.where(fin_lo, lo, hi)


@pytest.mark.parametrize("spec, n, m", [(FIG10B, 10, 12), (HYPERBOLOID, 10, 12), (HYPERBOLOID, 10, 100),
                                        (CONE, 4, 2), (CONE, 10, 50), (WIDENING, 16, 32),
                                        ({"radius": "3 + z/4", "z": [0, 12]}, 6, 7),
                                        ({"radius": "2*exp(-0.05*z)", "z": [0, 12]}, 7, 9)])
def test_window_edges_are_those_of_one_halving_per_march(spec, n, m, monkeypatch):
    """The edges of the feasible windows (halvings marched in rounds, then judged on the one layer where a
    bracket's ends part, checked by a march) are, bit for bit, those of one march per halving; the edges of
    every kind are met: the first layer, a layer between, the last layer, all judged on one layer."""
    monkeypatch.setattr(D, "_marched_halvings", lambda *a: pytest.fail("an edge was marched to the end"))
    _, gen, _ = unit(spec)
    S = trial_sums()
    G, Z, C = D._shoot(n, gen, m, S, approx=True)
    fin = np.isfinite(G)
    k = np.nonzero(fin[:-1] != fin[1:])[0]
    assert k.size
    (edge, Ge, Ze, _), _ = D._window_edges(n, gen, m, (S, G, Z, C), k, np.empty(0))
    np.testing.assert_array_equal(edge, bisected_edges(n, gen, m, S, G))
    g, z, _ = D._shoot(n, gen, m, edge, approx=True)
    np.testing.assert_array_equal(Ge, g)
    np.testing.assert_array_equal(Ze, z)
    assert np.isfinite(Ge).all()


@pytest.mark.parametrize("spec, n", [(FIG10B, 10), (HYPERBOLOID, 4), (CONE, 4), (CONE, 40),
                                     ({"radius": "3 + z/4", "z": [0, 12]}, 6), ({"radius": "1 + z**2", "z": [0, 3]}, 8)])
def test_first_layer_halvings_are_those_of_its_scan(spec, n):
    """The first layer's halvings (a midpoint against the one end of the layer's feasible trial sums inside
    the bracket) against judging every midpoint on the layer's scan, for every transition of the layer's
    feasibility on a fine grid of trial sums: the same brackets, bit for bit."""
    _, gen, _ = unit(spec)
    S = np.linspace(np.pi - 1.5, np.pi + 1.5, 2001)
    span = np.full(S.size, gen.z2 - gen.z1)

    def feasible(S):
        V = D._scan_values(n, gen, np.full(S.size, gen.z1), S, span[:S.size])[0]
        return D._sign_change(V).any(axis=1) | np.all(np.isfinite(V) & (V > 0), axis=1)

    f = feasible(S)
    k = np.nonzero(f[:-1] != f[1:])[0]
    assert k.size >= 1
    lo, hi = D._first_layer_halvings(n, gen, S[k], S[k + 1], f[k], D.EDGE_BISECTIONS)
    a, b = S[k].copy(), S[k + 1].copy()
    for _ in range(D.EDGE_BISECTIONS):
        mid = 0.5 * (a + b)
        keep = feasible(mid) == f[k]
        a, b = np.where(keep, mid, a), np.where(keep, b, mid)
    np.testing.assert_array_equal(lo, a)
    np.testing.assert_array_equal(hi, b)
    assert np.all(feasible(lo) == f[k]) and np.all(feasible(hi) != f[k])


@pytest.mark.parametrize("n, m", [(4, 100), (6, 6), (20, 12)])
def test_later_rounds_start_where_the_brackets_part(n, m, monkeypatch):
    """A marched round after the first starts its marches at the layer where its bracket's ends part
    (:func:`_smooth_start`): the rings below, read off the round before's points, are the march's to
    rounding, the cells the march's, and the edges still those of one march per halving."""
    monkeypatch.setattr(D, "_marched_halvings", lambda *a: pytest.fail("an edge was marched to the end"))
    calls, smooth_start = [], D._smooth_start

    def spy(m, marched, a, S):
        calls.append((smooth_start(m, marched, a, S), S))
        return calls[-1][0]

    monkeypatch.setattr(D, "_smooth_start", spy)
    _, gen, _ = unit(CONE)
    S = trial_sums()
    G, Z, C = D._shoot(n, gen, m, S, approx=True)
    k = np.nonzero(np.isfinite(G[:-1]) != np.isfinite(G[1:]))[0]
    (edge, _, _, _), _ = D._window_edges(n, gen, m, (S, G, Z, C), k, np.empty(0))
    np.testing.assert_array_equal(edge, bisected_edges(n, gen, m, S, G))
    started = [(start, s) for start, s in calls if start[0] > 0]
    assert started
    for (L, z, cells), s in started:
        _, Zs, Cs = D._shoot(n, gen, m, s, approx=True)
        np.testing.assert_allclose(z, Zs[:, :L + 1], rtol=0, atol=1e-13 * (gen.z2 - gen.z1))
        np.testing.assert_array_equal(cells, Cs[:, :L])


def test_an_edge_off_a_smooth_piece_is_marched_to_the_end(monkeypatch):
    """Where the one-layer halvings cannot be checked (here: every stencil refused), every halving is
    marched: the same edges."""
    monkeypatch.setattr(D, "_smooth_stencil", lambda cells, zd, a: [-1] * D.EDGE_STENCIL)
    _, gen, _ = unit(HYPERBOLOID)
    S = trial_sums()
    G, Z, C = D._shoot(10, gen, 12, S, approx=True)
    k = np.nonzero(np.isfinite(G[:-1]) != np.isfinite(G[1:]))[0]
    (edge, _, _, _), _ = D._window_edges(10, gen, 12, (S, G, Z, C), k, np.empty(0))
    np.testing.assert_array_equal(edge, bisected_edges(10, gen, 12, S, G))


def test_polynomial_of_a_stencil_reproduces_a_quintic():
    rng = np.random.default_rng(6)
    xs = np.sort(rng.uniform(0, 1, (3, 6)), axis=1)
    use = np.ones((3, 6), bool)
    use[1, 5] = use[2, 0] = use[2, 5] = False              # stencils of 5 and 4 nodes
    coef = rng.standard_normal((3, 6))
    coef[1, 5] = coef[2, 4:] = 0.0                          # degree 4, 3: reproduced by 5, 4 nodes
    f = lambda x: sum(coef[:, j, None] * x ** j for j in range(6))  # noqa: E731
    ys = f(xs)
    x = rng.uniform(0.1, 0.9, (3, 50))
    w = D._barycentric_weights(xs, use)
    np.testing.assert_allclose(D._polynomial_at(xs, ys, w, x), f(x), rtol=1e-9, atol=1e-12)


# ----------------------------------------------------------------- the polish
def test_bordered_step_is_the_dense_solve():
    """The forward recurrence of the bidiagonal-with-a-column Newton system against numpy's dense solve."""
    rng = np.random.default_rng(7)
    for m in (2, 3, 12, 100):
        A, B, r = rng.uniform(-2, 2, m - 1), rng.uniform(0.5, 3, m - 1) * rng.choice([-1, 1], m - 1), rng.normal(size=m)
        J = np.zeros((m, m))
        for i in range(m):
            if i >= 1:
                J[i, i - 1] = A[i - 1]
            if i <= m - 2:
                J[i, i] = B[i]
            J[i, m - 1] = -1.0
        dz, dS = D._bordered_step(A, B, r)
        np.testing.assert_allclose(np.append(dz, dS), np.linalg.solve(J, -r), rtol=1e-9, atol=1e-12)
    assert D._bordered_step(np.ones(2), np.array([1.0, 0.0]), np.ones(3)) is None


def test_newton_on_the_rings_solves_the_developable_system():
    """From the march at a scan's sign change: every layer's angle sum (the model's) equals S to rounding,
    the rings on the exact surface, the heights summing to the span (3.6)."""
    surface, gen, _ = unit(FIG10B)
    n, m = 10, 7
    S, G, Z, idx, starts = D._sign_changes(n, gen, m)
    assert idx.size == 1
    z, s = starts[float(D._interpolated_roots(S, G, idx)[0])], float(D._interpolated_roots(S, G, idx)[0])
    z, s, R = D._polish(n, gen, surface, z, s, S[idx[0] - 1], S[idx[0] + 2])
    h = np.diff(z)
    sums = D._layer_angle_sum(n, R[:-1], R[1:], h)
    assert np.max(np.abs(sums - s)) <= 1e-14
    np.testing.assert_array_equal(R, surface.radius(z))
    assert z[0] == surface.z1 and z[-1] == surface.z2 and np.all(h > 0)


# ----------------------------------------------------------------- the previous implementation
class Previous:
    """The previous shooting solver, verbatim but for names: the exact radius everywhere, one halving per
    march, a dense Newton step on the layer heights (its least squares is the current one)."""

    @staticmethod
    def angle_sum(n, surface, z0, R0, h):
        z0, R0, h = np.broadcast_arrays(*(np.asarray(x, float) for x in (z0, R0, h)))
        return np.where(h > 0, D._layer_angle_sum(n, R0, surface.radius(z0 + h), h), np.nan)

    @classmethod
    def first_height(cls, n, surface, z0, R0, S, approx=False):
        from cko.model.roots import bracketed_root
        span = surface.z2 - z0
        t = np.linspace(0.0, 1.0, D.H_SCAN + 1)[1:] ** 2
        H = span[:, None] * t[None, :]
        V = cls.angle_sum(n, surface, z0[:, None], R0[:, None], H) - S[:, None]
        change = np.isfinite(V[:, :-1]) & np.isfinite(V[:, 1:]) & (V[:, :-1] * V[:, 1:] <= 0)
        has = change.any(axis=1) & (span > 0)
        out = np.full(S.shape, np.nan)
        if np.any(has):
            rows = np.nonzero(has)[0]
            j = np.argmax(change[has], axis=1)
            if approx:
                v0, v1 = V[rows, j], V[rows, j + 1]
                w = np.where(v0 != v1, v0 / (v0 - v1), 0.5)
                out[rows] = H[rows, j] + w * (H[rows, j + 1] - H[rows, j])
            else:
                f = lambda h, z, R, s: cls.angle_sum(n, surface, z, R, h) - s  # noqa: E731
                out[rows] = bracketed_root(f, H[rows, j], H[rows, j + 1], args=(z0[rows], R0[rows], S[rows]))
        over = ~has & np.all(np.isfinite(V) & (V > 0), axis=1)
        return out, np.where(over, V[:, -1], np.nan)

    @classmethod
    def march(cls, n, surface, m, S, approx=False):
        S = np.atleast_1d(np.asarray(S, float))
        z = np.full((S.size, m + 1), np.nan)
        z[:, 0] = surface.z1
        over = np.full(S.size, np.nan)
        for i in range(m - 1):
            ok = np.isfinite(z[:, i])
            h = np.full(S.size, np.nan)
            if np.any(ok):
                h[ok], o = cls.first_height(n, surface, z[ok, i], surface.radius(z[ok, i]), S[ok], approx=approx)
                over[ok] = np.where(np.isnan(over[ok]), o, over[ok])
            z[:, i + 1] = z[:, i] + h
        z[:, m] = np.where(np.isfinite(z[:, m - 1]) & (z[:, m - 1] < surface.z2), surface.z2, np.nan)
        return z, over

    @classmethod
    def residual(cls, n, surface, m, S, approx=False):
        z, over = cls.march(n, surface, m, S, approx=approx)
        last = np.isfinite(z[:, m])
        G = np.where(np.isfinite(over), over, np.nan)
        if np.any(last):
            G[last] = cls.angle_sum(n, surface, z[last, m - 1], surface.radius(z[last, m - 1]),
                                    z[last, m] - z[last, m - 1]) - np.atleast_1d(S)[last]
        return G

    @classmethod
    def edges(cls, n, surface, m, S, G):
        fin = np.isfinite(G)
        k = np.nonzero(fin[:-1] != fin[1:])[0]
        if k.size == 0:
            return S, G
        lo, hi, fin_lo = S[k].copy(), S[k + 1].copy(), fin[k]
        for _ in range(D.EDGE_BISECTIONS):
            mid = 0.5 * (lo + hi)
            same = np.isfinite(cls.residual(n, surface, m, mid, approx=True)) == fin_lo
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        edge = np.where(fin_lo, lo, hi)
        Ge = cls.residual(n, surface, m, edge, approx=True)
        order = np.argsort(np.concatenate([S, edge]), kind="stable")
        return np.concatenate([S, edge])[order], np.concatenate([G, Ge])[order]

    @classmethod
    def newton(cls, n, surface, h_start, S_start, S_lo, S_hi, iters=30):
        def system(U):
            h = np.concatenate([U[:, :-1], (surface.z2 - surface.z1 - U[:, :-1].sum(axis=1))[:, None]], axis=1)
            z = surface.z1 + np.concatenate([np.zeros((U.shape[0], 1)), np.cumsum(h, axis=1)], axis=1)
            R = surface.radius(z)
            return cls.angle_sum(n, surface, z[:, :-1], R[:, :-1], h) - U[:, -1:]

        U = np.concatenate([h_start[:-1], [S_start]])
        for _ in range(iters):
            eps = tol.DEVELOPABLE_FD_STEP * np.maximum(np.abs(U), tol.DEVELOPABLE_FD_FLOOR)
            F = system(np.vstack([U, U + np.diag(eps)]))
            if not np.all(np.isfinite(F)):
                return None
            try:
                step = np.linalg.solve(((F[1:] - F[0]) / eps[:, None]).T, -F[0])
            except np.linalg.LinAlgError:
                return None
            U = U + step
            if np.max(np.abs(step) / np.maximum(np.abs(U), tol.DEVELOPABLE_NEWTON_FLOOR)) <= tol.DEVELOPABLE_NEWTON_RTOL:
                break
        r = system(U[None, :])[0]
        if not (np.all(np.isfinite(r)) and np.max(np.abs(r)) <= tol.DEVELOPABLE_RESIDUAL_ATOL and S_lo <= U[-1] <= S_hi):
            return None
        h = np.concatenate([U[:-1], [surface.z2 - surface.z1 - U[:-1].sum()]])
        return None if np.any(h <= 0) else (h, U[-1])

    @classmethod
    def branch(cls, n, surface, m, S, G, k):
        from cko.model.roots import bracketed_root
        lo, hi = S[k], S[k + 1]
        wide_lo, wide_hi = S[max(k - 1, 0)], S[min(k + 2, S.size - 1)]
        w = G[k] / (G[k] - G[k + 1]) if np.isfinite(G[k + 1]) and G[k] != G[k + 1] else 0.5
        for s0 in (lo + w * (hi - lo), lo, hi):
            z0 = cls.march(n, surface, m, np.array([s0]), approx=True)[0][0]
            found = cls.newton(n, surface, np.diff(z0), s0, wide_lo, wide_hi) if np.all(np.isfinite(z0)) else None
            if found is not None:
                h1, s_root = found
                z = surface.z1 + np.concatenate([[0.0], np.cumsum(h1)])
                z[-1] = surface.z2
                return s_root, z, h1
        lo_, hi_ = max(k - 1, 0), min(k + 2, S.size - 1)
        Gx = cls.residual(n, surface, m, S[lo_:hi_ + 1])
        for j in sorted(range(hi_ - lo_), key=lambda j: abs(lo_ + j - k)):
            if np.isfinite(Gx[j]) and np.isfinite(Gx[j + 1]) and Gx[j] * Gx[j + 1] <= 0:
                s_root = bracketed_root(lambda x: cls.residual(n, surface, m, x), np.array([S[lo_ + j]]),
                                        np.array([S[lo_ + j + 1]]))[0]
                z = cls.march(n, surface, m, np.array([s_root]))[0][0]
                h1 = np.diff(z)
                return (s_root, z, h1) if np.all(np.isfinite(h1)) and np.all(h1 > 0) else None
        return None

    @classmethod
    def roots(cls, n, surface, m):
        """The previous solver's exact designs ``[(S, R, h1)]`` (before the bistability check)."""
        S = trial_sums()
        S, G = cls.edges(n, surface, m, S, cls.residual(n, surface, m, S, approx=True))
        idx = np.nonzero(np.isfinite(G[:-1]) & np.isfinite(G[1:]) & (G[:-1] * G[1:] <= 0))[0]
        if idx.size == 0:
            G = cls.residual(n, surface, m, S)
            idx = np.nonzero(np.isfinite(G[:-1]) & np.isfinite(G[1:]) & (G[:-1] * G[1:] <= 0))[0]
        out = []
        for k in idx:
            found = cls.branch(n, surface, m, S, G, k)
            if found is not None and not any(abs(found[0] - r[0]) <= tol.DEVELOPABLE_ROOT_MERGE * abs(r[0]) for r in out):
                out.append((found[0], surface.radius(found[1]), found[2]))
        return out


@pytest.mark.slow
@pytest.mark.parametrize("spec, n, m", [(FIG10B, 10, 6), (HYPERBOLOID, 10, 12), (CONE, 4, 2), (CONE, 10, 24),
                                        (WIDENING, 16, 32), ({"radius": "3 + z/4", "z": [0, 12]}, 10, 6),
                                        ({"radius": "2*exp(-0.05*z)", "z": [0, 12]}, 7, 9)])
def test_designs_are_the_previous_implementations(spec, n, m):
    """Every exact design the previous implementation finds, and no other: the same angle sums and rings to
    1e-12 (both polish to rounding; the two Newton paths round differently)."""
    surface, gen, _ = unit(spec)
    ref = Previous.roots(n, surface, m)
    S, G, Z, idx, starts = D._sign_changes(n, gen, m)
    new = D._branches(n, gen, surface, m, S, G, Z, idx, starts)
    assert len(new) == len(ref) >= 1
    for (R, h), (s_ref, R_ref, h_ref) in zip(new, ref):
        np.testing.assert_allclose(R, R_ref, rtol=1e-12)
        np.testing.assert_allclose(h, h_ref, rtol=1e-12)
        sums = D._layer_angle_sum(n, R[:-1], R[1:], h)
        assert abs(float(np.mean(sums)) - s_ref) <= 1e-12 and np.ptp(sums) <= 1e-13


def test_a_surface_without_a_sign_change_still_goes_to_the_least_squares():
    """Figure 10(a) at m = 2: no exact design (the exact scan finds no sign change either, as before): the
    least-squares design, reported as such."""
    r = solve({"name": "h2", "kind": "surface", "n": 10, "layers": 2, "developable": True,
               "surface": {"implicit": "(z + 6)*rho - 54", "rho_range": [0.1, 50], "z": [0, 12]}})
    assert "least squares" in r.solver["method"] and r.solver["branches"] == 0
    surface, gen, _ = unit({"implicit": "(z + 6)*rho - 54", "rho_range": [0.1, 50], "z": [0, 12]})
    assert D._sign_changes(10, gen, 2)[3].size == 0


def test_errors_stay_in_the_hierarchy():
    """Refusals of the developable solver are CkoErrors (a non-monotone radius, one layer too tall)."""
    with pytest.raises(InfeasibleDesignError):
        D.solve_developable(TargetSurface.from_spec({"radius": "2 + sin(z)", "z": [0, 6]}), 10, 6)
    with pytest.raises(CkoError):
        D.solve_developable(TargetSurface.from_spec({"radius": "(18 - z)/2", "z": [0, 12]}), 10, 1)
