"""Energy landscapes of a unit: the surface of figure 5(a) and the quasi-static
paths of figures 5(b) and 6.

- Under quasi-static *tension* (controlled height) the twist is free, so the
  unit follows ``dU/dphi = 0``; the energy and the axial force
  ``F = dU/dh`` are functions along it.
- Under quasi-static *torsion* (controlled twist) the height is free: the
  unit follows ``dU/dh = 0``, i.e. the axial balance (2.9) ``g = 0`` with
  ``h > 0`` (and the folded-flat plane ``h = 0`` where ``g(0, phi) >= 0``);
  the torque is ``T = dU/dphi``.

Both are traced by :func:`cko.model.continuation.trace_curve` from every
stationary point and every point where the path meets the edge of the
domain, so disconnected branches are found as well.

Forces are dimensionless ``F / EA`` and torques ``T / (EA c)``; energies
``Ubar = U / (EA c)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from .continuation import trace_curve
from .energy import crease_lengths, energy_bar, energy_gradient, energy_hessian
from .folded_flat import folded_flat_stationary_points
from .states import KINDS, balance_height, stable_states
from .unit import Units

__all__ = ["EnergySurface", "Path", "energy_surface", "grid_local_minima", "tension_paths", "torsion_paths"]


@dataclass(frozen=True)
class EnergySurface:
    """``Ubar`` on a grid: ``h`` (length units) and ``phi`` (radians), shape ``(nh, nphi)``."""

    h: np.ndarray
    phi: np.ndarray
    energy: np.ndarray


@dataclass(frozen=True)
class Path:
    """One branch of a quasi-static path.

    ``h`` (length units), ``phi`` (rad), ``energy`` (``U/(EA c)``) and
    ``load``: axial force ``F/EA`` for tension paths, torque ``T/(EA c)`` for
    torsion paths.  ``kind`` is ``"tension"`` or ``"torsion"``.
    """

    kind: str
    h: np.ndarray
    phi: np.ndarray
    energy: np.ndarray
    load: np.ndarray


def _hmax(units: Units):
    return 1.1 * max(float(units.c), float(units.d))


def energy_surface(units: Units, nh=201, nphi=201, hmax=None) -> EnergySurface:
    """``Ubar`` on an ``nh x nphi`` grid over ``0 <= h <= hmax``, ``0 <= phi <= phi_s``.

    ``hmax`` defaults to ``1.1 max(c, d)``; every stationary point lies below
    ``max(c, d)`` (both creases are stretched above it).
    """
    hmax = _hmax(units) if hmax is None else hmax
    h = np.linspace(0.0, hmax, nh)
    phi = np.linspace(0.0, float(units.phi_s), nphi)
    H, P = np.meshgrid(h, phi, indexing="ij")
    return EnergySurface(h, phi, energy_bar(units, H, P))


def grid_local_minima(E):
    """Mask of grid samples not above any of their (up to 8) neighbours.

    Parameters
    ----------
    E : ndarray, shape (k, m)
        Sampled energy, e.g. :attr:`EnergySurface.energy`.

    Returns
    -------
    ndarray of bool, shape (k, m)
    """
    k, m = E.shape
    pad = np.pad(E, 1, constant_values=np.inf)
    is_min = np.ones_like(E, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                is_min &= E <= pad[1 + di:1 + di + k, 1 + dj:1 + dj + m]
    return is_min


def _tension_residual(units: Units):
    c = float(units.c)

    def fun(y):
        h, p = y[0] * c, y[1]
        _, gp = energy_gradient(units, h, p)
        _, hp, pp = energy_hessian(units, h, p)
        return float(gp), np.array([float(hp) * c, float(pp)])
    return fun


def _torsion_residual(units: Units):
    c = float(units.c)
    rR = float(units.rR)
    psi_shift = 2.0 * np.pi / float(units.n)

    def fun(y):
        h, p = y[0] * c, y[1]
        ct, dt = crease_lengths(units, h, p)
        ct, dt = float(ct), float(dt)
        g = 1.0 / c - 1.0 / ct + 1.0 / float(units.d) - 1.0 / dt
        gh = h * (1.0 / ct ** 3 + 1.0 / dt ** 3)
        gp = rR * (np.sin(p) / ct ** 3 + np.sin(p + psi_shift) / dt ** 3)
        return g * c, np.array([gh * c * c, gp * c])
    return fun


def _stationary_seeds(units: Units):
    """Interior stationary points: zero-energy and prestressed states and ``(h0, phi0)``.

    (Contact states are constrained minima, on neither path.)
    """
    s = stable_states(units)
    seeds = [(float(h), float(p)) for h, p, k in zip(s.h, s.phi, s.kind)
             if k in (KINDS.index("zero-energy"), KINDS.index("prestressed")) and h > 0]
    if not np.isnan(s.h0):
        seeds.append((float(s.h0), float(units.phi0)))
    return seeds


def _seeds_tension(units: Units):
    seeds = _stationary_seeds(units)
    seeds += [(0.0, float(p)) for p in np.ravel(folded_flat_stationary_points(units)) if not np.isnan(p)]
    # where dU/dphi = 0 meets the walls: d~ = d on phi = 0, c~ = c on phi = phi_s
    d0 = float(crease_lengths(units, 0.0, 0.0)[1])
    cs = float(crease_lengths(units, 0.0, units.phi_s)[0])
    if units.d > d0:
        seeds.append((float(np.sqrt((units.d - d0) * (units.d + d0))), 0.0))
    if units.c > cs:
        seeds.append((float(np.sqrt((units.c - cs) * (units.c + cs))), float(units.phi_s)))
    return seeds


def _seeds_torsion(units: Units):
    seeds = _stationary_seeds(units)
    for wall in (0.0, float(units.phi_s)):
        hw, ok = balance_height(units, wall)
        if ok:
            seeds.append((float(hw), wall))
    return seeds


def _distance_to_polyline(pts, y):
    """Distance from ``y`` (2,) to the polyline ``pts`` (m, 2)."""
    a, b = pts[:-1], pts[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", y - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    return float(np.min(np.hypot(*(a + t[:, None] * ab - y).T)))


def _trace_all(units: Units, fun, seeds, fscale):
    c = float(units.c)
    lo = np.array([0.0, 0.0])
    hi = np.array([_hmax(units) / c, float(units.phi_s)])
    branches = []
    for h, p in seeds:
        y = np.array([h / c, p])
        # a seed on an already traced branch (the chord error of a step is < 1e-4)
        if any(_distance_to_polyline(b, y) < tol.LANDSCAPE_SEED_ATOL for b in branches):
            continue
        pts = trace_curve(fun, y, lo, hi, fscale=fscale)
        if len(pts) > 1:
            branches.append(pts)
    return branches


def tension_paths(units: Units):
    """Branches of the tension path ``dU/dphi = 0`` with energy and axial force.

    Returns
    -------
    list of Path
        ``load`` is the axial force ``F / EA = c dUbar/dh`` (positive: tension).
    """
    c = float(units.c)
    fscale = float(units.n * units.rR / units.c) * (1.0 / c + 1.0 / float(units.d))
    out = []
    for pts in _trace_all(units, _tension_residual(units), _seeds_tension(units), fscale):
        h, p = pts[:, 0] * c, pts[:, 1]
        gh, _ = energy_gradient(units, h, p)
        out.append(Path("tension", h, p, energy_bar(units, h, p), c * gh))
    return out


def torsion_paths(units: Units):
    """Branches of the torsion path (2.9) ``g = 0``, ``h > 0``, with energy and torque.

    Returns
    -------
    list of Path
        ``load`` is the torque ``T / (EA c) = dUbar/dphi``.  Where
        ``g(0, phi) >= 0`` the unit under torsion lies folded flat on
        ``h = 0`` instead (not part of these branches).
    """
    c = float(units.c)
    fscale = 1.0 + c / float(units.d)
    out = []
    for pts in _trace_all(units, _torsion_residual(units), _seeds_torsion(units), fscale):
        h, p = pts[:, 0] * c, pts[:, 1]
        _, gp = energy_gradient(units, h, p)
        out.append(Path("torsion", h, p, energy_bar(units, h, p), gp))
    return out
