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

The scans only bracket, and they need the radius at many heights on the way
up: they read it off :class:`ScanGenerator`, a cubic interpolation of the
surface's own samples (the exact radius at ``GENERATOR_SAMPLES`` heights),
which costs a few operations per height whatever the surface (an implicit
surface costs a bracketed root per height) and is within ~1e-13 of the radius
on a smooth generator.  The polish is Newton's method on the full system in
the interior ring heights and ``S``: each layer's angle sum depends on its two
rings and on ``S`` only, so the Jacobian is bidiagonal with a last column, and
one forward recurrence solves each step.  It runs on the scan generator first,
then with the exact radius, so every design it returns has its rings on the
surface and (3.9) to rounding.  A march is ``m - 1`` layers in sequence; how
the solver keeps to about three of them (the edges of the feasible windows
halved on one layer, each layer's scan stopped at its first sign change):
``docs/model.md``, "Reduction 2", "Cost".

Everything runs in the design's natural length unit (an exact rescaling, see
:mod:`cko.design.nondevelopable`): the finite-difference steps and floors of
:func:`_newton_rings` and the least-squares search are then relative to the
design's size, and the result does not depend on the spec's length unit.
"""

from __future__ import annotations

import math

import numpy as np

from .. import tolerances as tol
from ..errors import InfeasibleDesignError
from ..model.roots import bracketed_root
from ..model.unit import alpha_and_convexity
from .nondevelopable import (_solve_nondevelopable, check_tessellation_layers, layer_geometry, natural_exponent,
                             scale_tessellation, scaled_surface, tessellation_from_rings)

__all__ = ["angle_sum", "shooting_residual", "solve_developable", "ScanGenerator", "S_SCAN", "H_SCAN",
           "EDGE_BISECTIONS", "EDGE_ROUND_BISECTIONS", "EDGE_MARCHED_ROUNDS", "EDGE_STENCIL",
           "EDGE_LAYER_ROUND_BISECTIONS", "NEWTON_ITERATIONS", "H_SCAN_BY_ROW"]

#: Trial angle sums scanned for sign changes of the shooting residual.
S_SCAN = 256
#: Halvings locating each edge of a feasible window of trial sums: the
#: scan's widest spacing (~0.08 rad) / 2**30 ~ 1e-10 rad, far below any
#: window holding a root.
EDGE_BISECTIONS = 30
#: Halvings of one marched round of the edge search: the ``2**5 - 1`` midpoints they can visit are
#: marched at once (30 halvings: 6 marches instead of 30, where they cannot be judged on one layer).
EDGE_ROUND_BISECTIONS = 5
#: Rounds of an edge's halvings marched, at most, before the rest is decided on one layer.
EDGE_MARCHED_ROUNDS = 2
#: Marched points, at most, whose rings the one-layer halvings interpolate (a quintic on a smooth piece).
EDGE_STENCIL = 6
#: Halvings replayed, at most, on one evaluation of the last layer, where a bracket's ends part (up to
#: ``2**10 - 1`` points each, one angle sum a point; a layer between is scanned, ``2**5 - 1`` points a
#: round).  An evaluation's fixed cost (about a hundred array operations) outweighs its points' up to
#: this many: the 25 or 30 halvings of an edge take three evaluations.
EDGE_LAYER_ROUND_BISECTIONS = 10
#: Heights scanned per layer and trial to bracket the first root of ``S_i(h) = S``.
H_SCAN = 48
#: The scanned heights as fractions of the height left, dense near ``h = 0`` where ``S_i`` varies fastest.
_H_FRACTIONS = np.linspace(0.0, 1.0, H_SCAN + 1)[1:] ** 2
#: A layer's scan of more angle sums than this (rows x heights, guided by the tallest layer below) is
#: guided row by row instead, each row to twice its own layer below: the bookkeeping costs about ten
#: array operations, an angle sum about eighty operations an entry (the first march's wide layers).
H_SCAN_BY_ROW = 1024
#: Iterations of the Newton polish, at most, on each generator (the scan's, then the exact one).
NEWTON_ITERATIONS = 30


class ScanGenerator:
    """The generator ``rho = R(z)`` the scans read: cubic interpolation of equally spaced samples.

    Parameters
    ----------
    z1, z2 : float
        Heights of the first and the last sample (length units).
    R : (N,) array, ``N >= 4``
        Radii at ``N`` equally spaced heights from ``z1`` to ``z2`` (length units), as
        :meth:`~cko.design.surface.TargetSurface.samples` gives them.

    Notes
    -----
    ``radius(z)`` is the cubic through the four samples around ``z`` (the end cells use the four
    end samples; each cell's cubic kept as powers of its coordinate, for Horner's rule): the
    samples at the samples (to rounding), within ``(3/128) dz^4 max|R''''|`` between them
    (``dz = (z2 - z1) / (N - 1)``: ~1e-16 of the radius for the figure 10 surfaces).  Like a
    :class:`~cko.design.surface.TargetSurface` it has ``z1``, ``z2`` and a vectorised ``radius``;
    its cost per height is a few operations.  ``radii`` holds the samples.
    """

    def __init__(self, z1, z2, R):
        self.z1, self.z2 = float(z1), float(z2)
        self.radii = np.asarray(R, float)
        self._per_spacing = (self.radii.size - 1) / (self.z2 - self.z1)
        self._last_cell = self.radii.size - 3.0
        # the cubic of cell k (nodes k - 1 .. k + 2) in t = (z - z_k) / dz, cells 1 .. N - 3, as powers of t:
        # one array a power (coefficient of t**p of cell k at [p][k]), for one gather each
        r0, r1, r2, r3 = (self.radii[j:self.radii.size - 3 + j] for j in range(4))
        c = np.empty((4, self.radii.size))
        c[:, [0, -2, -1]] = np.nan
        c0, c1, c2, c3, work = c[0, 1:-2], c[1, 1:-2], c[2, 1:-2], c[3, 1:-2], np.multiply(r0, 2.0)
        c0[:] = r1
        np.multiply(r1, 3.0, out=c1)                     # c1 = r2 - (2 r0 + 3 r1 + r3) / 6, in place
        c1 += work
        c1 += r3
        c1 /= 6.0
        np.subtract(r2, c1, out=c1)
        np.add(r0, r2, out=c2)                           # c2 = (r0 + r2) / 2 - r1
        c2 /= 2.0
        c2 -= r1
        np.subtract(r3, r0, out=c3)                      # c3 = (r3 - r0) / 6 + (r1 - r2) / 2
        c3 /= 6.0
        np.subtract(r1, r2, out=work)
        work /= 2.0
        c3 += work
        self._cubics = tuple(c)

    def radius(self, z):
        """The interpolated ``R(z)`` (length units), elementwise; NaN where ``z`` is NaN."""
        z = np.asarray(z, float)
        if z.ndim == 0:
            return self.radius(z.reshape(1))[0]
        t = z - self.z1
        t *= self._per_spacing
        k = np.floor(t)
        np.fmax(k, 1.0, out=k)                                            # NaN -> cell 1, and t NaN
        np.fmin(k, self._last_cell, out=k)
        t -= k
        i = k.astype(np.intp)
        c0, c1, c2, c3 = self._cubics
        r = c3[i]
        r *= t                                                            # Horner's rule, in place
        r += c2[i]
        r *= t
        r += c1[i]
        r *= t
        r += c0[i]
        return r


def _scan_generator(surface, e):
    """The :class:`ScanGenerator` of ``surface``'s samples in the natural length unit ``2**e`` (exact scaling)."""
    R, _ = surface.samples()
    # times the power of two 2**-e: exact (e is bounded by the supported lengths), as np.ldexp, and cheaper
    return ScanGenerator(math.ldexp(surface.z1, -e), math.ldexp(surface.z2, -e), R * math.ldexp(1.0, -e))


def angle_sum(n, surface, z0, R0, h):
    """``alpha + beta`` (rad) of the layer from ring ``(z0, R0)`` with height ``h``, h2 = 0.

    Elementwise over broadcast arrays; NaN where the layer is infeasible (no
    cell, non-convex cell, negative twist).  ``surface``: anything with a
    vectorised ``radius`` (a :class:`~cko.design.surface.TargetSurface` or a
    :class:`ScanGenerator`).  The scans' form, :func:`_flat_angle_sum`.
    """
    z0, R0, h = np.broadcast_arrays(*(np.asarray(x, float) for x in (z0, R0, h)))
    return np.where(h > 0, _flat_angle_sum(n, R0, surface.radius(z0 + h), h), np.nan)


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


def _flat_angle_sum(n, R0, R1, h):
    """:func:`_layer_angle_sum` in the fewest operations, for the scans: ``alpha + beta`` (rad), NaN where
    infeasible, from the flat cell's vertices.

    Reduction 1 gives ``x = cos(phi1 + pi/n) = h^2 / (4 R0 R1 cos(pi/n))``
    (``lambda = sin(phi1 + pi/n)``; on the wall, ``phi1 < 0`` by at most
    ``ANGLE_ATOL``, ``phi1 = 0``), ``c^2 = h^2 + (R0 - R1)^2 + 2 R0 R1 (1 -
    cos phi1)`` and ``cos(beta) = (R0 sin(pi/n) - lambda R1) / c``.  In the
    flat cell ``B1 = 0``, ``B2 = (b, 0)``, ``A1 = c (cos beta, sin beta)``
    (``b = 2 R0 sin(pi/n)``, ``a = 2 R1 sin(pi/n)``); ``A2`` is at ``c`` from
    ``B2`` and ``a`` from ``A1``, beyond the valley crease ``B2 A1``, at the
    angle ``g`` of the triangle ``A1 B2 A2`` (``2 c d cos g = c^2 + d^2 -
    a^2``, ``2 c d sin g = 4 area``).  The angle sum is ``pi`` less the turn
    from ``B1 A1`` to ``B2 A2``: one ``atan2``, four square roots, no other
    transcendental.  Convex: ``0 < beta < pi``, the triangle exists
    (``area > 0``), ``A2`` above ``B1 B2`` (``alpha < pi``) and a left turn
    at ``A1``.  The valley length and Heron's factors are formed as in
    :func:`~cko.model.unit.alpha_and_convexity`.  Arrays of one shape.
    """
    sn, cn = math.sin(math.pi / n), math.cos(math.pi / n)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # each value rounded as its plain expression rounds it (operands at most commuted), in place where the
        # array has the layers' shape
        RR = R0 * R1
        hh = h * h
        x = hh / ((4.0 * cn) * RR)
        if not isinstance(x, np.ndarray):                                 # one layer of scalars
            return _flat_angle_sum(n, *(np.reshape(v, 1) for v in (R0, R1, h))).reshape(())
        xc = np.minimum(x, cn)                                            # phi1 < 0 (at most ANGLE_ATOL): 0
        lam = 1.0 - xc
        lam *= 1.0 + xc
        np.sqrt(lam, out=lam)
        dR = R0 - R1
        dR *= dR
        c = hh + dR
        xc *= cn                                                          # 1 - cos(phi1) = 1 - (x cn + lam sn)
        xc += lam * sn
        np.subtract(1.0, xc, out=xc)
        xc *= 2.0 * RR
        c += xc
        np.sqrt(c, out=c)
        cosb = R0 * sn - lam * R1
        cosb /= c
        versb = 1.0 - cosb                                                # 1 - cos(beta)
        sinb = 1.0 + cosb
        sinb *= versb
        np.sqrt(sinb, out=sinb)
        b, a = (2.0 * sn) * R0, (2.0 * sn) * R1
        b2 = 2.0 * b
        s2 = b2 * c
        s2 *= versb                                                       # 4 b c sin^2(beta / 2)
        d2 = b - c
        d2 *= d2
        d2 += s2                                                          # valley crease squared (2.1)
        a_b, a_b_sum, c2 = a - b, a + b, 2.0 * c                           # Heron: b - a = -(a - b), b + a = a + b
        area4 = a_b + c2
        area4 *= a_b_sum
        area4 -= s2
        heron = a_b_sum - c2
        heron *= a_b
        np.subtract(s2, heron, out=heron)
        area4 *= heron
        np.sqrt(area4, out=area4)
        cos_g = c * c
        cos_g += d2
        cos_g -= a * a
        ex = c * cosb
        ex -= b
        ey = c * sinb                                                     # B2 -> A1
        ux = cos_g * ex
        ux += area4 * ey
        uy = cos_g * ey
        uy -= area4 * ex                                                  # B2 -> A2, times 2 d^2
        turn_sin = cosb * uy
        turn_sin -= sinb * ux
        turn_cos = cosb * ux
        turn_cos += sinb * uy
        # convex: 0 < beta < pi (sin(beta) > 0: |cos(beta)| < 1), area4 > 0, uy > 0, and the left turn at A1
        # (2 d2 b sin(beta) > turn_sin); NaN fails every test
        left = d2 * b2
        left *= sinb
        left -= turn_sin
        np.minimum(left, sinb, out=left)
        np.minimum(left, area4, out=left)
        np.minimum(left, uy, out=left)
        ok = left > 0.0
        ok &= x <= math.cos(math.pi / n - tol.ANGLE_ATOL)
        out = np.arctan2(turn_sin, turn_cos)
        np.subtract(np.pi, out, out=out)
        return np.where(ok, out, np.nan)


def _sign_change(V):
    """Mask ``(k, H - 1)``: ``V`` changes sign (or touches 0) between neighbouring finite columns."""
    return np.isfinite(V[:, :-1]) & np.isfinite(V[:, 1:]) & (V[:, :-1] * V[:, 1:] <= 0)


def _scan_sign_changes(V):
    """:func:`_sign_change` of scanned values ``V`` (rows x :data:`H_SCAN`), as a mask of the same shape (the
    last column False).  The angle sums are finite or NaN, so the product of neighbours alone decides."""
    flat = V.ravel()
    change = np.zeros(V.shape, bool)
    np.less_equal(flat[:-1] * flat[1:], 0.0, out=change.reshape(-1)[:-1])
    change[:, -1] = False                                    # the pairs across the end of a row
    return change


def _first_change(change):
    """``(j, has, at)`` of a row-major mask ``(k, H_SCAN)``: each row's first True column (0 where none),
    whether it has one, and its flat index.  ``argmax`` and a gather, not ``any`` (a reduction, several
    times dearer on the scans' small arrays)."""
    j = change.argmax(axis=1)
    at = j + np.arange(0, change.size, H_SCAN)
    return j, change.reshape(-1)[at], at


def _every(mask):
    """Whether the 1-D boolean ``mask`` is all True: its first False, by ``argmin`` (cheaper than ``all``)."""
    return mask.size == 0 or bool(mask[mask.argmin()])


def _scan_values(n, surface, z0, S, span, first=H_SCAN, kernel=None):
    """``S_i(H) - S`` (rad) at the scanned heights ``H = span * _H_FRACTIONS`` (rows x :data:`H_SCAN`) of the
    layers from the rings at ``z0`` (``span = z2 - z0 > 0``), its sign changes (:func:`_scan_sign_changes`),
    the rings' radii ``R(z0)`` and each row's first sign change (:func:`_first_change`).  ``kernel``: the
    angle sum of rings and heights, :func:`_flat_angle_sum` by default.

    Rows that share one bottom ring (the first layer of every trial) share
    its angle sums: computed once.  Otherwise only the ``first`` columns
    (one count, or one a row) are computed first, the rest only for the
    rows without a sign change there: what the first sign change needs.
    Entries not computed are NaN.
    """
    kernel = kernel or _flat_angle_sum
    k = z0.size
    if z0[z0.argmin()] == z0[z0.argmax()]:
        H = span[0] * _H_FRACTIONS
        R = surface.radius(np.concatenate([z0[:1], z0[0] + H]))
        V = kernel(n, np.full(H_SCAN, R[0]), R[1:], H)[None, :] - S[:, None]
        change = _scan_sign_changes(V)
        return V, change, np.full(k, R[0]), _first_change(change)
    V = np.empty((k, H_SCAN))
    V.fill(np.nan)
    by_row = isinstance(first, np.ndarray)
    if by_row:                                        # one count a row: the entries of the rows, flat
        row, col = _scan_entries(np.zeros(k, np.intp), first)
        H = span[row] * _H_FRACTIONS[col]
        R = surface.radius(np.concatenate([z0, z0[row] + H]))
        R0 = R[:k]
        V.reshape(-1)[row * H_SCAN + col] = kernel(n, R0[row], R[k:], H) - S[row]
    else:
        H = span[:, None] * _H_FRACTIONS[:first]
        R = surface.radius(np.concatenate([z0, (H + z0[:, None]).ravel()]))
        R0 = R[:k]
        sums = kernel(n, R0.repeat(first), R[k:], H.ravel())         # one flat call: the rows' shapes agree
        np.subtract(sums.reshape(k, first), S[:, None], out=V[:, :first])
    change = _scan_sign_changes(V)                    # the first columns' changes (the rest NaN): argmax as on all
    first_change = _first_change(change)
    short = first < H_SCAN                            # the rows scanned short of the top (one flag, or one a row)
    rest = (short & ~first_change[1]).nonzero()[0] if by_row or short else ()
    if len(rest):
        row, col = _scan_entries(np.broadcast_to(first, (k,))[rest], np.full(rest.size, H_SCAN))
        row = rest[row]
        H = span[row] * _H_FRACTIONS[col]
        V.reshape(-1)[row * H_SCAN + col] = kernel(n, R0[row], surface.radius(z0[row] + H), H) - S[row]
        change = _scan_sign_changes(V)
        first_change = _first_change(change)
    return V, change, R0, first_change


def _scan_entries(start, stop):
    """Row and column indices of the entries ``start[r] <= col < stop[r]`` of every row ``r``, row by row."""
    counts = stop - start
    row = np.arange(counts.size).repeat(counts)
    return row, np.arange(row.size) - (counts.cumsum() - counts - start).repeat(counts)


def _first_height(n, surface, z0, S, approx=False, previous=None):
    """First ``h`` in ``(0, z2 - z0]`` with ``S_i(h) = S``, elementwise, for the layers from the rings at ``z0``.

    The heights are scanned (dense near ``h = 0``, where ``S_i`` varies
    fastest); the first sign change is polished by the bracketed solver, or,
    with ``approx=True`` (bracketing scans only), linearly interpolated in its
    cell.  ``previous`` (the height of each row's layer below) only says how
    far up the scan is likely to go (to twice the tallest in a first pass, or
    each row to twice its own where that scan would exceed
    :data:`H_SCAN_BY_ROW` angle sums): the first sign change is the same.
    The angle sums:
    :func:`_flat_angle_sum` for the approximate scans,
    :func:`_layer_angle_sum` for the exact ones.
    Returns ``(h, overshoot, cell)``: ``h`` is NaN where there is no root;
    ``overshoot`` is ``S_i(z2 - z0) - S`` where the layer would need to be
    taller than the height left (``S_i > S`` all the way up), NaN elsewhere;
    ``cell`` the scan cell of the root (-1 where none).
    """
    span = surface.z2 - z0
    if not span[span.argmin()] > 0.0:               # no layer where no height is left
        out, over, cell = np.full(S.shape, np.nan), np.full(S.shape, np.nan), np.full(S.shape, -1, np.intp)
        live = np.flatnonzero(span > 0)
        if live.size:
            out[live], over[live], cell[live] = _first_height(n, surface, z0[live], S[live], approx,
                                                              None if previous is None else previous[live])
        return out, over, cell
    first = H_SCAN
    if previous is not None:
        ratio = previous / span
        tallest = float(ratio[ratio.argmax()])
        if tallest < 0.5:
            first = min(H_SCAN, math.ceil(H_SCAN * math.sqrt(2.0 * tallest)) + 1)
        if first * z0.size > H_SCAN_BY_ROW:           # each row to twice its own layer below
            first = np.where(ratio < 0.5, np.minimum(np.ceil(H_SCAN * np.sqrt(2.0 * ratio)) + 1, H_SCAN),
                             H_SCAN).astype(np.intp)
    kernel = _flat_angle_sum if approx else _layer_angle_sum
    V, _, R0, (j, has, at) = _scan_values(n, surface, z0, S, span, first, kernel)
    every = _every(has)
    rows = slice(None) if every else has.nonzero()[0]
    if not every:
        j, at = j[rows], at[rows]
    lo, hi = span[rows] * _H_FRACTIONS[j], span[rows] * _H_FRACTIONS[j + 1]
    if approx:
        v0, v1 = V.reshape(-1)[at], V.reshape(-1)[at + 1]
        w = np.full(v0.shape, 0.5)                                 # the middle where flat
        np.divide(v0, v0 - v1, out=w, where=v0 != v1)
        hi -= lo
        hi *= w
        h = lo + hi
    else:
        f = lambda h, z, R, s: np.where(h > 0, kernel(n, R, surface.radius(z + h), h), np.nan) - s  # noqa: E731
        h = bracketed_root(f, lo, hi, args=(z0[rows], R0[rows], S[rows])) if j.size else lo
    over = np.empty(S.shape)
    over.fill(np.nan)
    if every:
        return h, over, j
    out, cell = np.full(S.shape, np.nan), np.full(S.shape, -1, np.intp)
    out[rows], cell[rows] = h, j
    up = ~has & np.all(np.isfinite(V) & (V > 0), axis=1)
    over[up] = V[up, -1]
    return out, over, cell


def _march(n, surface, m, S, approx=False, start=None):
    """Ring heights ``(len(S), m + 1)`` for trial sums ``S`` (last ring at z2), the overshoot residual of the
    first layer that needs more height than is left, and each layer's scan cell ``(len(S), m - 1)`` (-1
    where it has no root).

    Only the trials still standing are marched on, each layer's scan guided
    by the layer below (:func:`_first_height`).  ``start = (z, cells)``: the
    rings ``(len(S), L + 1)`` and scan cells ``(len(S), L)`` of the first
    ``L >= 1`` layers, known (:func:`_smooth_start`): the march starts at
    layer ``L``."""
    S = np.atleast_1d(np.asarray(S, float))
    z = np.full((S.size, m + 1), np.nan)
    z[:, 0] = surface.z1
    over = np.full(S.size, np.nan)
    cells = np.full((S.size, m - 1), -1, np.intp)
    rows, z0, s, below, bottom = slice(None), z[:, 0], S, None, 0  # rows: every trial, until one stops
    if start is not None:
        bottom = start[1].shape[1]
        z[:, :bottom + 1], cells[:, :bottom] = start
        z0, below = z[:, bottom], z[:, bottom] - z[:, bottom - 1]
    for i in range(bottom, m - 1):
        if z0.size == 0:
            break
        h, over[rows], cells[rows, i] = _first_height(n, surface, z0, s, approx, below)
        z0 = z0 + h
        z[rows, i + 1] = z0
        up = np.isfinite(h)
        if _every(up):
            below = h
        else:
            rows = up.nonzero()[0] if isinstance(rows, slice) else rows[up]
            z0, s, below = z0[up], s[up], h[up]
    z[:, m] = np.where(np.isfinite(z[:, m - 1]) & (z[:, m - 1] < surface.z2), surface.z2, np.nan)
    return z, over, cells


def _shoot(n, surface, m, S, approx=False, start=None):
    """:func:`shooting_residual` ``G(S)``, the ring heights ``(len(S), m + 1)`` and the scan cells
    ``(len(S), m - 1)`` of its march (:func:`_march`, from ``start``)."""
    z, over, cells = _march(n, surface, m, S, approx=approx, start=start)
    last = np.flatnonzero(np.isfinite(z[:, m]))
    G = np.where(np.isfinite(over), over, np.nan)
    if last.size:
        R = surface.radius(z[last, m - 1:].ravel()).reshape(-1, 2)
        G[last] = (_flat_angle_sum if approx else _layer_angle_sum)(n, R[:, 0], R[:, 1], z[last, m] - z[last, m - 1]) \
            - np.atleast_1d(S)[last]
    return G, z, cells


def shooting_residual(n, surface, m, S, approx=False):
    """``G(S) = S_m(z2 - z_m) - S`` (rad), vectorised over trial sums.

    Where an earlier layer already needs more height than is left, the
    shooting overshoots ``z2`` as it does for ``G > 0``; there ``G`` is that
    layer's (positive) residual at the height left, so the residual keeps its
    sign across the edge of the feasible set.  NaN where infeasible otherwise.
    """
    return _shoot(n, surface, m, S, approx)[0]


def _refine_window_edges(n, surface, m, scan, starts):
    """Add to the scan ``(S, G, Z, C)`` (trial sums, residuals, ring heights, scan cells) the edge points of
    every feasible window of ``S``; also march the trial sums ``starts`` (the returned ``(G, Z, C)``).

    ``G`` is NaN where the shooting is infeasible; a window of finite ``G``
    narrower than the scan's spacing may hold a sign change between its edge
    and its first sample (figure 10(c) cone with 2 layers of 4 cells: the
    window is 0.065 rad wide).  Each feasible/infeasible transition of the
    scan is bisected (all at once, :data:`EDGE_BISECTIONS` halvings,
    :func:`_window_edges`) and the finite end point is inserted, with its
    march, so every sign change inside a window is bracketed by finite
    samples.  ``starts`` ride along with the edges' last march.
    """
    S, G = scan[:2]
    fin = np.isfinite(G)
    k = np.nonzero(fin[:-1] != fin[1:])[0]
    if k.size == 0:
        return scan, _shoot(n, surface, m, starts, approx=True)
    edges, marched = _window_edges(n, surface, m, scan, k, starts)
    order = np.argsort(np.concatenate([S, edges[0]]), kind="stable")
    return tuple(np.concatenate([x, y])[order] for x, y in zip(scan, edges)), marched


def _window_edges(n, surface, m, scan, k, starts):
    """The finite ends ``(S, G, Z, C)`` after :data:`EDGE_BISECTIONS` halvings of the transitions ``k``
    (between ``S[k]`` and ``S[k + 1]``) of the scan ``(S, G, Z, C)``, and the march ``(G, Z, C)`` of ``starts``.

    A bracket whose ends lie on one smooth piece of the march (the same scan
    cells below the layer ``d`` where they part; any bracket when that is the
    first layer, every trial's) has its halvings decided on that one layer
    (:func:`_halvings_on_one_layer`); one march of those final brackets' ends
    checks that they still part, and gives the edges' marches.  The others
    first have rounds of :data:`EDGE_ROUND_BISECTIONS` halvings marched (at
    most :data:`EDGE_MARCHED_ROUNDS`), every midpoint a round can visit at
    once, the halvings replayed on them (:func:`_marched_round`): the same
    points and brackets as one halving per march.  A round after the first
    marches its points from the layer where the bracket's ends part, the
    rings below read off the round before's points on their smooth piece
    (:func:`_smooth_start`; figure 10(c) cone, 100 layers of 4 cells: from
    layer 51), a reading the final march checks as it checks the one-layer
    halvings'.  What is still undecided is marched round by round to the end
    (:func:`_marched_halvings`).  With one transition in a bracket (what the
    scan's resolution stands for), a final bracket that still parts is the
    one of one march per halving: a wrong turn on the way would have left the
    transition behind.
    """
    fin_lo = np.isfinite(scan[1][k])
    ends = [np.stack([x[k], x[k + 1]], axis=1) for x in scan]          # (S, G, Z, C) of the brackets' ends
    level = np.zeros(k.size, np.intp)
    final = np.full((k.size, 2), np.nan)
    todo = None
    for rnd in range(EDGE_MARCHED_ROUNDS + 1):
        before, todo = todo, np.flatnonzero(np.isnan(final[:, 0]))
        if todo.size == 0:
            break
        if rnd == 0:
            marched, a = [x[todo] for x in ends], np.zeros(todo.size, np.intp)
        else:
            p = np.searchsorted(before, todo)                          # the brackets' rows in the round before
            marched, a = _marched_round(n, surface, m, [x[todo] for x in ends], fin_lo[todo], EDGE_ROUND_BISECTIONS,
                                        ([x[p] for x in marched], a[p]))
            r = np.arange(todo.size)[:, None]
            for x, y in zip(ends, marched):
                x[todo] = y[r, np.stack([a, a + 1], axis=1)]
            level[todo] += EDGE_ROUND_BISECTIONS
        u, lo, hi = _halvings_on_one_layer(n, surface, m, marched, a, fin_lo[todo], EDGE_BISECTIONS - level[todo])
        final[todo[u]] = np.stack([lo, hi], axis=1)
    out = [np.empty(k.size), np.empty(k.size), np.empty((k.size, m + 1)), np.empty((k.size, m - 1), np.intp)]
    judged = np.flatnonzero(np.isfinite(final[:, 0]))
    G, Z, C = _shoot(n, surface, m, np.concatenate([final[judged].T.ravel(), starts]), approx=True)
    marched_starts = (G[2 * judged.size:], Z[2 * judged.size:], C[2 * judged.size:])
    fin = np.isfinite(G[:2 * judged.size]).reshape(2, judged.size)
    parted = (fin[0] == fin_lo[judged]) & (fin[1] != fin_lo[judged])
    pick = np.where(fin_lo[judged], 0, judged.size) + np.arange(judged.size)
    for x, y in zip(out, (final[judged, np.where(fin_lo[judged], 0, 1)], G[pick], Z[pick], C[pick])):
        x[judged] = y
    final[judged[~parted]] = np.nan
    for lv in np.unique(level[np.isnan(final[:, 0])]):          # marched to the end, from where they are
        u = np.flatnonzero(np.isnan(final[:, 0]) & (level == lv))
        lo, hi = _marched_halvings(n, surface, m, ends[0][u, 0], ends[0][u, 1], fin_lo[u], EDGE_BISECTIONS - lv)
        edge = np.where(fin_lo[u], lo, hi)
        for x, y in zip(out, (edge,) + _shoot(n, surface, m, edge, approx=True)):
            x[u] = y
    return tuple(out), marched_starts


def _marched_round(n, surface, m, ends, fin_lo, b, previous):
    """One round of ``b`` halvings of the brackets with ends ``ends = (S, G, Z, C)`` (each ``(k, 2, ...)``):
    ``(marched, a)``, the ``(S, G, Z, C)`` of all ``2**b + 1`` points it can visit (:func:`_halving_points`,
    the inner ones marched at once) and the index of the bracket ``[a, a + 1]`` it leaves.

    ``previous = (marched, a)``: the points the brackets were left between, the round before's (rows of
    brackets, the bracket between points ``a`` and ``a + 1``).  A bracket's points are marched from the
    layer where its ends' scan cells part, its rings below read off that round's points
    (:func:`_smooth_start`); brackets that share a start layer are marched at once."""
    points = _halving_points(ends[0][:, 0], ends[0][:, 1], b)
    inner = points[:, 1:-1]
    k, q = inner.shape
    starts = [_smooth_start(m, [x[r] for x in previous[0]], previous[1][r], inner[r]) for r in range(k)]
    G, Z, C = np.empty((k, q)), np.empty((k, q, m + 1)), np.empty((k, q, m - 1), np.intp)
    for bottom in sorted({start[0] for start in starts}):
        g = [r for r in range(k) if starts[r][0] == bottom]
        start = None if bottom == 0 else tuple(np.concatenate([starts[r][j] for r in g]) for j in (1, 2))
        shot = _shoot(n, surface, m, inner[g].ravel(), approx=True, start=start)
        for x, y in zip((G, Z, C), shot):
            x[g] = y.reshape((len(g), q) + y.shape[1:])
    marched = [points] + [np.concatenate([e[:, :1], x, e[:, 1:]], axis=1) for e, x in zip(ends[1:], (G, Z, C))]
    return marched, _replay_halvings(np.isfinite(marched[1][:, 1:-1]) == fin_lo[:, None], b)[0]


def _smooth_start(m, marched, a, S):
    """Where the marches of the trial sums ``S`` inside the bracket ``[a, a + 1]`` of one row of marched
    points ``marched = (P, G, Z, C)`` can start: ``(L, z, cells)``.

    Below the first layer where the bracket's ends' scan cells part, every
    ring is smooth in ``S`` across the bracket (the same cells below it).
    ``L`` is the highest layer, at most that one, whose bottom ring has a
    full stencil (:func:`_smooth_stencil`, :data:`EDGE_STENCIL` points on the
    bracket's smooth piece: these rings become the next one-layer halvings'
    nodes, and the four points those accept, at one end of a piece, can miss
    by ~1e-10 of the height, enough to fail the final march's check); ``z``
    ``(len(S), L + 1)`` are the rings up to it read off the stencil's
    polynomial (barycentric form, as the one-layer halvings read theirs),
    ``cells`` ``(len(S), L)`` the piece's scan cells.  ``(0, None, None)``
    where no layer has one: marched from the bottom.
    """
    P, _, Z, C = marched
    off = C != C[a]                                              # (points, m - 1): off the bracket's piece
    reach = np.where(off.any(axis=1), off.argmax(axis=1), m - 1)  # each point's first layer off it
    top = int(reach[a + 1])
    # the piece of layer L only grows as L drops to the reach of a point that bounds it
    for L in sorted(({top} | set(reach[reach < top].tolist())) - {0}, reverse=True):
        nodes = np.array(_smooth_stencil(C[:, :L], Z[:, L], a))
        if nodes[-1] < 0:
            continue
        xs, ys = np.repeat(P[None, nodes], L, axis=0), Z[nodes, 1:L + 1].T        # one stencil for every ring
        w = np.repeat(_barycentric_weights(xs[:1], np.ones((1, nodes.size), bool)), L, axis=0)
        z = np.empty((S.size, L + 1))
        z[:, 0] = Z[a, 0]
        z[:, 1:] = _polynomial_at(xs, ys, w, np.repeat(S[None], L, axis=0)).T
        return L, z, np.repeat(C[a, None, :L], S.size, axis=0)
    return 0, None, None


def _replay_halvings(same, b):
    """Indices ``(a, c)`` into ``2**b + 1`` points (:func:`_halving_points`) of the bracket left by ``b``
    halvings, ``same`` ``(k, 2**b - 1)`` saying at which inner points the end ``a`` stays."""
    a = []
    for row in same.tolist():                     # a few brackets: b steps each, in Python
        i = 0
        for level in range(b):
            half = 2 ** (b - 1 - level)           # the bracket [i, i + 2 * half], its midpoint i + half
            if row[i + half - 1]:
                i += half
        a.append(i)
    a = np.array(a, np.intp)
    return a, a + 1


def _halving_points(lo, hi, b):
    """Every point ``b`` successive halvings of the brackets ``[lo, hi]`` can visit, in order, ends included:
    ``(len(lo), 2**b + 1)``, each the midpoint ``0.5 * (left + right)`` of its two neighbours one level up,
    as a halving computes it."""
    points = np.empty((np.size(lo), 2 ** b + 1))
    points[:, 0], points[:, -1] = lo, hi
    for level in range(b):
        step = 2 ** (b - level)                                    # the points one level up, step apart
        mid = points[:, step // 2::step]
        np.add(points[:, :-1:step], points[:, step::step], out=mid)
        mid *= 0.5
    return points


def _marched_halvings(n, surface, m, lo, hi, fin_lo, halvings):
    """``(lo, hi)`` after ``halvings`` halvings of transitions between a finite and an infeasible shooting
    residual (``fin_lo``: whether ``lo``'s is finite), :data:`EDGE_ROUND_BISECTIONS` per march."""
    done = 0
    while done < halvings:
        b = min(EDGE_ROUND_BISECTIONS, halvings - done)
        points = _halving_points(lo, hi, b)
        inner = points[:, 1:-1]
        fin = np.isfinite(shooting_residual(n, surface, m, inner.ravel(), approx=True)).reshape(inner.shape)
        a, c = _replay_halvings(fin == fin_lo[:, None], b)
        rows = np.arange(lo.size)
        lo, hi, done = points[rows, a], points[rows, c], done + b
    return lo, hi


def _halvings_on_one_layer(n, surface, m, marched, a, fin_lo, halvings):
    """``(u, lo, hi)``: the brackets ``u`` (indices) halved ``halvings`` more times on one layer, and their ends.

    ``marched = (S, G, Z, C)`` holds marched points (rows of brackets), the
    bracket between points ``a`` and ``a + 1``.  ``d`` is the layer where the
    infeasible end's march stops (the last layer where it has every ring); a
    point is judged feasible where layer ``d`` has a first root or an
    overshoot (:func:`_first_height`), or, for the last layer, closes the
    height (:func:`_layer_feasible`), with its bottom ring ``z_d``: ``z1`` for
    the first layer, else read off the polynomial through up to
    :data:`EDGE_STENCIL` marched points on the bracket's smooth piece (the
    same scan cells below layer ``d``: ``z_d`` is smooth in ``S`` there, and
    kinked where a root crosses a scanned height; barycentric form,
    :func:`_barycentric_weights`).  Brackets with fewer than
    four such points are not halved.  :data:`EDGE_LAYER_ROUND_BISECTIONS`
    halvings are replayed on one evaluation of the last layer (one angle sum
    a point), :data:`EDGE_ROUND_BISECTIONS` on one of a layer between (a scan
    a point; :func:`_one_layer_rounds`); the first layer's angle sums are
    every trial's (:func:`_first_layer_halvings`).  ``halvings``: the same
    count for every bracket.
    """
    P, _, Z, C = marched
    rows = np.arange(a.size)
    bad = np.where(fin_lo, a + 1, a)                               # the infeasible end
    rings = np.isfinite(Z[rows, bad])                              # (k, m + 1)
    d = np.where(rings.all(axis=1), m - 1, np.argmin(rings, axis=1) - 1)
    nodes = np.array([_smooth_stencil(C[r, :, :d[r]], Z[r, :, d[r]], a[r]) for r in rows], np.intp)
    nodes = nodes.reshape(-1, EDGE_STENCIL)
    halvings = int(np.max(halvings))                               # one count for all: the same rounds
    u = np.flatnonzero((d == 0) | (nodes[:, 3] >= 0)) if halvings > 0 else np.empty(0, np.intp)
    if u.size == 0:
        return u, np.empty(0), np.empty(0)
    lo, hi = P[u, a[u]], P[u, a[u] + 1]
    first = np.flatnonzero(d[u] == 0)
    if first.size:
        lo[first], hi[first] = _first_layer_halvings(n, surface, lo[first], hi[first], fin_lo[u[first]], halvings)
    for cheap in (True, False):                 # the last layer costs one angle sum a point, another a scan
        g = np.flatnonzero((d[u] > 0) & ((d[u] == m - 1) == cheap))
        if g.size:
            v = u[g]
            lo[g], hi[g] = _one_layer_rounds(n, surface, m, [x[v] for x in marched], a[v], nodes[v], d[v],
                                             fin_lo[v], halvings, EDGE_LAYER_ROUND_BISECTIONS if cheap
                                             else EDGE_ROUND_BISECTIONS)
    return u, lo, hi


def _first_layer_halvings(n, surface, lo, hi, fin_lo, halvings):
    """The brackets ``[lo, hi]`` after ``halvings`` halvings judged on the first layer: ``(lo, hi)``.

    Its bottom ring is every trial's, so are its scanned angle sums ``s``
    (one evaluation); a trial ``S`` passes where ``s - S`` changes sign
    between neighbouring finite heights, or all are finite and above it
    (the overshoot), as in :func:`_first_height`: a union of closed
    intervals with ends among the ``s``.  With one of those ends inside a
    bracket, each halving compares its midpoint with it; else each judges
    its midpoint on the ``s``.
    """
    s = _scan_values(n, surface, np.array([surface.z1]), np.zeros(1), np.array([surface.z2 - surface.z1]))[0][0]
    paired = np.isfinite(s) & (np.isfinite(np.r_[np.nan, s[:-1]]) | np.isfinite(np.r_[s[1:], np.nan]))
    lo, hi = lo.copy(), hi.copy()
    for r in range(lo.size):
        inside = s[paired & (s > lo[r]) & (s < hi[r])]
        if inside.size == 1:                    # feasible on one side of it, and at it
            c, a, b = float(inside[0]), float(lo[r]), float(hi[r])
            for _ in range(halvings):
                mid = 0.5 * (a + b)
                if (mid <= c) if fin_lo[r] else (mid < c):
                    a = mid
                else:
                    b = mid
            lo[r], hi[r] = a, b
            continue
        for _ in range(halvings):
            mid = 0.5 * (lo[r] + hi[r])
            V = s - mid
            feasible = _sign_change(V[None, :])[0].any() or bool(np.all(np.isfinite(V) & (V > 0)))
            lo[r], hi[r] = (mid, hi[r]) if feasible == fin_lo[r] else (lo[r], mid)
    return lo, hi


def _one_layer_rounds(n, surface, m, marched, a, nodes, d, fin_lo, halvings, bits):
    """The brackets ``[a, a + 1]`` of ``marched`` after ``halvings`` halvings judged on layer ``d``, at most
    ``bits`` per evaluation of the layer (as few evaluations as that allows, the halvings spread evenly over
    them), its bottom ring interpolated on the stencil ``nodes`` (:func:`_halvings_on_one_layer`):
    ``(lo, hi)``."""
    P, _, Z, _ = marched
    r = np.arange(a.size)
    use = (nodes >= 0) & (d[:, None] > 0)
    full = np.where(use, nodes, a[:, None])
    xs, ys = P[r[:, None], full], Z[r[:, None], full, d[:, None]]
    w = _barycentric_weights(xs, use)
    good = np.where(fin_lo, a, a + 1)                              # the feasible end: its layer below d
    below = np.where(d > 0, Z[r, good, d] - Z[r, good, np.maximum(d - 1, 0)], np.nan)
    lo, hi, done = P[r, a], P[r, a + 1], 0
    rounds = -(-halvings // bits)
    for left in range(rounds, 0, -1):
        b = -(-(halvings - done) // left)
        pts = _halving_points(lo, hi, b)
        inner = pts[:, 1:-1]
        zd = _polynomial_at(xs, ys, w, inner) if np.any(d > 0) else np.zeros(inner.shape)
        zd = np.where(d[:, None] > 0, zd, surface.z1)
        i = _replay_halvings(_layer_feasible(n, surface, m, d, zd, inner, below) == fin_lo[:, None], b)[0]
        lo, hi, done = pts[r, i], pts[r, i + 1], done + b
    return lo, hi


def _smooth_stencil(cells, zd, a):
    """Up to :data:`EDGE_STENCIL` indices of marched points nearest the bracket ``[a, a + 1]`` on its smooth
    piece: consecutive points with the bracket's scan ``cells`` (rows of points) and a finite ring ``zd``;
    -1 for the places left (fewer than four: no stencil)."""
    same = np.all(cells == cells[a], axis=1) & np.isfinite(zd)
    out = [-1] * EDGE_STENCIL
    if not (same[a] and same[a + 1]):
        return out
    lo, hi = a, a + 1
    while lo > 0 and same[lo - 1]:
        lo -= 1
    while hi < same.size - 1 and same[hi + 1]:
        hi += 1
    near = sorted(range(lo, hi + 1), key=lambda j: (abs(2 * j - 2 * a - 1), j))[:EDGE_STENCIL]
    out[:len(near)] = sorted(near)
    return out


def _barycentric_weights(xs, use):
    """Barycentric weights ``(k, nodes)`` of the interpolating polynomials through the nodes ``xs`` (rows)
    where ``use``, 0 at the others."""
    diff = xs[:, :, None] - xs[:, None, :]
    pair = use[:, :, None] & use[:, None, :] & ~np.eye(xs.shape[1], dtype=bool)[None]
    return np.where(use, 1.0 / np.prod(np.where(pair, diff, 1.0), axis=2), 0.0)


def _polynomial_at(xs, ys, w, x):
    """The interpolating polynomial of the nodes ``(xs, ys)`` with barycentric weights ``w`` (rows) at ``x``
    (rows; no ``x`` at a node), in the barycentric form."""
    q = w[:, :, None] / (x[:, None, :] - xs[:, :, None])
    return np.sum(q * ys[:, :, None], axis=1) / np.sum(q, axis=1)


def _layer_feasible(n, surface, m, d, zd, S, below):
    """Whether layer ``d`` (per row) from the ring at ``zd`` lets the march at the trial sums ``S`` (rows x points)
    on: a first root or an overshoot (:func:`_first_height`, its scan guided by ``below``, the height of
    each row's layer below; NaN: none), or for the last layer (``d = m - 1``) a feasible layer to ``z2``."""
    last = (d == m - 1).repeat(S.shape[1])                   # flat, as S.ravel()
    z, s = zd.ravel(), S.ravel()
    out = np.zeros(z.size, bool)
    top = (last & (z < surface.z2)).nonzero()[0]
    if top.size:
        R = surface.radius(np.concatenate([z[top], [surface.z2]]))
        out[top] = np.isfinite(_flat_angle_sum(n, R[:-1], R[-1], surface.z2 - z[top]))
    mid = () if _every(last) else (~last & (z < surface.z2)).nonzero()[0]
    if len(mid):
        previous = below.repeat(S.shape[1])[mid]
        h, over, _ = _first_height(n, surface, z[mid], s[mid], approx=True,
                                   previous=None if np.isnan(previous).any() else previous)
        out[mid] = np.isfinite(h) | np.isfinite(over)
    return out.reshape(S.shape)


def _exact_bracket(n, surface, m, S, k):
    """A sign change of the exact shooting residual in scan cell ``k`` or a neighbour; None if none."""
    lo, hi = max(k - 1, 0), min(k + 2, S.size - 1)
    G = shooting_residual(n, surface, m, S[lo:hi + 1])
    for j in sorted(range(hi - lo), key=lambda j: abs(lo + j - k)):     # cell k first
        if np.isfinite(G[j]) and np.isfinite(G[j + 1]) and G[j] * G[j + 1] <= 0:
            return S[lo + j], S[lo + j + 1]
    return None


def _ring_sums(n, surface, z, exact=True, jacobian=False):
    """The angle sums ``S_i`` (rad) of the layers between the ring heights ``z`` (m + 1,), the radii ``R(z)``,
    and with ``jacobian`` their derivatives ``(A, B)`` (else None).

    The rings on ``surface`` (3.7), the heights ``h_i = z_(i+1) - z_i``
    (summing to ``z2 - z1``, (3.6), for ``z`` from ``z1`` to ``z2``); NaN for a
    layer that is infeasible or not of positive height.  (3.9) holds where all
    equal one ``S``: :func:`_newton_rings` solves for that.  ``exact``: by
    :func:`_layer_angle_sum`, else by the scans' :func:`_flat_angle_sum`.
    ``A_i = dS_i/dz_i`` (layers 2..m, bottom ring moved), ``B_i =
    dS_i/dz_(i+1)`` (layers 1..m-1, top ring moved), rad per length, by
    forward differences: each interior ring moved by
    :data:`~cko.tolerances.DEVELOPABLE_FD_STEP` of the thinner of its two
    layers (floored at :data:`~cko.tolerances.DEVELOPABLE_FD_FLOOR`), in the
    same two vectorised calls (radii, angle sums) as the layers themselves.
    """
    h = np.diff(z)
    kernel = _layer_angle_sum if exact else _flat_angle_sum
    if not jacobian:
        R = surface.radius(z)
        return np.where(h > 0, kernel(n, R[:-1], R[1:], h), np.nan), R, None
    moved = z[1:-1] + tol.DEVELOPABLE_FD_STEP * np.maximum(np.minimum(h[:-1], h[1:]), tol.DEVELOPABLE_FD_FLOOR)
    step = moved - z[1:-1]
    R = surface.radius(np.concatenate([z, moved]))
    R, Rm = R[:z.size], R[z.size:]
    sums = kernel(n, np.concatenate([R[:-1], R[:-2], Rm]), np.concatenate([R[1:], Rm, R[2:]]),
                  np.concatenate([h, moved - z[:-2], z[2:] - moved]))
    k = step.size
    sums, top, bottom = np.where(h > 0, sums[:k + 1], np.nan), sums[k + 1:2 * k + 1], sums[2 * k + 1:]
    return sums, R, ((bottom - sums[1:]) / step, (top - sums[:-1]) / step)


def _bordered_step(A, B, r):
    """Newton step ``(dz, dS)`` of ``A_i dz_i + B_i dz_(i+1) - dS = -r_i``, ``dz`` 0 at both end rings.

    The Jacobian of ``r_i = S_i - S`` (:func:`_ring_sums`) is bidiagonal with a last column:
    layer ``i`` fixes ``dz_(i+1) = p_(i+1) + q_(i+1) dS`` from ring ``i``
    (forward recurrence; ``q`` is the march's sensitivity to ``S``), and the
    last layer fixes ``dS``.  None if the recurrence breaks down (a layer
    whose angle sum does not depend on its top ring, ``B_i = 0``).
    """
    a, b, res = A.tolist(), B.tolist(), r.tolist()
    p = q = 0.0
    P, Q = [], []
    try:
        for i in range(len(res) - 1):
            ai = a[i - 1] if i else 0.0
            p, q = (-res[i] - ai * p) / b[i], (1.0 - ai * q) / b[i]
            P.append(p)
            Q.append(q)
        dS = (-res[-1] - a[-1] * p) / (a[-1] * q - 1.0)
    except ZeroDivisionError:
        return None
    dz = np.array(P) + np.array(Q) * dS
    return (dz, dS) if np.all(np.isfinite(dz)) and math.isfinite(dS) else None


def _newton_rings(n, surface, z, S, jacobian=None, exact=True, until=None):
    """Newton's method on ``r_i = S_i - S`` (:func:`_ring_sums`) over the interior ring heights and ``S``, from ``(z, S)``.

    With ``jacobian=None`` a forward-difference Jacobian (:func:`_ring_sums`)
    at every iterate; else that ``(A, B)`` throughout (the chord method: the
    scan generator's Jacobian for the exact generator); ``exact``: the angle
    sums of :func:`_ring_sums`.  Stops when the step is small
    (:func:`_newton_update`), when the residual, already within :data:`~cko.tolerances.DEVELOPABLE_RESIDUAL_ATOL`,
    stops halving (rounding), or after :data:`NEWTON_ITERATIONS` steps; with ``until`` (rad), at the
    first iterate whose residual is within it (its Jacobian the one returned).

    Returns
    -------
    None or tuple
        The iterate with the smallest residual: ``(z, S, r, R, (A, B))`` (its
        residual, radii and the last Jacobian); None if not even the start
        has a finite residual.
    """
    best, A_B = None, jacobian
    for _ in range(NEWTON_ITERATIONS + 1):
        sums, R, fresh = _ring_sums(n, surface, z, exact, jacobian is None)
        r = sums - S
        size = float(np.max(np.abs(r)))
        if not math.isfinite(size):
            break
        if best is not None and size > 0.5 * best[0] and best[0] <= tol.DEVELOPABLE_RESIDUAL_ATOL:
            best = best if size >= best[0] else (size, z, S, r, R)
            break                                   # rounding: no more to gain
        if best is None or size < best[0]:
            best = (size, z, S, r, R)
        A_B = fresh or A_B
        if until is not None and size <= until:
            break
        step = _bordered_step(*A_B, r)
        if step is None:
            break
        z, S, small = _newton_update(z, S, *step)
        if small:
            sums, R, _ = _ring_sums(n, surface, z, exact)
            r = sums - S
            size = float(np.max(np.abs(r)))
            if size < best[0]:
                best = (size, z, S, r, R)
            break
    return None if best is None else best[1:] + (A_B,)


def _newton_update(z, S, dz, dS):
    """``(z, S)`` after the Newton step ``(dz, dS)`` (interior rings and the sum), and whether the step is
    below :data:`~cko.tolerances.DEVELOPABLE_NEWTON_RTOL` of its scale (the thinner adjacent layer for a ring,
    floored at :data:`~cko.tolerances.DEVELOPABLE_NEWTON_FLOOR`; ``|S|``)."""
    h = np.diff(z)
    scale = np.maximum(np.minimum(h[:-1], h[1:]), tol.DEVELOPABLE_NEWTON_FLOOR)
    small = max(float(np.max(np.abs(dz) / scale, initial=0.0)),
                abs(dS) / max(abs(S + dS), tol.DEVELOPABLE_NEWTON_FLOOR)) <= tol.DEVELOPABLE_NEWTON_RTOL
    return np.concatenate([z[:1], z[1:-1] + dz, z[-1:]]), S + dS, small


def _polish(n, scan, surface, z, S, S_lo, S_hi):
    """The exact developable design from the approximate march ``(z, S)``: ``(z, S, R)``, or None.

    :func:`_newton_rings` on the scan generator, then with the exact radius
    (the chord method with the scan generator's Jacobian; fresh exact
    Jacobians if that stops short of
    :data:`~cko.tolerances.DEVELOPABLE_RESIDUAL_ATOL`).  The scan stage runs
    to rounding: its last residual, where within that tolerance, is what
    rounding leaves of these angle sums, and the exact stage stops at its
    first iterate within it (at once where the scan generator is the radius
    at the rings, as a cubic is on a cone: no step, and no evaluation to see
    the step gain nothing).  Kept only where the residual is within that
    tolerance, ``S`` is inside ``[S_lo, S_hi]`` and every layer has a
    positive height.
    """
    coarse = _newton_rings(n, scan, z, S, exact=False)
    if coarse is None:
        return None
    z, S, r, _, jacobian = coarse
    floor = min(float(np.max(np.abs(r))), tol.DEVELOPABLE_RESIDUAL_ATOL)
    fine = None if jacobian is None else _newton_rings(n, surface, z, S, jacobian, until=floor)
    if fine is None or np.max(np.abs(fine[2])) > tol.DEVELOPABLE_RESIDUAL_ATOL:
        fine = _newton_rings(n, surface, *((z, S) if fine is None else fine[:2]))
    if fine is None:
        return None
    z, S, r, R, _ = fine
    if not (np.max(np.abs(r)) <= tol.DEVELOPABLE_RESIDUAL_ATOL and S_lo <= S <= S_hi and np.all(np.diff(z) > 0)):
        return None
    return z, S, R


def _branches(n, scan, surface, m, S, G, Z, idx, starts):
    """The exact developable designs ``(R, h1)`` at the sign changes ``idx`` of the scan ``(S, G)``.

    Each is polished (:func:`_polish`) from the march at the interpolated
    sign change (from ``starts``, trial sum -> rings, else marched, all at
    once), else from the scan's marches at the cell's ends ``Z``; the polish
    may land up to a scan cell away (interpolated layer heights), so it is
    kept anywhere in the neighbouring cells.  Without a polish, the exact
    bracketed shooting (:func:`_bracketed_branch`).  A root reached again
    from a neighbouring cell is kept once.
    """
    s0 = _interpolated_roots(S, G, idx)
    new = [j for j, s in enumerate(s0.tolist()) if s not in starts]
    if new:
        starts = {**starts, **dict(zip(s0[new].tolist(), _march(n, scan, m, s0[new], approx=True)[0]))}
    Z0 = [starts[s] for s in s0.tolist()]
    branches, roots = [], []
    for j, k in enumerate(idx):
        wide_lo, wide_hi = S[max(k - 1, 0)], S[min(k + 2, S.size - 1)]
        found = None
        for z, s in ((Z0[j], s0[j]), (Z[k], S[k]), (Z[k + 1], S[k + 1])):   # interpolated start first
            if np.all(np.isfinite(z)):
                found = _polish(n, scan, surface, z, s, wide_lo, wide_hi)
            if found is not None:
                break
        if found is None:                   # fall back to the exact bracketed shooting
            found = _bracketed_branch(n, surface, m, S, k)
        if found is None:
            continue
        z, s_root, R = found
        if any(abs(s_root - r) <= tol.DEVELOPABLE_ROOT_MERGE * abs(r) for r in roots):
            continue                        # the same root reached from a neighbouring bracket
        roots.append(s_root)
        branches.append((R, np.diff(z)))
    return branches


def _bracketed_branch(n, surface, m, S, k):
    """The exact bracketed shooting root of the sign change ``k``: ``(z, S, R)``, or None if the approximate
    sign change has no exact counterpart or its layers are not all positive."""
    bracket = _exact_bracket(n, surface, m, S, k)
    if bracket is None:
        return None
    s_root = bracketed_root(lambda x: shooting_residual(n, surface, m, x), np.array([bracket[0]]),
                            np.array([bracket[1]]))[0]
    z = _march(n, surface, m, np.array([s_root]))[0][0]
    if not (np.all(np.isfinite(z)) and np.all(np.diff(z) > 0)):
        return None
    return z, s_root, surface.radius(z)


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
    docstring); the tessellations are returned in the spec's unit.  The
    scans read the surface's own samples (:class:`ScanGenerator`).
    """
    e = natural_exponent(surface)
    if not surface.is_monotone():
        raise InfeasibleDesignError("the radius is not monotone in z: a developable CKO tessellation can only "
                                    "approximate surfaces whose radius is monotone (remark 3.2); "
                                    "use developable: false")
    chosen, branches, exact = _solve_developable(scaled_surface(surface, e), _scan_generator(surface, e), n, m, e,
                                                 record)
    k = next(i for i, t in enumerate(branches) if t is chosen)
    branches = [scale_tessellation(t, e) for t in branches]
    return branches[k], branches, exact


def _solve_developable(surface, scan, n, m, e, record=None):
    """:func:`solve_developable` of ``surface`` in its natural length unit ``2**e`` (monotone), scanned on
    ``scan``, its :class:`ScanGenerator`."""
    if m == 1 or np.ptp(scan.radii) <= tol.CYLINDER_RTOL * np.max(scan.radii):
        # One layer has no interior vertex; on a cylinder every layer is a
        # parallelogram Kresling layer with alpha + beta = pi: (3.9) holds for
        # any heights, and uniform ones are the natural (closed-form) choice.
        t = _solve_nondevelopable(surface, n, m, None, np.zeros(m), e)
        return t, [t], True
    S, G, Z, idx, starts = _sign_changes(n, scan, m)
    if idx.size == 0:
        t = least_squares_developable(surface, n, m, e, record)
        return t, [t], False
    good = _bistable_branches(n, m, e, surface, _branches(n, scan, surface, m, S, G, Z, idx, starts))
    chosen = min(good, key=lambda t: float(np.max(t.h1) / np.min(t.h1)))
    return chosen, good, True


def _trial_sums():
    """The scan's trial angle sums (rad), increasing: dense towards ``S = pi`` (thin layers, many of them) on
    both sides, and uniform over the whole range; one read-only array, the same for every design."""
    gap = np.geomspace(1e-7, 1.5, S_SCAN // 2)
    S = np.unique(np.concatenate([np.pi - gap, np.pi + gap, np.linspace(np.pi - 1.5, np.pi + 1.5, S_SCAN)]))
    S.flags.writeable = False
    return S


#: The scan's trial sums, built once (they do not depend on the design).
_S_TRIALS = _trial_sums()


def _sign_changes(n, scan, m):
    """The scan on the scan generator: ``(S, G, Z, idx, starts)``, the trial sums, the shooting residual
    ``G(S)``, the ring heights ``Z`` of the approximate marches, the indices ``k`` of the sign changes of ``G``
    between ``S[k]`` and ``S[k + 1]`` (approximate scan, exact where the approximate one finds none), and
    the approximate marches at the interpolated sign changes known before the edges (trial sum -> rings)."""
    S = _S_TRIALS
    G, Z, C = _shoot(n, scan, m, S, approx=True)
    s0 = _interpolated_roots(S, G, _sign_change(G[None, :])[0].nonzero()[0])
    (S, G, Z, _), (_, Z0, _) = _refine_window_edges(n, scan, m, (S, G, Z, C), s0)
    idx = np.nonzero(_sign_change(G[None, :])[0])[0]
    if idx.size == 0:                       # the approximate scan may miss a narrow window: exact scan
        G = shooting_residual(n, scan, m, S)
        idx = np.nonzero(_sign_change(G[None, :])[0])[0]
    return S, G, Z, idx, dict(zip(s0.tolist(), Z0))


def _interpolated_roots(S, G, idx):
    """The roots of the scan ``G(S)`` interpolated linearly in the cells ``idx`` (the middle where flat)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(np.isfinite(G[idx + 1]) & (G[idx] != G[idx + 1]), G[idx] / (G[idx] - G[idx + 1]), 0.5)
    return S[idx] + w * (S[idx + 1] - S[idx])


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
