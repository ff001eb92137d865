"""Phase diagrams (figure 4) and energy-barrier maps (figure 7), vectorised.

Every grid point is a unit analysed by :func:`cko.model.states.stable_states`: the
phase is read off the stable states actually found, not off the paper's
boundary formulas, so the diagram is also right where the paper's cases do
not apply.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .classify import PHASES, phase_code
from .energy import energy_bar
from .states import saddle_point, stable_states
from .unit import Units, is_valid_unit

__all__ = ["PhaseDiagram", "phase_diagram", "BarrierMap", "barrier_map"]


@dataclass(frozen=True)
class PhaseDiagram:
    """Phases over a ``(c, beta)`` grid.

    Attributes
    ----------
    c : (nc,) ndarray
        Mountain crease lengths (length units).
    beta : (nbeta,) ndarray
        Angles (radians).
    phase : (nbeta, nc) int8 ndarray
        Index into :data:`cko.model.classify.PHASES` (0: invalid cell).
    barrier : (nbeta, nc) ndarray
        Energy barrier ``U/(EA c)`` of bistable units (the exact mountain pass
        minus the lower state's energy; ``Ubar(h0, phi0)`` for two zero-energy
        states, figure 7), NaN elsewhere.
    """

    n: int
    a: float
    b: float
    c: np.ndarray
    beta: np.ndarray
    phase: np.ndarray
    barrier: np.ndarray

    @property
    def labels(self):
        return PHASES


def phase_diagram(n, a, b, c, beta, *, chunk=250_000) -> PhaseDiagram:
    """Phase diagram of figure 4 for given ``n``, ``a``, ``b`` over ``c`` x ``beta``.

    Parameters
    ----------
    n : int
    a, b : float
        Top and bottom edges (length units).
    c : (nc,) array_like
        Mountain crease lengths.
    beta : (nbeta,) array_like
        Angles in radians.
    chunk : int
        Units analysed per vectorised batch (bounds memory).

    Returns
    -------
    PhaseDiagram
    """
    c = np.asarray(c, float)
    beta = np.asarray(beta, float)
    C, B = np.meshgrid(c, beta)
    valid = is_valid_unit(n, a, b, C, B)
    phase = np.zeros(C.shape, dtype=np.int8)
    barrier = np.full(C.shape, np.nan)
    idx = np.flatnonzero(valid)
    for part in np.array_split(idx, max(1, -(-idx.size // chunk))):
        if part.size == 0:
            continue
        units = Units(n, a, b, C.flat[part], B.flat[part])
        s = stable_states(units)
        code = phase_code(s)
        phase.flat[part] = code
        barrier.flat[part] = s.barrier
    return PhaseDiagram(int(n), float(a), float(b), c, beta, phase, barrier)


@dataclass(frozen=True)
class BarrierMap:
    """Energy barrier ``Ubar(h0, phi0)`` over edge ratio ``a/b`` and height ``h1`` (figure 7).

    ``barrier`` has shape ``(nh1, nratio)``; NaN where no valid bistable unit
    with these stable heights exists.  ``b`` and ``beta`` are the solved unit
    parameters on the same grid.
    """

    n: int
    c: float
    h2: float
    ratio: np.ndarray
    h1: np.ndarray
    barrier: np.ndarray
    b: np.ndarray
    beta: np.ndarray


def barrier_map(n, c, h2, ratio, h1) -> BarrierMap:
    """Figure 7: barrier of the bistable unit with mountain crease ``c`` and
    zero-energy heights ``h1``, ``h2``, over a grid of ``a/b`` and ``h1``.

    For given ``rho = a/b`` the unit follows in closed form (``docs/model.md``,
    "The barrier map of figure 7"): with ``X = R^2`` and ``k = (h1^2 - h2^2)/(4 rho cos(pi/n))``,
    (3.2)-(3.5) give ``cos(phi1 + pi/n) = k/X`` and
    ``(1 + rho^2) X - C = 2 rho sin(pi/n) sqrt(X^2 - k^2)`` with
    ``C = 2 rho k cos(pi/n) + c^2 - h1^2``, a quadratic in ``X`` once squared.
    Of its roots those that satisfy the unsquared equation and give a valid
    cell with both states in the domain are kept; where two remain, the one
    with the larger ``R`` (the wider unit) is shown.

    Returns
    -------
    BarrierMap
    """
    ratio = np.asarray(ratio, float)
    h1 = np.asarray(h1, float)
    Q, H1 = np.meshgrid(ratio, h1)
    sn, cn = np.sin(np.pi / n), np.cos(np.pi / n)
    k = (H1 ** 2 - h2 ** 2) / (4.0 * Q * cn)
    C = 2.0 * Q * k * cn + c * c - H1 ** 2
    A2 = (1.0 + Q ** 2) ** 2 - 4.0 * Q ** 2 * sn ** 2
    A1 = -2.0 * C * (1.0 + Q ** 2)
    A0 = C ** 2 + 4.0 * Q ** 2 * sn ** 2 * k ** 2
    disc = A1 ** 2 - 4.0 * A2 * A0
    best_b = np.full(Q.shape, np.nan)
    best_beta = np.full(Q.shape, np.nan)
    best_R = np.full(Q.shape, -np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        for sign in (1.0, -1.0):
            X = (-A1 + sign * np.sqrt(disc)) / (2.0 * A2)
            ok = (disc >= 0) & (X > 0) & (X >= np.abs(k)) & ((1.0 + Q ** 2) * X - C >= 0)
            R = np.sqrt(np.where(ok, X, 1.0))
            lam = np.sqrt(np.clip(1.0 - (k / np.where(ok, X, 1.0)) ** 2, 0.0, 1.0))   # sin(phi1 + pi/n)
            cosb = (R * sn - lam * Q * R) / c
            ok &= np.abs(cosb) < 1.0
            ok &= lam >= sn                       # phi1 >= 0: both states in the domain
            b = 2.0 * R * sn
            beta = np.arccos(np.clip(cosb, -1.0, 1.0))
            ok &= is_valid_unit(n, Q * b, b, c, beta)
            better = ok & (R > best_R)
            best_R = np.where(better, R, best_R)
            best_b = np.where(better, b, best_b)
            best_beta = np.where(better, beta, best_beta)
    barrier = np.full(Q.shape, np.nan)
    found = ~np.isnan(best_b)
    if np.any(found):
        units = Units(n, Q[found] * best_b[found], best_b[found], c, best_beta[found])
        h0, phi0 = saddle_point(units)
        barrier[found] = energy_bar(units, np.nan_to_num(h0), phi0)
        barrier[found] = np.where(np.isnan(h0), np.nan, barrier[found])
    return BarrierMap(int(n), float(c), float(h2), ratio, h1, barrier, best_b, best_beta)
