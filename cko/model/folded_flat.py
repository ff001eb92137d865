"""The folded-flat plane ``h = 0``: where (2.10) holds there, and ``phi_f``.

On ``h = 0`` the axial balance (2.9) holds identically (``U`` is even in
``h``), so the stationary points are the roots of the torque (2.10) alone.
They lie in a closed-form interval and are bracketed there by a short scan
that also brackets pairs of roots closer than the scan spacing.
"""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from .energy import energy_hessian
from .roots import bracketed_root
from .unit import Units

__all__ = ["folded_flat_stationary_points", "folded_flat_twist", "kinematic_twist"]


def _edge_torque_and_slope(phi, n, c, d, rR, off_sq):
    """(2.10) at ``h = 0`` divided by ``n r R / c``, and its derivative in ``phi``.

    ``G = (1/c - 1/c~) sin(phi) + (1/d - 1/d~) sin(psi)`` with
    ``psi = phi + 2 pi/n``.  Only ``sin(phi/2)`` and ``cos(phi/2)`` are
    evaluated; the other angles follow by the double-angle and addition
    formulas (this scan is the hot path of :func:`stable_states`).
    """
    x, y = np.sin(0.5 * phi), np.cos(0.5 * phi)
    sp, cp = np.sin(np.pi / n), np.cos(np.pi / n)
    xs = x * cp + y * sp              # sin(psi/2)
    ys = y * cp - x * sp              # cos(psi/2)
    u = np.sqrt(off_sq + 4.0 * rR * x * x)
    v = np.sqrt(off_sq + 4.0 * rR * xs * xs)
    s1, c1 = 2.0 * x * y, 1.0 - 2.0 * x * x
    s2, c2 = 2.0 * xs * ys, 1.0 - 2.0 * xs * xs
    tc, td = 1.0 / c - 1.0 / u, 1.0 / d - 1.0 / v
    # c-term and its slope; at the cone point u = 0 (R = r, phi = 0) their
    # limits along phi -> 0+ are -1/sqrt(rR) and 1/c (sin(phi)/u = cos(phi/2)/R there).
    cone = u == 0.0
    Gc = np.where(cone, -1.0 / np.sqrt(rR), tc * s1)
    dGc = np.where(cone, 1.0 / c, rR * s1 * s1 / u ** 3 + tc * c1)
    G = Gc + td * s2
    dG = dGc + rR * s2 * s2 / v ** 3 + td * c2
    return G, dG


def _edge_torque(phi, *args):
    return _edge_torque_and_slope(phi, *args)[0]


def _edge_torque_slope(phi, *args):
    return _edge_torque_and_slope(phi, *args)[1]


def kinematic_twist(units: Units, length, shift):
    """Twist where a crease of rest length ``length`` has that length at ``h = 0``.

    Solves ``(R - r)^2 + 4 r R sin^2((phi + shift)/2) = length^2`` for
    ``phi + shift`` in ``[0, pi]``: 0 if the crease is longer than ``length``
    everywhere, pi if shorter everywhere.
    """
    u = units.normalized                 # natural length unit (exact): squares stay in the double range
    if u is not units:
        return kinematic_twist(u, np.ldexp(np.asarray(length, float), -units.length_exponent), shift)
    x = (length ** 2 - units.ring_offset_sq) / (4.0 * units.rR)
    return 2.0 * np.arcsin(np.sqrt(np.clip(x, 0.0, 1.0))) - shift


def folded_flat_twist(units: Units, stationary=False):
    """``phi_f``, the twist of the folded-flat state ``h = 0``.

    With ``stationary=False``: the kinematic twist at which ``c~(0, phi) = c``
    (``theta`` of the AFC boundary of figure 4; ``phi_f = phi_s`` exactly when
    ``c = c_fs``, case 1).  With ``stationary=True``: the paper's definition
    below (2.10), the folded-flat stationary point, i.e. the first root of
    (2.10) at ``h = 0`` that is not an energy maximum along ``phi`` (NaN if
    none); this is the ``phi_f`` that decides cases 3(i)-(iii).
    """
    units = units.normalized             # angles only: work in the natural length unit
    if not stationary:
        return kinematic_twist(units, units.c, 0.0)
    pe = folded_flat_stationary_points(units)
    hh, hp, pp = energy_hessian(units.expand(), 0.0, np.nan_to_num(pe))
    return np.min(np.where(~np.isnan(pe) & (pp >= 0.0), pe, np.inf), axis=-1)


def folded_flat_stationary_points(units: Units):
    """All roots of (2.10) on the folded-flat plane ``h = 0``.

    ``dU/dphi (0, phi) = (n r R/c) [(1/c - 1/c~) sin phi + (1/d - 1/d~) sin(phi + 2pi/n)]``.
    Both sines are ``>= 0`` on ``[0, phi_s]`` and ``c~``, ``d~`` increase with
    ``phi``, so roots lie only between ``phi_f`` (``c~ = c``) and ``phi_d``
    (``d~ = d``), where the two crease terms have opposite signs.  That
    interval is scanned at ``EDGE_SCAN_POINTS`` points; sign changes of the
    torque and of its slope (a root pair inside one cell) give brackets,
    each polished by Chandrupatla's method.

    Returns
    -------
    phi : (..., K) ndarray
        Roots sorted, NaN padded (``K >= 1``).
    """
    units = units.normalized             # angles only: the scan runs in the natural length unit
    flat = units.ravel()
    grid, args = _torque_scan_grid(flat)
    with np.errstate(divide="ignore", invalid="ignore"):
        G, dG = _edge_torque_and_slope(grid, *args)
    sG = np.sign(G)
    # 1. exact zeros on the grid; 2. sign changes; 3. extrema with a sign flip.
    rows, cols = np.nonzero(sG == 0.0)
    roots_u = [rows]
    roots_x = [grid[rows, cols]]
    change = sG[:, :-1] * sG[:, 1:] < 0.0
    r1, c1 = np.nonzero(change)
    r2, c2, xm = _root_pair_cells(grid, args, sG, dG)
    b_u = np.concatenate([r1, r2, r2])
    b_lo = np.concatenate([grid[r1, c1], grid[r2, c2], xm])
    b_hi = np.concatenate([grid[r1, c1 + 1], xm, grid[r2, c2 + 1]])
    if b_u.size:
        sub = tuple(np.broadcast_to(a, grid.shape)[b_u, 0] for a in args)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = bracketed_root(_edge_torque, b_lo, b_hi, args=sub)
        roots_u.append(b_u)
        roots_x.append(x)
    out = _roots_by_unit(np.concatenate(roots_u), np.concatenate(roots_x), flat.size)
    return out.reshape(units.shape + (out.shape[-1],))


def _torque_scan_grid(flat: Units):
    """The scan of :func:`folded_flat_stationary_points`: ``(N, EDGE_SCAN_POINTS)`` twists from ``min(phi_f,
    phi_d)`` to ``max(phi_f, phi_d)`` (clipped to ``[0, phi_s]``), and the ``(N, 1)`` arguments of the torque."""
    pf = folded_flat_twist(flat)
    pd = kinematic_twist(flat, flat.d, 2.0 * np.pi / flat.n)
    lo = np.clip(np.minimum(pf, pd), 0.0, flat.phi_s)
    hi = np.clip(np.maximum(pf, pd), 0.0, flat.phi_s)
    M = tol.EDGE_SCAN_POINTS
    t = np.linspace(0.0, 1.0, M)
    grid = lo[:, None] + (hi - lo)[:, None] * t[None, :]
    args = (flat.n[:, None], flat.c[:, None], flat.d[:, None], flat.rR[:, None], flat.ring_offset_sq[:, None])
    return grid, args


def _root_pair_cells(grid, args, sG, dG):
    """Scan cells holding a pair of roots: the torque keeps its sign at both ends, its slope changes sign,
    and the torque at the slope's root has the other sign.  Returns the cells' rows and columns and that
    extremum's twist (which splits the cell into two brackets)."""
    same = (sG[:, :-1] * sG[:, 1:] > 0.0) & (np.sign(dG[:, :-1]) * np.sign(dG[:, 1:]) < 0.0)
    r2, c2 = np.nonzero(same)
    if not r2.size:
        return r2, c2, np.empty(0)
    sub = tuple(np.broadcast_to(a, grid.shape)[r2, c2] for a in args)
    with np.errstate(divide="ignore", invalid="ignore"):     # c~ = 0 at phi = 0 when a = b: an infinite slope
        xm = bracketed_root(_edge_torque_slope, grid[r2, c2], grid[r2, c2 + 1], args=sub)
        gm = _edge_torque(xm, *sub)
    flip = np.sign(gm) * sG[r2, c2] < 0.0
    return r2[flip], c2[flip], xm[flip]


def _roots_by_unit(ru, rx, N):
    """``(N, K)`` array of the roots ``rx`` of units ``ru``, each row sorted and NaN padded (``K >= 1``)."""
    counts = np.bincount(ru, minlength=N)
    K = max(1, int(counts.max()) if N else 1)
    out = np.full((N, K), np.nan)
    if ru.size:
        order = np.lexsort((rx, ru))
        ru, rx = ru[order], rx[order]
        start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        slot = np.arange(ru.size) - start[ru]
        out[ru, slot] = rx
    return out
