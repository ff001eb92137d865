"""Checks of a designed tessellation, each a named result (section 3 and 4).

Each check is a :class:`cko.check.Check` ``{"name", "passed", "value", "tolerance"}``: ``value`` is the
measured worst case in the unit stated by the check's name, ``tolerance`` the
bound it must not exceed (or, for margins, fall below).
"""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from ..check import Check
from ..model.states import KINDS, stable_states
from ..model.unit import is_valid_unit

__all__ = ["layer_compatibility", "convex_cells", "no_locking", "bistable_as_designed",
           "developability", "ring_fit", "facet_fit", "energy_targets_met", "design_checks", "surface_checks"]


def layer_compatibility(t):
    """Top edge of layer ``i`` equals bottom edge of ``i + 1`` and the rings coincide in 3D.

    Value: largest distance between the top ring of a layer, rebuilt from that
    layer's own ``(a, c, beta, h1, phi1)``, and the bottom ring of the next
    (relative to the largest radius).
    """
    scale = float(np.max(t.radii))
    u = t.units
    # Top ring of layer i from layer i alone: radius r_i = a_i/(2 sin(pi/n)) at twist tw_i + phi1_i and
    # height z_i + h1_i; the bottom ring of layer i + 1: R_{i+1} at tw_{i+1}, z_{i+1}.  Corresponding
    # vertices of two rotated copies of one regular polygon are all equally far apart, so the rings (not
    # the 3D vertices) decide it.
    tw, z, R = t.ring_twists(1), t.ring_heights(1), np.asarray(t.radii)
    top = np.asarray(u.r) * np.exp(1j * (tw[:-1] + t.phi1 - tw[1:]))
    gap = np.hypot(np.abs(top - R[1:]), z[:-1] + t.h1 - z[1:])
    worst = float(np.max(gap))
    rel = worst / scale
    return Check("layer compatibility (ring mismatch / max radius)", rel <= tol.DESIGN_RTOL, rel, tol.DESIGN_RTOL)


def convex_cells(t):
    """Every cell a valid convex quadrilateral: value = smallest margin ``pi - max interior angle`` (rad)."""
    ok = is_valid_unit(t.n, t.a, t.b[:-1], t.c, t.beta)
    margin = float(np.min(np.pi - np.max(t.units.cell_angles, axis=-1))) if np.all(ok) else -1.0
    return Check("convex cells (min of pi - largest angle, rad)", bool(np.all(ok)) and margin > 0, margin, 0.0)


def no_locking(t):
    """``0 <= phi <= phi_s`` in every designed state: value = smallest margin to the edges (rad)."""
    phi_s = np.pi - 2 * np.pi / t.n
    phis = np.concatenate([t.phi1, t.phi2])
    margin = float(np.min(np.minimum(phis, phi_s - phis)))
    return Check("no locking (min margin of phi to 0 and phi_s, rad)", margin >= -tol.ANGLE_ATOL, margin, 0.0)


def bistable_as_designed(t):
    """The unit model finds exactly the designed states of every layer, both zero-energy.

    Value: largest distance, in ``(h/c, phi)``, of a designed state to the
    nearest zero-energy state found (inf if a layer has not two of them).
    Tolerance: ``DESIGN_RTOL`` plus the conditioning of the states
    themselves, which carry an error ~ eps / sqrt(1 - lambda) as they merge
    (thin layers have ``lambda`` near 1).
    """
    s = stable_states(t.units)
    zero = s.kind == KINDS.index("zero-energy")
    om = np.maximum(np.abs(t.units.one_minus_lam), np.finfo(float).eps)
    layer_tol = tol.DESIGN_RTOL + 256.0 * np.finfo(float).eps / np.sqrt(om)   # factor: margin over the observed error
    worst, worst_tol, ok = 0.0, tol.DESIGN_RTOL, True
    for i in range(t.m):
        if int(np.sum(zero[i])) != 2 or int(s.count[i]) != 2:
            worst, ok = np.inf, False
            break
        for h, p in ((t.h1[i], t.phi1[i]), (t.h2[i], t.phi2[i])):
            d = float(np.min(np.hypot((s.h[i][zero[i]] - h) / t.c[i], s.phi[i][zero[i]] - p)))
            ok &= d <= layer_tol[i]
            if d > worst:
                worst, worst_tol = d, float(layer_tol[i])
    return Check("every layer bistable as designed (state mismatch)", ok, worst, worst_tol)


def developability(t):
    """Angle sum at every interior vertex of the flat pattern equals 2 pi, (3.8)-(3.9).

    Value: largest ``|alpha_i + beta_i - alpha_{i-1} - beta_{i-1}|`` (rad).
    """
    s = t.units.alpha + t.beta
    worst = float(np.max(np.abs(np.diff(s)))) if t.m > 1 else 0.0
    return Check("developability (max angle-sum defect, rad)", worst <= tol.DESIGN_RTOL, worst, tol.DESIGN_RTOL)


#: The fit checks measure distances in the design's natural length unit
#: (``2**e`` near the largest radius, an exact rescaling) when ``|e|`` exceeds
#: this: their squared distances (``|AB|^2`` of a generator segment ~1e-9 of
#: the size squared, a ring's squared distance ~1e-30 of it) would otherwise
#: underflow or overflow for designs far from size 1.
FIT_RESCALE_EXPONENT = 64


def _natural(t, surface):
    """``(t, surface, e)`` in the design's natural length unit ``2**e`` (``e = 0``: as given)."""
    from .nondevelopable import scale_tessellation, scaled_surface    # cko.design imports this module
    from ..model.unit import length_exponent

    e = int(length_exponent(float(np.max(t.radii))))
    if abs(e) <= FIT_RESCALE_EXPONENT:
        return t, surface, 0
    key = ("natural", e)
    if key not in surface._cache:
        surface._cache[key] = scaled_surface(surface, e)
    return scale_tessellation(t, -e), surface._cache[key], e


def ring_fit(t, surface):
    """Rings on the target (3.7): largest ring distance to the generator / max radius."""
    t, surface, _ = _natural(t, surface)
    err = float(np.max(surface.distance(t.radii, t.ring_heights(1), refine=True))) / float(np.max(t.radii))
    return err


def facet_fit(t, surface, samples=6):
    """Largest deviation of the deployed facets from the target surface (length units).

    Each triangular facet (two per cell: split by the valley crease) is
    sampled on a triangular lattice of ``samples`` points per edge; each
    sample's distance to the surface of revolution is its meridian-plane
    distance to the generator.
    """
    from .mesh import grid_topology

    t, surface, e = _natural(t, surface)
    tris = t.vertices(1).reshape(-1, 3)[grid_topology(t.m, t.n, closed=True).faces]   # (2 m n, 3, 3)
    k = samples - 1
    w = np.array([(i / k, j / k, 1 - (i + j) / k) for i in range(samples) for j in range(samples - i)])
    P = np.einsum("sk,tkx->tsx", w, tris).reshape(-1, 3)
    rho = np.hypot(P[:, 0], P[:, 1])
    return float(np.ldexp(np.max(surface.distance(rho, P[:, 2])), e))


def energy_targets_met(t, targets):
    """Designed heights and barriers equal the targets (4.2): largest relative error.

    Heights are compared through the states the unit model finds (targets
    are in units of ``c_1``, (4.1), so the tessellation may be given in any
    length unit), barriers through ``Ubar(h0, phi0) c_i / c_1``.
    """
    s = stable_states(t.units)
    worst = 0.0
    c1 = float(t.c[0])
    for i, tg in enumerate(targets):
        hs = np.sort(s.h[i][s.kind[i] >= 0])[::-1]
        if len(hs) != 2:
            worst = np.inf
            break
        worst = max(worst, abs(hs[0] - tg["h1"] * c1) / c1, abs(hs[1] - tg.get("h2", 0.0) * c1) / c1,
                    abs(t.barrier[i] - tg["barrier"]) / tg["barrier"])
    return Check("energy targets met (max relative error of heights and barriers)", worst <= tol.DESIGN_RTOL,
                 float(worst), tol.DESIGN_RTOL)


def design_checks(t, *, developable=False):
    """The checks every tessellation gets, in a fixed order."""
    checks = [layer_compatibility(t), convex_cells(t), no_locking(t), bistable_as_designed(t)]
    if developable:
        checks.append(developability(t))
    return checks


def surface_checks(t, surface, facet_tolerance=None):
    """Fit of a surface design: checks and the ``fit`` record, each distance computed once.

    Returns ``(checks, fit)`` with ``fit = {"max_ring_error", "max_facet_error"}``
    in length units.
    """
    ring = ring_fit(t, surface)
    facet = facet_fit(t, surface)
    checks = [Check("surface fit (max ring distance / max radius)", ring <= tol.DESIGN_RTOL, ring, tol.DESIGN_RTOL)]
    if facet_tolerance is not None:
        checks.append(Check("surface fit (max facet deviation, length units)", facet <= facet_tolerance, facet,
                            float(facet_tolerance)))
    return checks, {"max_ring_error": ring * float(np.max(t.radii)), "max_facet_error": facet}
