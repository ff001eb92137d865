"""Non-developable curvature programming, (3.2)-(3.7), in closed form.

``docs/model.md``, "Reduction 1": with the rings on the target surface
(``R_i = R(z_i)``) and prescribed heights ``h1_i``, ``h2_i``, (3.3) and (3.5)
share one sine, so ``phi2 = phi_s - phi1``; subtracting (3.4) from (3.2):

    cos(phi1 + pi/n) = (h1^2 - h2^2) / (4 R_i R_{i+1} cos(pi/n))

then ``c`` from (3.2), ``lambda = sin(phi1 + pi/n)`` and, from (3.3),
``cos(beta) = (R_i sin(pi/n) - lambda R_{i+1}) / c``.  No iteration; all
layers at once.

Scale: the surface solvers (this one and :mod:`cko.design.developable`) run
in the design's natural length unit ``2**e`` (:func:`natural_exponent`, a
power of two near the largest radius or height span: an exact rescaling, see
:func:`scaled_surface`), where squared lengths stay near 1 and every
absolute constant of the solvers means what it says, and hand back the
tessellation in the spec's unit (:func:`scale_tessellation`); refusals print
lengths in the spec's unit.  So designs do not depend on the length unit.
"""

from __future__ import annotations

import math

import numpy as np

from .. import tolerances as tol
from ..errors import InfeasibleDesignError, SpecError
from .tessellation import Tessellation
from ..model.unit import is_valid_unit, length_exponent

__all__ = ["solve_nondevelopable", "layer_geometry", "tessellation_from_rings", "feasibility",
           "check_tessellation_layers", "natural_exponent", "scaled_surface", "scale_tessellation",
           "show_length"]


def natural_exponent(surface):
    """Exponent ``e`` of the natural length unit ``2**e`` of designs on ``surface``.

    The power of two just above the largest radius and the height span;
    :class:`SpecError` if the surface's lengths lie outside
    ``[LENGTH_MIN, LENGTH_MAX]`` (the supported range, :mod:`cko.tolerances`).
    """
    R, _ = surface.samples()
    span = surface.z2 - surface.z1
    lo, hi = float(np.min(R)), max(float(np.max(R)), span, abs(surface.z1), abs(surface.z2))
    if not (lo >= tol.LENGTH_MIN and span >= tol.LENGTH_MIN and hi <= tol.LENGTH_MAX):
        raise SpecError(f"surface: radii in [{lo:.6g}, {float(np.max(R)):.6g}] over z in [{surface.z1:.6g}, "
                        f"{surface.z2:.6g}] leave the supported range of lengths [{tol.LENGTH_MIN:g}, "
                        f"{tol.LENGTH_MAX:g}] (the design is scale-free: express the surface in another unit)")
    return int(length_exponent(max(float(np.max(R)), span)))


def scaled_surface(surface, e):
    """``surface`` in the length unit ``2**e``: ``z -> z / 2**e``, ``R -> R / 2**e`` (exact); itself for ``e = 0``."""
    if e == 0:
        return surface
    from .surface import TargetSurface

    def radius(z):
        return np.ldexp(surface.radius(np.ldexp(np.asarray(z, float), e)), -e)
    return TargetSurface(math.ldexp(surface.z1, -e), math.ldexp(surface.z2, -e), radius, surface.description)


def scale_tessellation(t, e):
    """Tessellation ``t`` with every length multiplied by ``2**e`` (exact); itself for ``e = 0``."""
    if e == 0:
        return t
    up = lambda x: np.ldexp(np.asarray(x, float), e)  # noqa: E731
    return Tessellation(n=t.n, b=up(t.b), c=up(t.c), beta=t.beta, h1=up(t.h1), phi1=t.phi1, h2=up(t.h2),
                        phi2=t.phi2, z0=float(up(t.z0)))


def show_length(x, e=0, power=1, digits=12):
    """``x`` (a length to ``power`` in the unit ``2**e``) in the caller's unit, formatted ``.{digits}g``.

    Exact decimal arithmetic where the value leaves the double range (a
    squared length of 1e200 is 1e400).
    """
    x = float(x)
    if not math.isfinite(x) or x == 0.0:
        return f"{x:.{digits}g}"
    try:
        v = math.ldexp(x, power * e)
    except OverflowError:
        v = math.inf
    if math.isfinite(v) and abs(v) >= 1e-300:
        return f"{v:.{digits}g}"
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = digits + 10
        value = Decimal(x) * Decimal(2) ** (power * e)
        ctx.prec = digits                          # then `digits` significant digits, as .{digits}g
        return f"{(+value).normalize():g}"


def layer_geometry(n, R_bottom, R_top, h1, h2):
    """Closed-form layer geometry from its rings and designed heights.

    Parameters
    ----------
    n : int
    R_bottom, R_top : (m,) arrays
        Ring radii ``R_i``, ``R_{i+1}`` (length units).
    h1, h2 : (m,) arrays
        Deployed and folded heights, ``h1 > h2 >= 0``.

    Returns
    -------
    dict of (m,) arrays
        ``c``, ``beta``, ``phi1``, ``phi2``, ``x = cos(phi1 + pi/n)``, ``cosb``
        and ``one_minus_lam`` (``1 - lambda``); NaN where the layer is
        infeasible (see :func:`feasibility`).

    Notes
    -----
    Two limits are evaluated in well-conditioned forms:

    - tall layers, ``h1^2 - h2^2 -> 4 R_i R_{i+1} cos^2(pi/n)``: ``phi1 -> 0``
      (an isosceles trapezoid, remark 2.1).  A ``phi1`` that comes out
      negative by no more than ``ANGLE_ATOL`` is the rounding of that limit
      and is set to 0 exactly (``lambda = sin(pi/n)``), instead of being
      refused as a negative twist;
    - thin layers, ``x -> 0``: ``lambda = sin(acos x) = sqrt((1 - x)(1 + x))``
      and ``1 - lambda = x^2 / (1 + lambda)``, which keeps full relative
      accuracy where ``1 - sin(acos x)`` is all rounding (``x < 1e-8``).
    """
    sn, cn = np.sin(np.pi / n), np.cos(np.pi / n)
    x = (h1 * h1 - h2 * h2) / (4.0 * R_bottom * R_top * cn)
    with np.errstate(invalid="ignore"):
        theta = np.arccos(np.clip(x, -1.0, 1.0))            # phi1 + pi/n
        phi1 = theta - np.pi / n
        wall = (phi1 < 0.0) & (phi1 >= -tol.ANGLE_ATOL)      # the tall-layer limit, to rounding
        phi1 = np.where(wall, 0.0, phi1)
        lam = np.where(wall, sn, np.sqrt(np.clip((1.0 - x) * (1.0 + x), 0.0, None)))   # sin(theta)
        one_minus_lam = np.where(wall, 1.0 - sn, x * x / (1.0 + lam))
        c = np.sqrt(h1 * h1 + (R_bottom - R_top) ** 2 + 4.0 * R_bottom * R_top * np.sin(0.5 * phi1) ** 2)
        cosb = (R_bottom * sn - lam * R_top) / c
        beta = np.arccos(np.clip(cosb, -1.0, 1.0))
    phi2 = np.pi - 2.0 * np.pi / n - phi1
    return {"x": x, "c": c, "beta": beta, "phi1": phi1, "phi2": phi2, "cosb": cosb, "one_minus_lam": one_minus_lam}


def tessellation_from_rings(n, R, h1, h2, z0=0.0):
    """The tessellation with ring radii ``R`` (``m + 1``) and designed heights (reduction 1)."""
    g = layer_geometry(n, R[:-1], R[1:], h1, h2)
    return Tessellation(n=n, b=2.0 * R * np.sin(np.pi / n), c=g["c"], beta=g["beta"], h1=h1, phi1=g["phi1"],
                        h2=h2, phi2=g["phi2"], z0=z0)


def feasibility(n, R_bottom, R_top, h1, h2, geom, e=0):
    """First violated condition of each layer, or None: a list of str/None.

    The conditions, in order: ``h1 > h2 >= 0``; a deployed twist in the
    domain (``phi1 >= 0``, i.e. ``h1^2 - h2^2 <= 4 R_i R_{i+1} cos^2(pi/n)``
    to ``ANGLE_ATOL``; (3.3) alone only needs ``cos(pi/n)``, but then
    ``phi1 < 0``, outside (2.6)); two distinct states (``1 - lambda >
    LAMBDA_ATOL``: thinner layers have their states merged into one, (2.18));
    a cell angle from (3.3); a convex cell.  The conditions are evaluated for
    all layers at once; messages are only formatted for the failing ones,
    with lengths in the caller's unit when the layers are given in the unit
    ``2**e`` (:func:`natural_exponent`).
    """
    L = lambda x, digits=12, power=1: show_length(x, e, power, digits)  # noqa: E731
    cn, sn = np.cos(np.pi / n), np.sin(np.pi / n)
    bad_h = ~((h1 > h2) & (h2 >= 0))
    bad_twist = ~(geom["phi1"] >= 0.0)
    bad_merge = ~bad_twist & ~(geom["one_minus_lam"] > tol.LAMBDA_ATOL)
    bad_beta = ~(np.abs(geom["cosb"]) < 1.0)
    ok_so_far = ~(bad_h | bad_twist | bad_merge | bad_beta)
    bad_cell = np.zeros_like(bad_h)
    if np.any(ok_so_far):
        bad_cell[ok_so_far] = ~is_valid_unit(n, 2 * R_top[ok_so_far] * sn, 2 * R_bottom[ok_so_far] * sn,
                                             geom["c"][ok_so_far], geom["beta"][ok_so_far])
    out = [None] * len(h1)
    for i in np.flatnonzero(bad_h | bad_twist | bad_merge | bad_beta | bad_cell):
        k = h1[i] ** 2 - h2[i] ** 2
        if bad_h[i]:
            out[i] = f"heights must satisfy h1 > h2 >= 0 (h1 = {L(h1[i], 6)}, h2 = {L(h2[i], 6)})"
        elif bad_twist[i]:
            lim = 4.0 * R_bottom[i] * R_top[i] * cn * cn
            # 12 digits and the excess: a layer just outside the limit must not print as equal to it
            why = ("the deployed twist phi1 would be negative (outside 0 <= phi <= phi_s, (2.6))"
                   if geom["x"][i] <= 1.0 else
                   f"it even exceeds 4 R_i R_(i+1) cos(pi/n) = {L(lim / cn, power=2)}, so (3.2)-(3.5) have no "
                   "real twist")
            out[i] = (f"h1^2 - h2^2 = {L(k, power=2)} exceeds 4 R_i R_(i+1) cos^2(pi/n) = {L(lim, power=2)} "
                      f"by {k / lim - 1.0:.3g} (relative; R_i = {L(R_bottom[i])}, R_(i+1) = {L(R_top[i])}, "
                      f"h1 = {L(h1[i])}, h2 = {L(h2[i])}): {why}")
        elif bad_merge[i]:
            x_min = np.sqrt(tol.LAMBDA_ATOL * (2.0 - tol.LAMBDA_ATOL))     # 1 - sqrt(1 - x^2) = LAMBDA_ATOL
            k_min = x_min * 4.0 * R_bottom[i] * R_top[i] * cn
            out[i] = (f"too thin to be bistable: h1^2 - h2^2 = {L(k, 6, 2)} against rings R_i = {L(R_bottom[i], 6)}, "
                      f"R_(i+1) = {L(R_top[i], 6)} gives 1 - lambda = {geom['one_minus_lam'][i]:.3g} <= "
                      f"{tol.LAMBDA_ATOL:g}: the deployed and folded states (twists {geom['phi1'][i]:.9g} and "
                      f"{geom['phi2'][i]:.9g} rad) merge into one (2.18); h1^2 - h2^2 must exceed {L(k_min, 6, 2)} "
                      f"(taller or fewer layers)")
        elif bad_beta[i]:
            out[i] = f"no cell angle: cos(beta) = {geom['cosb'][i]:.6g} from (3.3) is outside (-1, 1)"
        else:
            out[i] = "the cell would not be a convex quadrilateral"
    return out


def check_tessellation_layers(n, R, h1, h2, e=0):
    """Raise :class:`InfeasibleDesignError` naming the first layer of rings ``R`` that fails :func:`feasibility`
    (lengths given in the unit ``2**e``, printed in the caller's)."""
    geom = layer_geometry(n, R[:-1], R[1:], h1, h2)
    for i, why in enumerate(feasibility(n, R[:-1], R[1:], h1, h2, geom, e)):
        if why:
            raise InfeasibleDesignError(f"layer {i + 1}: {why}")


def solve_nondevelopable(surface, n, m, h1=None, h2=0.0):
    """Non-developable tessellation approximating ``surface`` with ``m`` layers.

    Parameters
    ----------
    surface : TargetSurface
    n, m : int
    h1 : None, float or (m,) array
        Deployed heights; default uniform ``(z2 - z1) / m``.  A list must sum
        to ``z2 - z1`` (3.6).
    h2 : float or (m,) array
        Folded heights (default 0: folded flat).

    Returns
    -------
    Tessellation

    Raises
    ------
    InfeasibleDesignError
        Naming the first infeasible layer and its condition.
    SpecError
        If the surface's lengths leave the supported range (:func:`natural_exponent`).

    Solved in the natural length unit (module docstring): the result does not
    depend on the spec's unit.
    """
    e = natural_exponent(surface)
    down = lambda x: np.ldexp(np.broadcast_to(np.asarray(x, float), (m,)), -e)  # noqa: E731
    t = _solve_nondevelopable(scaled_surface(surface, e), n, m, None if h1 is None else down(h1), down(h2), e)
    return scale_tessellation(t, e)


def _solve_nondevelopable(surface, n, m, h1, h2, e):
    span = surface.z2 - surface.z1
    h1 = np.full(m, span / m) if h1 is None else np.broadcast_to(np.asarray(h1, float), (m,)).copy()
    h2 = np.broadcast_to(np.asarray(h2, float), (m,)).copy()
    if not np.isclose(h1.sum(), span, rtol=tol.HEIGHT_SUM_RTOL, atol=0.0):
        raise InfeasibleDesignError(f"the deployed heights sum to {show_length(h1.sum(), e)}, not z2 - z1 = "
                                    f"{show_length(span, e)} (3.6)")
    z = surface.z1 + np.concatenate([[0.0], np.cumsum(h1)])
    z[-1] = surface.z2
    R = surface.radius(z)                                   # (3.7): rings on the surface
    check_tessellation_layers(n, R, h1, h2, e)
    return tessellation_from_rings(n, R, h1, h2, surface.z1)
