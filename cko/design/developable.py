"""Developable curvature programming, (3.2)-(3.7) with (3.9): a 1-D shooting problem.

``docs/model.md``, "Reduction 2".  With ``h2 = 0`` and the rings on the surface,
a layer is fixed by its bottom ring ``(z_i, R_i)`` and its height ``h``
(reduction 1), hence so is its angle sum ``S_i(h) = alpha_i + beta_i``
((3.10)).  Developability (3.9) says ``S`` is the same for every layer.  For a
trial ``S`` the layers are marched upwards, layer ``i < m`` taking the first
height with ``S_i(h) = S``; the last layer closes the height, ``h_m = z2 - z_m``
(3.6), and the residual is ``G(S) = S_m(z2 - z_m) - S``.  ``G`` is scanned
over the whole range of ``S``, vectorised over all trial values at once, and
every sign change is polished: each is an exact developable design.

Everything runs in the design's natural length unit (an exact rescaling, see
:mod:`cko.design.nondevelopable`): the finite-difference steps and floors of
:func:`_newton_polish` and the least-squares search are then relative to the
design's size, and the result does not depend on the spec's length unit.
"""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from ..errors import InfeasibleDesignError
from ..model.roots import bracketed_root
from ..model.unit import alpha_and_convexity
from .nondevelopable import (_solve_nondevelopable, check_tessellation_layers, layer_geometry, natural_exponent,
                             scale_tessellation, scaled_surface, tessellation_from_rings)

__all__ = ["angle_sum", "shooting_residual", "solve_developable", "S_SCAN", "H_SCAN", "EDGE_BISECTIONS"]

#: Trial angle sums scanned for sign changes of the shooting residual.
S_SCAN = 256
#: Halvings locating each edge of a feasible window of trial sums: the
#: scan's widest spacing (~0.08 rad) / 2**30 ~ 1e-10 rad, far below any
#: window holding a root.
EDGE_BISECTIONS = 30
#: Heights scanned per layer and trial to bracket the first root of ``S_i(h) = S``.
H_SCAN = 48


def angle_sum(n, surface, z0, R0, h):
    """``alpha + beta`` (rad) of the layer from ring ``(z0, R0)`` with height ``h``, h2 = 0.

    Elementwise over broadcast arrays; NaN where the layer is infeasible (no
    cell, non-convex cell, negative twist).
    """
    z0, R0, h = np.broadcast_arrays(*(np.asarray(x, float) for x in (z0, R0, h)))
    return np.where(h > 0, _layer_angle_sum(n, R0, surface.radius(z0 + h), h), np.nan)


def _layer_angle_sum(n, R0, R1, h):
    """``alpha + beta`` (rad) of the layer with rings ``R0``, ``R1`` and height ``h`` (h2 = 0), NaN where
    it has no convex cell or a negative twist: :func:`~cko.design.nondevelopable.layer_geometry` and
    :func:`~cko.model.unit.alpha_and_convexity`.  Arrays of one shape."""
    s = np.sin(np.pi / n)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        g = layer_geometry(n, R0, R1, h, 0.0)
        alpha, convex = alpha_and_convexity(2 * R1 * s, 2 * R0 * s, g["c"], g["beta"])
        ok = (g["phi1"] >= 0.0) & (np.abs(g["cosb"]) < 1) & convex
    return np.where(ok, alpha + g["beta"], np.nan)


def _first_height(n, surface, z0, R0, S, approx=False):
    """First ``h`` in ``(0, z2 - z0]`` with ``S_i(h) = S``, elementwise.

    The heights are scanned (dense near ``h = 0``, where ``S_i`` varies
    fastest); the first sign change is polished by the bracketed solver, or,
    with ``approx=True`` (bracketing scans only), linearly interpolated in its
    cell.  Returns ``(h, overshoot)``: ``h`` is NaN where there is no root;
    ``overshoot`` is ``S_i(z2 - z0) - S`` where the layer would need to be
    taller than the height left (``S_i > S`` all the way up), NaN elsewhere.
    """
    span = surface.z2 - z0
    t = np.linspace(0.0, 1.0, H_SCAN + 1)[1:] ** 2
    H = span[:, None] * t[None, :]
    V = angle_sum(n, surface, z0[:, None], R0[:, None], H) - S[:, None]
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
            f = lambda h, z, R, s: angle_sum(n, surface, z, R, h) - s  # noqa: E731
            out[rows] = bracketed_root(f, H[rows, j], H[rows, j + 1], args=(z0[rows], R0[rows], S[rows]))
    over = ~has & np.all(np.isfinite(V) & (V > 0), axis=1)
    return out, np.where(over, V[:, -1], np.nan)


def _march(n, surface, m, S, approx=False):
    """Ring heights ``(len(S), m + 1)`` for trial sums ``S`` (last ring at z2), and the
    overshoot residual of the first layer that needs more height than is left."""
    S = np.atleast_1d(np.asarray(S, float))
    z = np.full((S.size, m + 1), np.nan)
    z[:, 0] = surface.z1
    over = np.full(S.size, np.nan)
    for i in range(m - 1):
        ok = np.isfinite(z[:, i])
        h = np.full(S.size, np.nan)
        if np.any(ok):
            h[ok], o = _first_height(n, surface, z[ok, i], surface.radius(z[ok, i]), S[ok], approx=approx)
            over[ok] = np.where(np.isnan(over[ok]), o, over[ok])
        z[:, i + 1] = z[:, i] + h
    z[:, m] = np.where(np.isfinite(z[:, m - 1]) & (z[:, m - 1] < surface.z2), surface.z2, np.nan)
    return z, over


def shooting_residual(n, surface, m, S, approx=False):
    """``G(S) = S_m(z2 - z_m) - S`` (rad), vectorised over trial sums.

    Where an earlier layer already needs more height than is left, the
    shooting overshoots ``z2`` as it does for ``G > 0``; there ``G`` is that
    layer's (positive) residual at the height left, so the residual keeps its
    sign across the edge of the feasible set.  NaN where infeasible otherwise.
    """
    z, over = _march(n, surface, m, S, approx=approx)
    last = np.isfinite(z[:, m])
    G = np.where(np.isfinite(over), over, np.nan)
    if np.any(last):
        G[last] = angle_sum(n, surface, z[last, m - 1], surface.radius(z[last, m - 1]),
                            z[last, m] - z[last, m - 1]) - np.atleast_1d(S)[last]
    return G


def _refine_window_edges(n, surface, m, S, G):
    """Add to the scan ``(S, G)`` the edge points of every feasible window of ``S``.

    ``G`` is NaN where the shooting is infeasible; a window of finite ``G``
    narrower than the scan's spacing may hold a sign change between its edge
    and its first sample (figure 10(c) cone with 2 layers of 4 cells: the
    window is 0.065 rad wide).  Each feasible/infeasible transition of the
    scan is bisected (all at once, :data:`EDGE_BISECTIONS` halvings) and the
    finite end point is inserted, so every sign change inside a window is
    bracketed by finite samples.
    """
    fin = np.isfinite(G)
    k = np.nonzero(fin[:-1] != fin[1:])[0]
    if k.size == 0:
        return S, G
    lo, hi, fin_lo = S[k].copy(), S[k + 1].copy(), fin[k]
    for _ in range(EDGE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        same = np.isfinite(shooting_residual(n, surface, m, mid, approx=True)) == fin_lo
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    edge = np.where(fin_lo, lo, hi)
    Ge = shooting_residual(n, surface, m, edge, approx=True)
    order = np.argsort(np.concatenate([S, edge]), kind="stable")
    return np.concatenate([S, edge])[order], np.concatenate([G, Ge])[order]


def _exact_bracket(n, surface, m, S, k):
    """A sign change of the exact shooting residual in scan cell ``k`` or a neighbour; None if none."""
    lo, hi = max(k - 1, 0), min(k + 2, S.size - 1)
    G = shooting_residual(n, surface, m, S[lo:hi + 1])
    for j in sorted(range(hi - lo), key=lambda j: abs(lo + j - k)):     # cell k first
        if np.isfinite(G[j]) and np.isfinite(G[j + 1]) and G[j] * G[j + 1] <= 0:
            return S[lo + j], S[lo + j + 1]
    return None


def _system_residual(n, surface, U):
    """Residuals of the developable system for unknowns ``U = (h_1..h_{m-1}, S)``, rows of ``U``.

    ``r_i = S_i(h_i) - S`` for every layer, the last one with
    ``h_m = z2 - z1 - sum(h_i)`` (3.6).
    """
    h = np.concatenate([U[:, :-1], (surface.z2 - surface.z1 - U[:, :-1].sum(axis=1))[:, None]], axis=1)
    z = surface.z1 + np.concatenate([np.zeros((U.shape[0], 1)), np.cumsum(h, axis=1)], axis=1)
    R = surface.radius(z)
    return angle_sum(n, surface, z[:, :-1], R[:, :-1], h) - U[:, -1:]


def _newton_polish(n, surface, h_start, S_start, S_lo, S_hi, iters=30):
    """Newton on the full developable system from a bracketed starting point.

    The Jacobian is by forward differences, all columns in one vectorised call.
    Returns ``(h, S)`` or None when it does not converge to a point with the
    same first-root structure inside the bracket ``[S_lo, S_hi]``.
    """
    U = np.concatenate([h_start[:-1], [S_start]])
    for _ in range(iters):
        eps = tol.DEVELOPABLE_FD_STEP * np.maximum(np.abs(U), tol.DEVELOPABLE_FD_FLOOR)
        batch = np.vstack([U, U + np.diag(eps)])
        F = _system_residual(n, surface, batch)
        if not np.all(np.isfinite(F)):
            return None
        r = F[0]
        J = ((F[1:] - r) / eps[:, None]).T
        try:
            step = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return None
        U = U + step
        if np.max(np.abs(step) / np.maximum(np.abs(U), tol.DEVELOPABLE_NEWTON_FLOOR)) <= tol.DEVELOPABLE_NEWTON_RTOL:
            break
    r = _system_residual(n, surface, U[None, :])[0]
    if not (np.all(np.isfinite(r)) and np.max(np.abs(r)) <= tol.DEVELOPABLE_RESIDUAL_ATOL and S_lo <= U[-1] <= S_hi):
        return None
    h = np.concatenate([U[:-1], [surface.z2 - surface.z1 - U[:-1].sum()]])
    if np.any(h <= 0):
        return None
    return h, U[-1]


#: Top radii scanned per layer by the least-squares march: log-spaced ratios ``R_{i+1} / R_i`` over (0.02, 50).
R_SCAN = 400
_R_RATIOS = np.geomspace(0.02, 50.0, R_SCAN)
#: The scan starts with the cells within this many of ``R_i`` (plus the previous layer's ratio) on
#: either side; a row whose nearest sign change is not proven inside that window scans the whole grid.
R_WINDOW = 4
_R_DLOG = float(np.log(_R_RATIOS[1] / _R_RATIOS[0]))
_R_MID = R_SCAN // 2                        # _R_RATIOS[_R_MID - 1] < 1 < _R_RATIOS[_R_MID]
#: Budget of the least-squares search, in residual evaluations (scipy's ``max_nfev``):
#: ``min(LSQ_MAX_NFEV, LSQ_LAYER_BUDGET // m) = min(400, 9600 // m)`` for ``m`` layers.  Each evaluation
#: marches the ``m`` layers once, and so does each Jacobian (all its forward-difference columns in one
#: batch; at most one per evaluation): at most ``2 * 9600`` layers marched in sequence whatever ``m``
#: (about 20 s at n = layers = 200 on the 2-core reference machine), the previous 400 evaluations up to m = 24.
LSQ_MAX_NFEV = 400
LSQ_LAYER_BUDGET = 9600


def _top_residual(n, R1, R0, h, S):
    """``alpha + beta - S`` of the layer with rings ``R0``, ``R1`` and height ``h > 0`` (h2 = 0); NaN if
    infeasible: :func:`_layer_angle_sum` with the top ring given instead of read off the surface."""
    return _layer_angle_sum(n, R0, R1, h) - S


def _nearest_sign_change(n, R0, h, S, a, b):
    """Cell (index into :data:`_R_RATIOS`) of the sign change of ``alpha + beta - S`` nearest ``R0``,
    scanning the grid points ``a..b`` only; -1 where there is none there.

    Returns ``(cell, decided)``: ``decided`` says that this is the whole
    grid's answer (the cell is nearer, in ``|log(R / R0)|``, the whole-grid
    scan's rule, than any cell the window leaves out, or the window is the
    grid).
    """
    grid = R0[:, None] * _R_RATIOS[None, a:b + 1]
    shape = grid.shape
    v = _top_residual(n, grid, np.broadcast_to(R0[:, None], shape), np.broadcast_to(h[:, None], shape),
                      np.broadcast_to(S[:, None], shape))
    change = np.isfinite(v[:, :-1]) & np.isfinite(v[:, 1:]) & (v[:, :-1] * v[:, 1:] <= 0)
    key = np.where(change, np.abs(np.log(grid[:, :-1] / R0[:, None])), np.inf)
    k = np.argmin(key, axis=1)               # the first of equal keys, as the whole-grid argmin
    rows = np.arange(R0.size)
    best = key[rows, k]
    # cells left out: below a (nearest: a - 1) and from b on; |log| grows away from R0 on either side
    out_lo = np.abs(np.log((R0 * _R_RATIOS[a - 1]) / R0)) if a > 0 else np.full(R0.size, np.inf)
    out_hi = np.abs(np.log((R0 * _R_RATIOS[b]) / R0)) if b < R_SCAN - 1 else np.full(R0.size, np.inf)
    bound = np.minimum(out_lo, out_hi)
    decided = (best < bound) | np.isinf(bound)
    return np.where(np.isfinite(best), a + k, -1), decided


def _top_radii(n, R0, h, S, reach=0.0):
    """``R_{i+1}`` with ``S_i = S`` for layers of bottom radii ``R0`` and heights ``h``, elementwise.

    The sign change of ``alpha + beta - S`` closest to ``R0`` (in ``log R``)
    on a log-spaced scan of the top radius over ``(0.02, 50) R0``
    (:data:`R_SCAN` points), polished by :func:`~cko.model.roots.bracketed_root`
    (all rows in one call); NaN if there is none.  Only the grid points
    within :data:`R_WINDOW` cells plus ``reach`` (a log ratio the caller
    expects, e.g. the previous layer's) of ``R0`` are scanned first; rows
    where a nearer sign change could lie outside that window are scanned
    over the whole grid, so the cell is the whole-grid scan's.
    """
    R0, h, S = (np.atleast_1d(np.asarray(x, float)) for x in (R0, h, S))
    w = R_WINDOW + int(np.ceil(min(reach, 10.0) / _R_DLOG))
    a, b = max(_R_MID - 1 - w, 0), min(_R_MID + w, R_SCAN - 1)
    cell, decided = _nearest_sign_change(n, R0, h, S, a, b)
    if not decided.all():
        u = np.flatnonzero(~decided)
        cell[u] = _nearest_sign_change(n, R0[u], h[u], S[u], 0, R_SCAN - 1)[0]
    out = np.full(R0.size, np.nan)
    r = np.flatnonzero(cell >= 0)
    if r.size:
        j, R = cell[r], R0[r]
        out[r] = bracketed_root(lambda R1, R_, hh, s: _top_residual(n, R1, R_, hh, s), R * _R_RATIOS[j],
                                R * _R_RATIOS[j + 1], args=(R, h[r], S[r]))
    return out


def _march_rings(n, surface, m, P, stats=None):
    """Rings and heights of the developable tessellations of the parameter rows ``P`` (``(k, m + 1)``).

    Row ``p``: ``R_1 = p[0]``, ``S = p[1]``, ``h_1..h_{m-1} = p[2:]`` and
    ``h_m`` closing the height; (3.2)-(3.6) and (3.9) hold exactly by
    construction.  All rows are marched up together, one vectorised scan
    and root per layer.  Returns ``(R, h, ok)``: ``R`` ``(k, m + 1)``, ``h``
    ``(k, m)``, ``ok`` the rows where every layer exists (``R`` NaN from the
    first missing layer on elsewhere).  ``stats`` (a dict) counts the
    ``marches`` (batches) and ``layers`` (rows x layers solved).
    """
    P = np.atleast_2d(np.asarray(P, float))
    k = P.shape[0]
    span = surface.z2 - surface.z1
    h = np.concatenate([P[:, 2:], (span - np.sum(P[:, 2:], axis=1))[:, None]], axis=1)
    ok = np.all(h > 0, axis=1)
    R = np.full((k, m + 1), np.nan)
    R[:, 0] = P[:, 0]
    reach = 0.0
    for i in range(m):
        rows = np.flatnonzero(ok)
        if rows.size == 0:
            break
        r = _top_radii(n, R[rows, i], h[rows, i], P[rows, 1], reach)
        if stats is not None:
            stats["layers"] = stats.get("layers", 0) + rows.size
        R[rows, i + 1] = r
        good = np.isfinite(r)
        ok[rows[~good]] = False
        if np.any(good):
            reach = float(np.max(np.abs(np.log(r[good] / R[rows[good], i]))))
    if stats is not None:
        stats["marches"] = stats.get("marches", 0) + 1
    return R, h, ok


def _rings_from_parameters(n, surface, m, p):
    """Rings of the developable tessellation with ``R_1 = p[0]``, ``S = p[1]``,
    ``h_1..h_{m-1} = p[2:]`` and ``h_m`` closing the height: (3.2)-(3.6) and
    (3.9) hold exactly by construction.  ``(None, None)`` where a layer does not exist."""
    R, h, ok = _march_rings(n, surface, m, np.asarray(p, float)[None, :])
    return (R[0], h[0]) if ok[0] else (None, None)


def least_squares_developable(surface, n, m, e=0, record=None):
    """Best developable design when no exact one exists.

    Developability (3.9) and (3.2)-(3.6) hold exactly by construction
    (:func:`_rings_from_parameters`); the free parameters ``(R_1, S,
    h_1..h_{m-1})`` minimise the sum of squared distances of the rings to the
    generator, measured along the generator's normal (geometric, independent
    of how the surface is written).  scipy ``least_squares`` (trust region),
    started from the non-developable design with uniform heights; its
    forward-difference Jacobian (scipy's ``2-point`` steps) is one batched
    march of the point and its ``m + 1`` perturbed parameter vectors.  The
    search is bounded by an evaluation budget (:data:`LSQ_LAYER_BUDGET`), not by time:
    stopped there, it returns its best point so far (the fit checks say how
    good it is) and says so in ``record``.

    Returns
    -------
    Tessellation

    Raises
    ------
    InfeasibleDesignError
        If no feasible developable tessellation is found near the start.

    ``surface`` in the natural length unit ``2**e`` of :func:`solve_developable`
    (the default ``e = 0``: lengths as they are); messages in the caller's unit.
    ``record`` (a dict), if given, receives the search's ``evaluations``,
    ``jacobians``, ``budget`` (the evaluation budget), ``converged`` (False
    when it stopped at the budget), scipy's ``message``, and the ``marches``
    and ``layer_solves`` (rows x layers) of :func:`_march_rings`.
    """
    from scipy.optimize import least_squares

    p0, scale = _least_squares_start(surface, n, m, e)
    dz = tol.DEVELOPABLE_SLOPE_STEP * (surface.z2 - surface.z1)
    stats = {"marches": 0, "layers": 0}

    def residuals(P):
        return _generator_distances(n, surface, m, P, stats, dz, scale)

    def fun(p):
        return residuals(p[None, :])[0]

    def jac(p):
        return _forward_difference_jacobian(residuals, p)

    budget = int(min(LSQ_MAX_NFEV, max(LSQ_LAYER_BUDGET // m, 1)))
    res = least_squares(fun, p0, jac=jac, method="trf", x_scale="jac", xtol=tol.DEVELOPABLE_LSQ_TOL,
                        ftol=tol.DEVELOPABLE_LSQ_TOL, gtol=tol.DEVELOPABLE_LSQ_TOL,
                        max_nfev=budget)
    if record is not None:
        record.update(evaluations=int(res.nfev), jacobians=int(res.njev), budget=budget,
                      converged=bool(res.status > 0), message=str(res.message), marches=stats["marches"],
                      layer_solves=stats["layers"])
    R, h = _rings_from_parameters(n, surface, m, res.x)
    if R is None:
        raise InfeasibleDesignError(f"no developable design with {m} layers of {n} cells was found, exact or "
                                    "least-squares")
    check_tessellation_layers(n, R, h, np.zeros(m), e)
    return tessellation_from_rings(n, R, h, np.zeros(m), surface.z1)


def _least_squares_start(surface, n, m, e):
    """Start ``(R_1, S, h_1..h_{m-1})`` of :func:`least_squares_developable` (the non-developable design with
    uniform heights, ``S`` its mean angle sum) and its largest ring radius (the residuals' scale)."""
    try:
        start = _solve_nondevelopable(surface, n, m, None, np.zeros(m), e)
    except InfeasibleDesignError as exc:
        raise InfeasibleDesignError(f"no exact developable design with {m} layers of {n} cells was found, and the "
                                    f"least-squares search has no start: its start, the non-developable design "
                                    f"with uniform heights, is infeasible at {exc}") from None
    S0 = float(np.mean(start.units.alpha + start.beta))
    p0 = np.concatenate([[start.radii[0], S0], start.h1[:-1]])
    return p0, float(np.max(start.radii))


def _generator_distances(n, surface, m, P, stats, dz, scale):
    """Residuals of :func:`least_squares_developable` for parameter rows ``P (k, m + 1)``: the rings' distances
    to the generator along its normal (slope by central differences of step ``dz``) over ``scale``, ``(k, m + 1)``;
    1e3 for a row whose rings do not exist."""
    R, h, ok = _march_rings(n, surface, m, P, stats)
    out = np.full(R.shape, 1e3)
    if np.any(ok):
        R, h = R[ok], h[ok]
        z = surface.z1 + np.concatenate([np.zeros((h.shape[0], 1)), np.cumsum(h, axis=1)], axis=1)
        zc = np.clip(z, surface.z1, surface.z2)
        up, down = np.minimum(zc + dz, surface.z2), np.maximum(zc - dz, surface.z1)
        slope = (surface.radius(up.ravel()) - surface.radius(down.ravel())).reshape(z.shape) / (up - down)
        out[ok] = (R - surface.radius(zc.ravel()).reshape(z.shape)) / np.sqrt(1.0 + slope ** 2) / scale
    return out


def _forward_difference_jacobian(residuals, p):
    """Jacobian of ``residuals`` at ``p`` by scipy's 2-point forward differences (``approx_derivative``
    without bounds), all columns in one call with the point itself."""
    # every row of a batch has its roots solved by the same solver, so a layer that a column leaves
    # unchanged has the point's ring bit for bit and differences to exactly 0
    step = np.sqrt(np.finfo(float).eps) * np.where(p >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(p))
    dx = (p + step) - p
    F = residuals(np.vstack([p, p + np.diag(step)]))
    return ((F[1:] - F[0]) / dx[:, None]).T


def solve_developable(surface, n, m, record=None):
    """Every exact developable tessellation of ``m`` layers on ``surface``, and the chosen one.

    Returns
    -------
    chosen : Tessellation
    branches : list of Tessellation
    exact : bool
        False when no exact design exists and ``chosen`` is the constrained
        least-squares design of :func:`least_squares_developable`; then
        ``record`` (a dict), if given, receives that search's record (its
        evaluations against its budget, and whether it converged).

    Raises
    ------
    InfeasibleDesignError
        For a radius that is not monotone (remark 3.2), or when not even a
        least-squares developable design is found.

    SpecError
        If the surface's lengths leave the supported range.

    Notes
    -----
    Choice rule: the solution with the most uniform layer heights (smallest
    ``max h / min h``).  Solved in the natural length unit (module
    docstring); the tessellations are returned in the spec's unit.
    """
    e = natural_exponent(surface)
    chosen, branches, exact = _solve_developable(scaled_surface(surface, e), n, m, e, record)
    k = next(i for i, t in enumerate(branches) if t is chosen)
    branches = [scale_tessellation(t, e) for t in branches]
    return branches[k], branches, exact


def _solve_developable(surface, n, m, e, record=None):
    """:func:`solve_developable` of ``surface`` in its natural length unit ``2**e``."""
    if not surface.is_monotone():
        raise InfeasibleDesignError("the radius is not monotone in z: a developable CKO tessellation can only "
                                    "approximate surfaces whose radius is monotone (remark 3.2); "
                                    "use developable: false")
    R_samples, _ = surface.samples()
    if m == 1 or np.ptp(R_samples) <= tol.CYLINDER_RTOL * np.max(R_samples):
        # One layer has no interior vertex; on a cylinder every layer is a
        # parallelogram Kresling layer with alpha + beta = pi: (3.9) holds for
        # any heights, and uniform ones are the natural (closed-form) choice.
        t = _solve_nondevelopable(surface, n, m, None, np.zeros(m), e)
        return t, [t], True
    S, G, idx = _sign_changes(n, surface, m)
    if idx.size == 0:
        t = least_squares_developable(surface, n, m, e, record)
        return t, [t], False
    branches, roots = [], []
    for k in idx:
        found = _branch_at(n, surface, m, S, G, k)
        if found is None:
            continue
        s_root, z, h1 = found
        if any(abs(s_root - r) <= tol.DEVELOPABLE_ROOT_MERGE * abs(r) for r in roots):
            continue                        # the same root reached from a neighbouring bracket
        roots.append(s_root)
        branches.append((surface.radius(z), h1))
    good = _bistable_branches(n, m, e, surface, branches)
    chosen = min(good, key=lambda t: float(np.max(t.h1) / np.min(t.h1)))
    return chosen, good, True


def _sign_changes(n, surface, m):
    """Trial sums ``S``, the shooting residual ``G(S)`` and the indices ``k`` of its sign changes between
    ``S[k]`` and ``S[k + 1]`` (approximate scan, exact where the approximate one finds none)."""
    # dense towards S = pi (thin layers, many of them) on both sides, and uniform over the whole range
    gap = np.geomspace(1e-7, 1.5, S_SCAN // 2)
    S = np.unique(np.concatenate([np.pi - gap, np.pi + gap, np.linspace(np.pi - 1.5, np.pi + 1.5, S_SCAN)]))
    G = shooting_residual(n, surface, m, S, approx=True)
    S, G = _refine_window_edges(n, surface, m, S, G)
    sign = np.isfinite(G[:-1]) & np.isfinite(G[1:]) & (G[:-1] * G[1:] <= 0)
    idx = np.nonzero(sign)[0]
    if idx.size == 0:                       # the approximate scan may miss a narrow window: exact scan
        G = shooting_residual(n, surface, m, S)
        sign = np.isfinite(G[:-1]) & np.isfinite(G[1:]) & (G[:-1] * G[1:] <= 0)
        idx = np.nonzero(sign)[0]
    return S, G, idx


def _branch_at(n, surface, m, S, G, k):
    """The exact developable design at the sign change ``k``: ``(S, ring heights z, layer heights h1)``,
    or None if it has no exact counterpart."""
    polished = _newton_branch(n, surface, m, S, G, k)
    if polished is None:                # fall back to the exact bracketed shooting
        return _bracketed_branch(n, surface, m, S, k)
    h1, s_root = polished
    z = surface.z1 + np.concatenate([[0.0], np.cumsum(h1)])
    z[-1] = surface.z2
    return s_root, z, h1


def _newton_branch(n, surface, m, S, G, k):
    """:func:`_newton_polish` of the sign change ``k``: ``(h1, S)``, or None if it does not converge.

    The approximate scan's sign change can sit up to a scan cell away from
    the exact one (interpolated layer heights): polish within the
    neighbouring cells as well, and keep only roots that are exact.
    """
    lo, hi = S[k], S[k + 1]
    wide_lo, wide_hi = S[max(k - 1, 0)], S[min(k + 2, S.size - 1)]
    w = G[k] / (G[k] - G[k + 1]) if np.isfinite(G[k + 1]) and G[k] != G[k + 1] else 0.5
    polished = None
    for s0 in (lo + w * (hi - lo), lo, hi):            # interpolated start first, then the bracket ends
        z0 = _march(n, surface, m, np.array([s0]), approx=True)[0][0]
        if np.all(np.isfinite(z0)):
            polished = _newton_polish(n, surface, np.diff(z0), s0, wide_lo, wide_hi)
        if polished is not None:
            break
    return polished


def _bracketed_branch(n, surface, m, S, k):
    """The exact bracketed shooting root of the sign change ``k``: ``(S, z, h1)``, or None if the approximate
    sign change has no exact counterpart or its layers are not all positive."""
    bracket = _exact_bracket(n, surface, m, S, k)
    if bracket is None:
        return None
    s_root = bracketed_root(lambda x: shooting_residual(n, surface, m, x), np.array([bracket[0]]),
                            np.array([bracket[1]]))[0]
    z = _march(n, surface, m, np.array([s_root]))[0][0]
    h1 = np.diff(z)
    if not (np.all(np.isfinite(h1)) and np.all(h1 > 0)):
        return None
    return s_root, z, h1


def _bistable_branches(n, m, e, surface, branches):
    """The tessellations of the exact branches ``(R, h1)`` whose every layer is bistable.

    Every exact branch is a valid tessellation by construction except for one
    condition the angle sums do not see: a layer so thin that its two states
    have merged (1 - lambda <= LAMBDA_ATOL, (2.18)) is not bistable.  Such
    branches are dropped; if none is left, the refusal names that layer.
    """
    good, refusals = [], []
    for R, h1 in branches:
        try:
            check_tessellation_layers(n, R, h1, np.zeros(m), e)
            good.append(tessellation_from_rings(n, R, h1, np.zeros(m), surface.z1))
        except InfeasibleDesignError as exc:
            refusals.append(str(exc))
    if not good:
        raise InfeasibleDesignError(f"the exact developable design{'s' if len(refusals) > 1 else ''} with {m} "
                                    f"layers of {n} cells {'are' if len(refusals) > 1 else 'is'} not bistable: "
                                    + "; ".join(refusals))
    return good
