"""Geometry of the facet mesh, in mm: per-facet frames and neighbours, vertex joints, flat ends.

Two additions keep the shell and the hinged wall from touching themselves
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
  them and gives a flat base to print on.

Both stay within ``t/2`` of the facets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FabricationError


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
    P = V[F] * scale_mm
    cross = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    edges_vec = np.stack([P[:, (i + 2) % 3] - P[:, (i + 1) % 3] for i in range(3)], axis=1)   # edge i: v(i+1) -> v(i+2)
    length = np.linalg.norm(edges_vec, axis=2)
    degenerate = area2 <= 1e-12 * np.max(length, axis=1) ** 2
    if np.any(degenerate):
        f = int(np.argmax(degenerate))
        raise FabricationError(f"facet {f} of the mesh is degenerate (area {area2[f] / 2:.3g} mm^2)")
    normal = cross / area2[:, None]
    inward = np.cross(normal[:, None, :], edges_vec) / length[..., None]
    altitude = area2[:, None] / length
    inradius = area2 / np.sum(length, axis=1)

    # half-edges -> mesh edges -> the face across
    nv = len(V)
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
    return _Facets(P, normal, area2 / 2, length, altitude, inward, partner_face, partner_edge,
                   he_edge.reshape(-1, 3), inradius)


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
        if np.linalg.svd(n, compute_uv=False)[-1] > 1e-6:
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
    eps = 1e-9 * max(float(np.ptp(V, axis=0).max()), 1e-300)
    zb = V[boundary, 2]
    if np.all((np.abs(zb - z0) <= eps) | (np.abs(zb - z1) <= eps)) and z1 - z0 > eps:
        return z0, z1
    return None


def _skin_edge_crossings(X, F, tol):
    """Pairs of skin edges of the facet prisms that meet at a point inside both: every vertex, every side.

    ``X (2, F, 3, 3)``: the prisms' skins (side -1 then side +1), corner
    ``k`` of skin ``s`` of prism ``f`` at ``X[s, f, k]``.  The skin edges of
    two prisms that share a vertex are tested pairwise (the lines' closest
    points, at most ``tol`` apart and at least ``tol`` inside both
    segments).  Returns ``(lips (C, 2, 5) int, d (C, 2), length (C, 2),
    point (C, 3))``: per crossing and per prism, ``(prism, corner at the
    vertex, far corner, side 0/1, 0)``, the distance from the corner to the
    crossing along the edge, the edge's length, and the crossing point.
    """
    flat = F.ravel()
    order = np.argsort(flat, kind="stable")
    count = np.bincount(flat)
    start = np.cumsum(count) - count
    lips, ds, ls, pts = [], [], [], []
    for c in np.unique(count[count >= 2]):
        verts = np.flatnonzero(count == c)
        groups = order[start[verts][:, None] + np.arange(c)]            # (nv, c) indices into F.ravel()
        ia, ib = np.triu_indices(c, 1)
        qa, qb = groups[:, ia].ravel(), groups[:, ib].ravel()
        fa, ka, fb, kb = qa // 3, qa % 3, qb // 3, qb % 3
        for s in (0, 1):
            for oa in (1, 2):
                for ob in (1, 2):
                    ja, jb = (ka + oa) % 3, (kb + ob) % 3
                    A0, B0 = X[s, fa, ka], X[s, fb, kb]
                    Da, Db = X[s, fa, ja] - A0, X[s, fb, jb] - B0
                    r = A0 - B0
                    a, b, e = (np.einsum("ix,ix->i", u, w) for u, w in ((Da, Da), (Da, Db), (Db, Db)))
                    cc, ff = np.einsum("ix,ix->i", Da, r), np.einsum("ix,ix->i", Db, r)
                    den = a * e - b * b
                    ok = den > 1e-12 * a * e                            # not parallel
                    den = np.where(ok, den, 1.0)
                    sa, sb = (b * ff - cc * e) / den, (a * ff - b * cc) / den
                    La, Lb = np.sqrt(a), np.sqrt(e)
                    pa, pb = A0 + sa[:, None] * Da, B0 + sb[:, None] * Db
                    gap = np.linalg.norm(pa - pb, axis=1)
                    hit = ok & (gap <= tol) & (sa * La >= tol) & ((1 - sa) * La >= tol) \
                        & (sb * Lb >= tol) & ((1 - sb) * Lb >= tol)
                    if not np.any(hit):
                        continue
                    h = np.flatnonzero(hit)
                    zero = np.zeros(len(h), int)
                    lips.append(np.stack([np.stack([fa[h], ka[h], ja[h], zero + s, zero], axis=1),
                                          np.stack([fb[h], kb[h], jb[h], zero + s, zero], axis=1)], axis=1))
                    ds.append(np.stack([sa[h] * La[h], sb[h] * Lb[h]], axis=1))
                    ls.append(np.stack([La[h], Lb[h]], axis=1))
                    pts.append(0.5 * (pa[h] + pb[h]))
    if not lips:
        return np.zeros((0, 2, 5), int), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 3))
    return np.concatenate(lips), np.concatenate(ds), np.concatenate(ls), np.concatenate(pts)


def _chamfer_points(X, f, corners):
    """Corners of prism ``f`` (skins ``X (2, F, 3, 3)``) with the given corners cut off.

    ``corners``: ``{(side, k): (lam (3,), mu)}``; the corner ``X[side, f, k]``
    is replaced by the points at ``lam[j]`` along its skin edges towards
    ``X[side, f, j]`` and at ``mu`` along the prism's side edge towards the
    other skin.
    """
    out = []
    for s in (0, 1):
        for k in range(3):
            c = X[s, f, k]
            if (s, k) not in corners:
                out.append(c)
                continue
            lam, mu = corners[s, k]
            for j in range(3):
                if j != k:
                    u = X[s, f, j] - c
                    out.append(c + lam[j] * u / np.linalg.norm(u))
            u = X[1 - s, f, k] - c
            out.append(c + mu * u / np.linalg.norm(u))
    return np.array(out)



def _bounds(cvx):
    """Bounding boxes ``(lo, hi) (G, 3)`` of the parts of a ``_Convex`` (padding tetrahedra left out)."""
    corners = cvx.tets.reshape(len(cvx.offsets), -1, 3)
    live = np.repeat(cvx.tet_volumes > 0, 4, axis=1)[..., None]
    return np.where(live, corners, np.inf).min(axis=1), np.where(live, corners, -np.inf).max(axis=1)


def _depths(points, cvx):
    """``(i, j, depth)``: point ``i`` lies in the bounding box of part ``j`` of ``cvx``, at ``depth`` inside it
    (mm, the distance to the nearest face plane; negative outside)."""
    from scipy.spatial import cKDTree

    lo, hi = _bounds(cvx)
    centre, radius = (lo + hi) / 2, np.linalg.norm(hi - lo, axis=1) / 2
    near = cKDTree(points).query_ball_point(centre, radius)            # per part: the points near it
    j = np.repeat(np.arange(len(centre)), [len(c) for c in near])
    i = np.concatenate([np.asarray(c, int) for c in near]) if len(j) else np.zeros(0, int)
    inside = np.all((points[i] >= lo[j]) & (points[i] <= hi[j]), axis=1)
    i, j = i[inside], j[inside]
    return i, j, _depth_in(cvx, j, points[i])


def _depth_in(cvx, j, x):
    """Depth of each point ``x[k]`` inside part ``j[k]`` of ``cvx``, mm (negative outside)."""
    return np.min(cvx.offsets[j] - np.einsum("kpx,kx->kp", cvx.normals[j], x), axis=1)


def _skin_chamfers(bottom, top, F, first, half, groups, slab, tol):
    """Corners of the facet prisms ``first .. first + len(F)`` to cut off where their skin edges cross.

    ``bottom, top (G, 3, 3)``: every prism of the solid (shell: the panels;
    hinged: the panels, then the webs, the facet prisms); ``groups``: the
    solid's parts as ``_Convex`` groups, the prisms (in that order) first;
    ``slab``: the end cut or None.  A crossing of two skin edges
    (:func:`_skin_edge_crossings`) that no other part covers deeper than
    ``tol`` and that the end cut keeps is on the surface; it is resolved by
    cutting both prisms' corners back past it (:func:`_chamfer_points`):
    along the crossing edge to ``d + min(half, L - d) / 2`` (``d`` the
    crossing's distance from the corner, ``L`` the edge's length), along
    the corner's other skin edge as far (at most half of it), along the
    side edge ``half / 2``.  A cut corner can uncover another crossing, so
    the test is repeated until every crossing is covered, cut away from
    one of its prisms or outside the end cut.

    Returns ``{prism index: (n, 3) corner points}`` of the prisms with cut corners.
    """
    from ..errors import VerificationError
    from .volume import _hulls_of

    nf = len(F)
    X = np.stack([bottom[first:first + nf], top[first:first + nf]])
    lips, d, L, p = _skin_edge_crossings(X, F, tol)
    if slab is not None:
        keep = (p[:, 2] >= slab[0] - tol) & (p[:, 2] <= slab[1] + tol)
        lips, d, L, p = lips[keep], d[keep], L[keep], p[keep]
    if len(p) == 0:
        return {}
    pairs = [_depths(p, g) for g in groups]
    need = {}                                     # (facet, side, corner) -> (3,) length to cut along each skin edge
    cut = {}
    for _ in range(8):
        cover = np.full(len(p), -np.inf)
        for gi, (i, j, dep) in enumerate(pairs):
            keep = np.ones(len(j), bool) if gi else ~np.isin(j - first, list(cut))
            np.maximum.at(cover, i[keep], dep[keep])
        todo = cover <= tol
        if cut:
            order = sorted(cut)
            hulls = _hulls_of([cut[f] for f in order])
            cover_cut = _depths(p, hulls)
            np.maximum.at(cover, cover_cut[0], cover_cut[2])
            todo = cover <= tol
            slot = {f: k for k, f in enumerate(order)}
            for side in (0, 1):                   # already cut away from one of the two prisms
                f = lips[:, side, 0]
                has = todo & np.isin(f, order)
                if np.any(has):
                    k = np.array([slot[int(v)] for v in f[has]])
                    todo[np.flatnonzero(has)[_depth_in(hulls, k, p[has]) < -tol]] = False
        if not np.any(todo):
            return {first + f: pts for f, pts in cut.items()}
        for i in np.flatnonzero(todo):
            for side in (0, 1):
                f, k, j, s = (int(v) for v in lips[i, side, :4])
                lam = need.setdefault((f, s, k), np.zeros(3))
                lam[j] = max(lam[j], d[i, side] + 0.5 * min(half, L[i, side] - d[i, side]))
        cut = {f: _chamfer_points(X, f, _corner_cuts(X, f, need, half)) for f in {key[0] for key in need}}
    raise VerificationError(f"{int(np.sum(todo))} crossings of the facet prisms' skin edges on the surface "
                            "could not be cut away")


def _corner_cuts(X, f, need, half):
    """The corner cuts of prism ``f`` for :func:`_chamfer_points` from the lengths needed along its skin edges."""
    out = {}
    for (g, s, k), lam in need.items():
        if g != f:
            continue
        lam = lam.copy()
        top = lam.max()
        for j in range(3):
            if j != k and lam[j] == 0:
                lam[j] = min(top, 0.5 * np.linalg.norm(X[s, f, j] - X[s, f, k]))
        out[s, k] = (lam, 0.5 * half)
    return out
