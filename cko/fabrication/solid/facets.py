"""Geometry of the facet mesh, in mm: per-facet frames and neighbours, vertex joints, flat ends, corner cuts.

Three additions keep the shell and the hinged wall from touching themselves
(a surface that touches itself is a valid manifold3d solid, its touching
vertices duplicated, but a non-manifold STL once a reader merges equal
positions):

* a *joint* at every vertex whose facets are not coplanar, the convex hull
  of the panels' (hinged: the webs') corners ``v +- (t/2) n_f`` there
  (:func:`_vertex_joint_points`).  Where mountain and valley creases meet,
  the notches the panels leave on the two sides of the wall meet at the
  vertex itself;
* flat ends (:func:`_end_slab`): when the boundary rings lie in the planes
  of the lowest and highest vertices (always, for a tessellation), the solid
  is cut by those planes.  The panels' skin edges along a ring lie in one
  plane (rotational symmetry) and cross each other exactly; the cut removes
  them and gives a flat base to print on;
* *corner cuts* (:func:`_corner_cuts`) where such a crossing lies on the
  surface anywhere else.  Along an interior ring, two neighbouring panels
  of one layer are rotated copies: their skin edges along the ring lie in
  one horizontal plane and, on the skin offset into the ring polygon (the
  inner one), cross near the vertex.  Usually the other layer's panels
  cover the crossing, the ring crease's concave side facing inwards.  Where
  the ring crease folds the other way (ring 2 of the energy trilayer of
  figure 12b folds by +4 degrees, ring 1 by -76; most random bistable
  tessellations of a few cells have such a ring) the two layers' panels
  leave a notch on the inside and nothing covers the crossing: it is
  exactly ``t/2`` from the facets, so on the boundary of any solid within
  ``t/2`` of them, and more than ``t/2`` from the vertex, out of the
  joint's reach.  Four face planes meet in one point there and the union
  keeps two vertices at one position.  Every pair of skin edges at a vertex
  is tested (:func:`_skin_edge_crossings`, which also finds the crossings
  on an end ring that the flat end keeps); a crossing that no other part
  covers is cut away from one of its two prisms, whose corner there loses a
  small tetrahedron (:data:`_CUT_PAST`: about a tenth of the half thickness
  past the crossing, and deep), so that the other prism's skin edge meets
  the cut face at an ordinary point.  The hinged webs get the same cuts,
  with their half thickness ``w/2``.

All three stay within ``t/2`` of the facets (the cuts only remove
material, and keep every facet whole, so the bounding box is unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...tolerances import END_SLAB_RTOL, FACET_DEGENERATE_RTOL, JOINT_NORMALS_RTOL, SEGMENT_PARALLEL_RTOL
from ...errors import FabricationError, VerificationError
from .boxes import _box_pairs


@dataclass(frozen=True)
class _Facets:
    """Per-facet geometry, scaled to mm.  Local edge ``i`` is opposite vertex ``i``."""

    P: np.ndarray          # (F, 3, 3) corners
    normal: np.ndarray     # (F, 3) unit outward normals
    area: np.ndarray       # (F,)
    length: np.ndarray     # (F, 3) edge lengths
    altitude: np.ndarray   # (F, 3) altitude onto each edge
    inward: np.ndarray     # (F, 3, 3) unit in-plane normal of each edge, pointing into the facet
    partner: np.ndarray    # (F, 3) face across each edge, -1 on the boundary
    partner_edge: np.ndarray  # (F, 3) local edge index in the partner face
    edge: np.ndarray       # (F, 3) index into mesh.edges
    inradius: np.ndarray   # (F,)


def _facets(mesh, scale_mm):
    """The :class:`_Facets` of a facet mesh, scaled by ``scale_mm``; :class:`FabricationError` if malformed."""
    V, F, E, fold = _mesh_arrays(mesh)
    P = V[F] * scale_mm
    normal, area2, length, altitude, inward, inradius = _facet_frames(P)
    partner_face, partner_edge, he_edge = _edge_partners(F, E, fold, len(V))
    return _Facets(P, normal, area2 / 2, length, altitude, inward, partner_face, partner_edge,
                   he_edge.reshape(-1, 3), inradius)


def _mesh_arrays(mesh):
    """``V (V, 3), F (F, 3), E (E, 2), fold (E,)`` of the mesh, their shapes and indices checked."""
    V = np.asarray(mesh.vertices, float)
    F = np.asarray(mesh.faces)
    E = np.asarray(mesh.edges)
    fold = np.asarray(mesh.fold_angle, float)
    if V.ndim != 2 or V.shape[1] != 3 or not np.all(np.isfinite(V)):
        raise FabricationError(f"facet mesh vertices must be a finite (V, 3) array, got shape {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0 or not np.issubdtype(F.dtype, np.integer) \
            or F.min() < 0 or F.max() >= len(V):
        raise FabricationError(f"facet mesh faces must be a non-empty (F, 3) array of vertex indices, "
                               f"got shape {F.shape}")
    if E.ndim != 2 or E.shape[1] != 2 or fold.shape != (len(E),):
        raise FabricationError(f"facet mesh edges must be (E, 2) with one fold angle each, got {E.shape} "
                               f"and {fold.shape}")
    return V, F, E, fold


def _facet_frames(P):
    """Unit normals, twice the areas, edge lengths, altitudes, inward edge normals and inradii of the
    triangles ``P (F, 3, 3)`` (edge ``i``: from corner ``i + 1`` to ``i + 2``); refuses a degenerate one."""
    cross = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    edges_vec = np.stack([P[:, (i + 2) % 3] - P[:, (i + 1) % 3] for i in range(3)], axis=1)   # edge i: v(i+1) -> v(i+2)
    length = np.linalg.norm(edges_vec, axis=2)
    degenerate = area2 <= FACET_DEGENERATE_RTOL * np.max(length, axis=1) ** 2
    if np.any(degenerate):
        f = int(np.argmax(degenerate))
        raise FabricationError(f"facet {f} of the mesh is degenerate (area {area2[f] / 2:.3g} mm^2)")
    normal = cross / area2[:, None]
    inward = np.cross(normal[:, None, :], edges_vec) / length[..., None]
    altitude = area2[:, None] / length
    inradius = area2 / np.sum(length, axis=1)
    return normal, area2, length, altitude, inward, inradius


def _edge_partners(F, E, fold, nv):
    """Half-edges -> mesh edges -> the face across: ``partner_face, partner_edge (F, 3)`` (-1 on the boundary)
    and the mesh edge of every half-edge ``(3 F,)``; refuses an edge list that does not match the faces."""
    a = np.stack([F[:, (i + 1) % 3] for i in range(3)], axis=1).ravel()
    b = np.stack([F[:, (i + 2) % 3] for i in range(3)], axis=1).ravel()
    he_key = np.minimum(a, b).astype(np.int64) * nv + np.maximum(a, b)
    e_key = np.min(E, axis=1).astype(np.int64) * nv + np.max(E, axis=1)
    order = np.argsort(e_key)
    pos = np.searchsorted(e_key[order], he_key)
    pos = np.minimum(pos, len(E) - 1)
    if len(E) == 0 or np.any(e_key[order][pos] != he_key):
        raise FabricationError("facet mesh: a face side is missing from the edge list")
    he_edge = order[pos]
    count = np.bincount(he_edge, minlength=len(E))
    if np.any(count > 2) or np.any(count == 0):
        raise FabricationError("facet mesh: every edge must bound one or two faces "
                               f"(found {int(count.max())} faces on one edge, {int(np.sum(count == 0))} edges on none)")
    crease = np.isfinite(fold)
    if np.any(crease != (count == 2)):
        e = int(np.flatnonzero(crease != (count == 2))[0])
        raise FabricationError(f"facet mesh: edge {e} has a {'finite' if crease[e] else 'NaN'} fold angle but "
                               f"bounds {count[e]} face(s); creases bound two faces, boundary edges one")
    he_sorted = np.argsort(he_edge, kind="stable")
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    partner = np.full(len(he_edge), -1)
    two = np.flatnonzero(count == 2)
    h1, h2 = he_sorted[start[two]], he_sorted[start[two] + 1]
    partner[h1], partner[h2] = h2, h1
    partner_face = np.where(partner >= 0, partner // 3, -1).reshape(-1, 3)
    partner_edge = np.where(partner >= 0, partner % 3, -1).reshape(-1, 3)
    return partner_face, partner_edge, he_edge


def _design_bbox(mesh, scale_mm):
    V = np.asarray(mesh.vertices, float) * scale_mm
    return V.min(axis=0), V.max(axis=0)


def _vertex_joint_points(V, F, normal, half):
    """Point sets of the joints at the vertices whose facets' normals span 3D: ``v +- half n_f``.

    Where mountain and valley creases meet, the notches that the panels
    leave on the two sides of the wall meet at the vertex itself, and the
    union touches itself there (a pinched vertex, non-manifold once an STL
    reader merges positions).  The joint, the convex hull of the panels'
    corners at the vertex, lies within ``half`` of the vertex and fills that
    point.  Returns a list of ``(2 k, 3)`` arrays (vertices with k facets).
    """
    flat = F.ravel()
    order = np.argsort(flat, kind="stable")
    count = np.bincount(flat, minlength=len(V))
    start = np.cumsum(count) - count
    faces = order // 3
    sets = []
    for v in np.flatnonzero(count >= 3):
        n = normal[faces[start[v]:start[v] + count[v]]]
        if np.linalg.svd(n, compute_uv=False)[-1] > JOINT_NORMALS_RTOL:
            sets.append(np.concatenate([V[v] + half * n, V[v] - half * n]))
    return sets


def _end_slab(mesh, scale_mm):
    """``(z_bottom, z_top)`` mm when every boundary edge lies in the plane of the lowest or highest vertices
    (the end rings of a tessellation), else None."""
    V = np.asarray(mesh.vertices, float) * scale_mm
    boundary = np.unique(np.asarray(mesh.edges)[~np.isfinite(np.asarray(mesh.fold_angle, float))])
    if len(boundary) == 0:
        return None
    z0, z1 = float(V[:, 2].min()), float(V[:, 2].max())
    eps = END_SLAB_RTOL * max(float(np.ptp(V, axis=0).max()), 1e-300)
    zb = V[boundary, 2]
    if np.all((np.abs(zb - z0) <= eps) | (np.abs(zb - z1) <= eps)) and z1 - z0 > eps:
        return z0, z1
    return None


def _skin_edge_crossings(X, F, tol):
    """The skin edges of two facet prisms that share a vertex and cross: every vertex, both skins.

    ``X (2, F, 3, 3)``: the prisms' skins, corner ``k`` of skin ``s`` (0:
    ``-half n``, 1: ``+half n``) of prism ``f`` at ``X[s, f, k]``; its skin
    edges at that corner run to ``X[s, f, j]``, ``j != k``.  Two skin edges
    on the same skin of two prisms at one vertex cross when their lines come
    within ``tol`` of each other at least ``tol`` inside both segments.

    Returns
    -------
    lips : (C, 2, 4) int
        Per crossing, per prism: ``(facet, corner k at the vertex, far corner j, skin s)``.
    d, length : (C, 2)
        Distance of the crossing from the corner along each edge, and the edge's length, mm.
    point : (C, 3)
    """
    flat = F.ravel()
    order = np.argsort(flat, kind="stable")
    count = np.bincount(flat)
    start = np.cumsum(count) - count
    lips, ds, ls, pts = [], [], [], []
    for c in np.unique(count[count >= 2]):
        verts = np.flatnonzero(count == c)
        corners = order[start[verts][:, None] + np.arange(c)]           # (nv, c) indices into F.ravel()
        ia, ib = np.triu_indices(c, 1)
        qa, qb = corners[:, ia].ravel(), corners[:, ib].ravel()
        fa, ka, fb, kb = qa // 3, qa % 3, qb // 3, qb % 3
        for s in (0, 1):
            for oa in (1, 2):
                for ob in (1, 2):
                    ja, jb = (ka + oa) % 3, (kb + ob) % 3
                    A0, B0 = X[s, fa, ka], X[s, fb, kb]
                    Da, Db = X[s, fa, ja] - A0, X[s, fb, jb] - B0
                    r = A0 - B0
                    a, b, e = (np.einsum("ix,ix->i", u, w) for u, w in ((Da, Da), (Da, Db), (Db, Db)))
                    ca, cb = np.einsum("ix,ix->i", Da, r), np.einsum("ix,ix->i", Db, r)
                    den = a * e - b * b
                    ok = den > SEGMENT_PARALLEL_RTOL * a * e                # not parallel
                    den = np.where(ok, den, 1.0)
                    ta, tb = (b * cb - ca * e) / den, (a * cb - b * ca) / den
                    La, Lb = np.sqrt(a), np.sqrt(e)
                    pa, pb = A0 + ta[:, None] * Da, B0 + tb[:, None] * Db
                    hit = ok & (np.linalg.norm(pa - pb, axis=1) <= tol) & (np.minimum(ta, 1 - ta) * La >= tol) \
                        & (np.minimum(tb, 1 - tb) * Lb >= tol)
                    h = np.flatnonzero(hit)
                    if len(h) == 0:
                        continue
                    side = np.full(len(h), s)
                    lips.append(np.stack([np.stack([fa[h], ka[h], ja[h], side], axis=1),
                                          np.stack([fb[h], kb[h], jb[h], side], axis=1)], axis=1))
                    ds.append(np.stack([ta[h] * La[h], tb[h] * Lb[h]], axis=1))
                    ls.append(np.stack([La[h], Lb[h]], axis=1))
                    pts.append(0.5 * (pa[h] + pb[h]))
    if not lips:
        return np.zeros((0, 2, 4), int), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 3))
    return np.concatenate(lips), np.concatenate(ds), np.concatenate(ls), np.concatenate(pts)


#: Corner cuts (:func:`_corner_cuts`), in units of the prisms' half thickness
#: (the last in units of the cut along the crossing edge): how far past the
#: crossing the crossing edge is cut back (doubled on each pass that leaves
#: the crossing on the prism), how deep along the corner's side edge, how far
#: along its other skin edge.  Small: the cut leaves a dent of about a tenth
#: of the half thickness and adds few triangles to the union.
_CUT_PAST, _CUT_DEPTH, _CUT_ACROSS = 0.1, 0.1, 0.5


def _cut_prism_points(X, f, cuts, half):
    """Corner points of prism ``f`` (skins ``X``, see :func:`_skin_edge_crossings`) with corners cut off.

    ``cuts``: ``{(s, k): lam (3,)}``, the length to cut back along the skin
    edge from corner ``X[s, f, k]`` towards ``X[s, f, j]``; a zero length
    becomes :data:`_CUT_ACROSS` of the corner's largest (at most half that
    edge).  The corner is replaced by the points at those lengths along its
    two skin edges and at :data:`_CUT_DEPTH` ``half`` along its side edge
    towards the other skin: the tetrahedron between them is cut off.
    Returns the ``(6 + 2 len(cuts), 3)`` points.
    """
    out = []
    for s in (0, 1):
        for k in range(3):
            c = X[s, f, k]
            if (s, k) not in cuts:
                out.append(c)
                continue
            lam = cuts[s, k]
            for j in range(3):
                if j != k:
                    u = X[s, f, j] - c
                    length = float(np.linalg.norm(u))
                    out.append(c + (lam[j] if lam[j] > 0 else min(_CUT_ACROSS * lam.max(), length / 2)) / length * u)
            u = X[1 - s, f, k] - c
            out.append(c + (_CUT_DEPTH * half) / np.linalg.norm(u) * u)
    return np.array(out)


def _bounds(cvx):
    """Bounding boxes ``(lo, hi) (G, 3)`` of the parts of a ``_Convex`` (padding tetrahedra left out)."""
    corners = cvx.tets.reshape(len(cvx.offsets), -1, 3)
    live = np.repeat(cvx.tet_volumes > 0, 4, axis=1)[..., None]
    return np.where(live, corners, np.inf).min(axis=1), np.where(live, corners, -np.inf).max(axis=1)


def _depths(points, cvx):
    """``(i, j, depth)`` for every point ``points[i]`` in the bounding box of part ``j`` of the ``_Convex``
    ``cvx``: its depth inside the part (the distance to the nearest face plane, mm; negative outside)."""
    lo, hi = _bounds(cvx)
    pairs = list(_box_pairs(lo, hi, points, points)) or [(np.zeros(0, int), np.zeros(0, int))]
    i, j = np.concatenate([q[0] for q in pairs]), np.concatenate([q[1] for q in pairs])
    return i, j, _depth_in(cvx, j, points[i])


def _depth_in(cvx, j, x):
    """Depth of each point ``x[k]`` inside part ``j[k]`` of the ``_Convex`` ``cvx``, mm (negative outside)."""
    return np.min(cvx.offsets[j] - np.einsum("kpx,kx->kp", cvx.normals[j], x), axis=1)


def _corner_cuts(bottom, top, F, first, half, groups, slab, tol):
    """The facet prisms whose corners are cut back where their skin edges cross on the surface.

    Parameters
    ----------
    bottom, top : (G, 3, 3)
        Every prism of the solid, mm (shell: the panels; hinged: the panels,
        then the webs); ``first .. first + len(F)`` are the facet prisms
        (shell panels, hinged webs), of half thickness ``half``.
    groups : list of _Convex
        All parts, uncut: ``bottom, top`` in order first, then the joints.
    slab : (float, float) or None
        The end cut.
    tol : float
        mm, see :data:`~cko.tolerances.SOLID_SKIN_CROSSING_RTOL`.

    A crossing (:func:`_skin_edge_crossings`) that the end cut keeps and no
    part covers deeper than ``tol`` is on the surface.  It is cut away from
    one of its two prisms, the one whose crossing edge runs forward (from
    corner ``k`` to ``k + 1``) from its corner there (from both when both
    or neither do): the corner is cut back (:func:`_cut_prism_points`)
    along that edge to ``d + min(_CUT_PAST half, (L - d) / 2)``, ``d`` the
    crossing's distance from the corner and ``L`` the edge's length.  A
    cut corner can uncover another crossing, so the test is repeated until
    every crossing is covered, cut away from one of its prisms (deeper than
    ``tol``) or outside the end cut.

    Returns
    -------
    dict of int to (n, 3) array
        Prism index to the corner points of the prism with its corners cut.
    """
    X = np.stack([bottom[first:first + len(F)], top[first:first + len(F)]])
    lips, d, L, p = _skin_edge_crossings(X, F, tol)
    if slab is not None:
        keep = (p[:, 2] >= slab[0] - tol) & (p[:, 2] <= slab[1] + tol)
        lips, d, L, p = lips[keep], d[keep], L[keep], p[keep]
    if len(p) == 0:
        return {}
    uncut = [_depths(p, g) for g in groups]
    forward = lips[:, :, 2] == (lips[:, :, 1] + 1) % 3
    which = np.where((forward[:, 0] != forward[:, 1])[:, None], forward, True)   # (C, 2): the prisms to cut
    passes = np.zeros(len(p), int)
    cuts = {}                                      # facet -> {(skin, corner): (3,) lengths to cut back}
    points = {}                                    # facet -> corner points of its cut prism
    for _ in range(8):
        todo = _uncovered_crossings(p, lips, uncut, points, first, len(F), tol)
        if not np.any(todo):
            return {first + f: pts for f, pts in points.items()}
        _deepen_cuts(cuts, todo, which, lips, d, L, half, passes)
        passes[todo] += 1
        points = {f: _cut_prism_points(X, f, fcuts, half) for f, fcuts in cuts.items()}
    raise VerificationError(f"{int(np.sum(todo))} crossings of the facet prisms' skin edges on the surface could "
                            "not be cut away")


def _uncovered_crossings(p, lips, uncut, points, first, nf, tol_mm):
    """Which crossings ``p (C, 3)`` are still on the surface: no part covers them deeper than ``tol_mm`` (the
    uncut parts' depths ``uncut``, the cut facet prisms ``points`` by their hulls), and neither cut prism has
    cut them away (deeper than ``tol_mm`` outside it)."""
    from .volume import _hulls_of

    cover = np.full(len(p), -np.inf)
    for gi, (i, j, dep) in enumerate(uncut):
        keep = ~np.isin(j - first, list(points)) if gi == 0 else slice(None)   # cut prisms: their hulls
        np.maximum.at(cover, i[keep], dep[keep])
    if points:
        order = sorted(points)
        hulls = _hulls_of([points[f] for f in order])
        i, _, dep = _depths(p, hulls)
        np.maximum.at(cover, i, dep)
    todo = cover <= tol_mm
    if points:
        slot = np.full(nf, -1)
        slot[order] = np.arange(len(order))
        for side in (0, 1):                    # cut away from one of its prisms
            k = slot[lips[:, side, 0]]
            has = np.flatnonzero(todo & (k >= 0))
            todo[has[_depth_in(hulls, k[has], p[has]) < -tol_mm]] = False
    return todo


def _deepen_cuts(cuts, todo, which, lips, d, L, half, passes):
    """Cut the crossings ``todo`` away from their prisms ``which`` (in place in ``cuts``): back along the
    crossing edge to ``d + min(_CUT_PAST half 2**passes, (L - d) / 2)`` past the corner."""
    for c in np.flatnonzero(todo):
        for side in np.flatnonzero(which[c]):
            f, k, j, s = (int(v) for v in lips[c, side])
            past = min(_CUT_PAST * half * 2.0 ** passes[c], 0.5 * (L[c, side] - d[c, side]))
            lam = cuts.setdefault(f, {}).setdefault((s, k), np.zeros(3))
            lam[j] = max(lam[j], d[c, side] + past)
