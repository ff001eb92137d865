"""Truss mode: clearances and radii, bars, and the truss built as stitched stars.

The truss is built as stars (per vertex the union of its joint and the near
halves of its bars) stitched at the bars' middles, the same solid as the
union of all parts but three times faster on 20 x 40 designs (a global
boolean of thousands of acute bar crossings is the slow part); when bars
could touch beyond their middles it falls back to the global union.
"""

from __future__ import annotations

import math

import manifold3d as m3
import numpy as np
from scipy.spatial import cKDTree

from ... import tolerances as tol
from ...errors import FabricationError
from ..points import unique_rows
from .manifolds import _ok, _sphere, _union
from .options import DEFAULT_BAR_RADIUS_MM, MIN_FEATURE_NOZZLES, TRUSS_CLEARANCE_FRACTION


# ---------------------------------------------------------------------------- clearances and radii
def _segment_distance(p0, p1, q0, q1):
    """Smallest distance between segments ``p0 p1`` and ``q0 q1`` (rows), closest-point clamping."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    den = a * e - b * b
    a_s, e_s = np.where(a > 0, a, 1.0), np.where(e > 0, e, 1.0)
    ok = den > tol.SEGMENT_PARALLEL_RTOL * a * e
    s = np.where(ok, np.clip((b * f - c * e) / np.where(ok, den, 1.0), 0, 1), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0, np.clip(-c / a_s, 0, 1), np.where(t > 1, np.clip((b - c) / a_s, 0, 1), s))
    t = np.clip((b * s + f) / e_s, 0, 1)
    return np.linalg.norm(p0 + d1 * s[:, None] - (q0 + d2 * t[:, None]), axis=1)


def _truss_clearances(V, E, reach):
    """Smallest distances, mm, up to ``reach`` (inf beyond): between edges sharing no vertex, from a
    vertex to an edge not incident on it, between vertices sharing no edge."""
    inf = math.inf
    p0, p1 = V[E[:, 0]], V[E[:, 1]]
    L = np.linalg.norm(p1 - p0, axis=1)
    piece = max(reach, 1e-3 * float(np.max(L)))
    k = np.maximum(1, np.ceil(L / piece).astype(int))
    owner = np.repeat(np.arange(len(E)), k)
    j = np.arange(len(owner)) - np.repeat(np.cumsum(k) - k, k)
    s0, s1 = j / k[owner], (j + 1) / k[owner]
    a = p0[owner] + (p1 - p0)[owner] * s0[:, None]
    b = p0[owner] + (p1 - p0)[owner] * s1[:, None]
    mid = 0.5 * (a + b)
    radius = float(np.max(np.linalg.norm(b - a, axis=1))) / 2
    tree = cKDTree(mid)
    pairs = tree.query_pairs(2 * radius + reach, output_type="ndarray")
    c_ee = inf
    if len(pairs):
        ea, eb = E[owner[pairs[:, 0]]], E[owner[pairs[:, 1]]]
        apart = ~((ea[:, :1] == eb).any(axis=1) | (ea[:, 1:] == eb).any(axis=1))
        if np.any(apart):
            pa = pairs[apart]
            c_ee = float(np.min(_segment_distance(a[pa[:, 0]], b[pa[:, 0]], a[pa[:, 1]], b[pa[:, 1]])))
    c_ve = inf
    vtree = cKDTree(V)
    near = vtree.sparse_distance_matrix(tree, radius + reach, output_type="ndarray")
    if len(near):
        vi, pi = near["i"], near["j"]
        far = (E[owner[pi], 0] != vi) & (E[owner[pi], 1] != vi)
        if np.any(far):
            vi, pi = vi[far], pi[far]
            c_ve = float(np.min(_segment_distance(V[vi], V[vi], a[pi], b[pi])))
    c_vv = inf
    vp = vtree.query_pairs(reach, output_type="ndarray")
    if len(vp):
        nv = len(V)
        adj = np.sort(E, axis=1).astype(np.int64)
        adjacent = np.isin(np.sort(vp, axis=1).astype(np.int64) @ np.array([nv, 1]), adj @ np.array([nv, 1]))
        if np.any(~adjacent):
            q = vp[~adjacent]
            c_vv = float(np.min(np.linalg.norm(V[q[:, 0]] - V[q[:, 1]], axis=1)))
    return c_ee, c_ve, c_vv


def _truss_radii(fc, V, E, opt):
    """Bar and joint radii (mm): the options', or the documented defaults; refuse radii that close holes
    or fuse parts that share no vertex (limits of :data:`TRUSS_CLEARANCE_FRACTION`)."""
    phi = TRUSS_CLEARANCE_FRACTION
    r_in = float(fc.inradius.min())
    hole = f"{phi:g} x the smallest facet inradius {r_in:.3g} mm (triangle holes stay open)"

    def refuse(name, value, limit, why):
        if value > limit * (1 + tol.TRUSS_LIMIT_RTOL):     # a default at its limit passes despite rounding
            default = " (the default, 1.5 x bar_radius_mm)" if name == "joint_radius_mm" \
                and opt.joint_radius_mm is None else ""
            raise FabricationError(f"solid option '{name}' = {value:.4g} mm{default} is too large for this design "
                                   f"at this scale: it must be at most {max(limit, 0.0):.4g} mm, {why}")

    for name in ("bar_radius_mm", "joint_radius_mm"):
        if getattr(opt, name) is not None:
            refuse(name, getattr(opt, name), phi * r_in, hole)
    # clearances matter up to the largest radius sum allowed by the holes
    default = max(DEFAULT_BAR_RADIUS_MM, MIN_FEATURE_NOZZLES * opt.nozzle_mm / 2)
    big = min(max(opt.bar_radius_mm or default, opt.joint_radius_mm or 0.0,
                  1.5 * (opt.bar_radius_mm or default)), phi * r_in)
    c_ee, c_ve, c_vv = _truss_clearances(V, E, 2 * big / phi)
    rb = opt.bar_radius_mm
    if rb is None:
        rj_given = opt.joint_radius_mm
        rb = min(default, r_in / 3, phi * c_ee / 2,
                 phi * c_ve / 2.5 if rj_given is None else min(phi * c_ve - rj_given, rj_given),
                 phi * c_vv / 3 if rj_given is None else math.inf)
        if not rb > 0:
            why = (f"the facets' smallest inradius is {r_in:.3g} mm, edges that share no vertex come within "
                   f"{c_ee:.3g} mm, a vertex comes within {c_ve:.3g} mm of an edge not on it")
            if rj_given is None:
                raise FabricationError(f"solid option 'bar_radius_mm': no bar radius fits this design at this "
                                       f"scale ({why})")
            raise FabricationError(f"solid option 'joint_radius_mm' = {rj_given:g} mm leaves no room for a bar "
                                   f"({why})")
    rj = opt.joint_radius_mm
    if rj is None:
        rj = max(rb, min(1.5 * rb, phi * r_in, phi * c_ve - rb, phi * c_vv / 2))
    refuse("bar_radius_mm", rb, phi * r_in, hole)
    refuse("joint_radius_mm", rj, phi * r_in, hole)
    refuse("bar_radius_mm", rb, phi * c_ee / 2,
           f"{phi:g}/2 x {c_ee:.3g} mm, the smallest distance between edges that share no vertex")
    refuse("bar_radius_mm", rb, phi * c_ve - rj,
           f"{phi:g} x {c_ve:.3g} mm, the smallest distance of a vertex to an edge not on it, minus the joint radius")
    refuse("joint_radius_mm", rj, phi * c_vv / 2,
           f"{phi:g}/2 x {c_vv:.3g} mm, the smallest distance between vertices that share no edge")
    if rj < rb:
        raise FabricationError(f"solid option 'joint_radius_mm' = {rj:g} must be at least the bar radius {rb:g}")
    return float(rb), float(rj)


# ---------------------------------------------------------------------------- bars and stars
def _bar_frames(V, E):
    """Affine maps (E, 3, 4) taking the unit cylinder (z in [0, 1]) onto each edge, and the lengths (E,)."""
    p0, p1 = V[E[:, 0]], V[E[:, 1]]
    d = p1 - p0
    L = np.linalg.norm(d, axis=1)
    z = d / L[:, None]
    helper = np.where(np.abs(z[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1)[:, None]
    y = np.cross(z, x)
    return np.concatenate([np.stack([x, y, d], axis=2), p0[:, :, None]], axis=2), L


def _tube_triangles(segments, rings, flip=False):
    """Triangles of a closed polygonal tube: ring ``r`` is vertices ``r s .. r s + s - 1``, capped at both ends.

    Outward when the polygons run counter-clockwise about the direction from ring 0 to the last ring.
    """
    s = segments
    k = np.arange(s)
    k1 = (k + 1) % s
    r = np.arange(rings - 1)[:, None] * s
    side = np.concatenate([np.stack([r + k, r + k1, r + s + k1], -1).reshape(-1, 3),
                           np.stack([r + k, r + s + k1, r + s + k], -1).reshape(-1, 3)])
    last = (rings - 1) * s
    cap_a = np.stack([np.zeros(s - 2, int), np.arange(2, s), np.arange(1, s - 1)], 1)
    cap_b = np.stack([np.full(s - 2, last), last + np.arange(1, s - 1), last + np.arange(2, s)], 1)
    tri = np.concatenate([side, cap_a, cap_b])
    return np.ascontiguousarray(tri[:, ::-1] if flip else tri).astype(np.uint64)


def _bar_circles(frames, rb, segments):
    """Polygon offsets (E, s, 3) of every bar, counter-clockwise about its direction."""
    x, y = frames[:, :, 0], frames[:, :, 1]
    phi = 2 * np.pi * np.arange(segments) / segments
    return rb * (np.cos(phi)[None, :, None] * x[:, None, :] + np.sin(phi)[None, :, None] * y[:, None, :])


def _bar(p0, d, circle, divisions, what):
    """A bar from ``p0`` along ``d`` as a polygonal tube with ``divisions`` pieces."""
    s = np.linspace(0.0, 1.0, divisions + 1)
    rings = (p0[None, None, :] + s[:, None, None] * d[None, None, :] + circle[None]).reshape(-1, 3)
    tri = _tube_triangles(len(circle), divisions + 1)
    return _ok(m3.Manifold(m3.Mesh64(np.ascontiguousarray(rings), tri)), what)


def _stars_are_local(V, E, L, rb, rj):
    """True when the bars of a vertex stop touching each other, and its joint ends, before any bar's middle.

    Two bars leaving a vertex at angle ``theta`` touch up to ``2 r_b / sin(min(theta, 90 deg))`` from it.
    Together with the clearances of :func:`_truss_radii` this makes the union of each vertex's joint and
    half-bars (its *star*) meet the other stars only in the bars' middle cross-sections.
    """
    if 2 * rj >= float(np.min(L)):
        return False
    ends = np.concatenate([E[:, 0], E[:, 1]])
    edge = np.concatenate([np.arange(len(E)), np.arange(len(E))])
    direction = np.concatenate([V[E[:, 1]] - V[E[:, 0]], V[E[:, 0]] - V[E[:, 1]]]) / np.concatenate([L, L])[:, None]
    order = np.argsort(ends, kind="stable")
    ends, edge, direction = ends[order], edge[order], direction[order]
    deg = np.bincount(ends, minlength=len(V))
    start = np.cumsum(deg) - deg
    slot = np.arange(len(ends)) - start[ends]
    width = int(deg.max())
    table = np.full((len(V), width), -1)
    table[ends, slot] = np.arange(len(ends))
    reach = []
    for a in range(width):
        for b in range(a + 1, width):
            i, j = table[:, a], table[:, b]
            has = (i >= 0) & (j >= 0)
            i, j = i[has], j[has]
            cosang = np.clip(np.einsum("ij,ij->i", direction[i], direction[j]), -1.0, 1.0)
            sinang = np.where(cosang > 0, np.sqrt(1.0 - cosang ** 2), 1.0)
            with np.errstate(divide="ignore"):
                s_touch = np.where(sinang > 0, 2 * rb / sinang, np.inf)
            reach.append(s_touch - 0.5 * np.minimum(L[edge[i]], L[edge[j]]))
    return not reach or float(np.max(np.concatenate(reach))) < 0


class _StitchFailed(Exception):
    pass


def _truss_stars(V, E, frames, rb, rj, segments):
    """The truss as stitched stars: per vertex the union of its joint and the half of each incident bar
    nearest to it; the stars' mid-bar caps, identical polygons by construction, are removed and the rest
    merged.  Same solid as the union of every part, without a global boolean (3 x faster on 20 x 40)."""
    d, p0 = frames[:, :, 2], frames[:, :, 3]
    circle = _bar_circles(frames, rb, segments)
    ring0, ring_mid, ring1 = p0[:, None] + circle, (p0 + 0.5 * d)[:, None] + circle, (p0 + d)[:, None] + circle
    tri_a, tri_b = _tube_triangles(segments, 2), _tube_triangles(segments, 2, flip=True)
    sphere = _sphere(rj, segments)
    by_vertex = [[] for _ in range(len(V))]
    for e in range(len(E)):
        by_vertex[E[e, 0]].append(m3.Manifold(m3.Mesh64(np.ascontiguousarray(np.concatenate([ring0[e], ring_mid[e]])),
                                                         tri_a)))
        by_vertex[E[e, 1]].append(m3.Manifold(m3.Mesh64(np.ascontiguousarray(np.concatenate([ring1[e], ring_mid[e]])),
                                                         tri_b)))
    verts, tris, offset = [], [], 0
    for v in range(len(V)):
        star = _ok(m3.Manifold.batch_boolean([sphere.translate(tuple(V[v]))] + by_vertex[v], m3.OpType.Add),
                   f"star of vertex {v}")
        out = star.to_mesh64()
        pos = np.asarray(out.vert_properties)[:, :3]
        verts.append(pos)
        tris.append(np.asarray(out.tri_verts).astype(np.int64) + offset)
        offset += len(pos)
    verts, tris = np.concatenate(verts), np.concatenate(tris)
    # merge exactly equal positions (the mid rings), then drop the caps of every mid ring
    merged, inverse = unique_rows(np.concatenate([verts, ring_mid.reshape(-1, 3)]), return_inverse=True)
    inverse = inverse.reshape(-1)
    mid_edge = np.full(len(merged), -1)
    mid_edge[inverse[len(verts):]] = np.repeat(np.arange(len(E)), segments)
    tris = inverse[:len(verts)][tris]
    te = mid_edge[tris]
    cap = (te[:, 0] >= 0) & (te[:, 0] == te[:, 1]) & (te[:, 1] == te[:, 2])
    copies = np.bincount(inverse[:len(verts)], minlength=len(merged))
    if int(cap.sum()) != 2 * (segments - 2) * len(E) or np.any(copies[mid_edge >= 0] != 2):
        raise _StitchFailed
    tris = tris[~cap]
    used = np.unique(tris)
    remap = np.full(len(merged), -1)
    remap[used] = np.arange(len(used))
    man = m3.Manifold(m3.Mesh64(np.ascontiguousarray(merged[used]), remap[tris].astype(np.uint64)))
    if man.status() != m3.Error.NoError or man.is_empty():
        raise _StitchFailed
    return man


def _truss_flat(V, E, frames, L, rb, rj, segments):
    """The truss as one union of every bar and joint (fallback of :func:`_truss_stars`)."""
    # long side triangles make the booleans' broad phase quadratic: split bars into pieces
    piece = max(0.5 * float(np.median(L)), 4 * rj)
    divisions = np.maximum(1, np.ceil(L / piece).astype(int))
    circle = _bar_circles(frames, rb, segments)
    parts = [_bar(frames[e, :, 3], frames[e, :, 2], circle[e], int(divisions[e]), f"bar {e}") for e in range(len(E))]
    sphere = _sphere(rj, segments)
    parts.extend(sphere.translate(tuple(v)) for v in V)
    return _ok(_union(parts, "truss union").simplify(), "simplified truss")


def _truss_manifold(V, E, rb, rj, segments):
    frames, L = _bar_frames(V, E)
    if _stars_are_local(V, E, L, rb, rj):
        try:
            return _truss_stars(V, E, frames, rb, rj, segments)
        except _StitchFailed:
            pass
    return _truss_flat(V, E, frames, L, rb, rj, segments)
