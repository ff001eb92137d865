"""Developable curvature programming, (3.2)-(3.7) with (3.9): a 1-D shooting problem.

Reduction 2 of the math notes.  With ``h2 = 0`` and the rings on the surface,
a layer is fixed by its bottom ring ``(z_i, R_i)`` and its height ``h``
(reduction 1), hence so is its angle sum ``S_i(h) = alpha_i + beta_i``
((3.10)).  Developability (3.9) says ``S`` is the same for every layer.  For a
trial ``S`` the layers are marched upwards, layer ``i < m`` taking the first
height with ``S_i(h) = S``; the last layer closes the height, ``h_m = z2 - z_m``
(3.6), and the residual is ``G(S) = S_m(z2 - z_m) - S``.  ``G`` is scanned
over the whole range of ``S``, vectorised over all trial values at once, and
every sign change is polished: each is an exact developable design.
"""

from __future__ import annotations

import numpy as np

from ..errors import InfeasibleDesignError
from ..roots import bracketed_root
from ..tessellation import Tessellation
from ..unit import _cell_angles, flat_cell
from .nondevelopable import layer_geometry, solve_nondevelopable

__all__ = ["angle_sum", "shooting_residual", "solve_developable", "S_SCAN", "H_SCAN"]

#: Trial angle sums scanned for sign changes of the shooting residual.
S_SCAN = 256
#: Heights scanned per layer and trial to bracket the first root of ``S_i(h) = S``.
H_SCAN = 64


def angle_sum(n, surface, z0, R0, h):
    """``alpha + beta`` (rad) of the layer from ring ``(z0, R0)`` with height ``h``, h2 = 0.

    Elementwise over broadcast arrays; NaN where the layer is infeasible (no
    cell, non-convex cell, negative twist).
    """
    z0, R0, h = np.broadcast_arrays(*(np.asarray(x, float) for x in (z0, R0, h)))
    R1 = surface.radius(z0 + h)
    g = layer_geometry(n, R0, R1, h, np.zeros_like(h))
    s = np.sin(np.pi / n)
    with np.errstate(invalid="ignore"):
        ang = _cell_angles(flat_cell(2 * R1 * s, 2 * R0 * s, g["c"], g["beta"]))
        ok = (g["x"] <= np.cos(np.pi / n)) & (np.abs(g["cosb"]) < 1) & np.all(ang < np.pi, axis=-1) & (h > 0)
    return np.where(ok, ang[..., 1] + g["beta"], np.nan)


def _first_height(n, surface, z0, R0, S):
    """First ``h`` in ``(0, z2 - z0]`` with ``S_i(h) = S``, elementwise.

    Returns ``(h, overshoot)``: ``h`` is NaN where there is no root;
    ``overshoot`` is ``S_i(z2 - z0) - S`` where the layer would need to be
    taller than the height left (``S_i > S`` all the way up), NaN elsewhere.
    """
    span = surface.z2 - z0
    t = np.linspace(0.0, 1.0, H_SCAN + 1)[1:] ** 2          # dense near h = 0, where S_i varies fastest
    H = span[:, None] * t[None, :]
    V = angle_sum(n, surface, z0[:, None], R0[:, None], H) - S[:, None]
    change = np.isfinite(V[:, :-1]) & np.isfinite(V[:, 1:]) & (V[:, :-1] * V[:, 1:] <= 0)
    has = change.any(axis=1) & (span > 0)
    out = np.full(S.shape, np.nan)
    if np.any(has):
        j = np.argmax(change[has], axis=1)
        rows = np.nonzero(has)[0]
        f = lambda h, z, R, s: angle_sum(n, surface, z, R, h) - s  # noqa: E731
        out[rows] = bracketed_root(f, H[rows, j], H[rows, j + 1], args=(z0[rows], R0[rows], S[rows]))
    over = ~has & np.all(np.isfinite(V) & (V > 0), axis=1)
    return out, np.where(over, V[:, -1], np.nan)


def _march(n, surface, m, S):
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
            h[ok], o = _first_height(n, surface, z[ok, i], surface.radius(z[ok, i]), S[ok])
            over[ok] = np.where(np.isnan(over[ok]), o, over[ok])
        z[:, i + 1] = z[:, i] + h
    z[:, m] = np.where(np.isfinite(z[:, m - 1]) & (z[:, m - 1] < surface.z2), surface.z2, np.nan)
    return z, over


def shooting_residual(n, surface, m, S):
    """``G(S) = S_m(z2 - z_m) - S`` (rad), vectorised over trial sums.

    Where an earlier layer already needs more height than is left, the
    shooting overshoots ``z2`` as it does for ``G > 0``; there ``G`` is that
    layer's (positive) residual at the height left, so the residual keeps its
    sign across the edge of the feasible set.  NaN where infeasible otherwise.
    """
    z, over = _march(n, surface, m, S)
    last = np.isfinite(z[:, m])
    G = np.where(np.isfinite(over), over, np.nan)
    if np.any(last):
        G[last] = angle_sum(n, surface, z[last, m - 1], surface.radius(z[last, m - 1]),
                            z[last, m] - z[last, m - 1]) - np.atleast_1d(S)[last]
    return G


def solve_developable(surface, n, m):
    """Every exact developable tessellation of ``m`` layers on ``surface``, and the chosen one.

    Returns
    -------
    chosen : Tessellation
    branches : list of Tessellation

    Raises
    ------
    InfeasibleDesignError
        For a radius that is not monotone (remark 3.2), or when no exact
        developable design exists on the scanned branches.

    Notes
    -----
    Choice rule: the solution with the most uniform layer heights (smallest
    ``max h / min h``).
    """
    if not surface.is_monotone():
        raise InfeasibleDesignError("the radius is not monotone in z: a developable CKO tessellation can only "
                                    "approximate surfaces whose radius is monotone (remark 3.2); use developable: false")
    R_samples, _ = surface.samples()
    if m == 1 or np.ptp(R_samples) <= 1e-12 * np.max(R_samples):
        # One layer has no interior vertex; on a cylinder every layer is a
        # parallelogram Kresling layer with alpha + beta = pi: (3.9) holds for
        # any heights, and uniform ones are the natural (closed-form) choice.
        t = solve_nondevelopable(surface, n, m, h1=None, h2=0.0)
        return t, [t]
    # dense towards S = pi (thin layers, many of them) on both sides
    gap = np.geomspace(1e-7, 1.5, S_SCAN // 2)
    S = np.concatenate([np.pi - gap[::-1], np.pi + gap])
    G = shooting_residual(n, surface, m, S)
    sign = np.isfinite(G[:-1]) & np.isfinite(G[1:]) & (G[:-1] * G[1:] <= 0)
    idx = np.nonzero(sign)[0]
    if idx.size == 0:
        raise InfeasibleDesignError(f"no exact developable design with {m} layers of {n} cells was found "
                                    "(the least-squares fallback is not available in this version yet)")
    roots = bracketed_root(lambda s: shooting_residual(n, surface, m, s), S[idx], S[idx + 1])
    branches = []
    for s_root in roots:
        z = _march(n, surface, m, np.array([s_root]))[0][0]
        h1 = np.diff(z)
        R = surface.radius(z)
        g = layer_geometry(n, R[:-1], R[1:], h1, np.zeros(m))
        branches.append(Tessellation(n=n, b=2 * R * np.sin(np.pi / n), c=g["c"], beta=g["beta"], h1=h1,
                                     phi1=g["phi1"], h2=np.zeros(m), phi2=g["phi2"], z0=surface.z1))
    chosen = min(branches, key=lambda t: float(np.max(t.h1) / np.min(t.h1)))
    return chosen, branches
