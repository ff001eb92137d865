"""Building a solid: the plan of its parts, the booleans and the verification.

:func:`make_solid` plans the parts (:func:`_plan`: options checked against the
design -- the panel thickness against the thickness at which parts that share
no vertex touch, :func:`_touching_thickness` --, prismatoids and joints, or the
truss radii), unions them -- a shell or hinged wall whose parts are n-fold
symmetric from one wedge (:mod:`~cko.fabrication.solid.wedge`), its contacts
tested from one orbit of parts -- and verifies the result
(:func:`solid_checks`) before it is returned; a failed check is an error
(:class:`~cko.errors.VerificationError`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from numbers import Real

import numpy as np
import trimesh

from ... import tolerances as tol
from ...inputs import MAX_LENGTH_MM
from ...errors import FabricationError, VerificationError
from ...design.mesh import FacetMesh
from .boxes import _box_pairs
from .facets import _corner_cuts, _end_slab, _facets, _vertex_joint_points
from .hinged import _hinged_insets, _hinged_keep, _hinged_parts, _inset_triangles
from .manifolds import _hull, _hulls, _sphere, _trim, _union
from .options import (MIN_FEATURE_NOZZLES, MIN_PANEL_SCALE, MIN_PRINTABLE_MM, PANEL_OVERHANG, Solid,
                      SolidOptions, _round, wide_enough)
from .truss import _bar, _bar_circles, _bar_frames, _truss_manifold, _truss_radii
from .verify import _checks
from .volume import _part_groups
from .wedge import WedgeFailed, first_sector, symmetry_order, wedge_solid


@dataclass(frozen=True)
class _Plan:
    """Everything about a solid but the booleans: its parts and what the checks expect."""

    options: SolidOptions           # truss radii resolved
    expected_genus: int
    half_thickness: float           # mm: how far the solid may reach past the design's bounding box
    bottom: np.ndarray | None       # (G, 3, 3) prism parts (shell: panels; hinged: panels then webs), uncut
    top: np.ndarray | None
    n_panels: int
    joints: list                    # shell, hinged: point sets of the vertex joints
    slab: tuple | None              # the solid is cut to z0 <= z <= z1 (flat ends; truss: z1 may be None)
    volume_upper: float             # sum of the parts' volumes, mm^3
    cut: dict                       # shell, hinged: prism index -> points of the prism with corners cut (facets.py)
    groups: list                    # shell, hinged: the parts (cut) as quadrature groups, for the volume check


def _plan(mesh, scale_mm, options):
    if not isinstance(options, SolidOptions):
        raise FabricationError(f"options must be a SolidOptions, got {type(options).__name__}")
    if isinstance(scale_mm, bool) or not isinstance(scale_mm, Real) or not math.isfinite(scale_mm) or scale_mm <= 0:
        raise FabricationError(f"solid option 'scale_mm' must be positive, got {scale_mm!r}")
    scale_mm = float(scale_mm)
    fc = _facets(mesh, scale_mm)
    V = np.asarray(mesh.vertices, float) * scale_mm
    E = np.asarray(mesh.edges)
    chi = len(V) - len(E) + len(fc.P)
    opt = options
    if opt.mode in ("shell", "hinged"):
        _require_nozzles("thickness_mm", opt.thickness_mm, opt)
        if opt.mode == "hinged":
            _require_nozzles("web_mm", opt.web_mm, opt)
        if opt.mode == "shell":
            _check_shell_thickness(fc, V, mesh, scale_mm, opt)
            n = fc.normal[:, None, :] * (opt.thickness_mm / 2)
            bottom, top, n_panels, half = fc.P - n, fc.P + n, len(fc.P), opt.thickness_mm / 2
        else:
            (pb, pt), (wb, wt) = _hinged_parts(fc, opt, scale_mm)
            _check_hinged_thickness(fc, V, mesh, scale_mm, opt)
            bottom, top, n_panels, half = np.concatenate([pb, wb]), np.concatenate([pt, wt]), len(pb), opt.web_mm / 2
        joints = _vertex_joint_points(V, np.asarray(mesh.faces), fc.normal, half)
        slab = _end_slab(mesh, scale_mm)
        first = 0 if opt.mode == "shell" else n_panels            # the facet prisms: shell panels, hinged webs
        uncut = _part_groups(bottom, top, {}, joints, V)
        cut = _corner_cuts(bottom, top, np.asarray(mesh.faces), first, half, uncut, slab,
                           tol.SOLID_SKIN_CROSSING_RTOL * half)
        # shared with the volume check; the joints' hulls are the uncut groups' last
        groups = _part_groups(bottom, top, cut, uncut[-1] if joints else []) if cut else uncut
        upper = float(sum(g.volumes.sum() for g in groups))
        reach = opt.thickness_mm / 2 if opt.mode == "shell" else math.hypot(opt.thickness_mm / 2,
                                                                             PANEL_OVERHANG * opt.web_mm)
        return _Plan(opt, 1 - chi, reach, bottom, top, n_panels, joints, slab, upper, cut, groups)
    rb, rj = _truss_radii(fc, V, E, opt)
    _require_bar_nozzles(rb, opt, scale_mm)
    opt = replace(opt, bar_radius_mm=rb, joint_radius_mm=rj)
    L = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)
    bars = 0.5 * opt.segments * rb ** 2 * math.sin(2 * math.pi / opt.segments) * float(np.sum(L))
    joints = float(_sphere(rj, opt.segments).volume()) * len(V)
    slab = _end_slab(mesh, scale_mm) or (float(V[:, 2].min()), None)     # a flat foot at least
    return _Plan(opt, len(E) - len(V) + 1, max(rb, rj), None, None, 0, [], slab, bars + joints, {}, [])


def _require_nozzles(name, value, opt):
    """Refuse a printed feature ``name`` (mm) thinner than :data:`MIN_FEATURE_NOZZLES` nozzle widths."""
    least = MIN_FEATURE_NOZZLES * opt.nozzle_mm
    if not wide_enough(value, opt.nozzle_mm):
        raise FabricationError(f"solid option '{name}' = {value:g} mm is thinner than {MIN_FEATURE_NOZZLES} nozzle "
                               f"widths ({least:g} mm at nozzle_mm = {opt.nozzle_mm:g}), which a slicer breaks up: "
                               f"use {name} >= {least:g}")


def _require_bar_nozzles(rb, opt, scale_mm):
    """Refuse truss bars whose diameter ``2 rb`` is under :data:`MIN_FEATURE_NOZZLES` nozzle widths: the
    option's, or the default limited by the design's clearances, which grow with the scale (then say which
    scale allows them)."""
    least = MIN_FEATURE_NOZZLES * opt.nozzle_mm / 2
    if wide_enough(2 * rb, opt.nozzle_mm):
        return
    if opt.bar_radius_mm is not None:
        raise FabricationError(f"solid option 'bar_radius_mm' = {rb:g} mm makes bars thinner than "
                               f"{MIN_FEATURE_NOZZLES} nozzle widths ({2 * least:g} mm across at nozzle_mm = "
                               f"{opt.nozzle_mm:g}), which a slicer breaks up: use bar_radius_mm >= {least:g}")
    scale = _round(scale_mm * least / rb, math.ceil)
    raise FabricationError(f"solid option 'bar_radius_mm': the bars that fit this design at {scale_mm:g} mm per unit "
                           f"(radius {rb:.3g} mm, limited by its clearances) are thinner than {MIN_FEATURE_NOZZLES} "
                           f"nozzle widths ({2 * least:g} mm across at nozzle_mm = {opt.nozzle_mm:g}), which a slicer "
                           f"breaks up: use scale_mm >= {scale:g}")


# ---------------------------------------------------------------------------- the thickness that fits
# Every part of a shell or hinged solid lies in its facet's *prism* ``T +- (t/2) n`` (hinged: the facet
# widened by the panels' overhang) and every vertex joint in ``v + (t/2) conv{+-n_f}`` over the facets at
# ``v``.  The thickness is refused above SOLID_THICKNESS_CLEARANCE_FRACTION of the smallest thickness at
# which two of those that share no vertex touch, or one reaches the tube's axis (the inside closes up);
# hinged, also where panels that share no crease touch.  Contacts are separating-axis tests, vectorised
# over candidate pairs (sweep and prune on boxes, then the cheap axes first).

def _unit(axes):
    length = np.linalg.norm(axes, axis=-1, keepdims=True)
    return axes / np.where(length > 0, length, 1.0)


def _apart(u, A, B, reach):
    """Half thickness ``tau`` below which two growing convex sets stay apart on one of the unit axes
    ``u (K, X, 3)`` (zero rows ignored): ``A (K, p, 3)`` and ``B (K, q, 3)`` their points at ``tau = 0``,
    ``reach (K, X)`` how far both together grow along each axis per unit ``tau``.  The largest
    ``gap / reach``, ``(K,)`` (inf: never touch): a lower bound of the touching ``tau``, exact when ``u``
    holds every separating-axis candidate (with ``reach = 0``: positive iff the sets are disjoint)."""
    pa, pb = np.einsum("kax,kpx->kap", u, A), np.einsum("kax,kpx->kap", u, B)
    gap = np.maximum(pb.min(axis=2) - pa.max(axis=2), pa.min(axis=2) - pb.max(axis=2))
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(gap > 0, gap / reach, np.where(reach > 0, 0.0, gap))
    return np.max(tau, axis=1)


def _reach(u, normals):
    """``max_k |n_k . u|`` for unit axes ``u (K, X, 3)`` and normals ``(K, D, 3)``: how far ``conv{+-n_k}``
    reaches along each axis."""
    return np.max(np.abs(np.einsum("kax,kdx->kad", u, normals)), axis=2)


def _edges(T):
    return T[:, [2, 0, 1]] - T[:, [1, 2, 0]]


def _prism_contact(A, nA, B, nB):
    """Half thickness at which the prisms ``A +- tau nA`` and ``B +- tau nB`` first touch, ``(K,)``.

    ``A, B (K, 3, 3)`` triangles, ``nA, nB (K, 3)`` unit normals.  The
    separating-axis candidates of two prisms (cap normals ``n``, side normals
    ``n x e``, cross products of the edge directions ``e`` and ``n``) do not
    depend on ``tau``, so the touching ``tau`` is exact (it equals a linear
    programme's to 1e-14 on the paper's designs; inf for coplanar facets that
    do not overlap).
    """
    eA, eB = _edges(A), _edges(B)
    dA, dB = np.concatenate([eA, nA[:, None]], axis=1), np.concatenate([eB, nB[:, None]], axis=1)
    u = _unit(np.concatenate([nA[:, None], nB[:, None], np.cross(nA[:, None], eA), np.cross(nB[:, None], eB),
                              np.cross(dA[:, :, None], dB[:, None]).reshape(len(A), 16, 3)], axis=1))
    return _apart(u, A, B, _reach(u, nA[:, None]) + _reach(u, nB[:, None]))


def _prisms_within(A, nA, B, nB, tau):
    """The pairs of prisms (see :func:`_prism_contact`) that the caps' and then the sides' normals do not
    keep apart up to ``tau``: a cheap filter (boolean ``(K,)``)."""
    def apart_on(u):
        return _apart(u, A, B, _reach(u, nA[:, None]) + _reach(u, nB[:, None])) >= tau

    near = ~apart_on(np.stack([nA, nB], axis=1))
    k = np.flatnonzero(near)
    A, nA, B, nB = A[k], nA[k], B[k], nB[k]
    near[k] = ~apart_on(_unit(np.concatenate([np.cross(nA[:, None], _edges(A)), np.cross(nB[:, None], _edges(B))],
                                             axis=1)))
    return near


def _closest_on_triangles(p, T):
    """The point of each triangle ``T (K, 3, 3)`` nearest to ``p (K, 3)`` (Ericson's regions)."""
    a, b, c = T[:, 0], T[:, 1], T[:, 2]
    ab, ac = b - a, c - a

    def dots(q):
        return np.einsum("kx,kx->k", ab, q), np.einsum("kx,kx->k", ac, q)

    d1, d2 = dots(p - a)
    d3, d4 = dots(p - b)
    d5, d6 = dots(p - c)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        out = a + (ab * (vb / (va + vb + vc))[:, None] + ac * (vc / (va + vb + vc))[:, None])
        for m, q0, q1, w in (((va <= 0) & (d4 >= d3) & (d5 >= d6), b, c, (d4 - d3) / ((d4 - d3) + (d5 - d6))),
                             ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a, c, d2 / (d2 - d6)),
                             ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a, b, d1 / (d1 - d3))):
            out = np.where(m[:, None], q0 + (q1 - q0) * w[:, None], out)
    out = np.where(((d6 >= 0) & (d5 <= d6))[:, None], c, out)
    out = np.where(((d3 >= 0) & (d4 <= d3))[:, None], b, out)
    return np.where(((d1 <= 0) & (d2 <= 0))[:, None], a, out)


def _joint_contact(v, N, B, nB):
    """A lower bound of the half thickness at which the joint ``v + tau conv{+-N_k}`` touches the prism
    ``B +- tau nB``: separating axes the prism's face normals and the direction from ``v`` to its facet."""
    u = _unit(np.concatenate([nB[:, None], np.cross(nB[:, None], _edges(B)),
                              (v - _closest_on_triangles(v, B))[:, None]], axis=1))
    return _apart(u, v[:, None], B, _reach(u, N) + _reach(u, nB[:, None]))


def _stars(F, nv):
    """Facets at each vertex, ``(V, D)``, padded by repeating the first (-1 for a vertex on no facet)."""
    flat = F.ravel()
    order = np.argsort(flat, kind="stable")
    count = np.bincount(flat, minlength=nv)
    start = np.cumsum(count) - count
    slot = np.minimum(np.arange(max(int(count.max()), 1))[None, :], np.maximum(count - 1, 0)[:, None])
    return np.where(count[:, None] > 0, order[np.minimum(start[:, None] + slot, len(flat) - 1)] // 3, -1)


def _touching_thickness(normal, V, F, E, T, cap):
    """:func:`_touching_below` with caps growing fourfold from a quarter of the median facet inradius: a
    contact found below a small cap is the smallest, and small caps have few candidates."""
    inradius = np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1) \
        / np.sum(np.linalg.norm(_edges(T), axis=2), axis=1)
    c = 0.25 * float(np.median(inradius))
    n = symmetry_order(list(T), V)
    if n >= 2 and float(np.min(np.hypot(V[:, 0], V[:, 1]))) > 0:
        # one facet and one vertex of each orbit: every pair of parts is a rotation of one with its first
        # part among them (the contacts of rotated pairs are equal), so only those are tested
        reps = (np.flatnonzero(first_sector(T.mean(axis=1), n)), np.flatnonzero(first_sector(V, n)))
    else:
        reps = (np.arange(len(T)), np.arange(len(V)))
    while True:
        c = min(c, cap)
        touch, what = _touching_below(normal, V, F, E, T, c, reps)
        if what is not None or c >= cap:
            return touch, what
        c *= 4


def _touching_below(normal, V, F, E, T, cap, reps=None):
    """The smallest thickness, mm, at which two parts that share no vertex touch or a part reaches the
    tube's axis, and what touches (inf and None when not below ``cap``).

    ``T (F, 3, 3)``: the facets the parts lie in (shell: the facets; hinged: widened by the panels'
    overhang).  Tested: the prisms of facets that share no vertex (exact); a joint and the prism of a
    facet none of whose vertices is the joint's or a neighbour's (a lower bound); the vertical axis
    through the vertices' centroid (the design's) and every prism (exact) and joint (a lower bound): a
    union that does not meet the axis keeps the tube's hole.  Contacts closer than
    :data:`~cko.tolerances.SOLID_DESIGN_CONTACT_RTOL` of the design's extent are the design's own (a
    state folded flat) and set no limit.  ``reps``: the facets and the vertices whose pairs are tested (the
    first part of each pair; default all): one of each orbit of a symmetric design.
    """
    nv = len(V)
    rf, rv = reps if reps is not None else (np.arange(len(T)), np.arange(nv))
    eps = tol.SOLID_DESIGN_CONTACT_RTOL * float(np.max(np.ptp(V, axis=0)))
    star = _stars(F, nv)
    used = star[:, 0] >= 0
    Nv = np.where(used[:, None, None], normal[np.maximum(star, 0)], 0.0)          # (V, D, 3)
    best = [cap / 2, None]

    def keep(tau, what):
        tau = np.where(tau > eps, tau, np.inf)
        if len(tau) and np.min(tau) < best[0]:
            k = int(np.argmin(tau))
            best[:] = float(tau[k]), what(k)

    # the tube's axis: the horizontal separating axes of the projected prisms (of the joints: one)
    c = V.mean(axis=0)
    ez = np.array([0.0, 0.0, 1.0])
    u = _unit(np.concatenate([np.cross(_edges(T), ez), np.cross(normal, ez)[:, None]], axis=1))
    keep(_apart(u, T, np.broadcast_to(c, (len(T), 1, 3)), _reach(u, normal[:, None])),
         lambda f: f"the panel of facet {f} reaches the tube's axis (the inside closes up)")
    u = _unit(((V - c) * np.array([1.0, 1.0, 0.0]))[:, None])
    keep(np.where(used, _apart(u, V[:, None], np.broadcast_to(c, (nv, 1, 3)), _reach(u, Nv)), np.inf),
         lambda v: f"the joint at vertex {v} reaches the tube's axis (the inside closes up)")

    tmin, tmax, an = T.min(axis=1), T.max(axis=1), np.abs(normal)
    # prisms of facets that share no vertex
    lo, hi = tmin - an * best[0], tmax + an * best[0]
    for i, j in _box_pairs(lo, hi, lo[rf], hi[rf]):
        i = rf[i]
        apart = ~(F[i][:, :, None] == F[j][:, None, :]).any(axis=(1, 2))
        i, j = i[apart], j[apart]
        near = _prisms_within(T[i], normal[i], T[j], normal[j], best[0])
        i, j = i[near], j[near]
        keep(_prism_contact(T[i], normal[i], T[j], normal[j]),
             lambda k: f"the panels of facets {i[k]} and {j[k]}, which share no vertex, touch")

    # joints and the prisms of facets clear of the joint's vertex and its neighbours
    keys = np.unique(np.concatenate([E[:, 0] * nv + E[:, 1], E[:, 1] * nv + E[:, 0],
                                     np.arange(nv) * (nv + 1)]).astype(np.int64))
    jr = np.max(np.abs(Nv), axis=1)                                 # the joints' half boxes per unit tau
    for v, g in _box_pairs(lo, hi, (V - jr * best[0])[rv], (V + jr * best[0])[rv]):
        v = rv[v]
        live = used[v] & ~np.isin(v[:, None].astype(np.int64) * nv + F[g], keys).any(axis=1)
        v, g = v[live], g[live]
        keep(_joint_contact(V[v], Nv[v], T[g], normal[g]),
             lambda k: f"the joint at vertex {v[k]} touches the panel of facet {g[k]}")
    tau, what = best
    return (2 * tau, what) if what is not None else (math.inf, None)


def _check_shell_thickness(fc, V, mesh, scale_mm, opt):
    """Refuse a shell thickness above :data:`~cko.tolerances.SOLID_THICKNESS_CLEARANCE_FRACTION` of the
    touching thickness (:func:`_touching_thickness`), saying which thickness fits at this scale and which
    scale fits this thickness (every length but the thickness scales with ``scale_mm``)."""
    phi = tol.SOLID_THICKNESS_CLEARANCE_FRACTION
    t = opt.thickness_mm
    touch, what = _touching_thickness(fc.normal, V, np.asarray(mesh.faces), np.asarray(mesh.edges), fc.P, t / phi)
    if not phi * touch < t:
        return
    fits = _round(phi * touch, math.floor)
    scale = _round(scale_mm * t / (phi * touch), math.ceil)
    advice = [f"thickness_mm <= {fits:g} fits at scale_mm = {scale_mm:g}" if fits >= MIN_PRINTABLE_MM else
              f"no thickness_mm of at least {MIN_PRINTABLE_MM:g} fits at scale_mm = {scale_mm:g}"]
    if scale <= MAX_LENGTH_MM:
        advice.append(f"scale_mm >= {scale:g} fits this thickness")
    raise FabricationError(
        f"solid option 'thickness_mm' = {t:g} is too large for this design at this scale: {what} from a "
        f"thickness of {touch:.4g} mm and at most {phi:g} of it fits ({'; '.join(advice)})")


def _hinged_solids(fc, t, gap, web):
    """The hinged panels at thickness ``t`` and the webs as convex polytopes: points ``(F, 6, 3)``, face
    normals ``(F, 4, 3)`` and edge directions ``(F, 6, 3)`` each, and which panels are not cut away."""
    crease = fc.partner >= 0
    d_out, d_in = _hinged_insets(fc, gap, t)
    over = -PANEL_OVERHANG * web
    top, k_out = _inset_triangles(fc, np.where(crease, d_out, over))
    bottom, k_in = _inset_triangles(fc, np.where(crease, d_in, over))
    n = fc.normal[:, None, :]

    def solid(lo, hi):
        e, lateral = _edges(lo), hi - lo
        faces = np.concatenate([n, np.cross(e, lateral[:, [1, 2, 0]])], axis=1)
        return np.concatenate([lo, hi], axis=1), _unit(faces), np.concatenate([e, lateral], axis=1)

    return solid(bottom - n * t / 2, top + n * t / 2), solid(fc.P - n * web / 2, fc.P + n * web / 2), \
        (k_out > 0) & (k_in > 0)


def _polytopes_touch(A, B):
    """Whether convex polytopes ``A``, ``B`` (points, unit face normals, edge directions; ``(K, ., 3)``
    each) meet: no face normal, then no cross product of edges, separates them."""
    def apart_on(u, k):
        return _apart(u, A[0][k], B[0][k], np.zeros(u.shape[:2])) > 0

    touch = ~apart_on(np.concatenate([A[1], B[1]], axis=1), slice(None))
    k = np.flatnonzero(touch)
    if len(k):
        touch[k] = ~apart_on(_unit(np.cross(A[2][k][:, :, None], B[2][k][:, None]).reshape(len(k), -1, 3)), k)
    return touch


def _hinged_clash(fc, t, gap, web):
    """Two hinged panels, or a panel and another facet's web, that touch at panel thickness ``t``: what
    touches, or None.  (Across a crease the gap keeps the panels apart, and ``web < gap`` a panel clear
    of the other face's web; panels of facets that share only a vertex are not cut back from each
    other.)"""
    panels, webs, alive = _hinged_solids(fc, t, gap, web)
    lo, hi = panels[0].min(axis=1), panels[0].max(axis=1)
    for i, j in _box_pairs(lo, hi):
        i, j = i[alive[i] & alive[j]], j[alive[i] & alive[j]]
        touch = _polytopes_touch(tuple(x[i] for x in panels), tuple(x[j] for x in panels))
        if np.any(touch):
            k = int(np.argmax(touch))
            return f"the panels of facets {i[k]} and {j[k]} touch"
    for w, p in _box_pairs(lo, hi, webs[0].min(axis=1), webs[0].max(axis=1)):
        w, p = w[(w != p) & alive[p]], p[(w != p) & alive[p]]
        touch = _polytopes_touch(tuple(x[p] for x in panels), tuple(x[w] for x in webs))
        if np.any(touch):
            k = int(np.argmax(touch))
            return f"the panel of facet {p[k]} touches the web of facet {w[k]}"
    return None


def _check_hinged_thickness(fc, V, mesh, scale_mm, opt):
    """Refuse a hinged panel thickness ``t`` unless the parts keep clear as the shell's
    (:func:`_touching_thickness`, the facets widened by the panels' overhang) and the panels of thickness
    ``t /`` :data:`~cko.tolerances.SOLID_THICKNESS_CLEARANCE_FRACTION` touch neither each other nor
    another facet's web (:func:`_hinged_clash`); say which thickness fits (bisection, as for the gap)."""
    phi = tol.SOLID_THICKNESS_CLEARANCE_FRACTION
    t, g, w = opt.thickness_mm, opt.gap_mm, opt.web_mm
    T, _ = _inset_triangles(fc, np.where(fc.partner >= 0, 0.0, -PANEL_OVERHANG * w))
    touch, what = _touching_thickness(fc.normal, V, np.asarray(mesh.faces), np.asarray(mesh.edges), T, t / phi)
    if phi * touch < t:
        what = f"{what} from a thickness of {touch:.4g} mm and at most {phi:g} of it fits"
    else:
        what = _hinged_clash(fc, t / phi, g, w)
        if what is None:
            return
        what = f"at {1 / phi:.3g} x this thickness {what} (panels that share no crease must stay apart)"

    def fits(s):
        return _hinged_keep(fc, g, s).min() >= MIN_PANEL_SCALE and _hinged_clash(fc, s / phi, g, w) is None

    lo, hi = 0.0, min(t, phi * touch)
    if fits(hi):
        lo = hi
    else:
        while hi - lo > tol.THICKNESS_ADVICE_RTOL * hi:    # the advice is printed to 4 digits, rounded down
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    best = _round(lo, math.floor) if lo > 0 else 0.0
    at = (f"thickness_mm <= {best:g} fits" if best >= MIN_PRINTABLE_MM else
          f"no thickness_mm of at least {MIN_PRINTABLE_MM:g} fits")
    raise FabricationError(f"solid option 'thickness_mm' = {t:g} is too large for this design at this scale in "
                           f"hinged mode: {what} ({at} at scale_mm = {scale_mm:g} and gap_mm = {g:g}; a wider "
                           f"gap or a larger scale fits thicker panels)")


def _volume_lower_bound(plan, parts=None):
    """A rigorous lower bound on the union's volume, mm^3: disjoint parts inside it.

    Hinged: the panels (pairwise at least the gap apart), cut to the slab;
    truss: the joints (``2 r_j`` below the shortest edge and the clearances
    of :func:`_truss_radii`), cut to the slab; shell: the largest panel cut
    to the slab (built: the largest whole panel, area times thickness, where one is whole -- no corner cut,
    inside the slab --, without a boolean).
    """
    opt = plan.options
    if opt.mode == "truss":                 # the joints cut by the end planes (the flat foot) count as cut
        sphere = _sphere(opt.joint_radius_mm, opt.segments)
        z = np.asarray(parts["joints"], float)[:, 2]
        z0, z1 = plan.slab
        cut = z - z0 < opt.joint_radius_mm
        if z1 is not None:
            cut |= z1 - z < opt.joint_radius_mm
        whole = float(sphere.volume()) * int(np.sum(~cut))
        return whole + sum(_trim(sphere.translate(tuple(v)), plan.slab, "joint cut to the end rings").volume()
                           for v in np.asarray(parts["joints"], float)[cut])
    if parts is None and opt.mode == "shell":
        # a right prism of a facet's area and the thickness, where it is whole (no corner cut, inside the slab)
        X = np.concatenate([plan.bottom[:plan.n_panels], plan.top[:plan.n_panels]], axis=1)
        z0, z1 = plan.slab if plan.slab is not None else (-math.inf, math.inf)
        whole = (X[:, :, 2].min(axis=1) >= z0) & (X[:, :, 2].max(axis=1) <= z1)
        whole[list(plan.cut)] = False
        T = plan.bottom[:plan.n_panels]
        area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
        best = float(np.max(area[whole], initial=0.0)) * opt.thickness_mm
        if best > 0:
            return best
        return max(_trim(p, plan.slab, "panel").volume() for p in _panel_hulls(plan, np.flatnonzero(~whole)))
    panels = parts["panels"] if parts is not None else _panel_hulls(plan, range(plan.n_panels))
    # only the panels reaching past an end plane are cut (a cut copy of any other is the panel itself)
    cut = [_trim(p, plan.slab, "panel").volume() if _crosses(p, plan.slab) else p.volume() for p in panels]
    return float(np.sum(cut)) if opt.mode == "hinged" else float(np.max(cut))


def _panel_hulls(plan, which):
    """The hulls of the panels ``which`` (indices), corner cuts applied."""
    pts = np.concatenate([plan.bottom, plan.top], axis=1)
    return [_hull(plan.cut[i] if i in plan.cut else pts[i], f"panel {i}") for i in which]


def _crosses(man, slab):
    """Whether ``man`` reaches below ``z0`` or above ``z1`` of ``slab`` (None: no slab, False)."""
    if slab is None:
        return False
    box = man.bounding_box()
    return box[2] < slab[0] or box[5] > slab[1]


def resolve_options(mesh: FacetMesh, *, scale_mm, options: SolidOptions = SolidOptions()) -> SolidOptions:
    """The options :func:`make_solid` would use, checked against the design, without building anything.

    Returns
    -------
    SolidOptions
        ``options`` with the truss radii resolved to numbers (truss mode).

    Raises
    ------
    FabricationError
        As :func:`make_solid`: the options do not fit this design at this scale.
    """
    return _plan(mesh, scale_mm, options).options


def _parts(plan, mesh, scale_mm):
    opt = plan.options
    if opt.mode in ("shell", "hinged"):
        what = "panel" if opt.mode == "shell" else "panel or web"
        prisms = _hulls(plan.bottom, plan.top, what)
        for i, pts in plan.cut.items():
            prisms[i] = _hull(pts, f"{what} {i} (corners cut)")
        joints = [_hull(p, f"joint {i}")
                  for i, p in enumerate(plan.joints)]
        out = {"panels": prisms[:plan.n_panels], "joints": joints}
        if opt.mode == "hinged":
            out["webs"] = prisms[plan.n_panels:]
        return out
    V = np.asarray(mesh.vertices, float) * scale_mm
    frames, _ = _bar_frames(V, np.asarray(mesh.edges))
    circle = _bar_circles(frames, opt.bar_radius_mm, opt.segments)
    sphere = _sphere(opt.joint_radius_mm, opt.segments)
    return {"bars": [_bar(f[:, 3], f[:, 2], c, 1, "bar") for f, c in zip(frames, circle)],
            "joints": [sphere.translate(tuple(v)) for v in V]}


def solid_parts(mesh: FacetMesh, *, scale_mm, options: SolidOptions = SolidOptions()) -> dict:
    """The convex parts whose union :func:`make_solid` builds, in mm (before the shell's or hinge's end cut).

    Returns
    -------
    dict of str to list of manifold3d.Manifold
        Shell: ``"panels"`` (one per facet, face order; a few with a corner
        cut back where two skin edges would cross on the surface, see
        :mod:`~cko.fabrication.solid.facets`) and ``"joints"`` (at the vertices whose
        facets are not coplanar); hinged: ``"panels"``, ``"webs"`` (one each
        per facet; the webs' corners cut as the shell panels') and
        ``"joints"``; truss: ``"bars"`` (edge order, unsplit) and
        ``"joints"`` (vertex order).
    """
    return _parts(_plan(mesh, scale_mm, options), mesh, float(scale_mm))


def make_solid(mesh: FacetMesh, *, scale_mm, options: SolidOptions = SolidOptions()) -> Solid:
    """Build and verify the solid of a facet mesh.

    Parameters
    ----------
    mesh : cko.design.mesh.FacetMesh
        ``vertices (V, 3)`` in design units, ``faces (F, 3)`` counter-clockwise
        seen from outside, ``edges (E, 2)``, ``fold_angle (E,)`` degrees (NaN
        on boundary edges: those bound one face, every other edge two).
    scale_mm : float
        Millimetres per design unit.
    options : SolidOptions

    Returns
    -------
    Solid
        With every check of :func:`solid_checks` passed.

    Raises
    ------
    FabricationError
        ``scale_mm`` is not positive, the mesh is malformed, or the options
        do not fit the design (panels so thick that parts that share no
        vertex would touch or the tube's inside close, hinged panels that
        share no crease touch, hinged gap too large for some facet, truss
        radii that would close a triangle hole or fuse parts that share no
        vertex).
    VerificationError
        manifold3d failed, or a check of the result failed.
    """
    t0 = time.perf_counter()
    plan = _plan(mesh, scale_mm, options)
    opt = plan.options
    scale_mm = float(scale_mm)
    if opt.mode in ("shell", "hinged"):
        manifold, construction = _wall(plan, mesh, scale_mm, opt.mode)
        lower = _volume_lower_bound(plan)
    else:
        V = np.asarray(mesh.vertices, float) * scale_mm
        manifold = _trim(_truss_manifold(V, np.asarray(mesh.edges), opt.bar_radius_mm, opt.joint_radius_mm,
                                         opt.segments), plan.slab, "truss cut to its end rings (a flat foot)")
        lower = _volume_lower_bound(plan, {"joints": V})
        construction = "stars or union"
    out = manifold.to_mesh64()
    tm = trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3].copy(), np.asarray(out.tri_verts).astype(np.int64),
                         process=False)
    solid = Solid(manifold, tm, opt.mode, plan.expected_genus, [], 0.0, opt, scale_mm, construction)
    solid.checks = _checks(solid, mesh, scale_mm, plan, lower)
    failed = [c for c in solid.checks if not c.passed]
    if failed:
        raise VerificationError(f"{opt.mode} solid failed verification: "
                                + "; ".join(f"{c.name}: {c.value:.6g} (tolerance {c.tolerance:.6g})" for c in failed)
                                + _hint(opt.mode, failed))
    solid.seconds = time.perf_counter() - t0
    return solid


def _part_points(plan):
    """The point sets of the shell's or hinged wall's parts, in :func:`_parts`' order: prisms (corner-cut
    ones as cut), then joints."""
    prisms = list(np.concatenate([plan.bottom, plan.top], axis=1))
    for i, p in plan.cut.items():
        prisms[i] = np.asarray(p, float)
    return prisms + [np.asarray(p, float) for p in plan.joints]


def _wall(plan, mesh, scale_mm, mode):
    """The shell's or hinged wall's solid cut to its end rings, and how it was built: from one wedge where
    the parts are n-fold symmetric (:mod:`~cko.fabrication.solid.wedge`, about 9 x faster on 20 x 40
    designs), else (or where the wedge construction fails) the union of every part."""
    points = _part_points(plan)
    n = symmetry_order(points, np.asarray(mesh.vertices, float) * scale_mm)
    if n >= 3:
        try:
            return wedge_solid(points, n, plan.slab, f"{mode} solid"), f"{n} copies of one wedge ({n}-fold symmetry)"
        except WedgeFailed:
            pass
    parts = _parts(plan, mesh, scale_mm)
    union = _union(parts["panels"] + parts.get("webs", []) + parts["joints"], f"{mode} union")
    return _trim(union, plan.slab, f"{mode} solid cut to its end rings"), "union of every part"


def _hint(mode, failed):
    if mode == "shell" or not any("genus" in c.name for c in failed):
        return ""
    if mode == "hinged":
        return "; panels that share no crease probably touch: try thinner panels (thickness_mm) or a larger scale"
    return "; bars or joints that share no vertex probably touch: try a smaller bar_radius_mm / joint_radius_mm"


def solid_checks(solid: Solid, mesh: FacetMesh, scale_mm=None) -> list:
    """Verification of a solid against its facet mesh, as named :class:`~cko.check.Check` results.

    Parameters
    ----------
    solid : Solid
    mesh : cko.design.mesh.FacetMesh
        The mesh it was built from.
    scale_mm : float, optional
        Millimetres per design unit; default ``solid.scale_mm``.

    Returns
    -------
    list of Check
        In order: manifold3d status OK and non-empty; closed volume (trimesh
        ``is_volume``); one body; genus equal to ``solid.expected_genus``
        (manifold3d) and from trimesh's Euler characteristic ``1 - chi/2``;
        the surface never touches itself (no two vertices at one position,
        which an STL could not keep apart); volume positive and within
        rigorous bounds (at most the sum of the parts; at least the largest
        shell panel, the sum of the disjoint hinged panels or of the
        disjoint truss joints, inside the end cuts), relative violation;
        shell and hinged: volume equal to the Monte-Carlo quadrature of the
        parts' union within ``max(SOLID_VOLUME_RTOL, 6 x its standard-error
        bound)``; the thinnest printed feature at least ``MIN_FEATURE_NOZZLES``
        nozzle widths (:func:`~cko.fabrication.solid.verify.printed_feature`); the
        first layer's contact with the bed at least ``FIRST_LAYER_MIN_AREA_MM2``
        (:func:`~cko.fabrication.solid.verify.first_layer_contact`); bounding box
        equal to the design's scaled bounding box to
        ``h`` plus ``SOLID_BBOX_ATOL_MM``, value the largest excursion outside
        ``[design - h, design]`` (low faces) and ``[design, design + h]``
        (high faces), mm, with ``h`` the half thickness (shell), ``hypot(t/2,
        PANEL_OVERHANG w)`` (hinged) or the joint radius (truss).

    Notes
    -----
    The crude reference ``area x t`` is not used for the shell: Kresling
    creases are folded so far (``alpha = 180 deg - |fold|`` down to a few
    degrees) that the two panels of a crease overlap over
    ``(t^2 / 4) cot(alpha / 2)`` per unit length, 7 % to 25 % of
    ``area x t`` on the paper's designs at 5 to 30 mm per unit, 50 % on a
    20 x 40 design at 10 mm.  The quadrature counts the overlaps
    exactly in expectation; its standard error is below 0.5 %, so the 3 %
    tolerance is six standard errors and still catches a wrong thickness, a
    lost group of panels or a union that filled a cavity.
    """
    scale_mm = solid.scale_mm if scale_mm is None else float(scale_mm)
    plan = _plan(mesh, scale_mm, solid.options)
    parts = {"joints": np.asarray(mesh.vertices, float) * scale_mm} if plan.options.mode == "truss" \
        else _parts(plan, mesh, scale_mm)
    return _checks(solid, mesh, scale_mm, plan, _volume_lower_bound(plan, parts))
