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
