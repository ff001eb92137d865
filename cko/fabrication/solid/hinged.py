"""Hinged mode: panels cut back from the creases by a true 3D gap, and the webs that join them.

The gap of a hinged crease is a true 3D clearance.  Kresling creases are
folded far from flat (fold angles of 50 to 170 degrees in the deployed
states of the paper's designs, up to 173 degrees with 40 cells), so two panels cut back by ``g/2`` *in their
planes* would still collide on the acute side of the crease.  Each panel is
therefore cut by the plane parallel to the crease's bisector plane (the
plane through the crease halving the dihedral angle) at distance ``g/2`` on
the panel's side: every point of the two panels is at least ``g/2`` from the
bisector plane, so the panels are at least ``g`` apart.  On the facet's
mid-surface this cut lies ``(g/2) / sin(alpha/2)`` from the crease
(``alpha = 180 deg - |fold angle|`` the angle between the faces), on the
acute-side skin farther, on the obtuse-side skin nearer (never past the
crease).  Sharp creases thus need large facets; :func:`~cko.fabrication.solid.make_solid` refuses
(:class:`~cko.errors.FabricationError`) a gap that leaves some panel smaller
than :data:`~cko.fabrication.solid.MIN_PANEL_SCALE` of its facet, and says which gap would fit.
The web of every crease is, on each of its two faces, a slab ``+-w/2`` along
that face's normal covering the face from the crease into the panel; the
strips of the three edges of a face are extended over the whole face, which
covers the neighbourhood of every interior vertex (no holes where creases
meet) and takes one hull per face instead of one per crease side.  Along the
boundary edges the panels overhang the web by :data:`~cko.fabrication.solid.PANEL_OVERHANG` ``w``.  The two
slabs of a crease meet along the crease line, so their union is a bent thin
web; the dihedral wedge between them stays open.  The webs' skin edges
cross like the shell panels' where a ring crease's convex side faces the
inside: the webs get the shell's corner cuts (:mod:`~cko.fabrication.solid.facets`), with
the web's half thickness ``w/2``.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import FabricationError
from .options import MIN_PANEL_SCALE, PANEL_OVERHANG, _round


def _hinged_insets(fc, gap, thickness):
    """In-plane cut-back of each panel from each of its edges on the two skins.

    Returns ``(d_out, d_in)``, ``(F, 3)`` mm, for the skins at ``+t/2`` and
    ``-t/2`` along the normal; 0 on boundary edges.  For a crease with inward
    directions ``u_A`` (this face) and ``u_B`` (the other), ``sigma = sin(alpha/2)
    = |u_A - u_B| / 2`` and the skin at height ``h`` is cut at
    ``(g/2) / sigma + h (n_A . u_B) / (2 sigma^2)`` (clamped at 0), the trace of
    the plane parallel to the bisector plane at distance ``g/2``.
    """
    crease = fc.partner >= 0
    pf = np.where(crease, fc.partner, 0)
    pe = np.where(crease, fc.partner_edge, 0)
    uB = fc.inward[pf, pe]                                   # (F, 3, 3)
    uA = fc.inward
    sigma = 0.5 * np.linalg.norm(uA - uB, axis=2)
    nA_uB = np.einsum("fx,fex->fe", fc.normal, uB)
    with np.errstate(divide="ignore", invalid="ignore"):
        base = np.where(crease, (gap / 2) / sigma, 0.0)
        slope = np.where(crease, nA_uB / (2 * sigma ** 2), 0.0)
    base = np.where(np.isfinite(base), base, np.inf)
    slope = np.where(np.isfinite(slope), slope, 0.0)
    h = thickness / 2
    d_out = np.where(crease, np.maximum(base + h * slope, 0.0), 0.0)
    d_in = np.where(crease, np.maximum(base - h * slope, 0.0), 0.0)
    return d_out, d_in


def _inset_triangles(fc, d):
    """Triangles cut back by ``d (F, 3)`` from each edge: ``(F, 3, 3)`` and the scale ``1 - sum d/alt``."""
    delta = d / fc.altitude
    keep = 1.0 - np.sum(delta, axis=1)
    W = np.broadcast_to(delta[:, None, :], (len(d), 3, 3)).copy()     # row i: weights of the corner near vertex i
    idx = np.arange(3)
    W[:, idx, idx] = 1.0 - (np.sum(delta, axis=1)[:, None] - delta)
    return np.einsum("fij,fjx->fix", W, fc.P), keep


def _hinged_keep(fc, gap, thickness):
    d_out, d_in = _hinged_insets(fc, gap, thickness)
    k_out = 1.0 - np.sum(d_out / fc.altitude, axis=1)
    k_in = 1.0 - np.sum(d_in / fc.altitude, axis=1)
    return np.minimum(k_out, k_in)


def _hinged_parts(fc, opt, scale_mm):
    """The hinged panels and webs (bottom and top corner arrays each) of the facets ``fc`` at ``scale_mm``;
    refuse a web not thinner than the gap, or a gap that leaves a panel under :data:`MIN_PANEL_SCALE` of its
    facet (saying which gap fits, and which scale fits this gap: the insets are mm, the facets' altitudes
    grow with the scale, so a panel keeps ``1 - (1 - k) s0 / s`` of its size at scale ``s``)."""
    t, g, w = opt.thickness_mm, opt.gap_mm, opt.web_mm
    if w >= g:
        raise FabricationError(f"solid option 'web_mm' must be less than gap_mm = {g:g} in hinged mode (the web "
                               f"of one face would touch the panel across the crease), got {w:g}")
    keep = _hinged_keep(fc, g, t)
    if np.min(keep) < MIN_PANEL_SCALE:
        f = int(np.argmin(keep))
        sharp = _sharpest_fold_deg(fc, f)
        lo, hi = 0.0, g
        scale = scale_mm * (1 - float(keep[f])) / (1 - MIN_PANEL_SCALE)
        larger = f"scale_mm >= {_round(scale, math.ceil):g} fits this gap" if math.isfinite(scale) else \
            "no scale fits this gap"
        if _hinged_keep(fc, 0.0, t).min() < MIN_PANEL_SCALE:
            hint = f"no gap fits at thickness_mm = {t:g}: use thinner panels or {larger}"
        else:
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if _hinged_keep(fc, mid, t).min() >= MIN_PANEL_SCALE else (lo, mid)
            hint = (f"gap_mm <= {lo:.3g} fits at thickness_mm = {t:g}, or {larger}" if lo > w else
                    f"only gaps of at most {lo:.3g} mm fit at thickness_mm = {t:g}, not wider than the web "
                    f"(web_mm = {w:g}): {larger}")
        raise FabricationError(
            f"solid option 'gap_mm' = {g:g} is too large for this design at this scale: facet {f} (inradius "
            f"{fc.inradius[f]:.3g} mm, smallest facet inradius {fc.inradius.min():.3g} mm, creases folded up to "
            f"{sharp:.1f} deg) would keep a panel of {max(keep[f], 0.0):.2f} of its size, at least "
            f"{MIN_PANEL_SCALE:g} is needed ({hint})")
    d_out, d_in = _hinged_insets(fc, g, t)
    n = fc.normal[:, None, :]
    # the panels overhang the boundary edges by PANEL_OVERHANG w: flush with the web's side there, the two
    # coplanar faces make the union touch itself where the panel ends
    overhang = np.where(fc.partner >= 0, 0.0, -PANEL_OVERHANG * w)
    top, _ = _inset_triangles(fc, np.where(fc.partner >= 0, d_out, overhang))
    bottom, _ = _inset_triangles(fc, np.where(fc.partner >= 0, d_in, overhang))
    panels = (bottom - n * t / 2, top + n * t / 2)
    web = fc.P
    webs = (web - n * w / 2, web + n * w / 2)
    return panels, webs


def _sharpest_fold_deg(fc, f):
    crease = fc.partner[f] >= 0
    if not np.any(crease):
        return 0.0
    uB = fc.inward[fc.partner[f][crease], fc.partner_edge[f][crease]]
    cosang = np.clip(np.einsum("ex,ex->e", fc.inward[f][crease], uB), -1, 1)
    alpha = np.degrees(np.arccos(cosang))
    return float(np.max(180.0 - alpha))
