"""Energy programming (section 4, (4.2)): prescribed stable heights and barriers.

``docs/model.md``, "Reduction 3".  Everything is non-dimensional with
``c_1 = 1`` (4.1).  For a layer with rings ``R_i``, ``R_{i+1}`` and targets
``h1``, ``h2`` the geometry is the closed form of reduction 1
(:func:`cko.design.nondevelopable.layer_geometry`), ``h0`` follows from (2.9)
and the barrier is ``Ubar(h0, phi0) c_i / c_1``.  So:

- layer 1 is two equations (``c_1 = 1``, barrier = target) in ``(R_1, R_2)``.
  With ``P = R_1 R_2`` and ``D = R_1 - R_2``, ``c_1 = 1`` reads
  ``D^2 = 1 - h1^2 - 4 P sin^2(phi1(P)/2)``, so for each ``P`` in
  ``[P_min, P_max]`` there are two rings, ``D = +-sqrt(...)`` (a cone
  narrowing or widening upward): the barrier equation is one scalar equation
  in ``P`` on each of the two branches;
- each later layer is one equation (barrier = target) in ``R_{i+1}``.

Each scalar equation is scanned over its whole feasible interval, ends
included, and every sign change between neighbouring samples is bracketed and
polished: all branches are found, none depends on a guess.  A pair of roots
closer than one sample spacing (an interior extremum of the barrier grazing
the target) would be missed; no such extremum was seen: the barrier was
monotone on both branches of layer 1 for 126 combinations of n (3-50), h1 and
h2, and along the top radius of a later layer for 224, so the extremes of
the reachable range are the ends of the interval, where the scan samples
exactly (the top end, ``phi1 = 0``, is an isosceles trapezoid: see
:func:`cko.design.nondevelopable.layer_geometry` for its rounding).
"""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from ..model.energy import energy_bar
from ..errors import InfeasibleDesignError
from ..model.roots import bracketed_root
from ..model.states import saddle_point
from ..model.unit import Units, alpha_and_convexity
from .nondevelopable import layer_geometry, tessellation_from_rings

__all__ = ["layer_barrier", "first_layer_branches", "next_layer_branches", "solve_energy", "SCAN_POINTS",
           "TOP_RADIUS_SPAN", "MAX_BRANCHES"]

#: Samples of each scalar equation over its feasible interval (brackets).
SCAN_POINTS = 256
#: Later layers: top radii are searched up to this multiple of the feasible minimum
#: (beyond, the cells are needles far outside any fabricable design).
TOP_RADIUS_SPAN = 1e3
#: At most this many complete branches are enumerated.
MAX_BRANCHES = 256


def layer_barrier(n, R_bottom, R_top, h1, h2, c_ref=1.0):
    """Barrier ``Ubar(h0, phi0) c / c_ref`` of layers built by reduction 1 (vectorised).

    Returns ``(barrier, c, beta, phi1, phi2)``; NaN where the layer is not a
    valid bistable unit (no cell, non-convex cell, states merged into one
    (``1 - lambda <= LAMBDA_ATOL``), or no saddle).
    """
    R_bottom, R_top, h1, h2 = np.broadcast_arrays(*(np.asarray(x, float) for x in (R_bottom, R_top, h1, h2)))
    with np.errstate(all="ignore"):      # degenerate rings (a radius 0 at the end of a scan): NaN, refused below
        g = layer_geometry(n, R_bottom, R_top, h1, h2)
    s = np.sin(np.pi / n)
    # phi1 >= 0 (the tall-layer limit phi1 = 0 included, to rounding) and two distinct states
    ok = (g["phi1"] >= 0.0) & (g["one_minus_lam"] > tol.LAMBDA_ATOL) & (np.abs(g["cosb"]) < 1.0) \
        & np.isfinite(g["c"])
    ok &= alpha_and_convexity(2 * R_top * s, 2 * R_bottom * s, np.where(ok, g["c"], 1.0),
                              np.where(ok, g["beta"], 1.0))[1]
    out = np.full(R_bottom.shape, np.nan)
    if np.any(ok):
        u = Units.trusted(n, 2 * R_top[ok] * s, 2 * R_bottom[ok] * s, g["c"][ok], g["beta"][ok])
        h0, phi0 = saddle_point(u)
        e = energy_bar(u, np.nan_to_num(h0), phi0) * g["c"][ok] / c_ref
        out[ok] = np.where(np.isnan(h0), np.nan, e)
    return out, g["c"], g["beta"], g["phi1"], g["phi2"]


def _roots(fun, grids):
    """All roots of ``fun`` on each grid of ``grids`` (one list per grid).

    ``fun(x, k)`` evaluates branch ``k`` elementwise.  All grids are scanned in
    one call; sign changes between finite neighbours are bracketed and all
    brackets polished together (:func:`_polish`).
    """
    G = np.stack(grids)
    k = np.broadcast_to(np.arange(len(grids))[:, None], G.shape)
    V = fun(G, k)
    a, b = V[:, :-1], V[:, 1:]
    br = np.isfinite(a) & np.isfinite(b) & (a * b <= 0)
    rows, cols = np.nonzero(br)
    roots = [[] for _ in grids]
    if rows.size:
        x = _polish(fun, G[rows, cols], G[rows, cols + 1], a[rows, cols], b[rows, cols], rows)
        for r, xv in zip(rows, x):
            roots[r].append(float(xv))
    return roots, V


def _polish(fun, lo, hi, flo, fhi, branch, iters=8):
    """Roots in the brackets ``[lo, hi]``: Newton from the secant point, with the
    derivative by a forward difference evaluated in the same vectorised call;
    any root that leaves its bracket or does not settle is redone by the
    bracketed solver."""
    with np.errstate(invalid="ignore", divide="ignore"):
        x = np.where(flo != fhi, lo + (hi - lo) * flo / (flo - fhi), 0.5 * (lo + hi))
    done = np.zeros(x.shape, dtype=bool)
    k = x.size
    for _ in range(iters):
        dx = tol.BARRIER_FD_STEP * np.abs(x)
        v = fun(np.concatenate([x, x + dx]), np.concatenate([branch, branch]))
        f, fp = v[:k], (v[k:] - v[:k]) / dx
        with np.errstate(invalid="ignore", divide="ignore"):
            step = np.where(done, 0.0, -f / fp)
        x = x + step
        done |= np.abs(step) <= tol.BARRIER_NEWTON_RTOL * np.abs(x)     # the barrier itself is good to ~1e-15
        if done.all():
            break
    bad = ~done | ~np.isfinite(x) | (x < lo) | (x > hi)
    if np.any(bad):
        x[bad] = bracketed_root(fun, lo[bad], hi[bad], args=(branch[bad],), vectorized=True)
    return x


def _rings_from_PD(P, D):
    R1 = 0.5 * (D + np.sqrt(D * D + 4.0 * P))
    return R1, R1 - D


def first_layer_branches(n, h1, h2, barrier):
    """All ``(R_1, R_2)`` with ``c_1 = 1`` and the target barrier for layer 1.

    Returns
    -------
    roots : list of (R1, R2)
    achievable : (float, float)
        Smallest and largest barrier over the feasible set (for messages).
    """
    cn = np.cos(np.pi / n)
    kk = (h1 * h1 - h2 * h2) / (4.0 * cn)
    if not (1.0 > h1 > h2 >= 0.0):
        raise InfeasibleDesignError(f"layer 1: heights must satisfy c_1 = 1 > h1 > h2 >= 0 "
                                    f"(h1 = {h1:g}, h2 = {h2:g})")
    P_min = kk / cn                                      # phi1 = 0 (isosceles trapezoid)

    def slack(P):                                        # D^2 as a function of P
        phi1 = np.arccos(np.clip(kk / P, -1.0, 1.0)) - np.pi / n
        return 1.0 - h1 * h1 - 4.0 * P * np.sin(0.5 * phi1) ** 2

    if slack(P_min) <= 0:
        raise InfeasibleDesignError(f"layer 1: no unit with c_1 = 1 has h1 = {h1:g}, h2 = {h2:g}")
    hi = P_min * 2.0
    while slack(hi) > 0:
        hi *= 2.0
    from scipy.optimize import brentq

    P_max = brentq(slack, P_min, hi, xtol=1e-300, rtol=tol.ROOT_XRTOL)     # xtol > 0 is required: none
    t = np.linspace(0.0, 1.0, SCAN_POINTS)
    grid = P_min + (P_max - P_min) * (0.5 - 0.5 * np.cos(np.pi * t))     # dense at both ends
    signs = np.array([1.0, -1.0])

    def fun(P, branch):
        D = signs[branch] * np.sqrt(np.clip(slack(P), 0.0, None))
        R1, R2 = _rings_from_PD(P, D)
        return layer_barrier(n, R1, R2, h1, h2)[0] - barrier

    found, V = _roots(fun, [grid, grid])
    roots = []
    for branch, Ps in enumerate(found):
        for P in Ps:
            D = signs[branch] * np.sqrt(max(slack(P), 0.0))
            R1, R2 = _rings_from_PD(P, D)
            merge = tol.TOP_RADII_MERGE_RTOL
            if not any(abs(R1 - x) <= merge * R1 and abs(R2 - y) <= merge * R2 for x, y in roots):
                roots.append((float(R1), float(R2)))
    allv = V[np.isfinite(V)] + barrier
    return roots, (float(allv.min()), float(allv.max())) if allv.size else (np.nan, np.nan)


def next_layer_branches(n, R_bottom, h1, h2, barrier):
    """All top radii ``R_{i+1}`` giving the target barrier (units of ``c_1 = 1``)."""
    cn = np.cos(np.pi / n)
    if not h1 > h2 >= 0.0:
        raise InfeasibleDesignError(f"heights must satisfy h1 > h2 >= 0 (h1 = {h1:g}, h2 = {h2:g})")
    r_min = (h1 * h1 - h2 * h2) / (4.0 * R_bottom * cn * cn)
    grid = r_min * np.geomspace(1.0, TOP_RADIUS_SPAN, SCAN_POINTS)
    (roots,), v = _roots(lambda r, k: layer_barrier(n, R_bottom, r, h1, h2)[0] - barrier, [grid])
    v = v[np.isfinite(v)] + barrier
    return roots, (float(v.min()), float(v.max())) if v.size else (np.nan, np.nan)


def _branch_tessellation(n, rings, targets):
    h1 = np.array([t["h1"] for t in targets])
    h2 = np.array([t["h2"] for t in targets])
    return tessellation_from_rings(n, np.asarray(rings), h1, h2)


def solve_energy(n, targets):
    """Every tessellation meeting the energy targets, and the chosen one.

    Parameters
    ----------
    n : int
    targets : list of dict
        ``{"h1", "h2", "barrier"}`` per layer, bottom first, in units of
        ``c_1`` and ``EA c_1``.

    Returns
    -------
    chosen : Tessellation
    branches : list of Tessellation
        All solutions found (the chosen one included).

    Raises
    ------
    InfeasibleDesignError
        Naming the first layer whose target no branch reaches, with the
        barrier range achievable there at the given heights.

    Notes
    -----
    Choice rule: the branch whose ring radii vary least (smallest
    ``max R / min R``: the most nearly cylindrical, most compact tube), ties
    (to 1e-9) broken by the smaller total crease length, then by the first
    layer narrowing upward (``R_1 >= R_2``).
    """
    t0 = targets[0]
    first, rng = first_layer_branches(n, t0["h1"], t0["h2"], t0["barrier"])
    if not first:
        if not np.all(np.isfinite(rng)):
            raise InfeasibleDesignError(f"layer 1: no valid bistable unit has c_1 = 1, h1 = {t0['h1']:g}, "
                                        f"h2 = {t0['h2']:g} (heights are in units of c_1, (4.1); a layer this "
                                        "thin has its two states merged or no convex cell)")
        # 12 digits: a target just outside the range must not print as its end
        raise InfeasibleDesignError(f"layer 1: barrier {t0['barrier']:.12g} is not reachable with h1 = {t0['h1']:g}, "
                                    f"h2 = {t0['h2']:g}, c_1 = 1; achievable barriers: [{rng[0]:.12g}, {rng[1]:.12g}]")
    partial = [list(p) for p in first]
    for i, t in enumerate(targets[1:], start=2):
        grown, ranges = [], []
        for rings in partial:
            tops, rng = next_layer_branches(n, rings[-1], t["h1"], t["h2"], t["barrier"])
            ranges.append(rng)
            grown += [rings + [r] for r in tops]
        if not grown:
            lo = min(r[0] for r in ranges)
            hi = max(r[1] for r in ranges)
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise InfeasibleDesignError(f"layer {i}: no valid bistable unit has h1 = {t['h1']:g}, "
                                            f"h2 = {t['h2']:g} (units of c_1, (4.1)) on any branch of the layers "
                                            "below")
            raise InfeasibleDesignError(f"layer {i}: barrier {t['barrier']:.12g} is not reachable with "
                                        f"h1 = {t['h1']:g}, h2 = {t['h2']:g} on any branch of the layers below; "
                                        f"achievable barriers: [{lo:.12g}, {hi:.12g}] (units of EA c_1)")
        partial = grown[:MAX_BRANCHES]
    branches = [_branch_tessellation(n, rings, targets) for rings in partial]
    key = lambda tt: (round(float(np.max(tt.radii) / np.min(tt.radii)), 9), round(float(np.sum(tt.c)), 9),  # noqa: E731
                      float(tt.radii[1] - tt.radii[0]))
    return min(branches, key=key), branches
