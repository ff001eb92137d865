"""Volume of a union of convex parts by Monte-Carlo quadrature (the reference of the volume check)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from ... import tolerances as tol
from .boxes import _box_pairs
from .wedge import _rotation, orbits

#: Samples of the volume quadrature (:func:`_union_volume_quadrature`): with
#: 2**16 samples allocated by part volume the standard error of the estimate
#: is at most ``0.5 (sum of part volumes / union volume) / 256`` of the union
#: volume, 0.4 % when the parts overlap to half their total volume.
_VOLUME_SAMPLES = 1 << 16
#: Samples of the pilot estimate that sizes the real one (:func:`samples_for_tolerance`).
_VOLUME_SAMPLES_PILOT = 1 << 12


def samples_for_tolerance(total, estimate, rtol, sigmas=6.0, margin=1.2):
    """Samples at which ``sigmas`` standard-error bounds of the union's volume are at most ``rtol`` of it.

    With samples allotted by part volume the bound is ``0.5 total / sqrt(N)`` (``Var(1/k) <= 1/4``), so
    ``N = (0.5 sigmas total / (rtol estimate))**2``, times ``margin`` for the error of a pilot
    ``estimate``; clipped to [:data:`_VOLUME_SAMPLES_PILOT`, :data:`_VOLUME_SAMPLES`].

    Examples
    --------
    >>> samples_for_tolerance(1.32, 1.0, 0.03)          # a shell whose parts overlap by a third
    20909
    """
    need = margin * (0.5 * sigmas * total / (rtol * estimate)) ** 2
    return int(min(_VOLUME_SAMPLES, max(_VOLUME_SAMPLES_PILOT, np.ceil(need))))

_TETS = np.array([[0, 1, 2, 5], [0, 1, 4, 5], [0, 3, 4, 5]])      # a prism a0 a1 a2 b0 b1 b2 in 3 tetrahedra
_SIDES = np.array([[0, 2, 1], [3, 4, 5], [0, 1, 4], [1, 2, 5], [2, 0, 3]])   # its 5 face planes


@dataclass(frozen=True)
class _Convex:
    """Convex parts for the quadrature: inside iff ``normals . x <= offsets``; tetrahedra tile each part."""

    normals: np.ndarray      # (G, P, 3)
    offsets: np.ndarray      # (G, P)
    tets: np.ndarray         # (G, T, 4, 3)
    tet_volumes: np.ndarray  # (G, T)

    @property
    def volumes(self):
        return self.tet_volumes.sum(axis=1)


def _prismatoids(bottom, top):
    """Convex hulls of triangle pairs ``(G, 3, 3)`` whose corresponding corners are joined by planar sides."""
    X = np.concatenate([bottom, top], axis=1)
    T = X[:, _TETS]
    tv = np.abs(np.linalg.det(T[:, :, 1:] - T[:, :, :1])) / 6.0          # valid for convex position
    Q = X[:, _SIDES]
    nrm = np.cross(Q[:, :, 1] - Q[:, :, 0], Q[:, :, 2] - Q[:, :, 0])
    nlen = np.linalg.norm(nrm, axis=2, keepdims=True)
    nrm = nrm / np.where(nlen > 0, nlen, 1.0)
    off = np.einsum("gpx,gpx->gp", nrm, Q[:, :, 0])
    flip = np.einsum("gpx,gx->gp", nrm, X.mean(axis=1)) > off
    return _Convex(np.where(flip[..., None], -nrm, nrm), np.where(flip, -off, off), T, tv)


class _Turned:
    """A qhull hull rotated about the z axis by ``R`` ``(3, 3)``: its ``equations``, ``points``, ``vertices``
    and ``simplices`` as :class:`scipy.spatial.ConvexHull`'s (the offsets do not change)."""

    def __init__(self, hull, R):
        self.points = hull.points @ R.T
        self.equations = np.concatenate([hull.equations[:, :3] @ R.T, hull.equations[:, 3:]], axis=1)
        self.vertices, self.simplices = hull.vertices, hull.simplices


def _qhulls(point_sets, vertices=None):
    """qhull's hull of every point set; of an n-fold symmetric family (``vertices`` given, ``(V, 3)`` mm:
    :func:`~cko.fabrication.solid.wedge.orbits`), of one set of each orbit, the others rotated copies."""
    orbit = orbits(point_sets, vertices) if vertices is not None and len(point_sets) else None
    if orbit is None:
        return [ConvexHull(p) for p in point_sets]
    n, rep, k = orbit
    first = {int(r): ConvexHull(point_sets[r]) for r in np.unique(rep)}
    turns = [_rotation(2 * np.pi * s / n) for s in range(n)]
    return [first[int(r)] if s == 0 else _Turned(first[int(r)], turns[s]) for r, s in zip(rep, k)]


def _hulls_of(point_sets, vertices=None):
    """Convex hulls of point sets (scipy/qhull), padded to a common number of planes and tetrahedra.

    Each hull is tiled by the tetrahedra from the mean of its vertices to its facets (qhull's simplices);
    the padding is the empty half-space ``0 . x <= 1`` and empty tetrahedra, never drawn.  With the
    design's ``vertices`` (mm), an n-fold symmetric family is hulled one orbit at a time (:func:`_qhulls`).
    """
    hulls = _qhulls(point_sets, vertices)
    G = len(hulls)
    k = np.array([len(h.equations) for h in hulls], np.intp)
    P = int(k.max())
    g, slot = np.repeat(np.arange(G), k), np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
    nrm, off = np.zeros((G, P, 3)), np.ones((G, P))
    tets, tv = np.zeros((G, P, 4, 3)), np.zeros((G, P))
    eq = np.concatenate([h.equations for h in hulls])
    nrm[g, slot], off[g, slot] = eq[:, :3], -eq[:, 3]
    nv = np.array([len(h.vertices) for h in hulls], np.intp)
    corners = np.concatenate([h.points[h.vertices] for h in hulls])
    centre = np.add.reduceat(corners, np.cumsum(nv) - nv, axis=0) / nv[:, None]
    tri = np.concatenate([h.points[h.simplices] for h in hulls])
    tets[g, slot] = np.concatenate([centre[g][:, None], tri], axis=1)
    tv[g, slot] = np.abs(np.linalg.det(tri - centre[g][:, None])) / 6.0
    return _Convex(nrm, off, tets, tv)


def _part_groups(bottom, top, cut, joints, vertices=None):
    """The shell's or hinge's parts as quadrature groups: the prismatoids, the prisms with cut corners, the
    joints (point sets, or their group :func:`_hulls_of` already made; hulled one orbit at a time with the
    design's ``vertices``, mm, where they are symmetric)."""
    plain = np.setdiff1d(np.arange(len(bottom)), list(cut))
    groups = [_prismatoids(bottom[plain], top[plain])] if len(plain) else []
    if cut:
        groups.append(_hulls_of([cut[i] for i in sorted(cut)]))
    if isinstance(joints, _Convex) or joints:
        groups.append(joints if isinstance(joints, _Convex) else _hulls_of(joints, vertices))
    return groups


def _union_volume_quadrature(groups, slab=None, samples=_VOLUME_SAMPLES, seed=0):
    """Volume of a union of convex parts (optionally cut to ``z0 <= z <= z1``), by Monte Carlo, mm^3.

    The union's volume is ``sum_i integral over part i of 1 / k(x)``, ``k(x)``
    the number of parts containing ``x`` (an exact identity); each integral
    is estimated from points drawn uniformly in the part (by tetrahedra),
    ``k`` counted by half-space tests against every part whose bounding box
    overlaps.  With a slab, points outside it count 0.

    Parameters
    ----------
    groups : list of _Convex
    slab : (float, float) or None

    Returns
    -------
    estimate, standard_error_bound, total_part_volume : float
        The bound uses ``Var(1/k) <= 1/4``, independent of the samples.
    """
    vol = np.concatenate([g.volumes for g in groups])
    G, total = len(vol), float(vol.sum())
    base = np.cumsum([0] + [len(g.volumes) for g in groups])
    rng = np.random.default_rng(seed)
    n_i = np.maximum(8, np.round(samples * vol / total).astype(int))
    pts, lo, hi = _sample_parts(groups, base, n_i, rng)
    owner = np.repeat(np.arange(G), n_i)
    pi, pj = _overlapping_boxes(lo, hi)
    k = _containing_counts(groups, base, n_i, pts, lo, hi, pi, pj)
    weight = 1.0 / k
    if slab is not None:
        weight = weight * ((pts[:, 2] >= slab[0]) & (pts[:, 2] <= slab[1]))
    mean = np.bincount(owner, weights=weight, minlength=G) / n_i
    estimate = float(np.sum(vol * mean))
    se_bound = float(0.5 * np.sqrt(np.sum(vol ** 2 / n_i)))
    return estimate, se_bound, total


def _sample_parts(groups, base, n_i, rng):
    """``n_i[p]`` points drawn uniformly in each part ``p`` (a tetrahedron by volume, then uniform
    barycentric weights), concatenated part by part, and the parts' bounding boxes ``lo, hi (G, 3)``."""
    pts, lo, hi = [], [], []
    for gi, g in enumerate(groups):
        n_g = n_i[base[gi]:base[gi + 1]]
        owner = np.repeat(np.arange(len(n_g)), n_g)
        cum = np.cumsum(g.tet_volumes, axis=1) / g.volumes[:, None]
        tet = np.minimum((rng.random(len(owner))[:, None] > cum[owner]).sum(axis=1), g.tets.shape[1] - 1)
        w = rng.exponential(size=(len(owner), 4))
        w /= w.sum(axis=1, keepdims=True)
        pts.append(np.einsum("sk,skx->sx", w, g.tets[owner, tet]))
        corners = g.tets.reshape(len(n_g), -1, 3)
        live = np.repeat(g.tet_volumes > 0, 4, axis=1)[..., None]
        lo.append(np.where(live, corners, np.inf).min(axis=1))
        hi.append(np.where(live, corners, -np.inf).max(axis=1))
    return np.concatenate(pts), np.concatenate(lo), np.concatenate(hi)


def _overlapping_boxes(lo, hi):
    """Candidate pairs ``(i, j)``, ``i != j``, of parts whose bounding boxes overlap (both orders), by
    sweep and prune (:func:`~cko.fabrication.solid.boxes._box_pairs`)."""
    pairs = list(_box_pairs(lo, hi)) or [(np.empty(0, np.intp), np.empty(0, np.intp))]
    i, j = np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])
    return np.concatenate([i, j]), np.concatenate([j, i])


def _axis_orders(owner, pts):
    """The samples sorted by (owner, ``x_a``) along each axis ``a``, with integer keys for exact range searches.

    Parameters
    ----------
    owner : (S,) int
        The part of each sample.
    pts : (S, 3) float
        The samples, mm.

    Returns
    -------
    order : (3, S) int
        ``order[a]``: the samples sorted by (owner, ``x_a``).
    key : (3, S) int64
        ``owner * S + rank`` of ``order[a]``'s samples (increasing), ``rank`` a sample's place among all
        samples sorted by ``x_a``.
    value : (3, S) float
        Every sample's ``x_a``, sorted, mm: ``x_a >= v`` iff ``rank >= searchsorted(value[a], v, "left")``
        and ``x_a <= v`` iff ``rank < searchsorted(value[a], v, "right")``.
    """
    S = len(pts)
    order, key, value = np.empty((3, S), np.intp), np.empty((3, S), np.int64), np.empty((3, S))
    for a in range(3):
        by_value = np.argsort(pts[:, a], kind="stable")
        rank = np.empty(S, np.int64)
        rank[by_value] = np.arange(S)
        k = owner.astype(np.int64) * S + rank                   # unique
        order[a] = np.argsort(k)
        key[a], value[a] = k[order[a]], pts[by_value, a]
    return order, key, value


def _slab_ranges(owner, pts, lo, hi, pi, pj):
    """For each candidate pair, an axis ``a`` and the samples of part ``pi`` inside part ``pj``'s box along
    it (``lo[pj, a] <= x_a <= hi[pj, a]``, exact comparisons): a range of a sort of the samples.

    The axis is the one along which the two boxes overlap least, as a fraction of ``pi``'s box (an
    estimate of the fewest samples; the ranges are exact whichever axis is taken).

    Parameters
    ----------
    owner, pts
        As :func:`_axis_orders`.
    lo, hi : (G, 3) float
        The parts' bounding boxes, mm.
    pi, pj : (Q,) int
        Candidate pairs: the samples of part ``pi[q]`` are tested against part ``pj[q]``.

    Returns
    -------
    order : (3, S) int
        ``order[a]``: the samples sorted by (owner, ``x_a``) (:func:`_axis_orders`).
    axis, first, count : (Q,) int
        The samples of pair ``q`` inside ``pj[q]``'s box along ``axis[q]`` are
        ``order[axis[q], first[q]:first[q] + count[q]]``.
    """
    order, key, value = _axis_orders(owner, pts)
    share = np.empty((3, len(pi)))
    with np.errstate(divide="ignore", invalid="ignore"):    # a flat box: any axis is exact
        for a in range(3):
            l, h = lo[:, a], hi[:, a]
            share[a] = (np.minimum(h[pi], h[pj]) - np.maximum(l[pi], l[pj])) / (h[pi] - l[pi])
    axis = np.argmin(share, axis=0)
    first, count = np.empty(len(pi), np.intp), np.empty(len(pi), np.intp)
    S = len(pts)
    for a in range(3):
        q = np.flatnonzero(axis == a)
        block = pi[q].astype(np.int64) * S
        f = np.searchsorted(key[a], block + np.searchsorted(value[a], lo[:, a], side="left")[pj[q]])
        first[q] = f
        count[q] = np.searchsorted(key[a], block + np.searchsorted(value[a], hi[:, a], side="right")[pj[q]]) - f
    return order, axis, first, count


def _containing_counts(groups, base, n_i, pts, lo, hi, pi, pj):
    """``k(x)`` of every sample: the number of parts containing it (its own, and each part ``pj`` of a
    candidate pair whose bounding box and half-spaces all hold it).

    For each pair only the samples of ``pi`` inside ``pj``'s box along one axis are visited
    (:func:`_slab_ranges`), in chunks of about a million sample-part pairs.  Each face plane of ``pj`` in
    turn drops the samples outside it by more than a margin, :data:`~cko.tolerances.SOLID_QUADRATURE_PRETEST_RTOL`
    of a bound of ``|normal . x| + |offset|`` (far above the ~1e-15 of it by which rounding can move
    ``normal . x - offset``: such a sample fails the exact test whatever the rounding); the box along the other two
    axes and the exact test (every half-space, as one ``einsum``) decide the few left.  Every sample-part
    pair dropped on the way fails the box or the exact test, so ``k`` is the count of testing every sample
    of ``pi`` against ``pj``'s box and half-spaces, bitwise.

    Parameters
    ----------
    groups : list of _Convex
    base : (len(groups) + 1,) int
        First part of each group.
    n_i : (G,) int
        Samples per part.
    pts : (S, 3) float
        The samples, part by part, mm.
    lo, hi : (G, 3) float
        The parts' bounding boxes, mm.
    pi, pj : (Q,) int
        Candidate pairs (:func:`_overlapping_boxes`).

    Returns
    -------
    k : (S,) float
        Parts containing each sample, at least 1.
    """
    k = np.ones(len(pts))
    if not len(pi):
        return k
    order, axis, first, count = _slab_ranges(np.repeat(np.arange(len(n_i)), n_i), pts, lo, hi, pi, pj)
    extent = max(np.max(np.abs(lo)), np.max(np.abs(hi)))          # bounds |x_c| of every sample, mm
    terms = max(3 * extent * max(np.max(np.abs(g.normals)) for g in groups) +
                max(np.max(np.abs(g.offsets)) for g in groups), extent)  # bounds |normal . x| + |offset|
    margin = tol.SOLID_QUADRATURE_PRETEST_RTOL * float(terms)
    group = np.searchsorted(base, pj, side="right") - 1
    chunk = 1_000_000                                         # sample-part pairs per step
    for a in range(3):
        x_a = [np.ascontiguousarray(pts[order[a], c]) for c in range(3)]    # the samples in the order of axis a
        others = [c for c in range(3) if c != a]
        for gi, g in enumerate(groups):
            sel = np.flatnonzero((group == gi) & (axis == a) & (count > 0))
            reps = count[sel]
            bounds = np.concatenate([[0], np.cumsum(reps)])
            planes = [(g.normals[:, p, 0], g.normals[:, p, 1], g.normals[:, p, 2], g.offsets[:, p])
                      for p in range(g.normals.shape[1])]
            p = 0
            while p < len(sel):
                q = max(int(np.searchsorted(bounds, bounds[p] + chunk, side="right")) - 1, p + 1)
                r = reps[p:q]
                pos = np.repeat(first[sel[p:q]] - (bounds[p:q] - bounds[p]), r) + np.arange(int(bounds[q] - bounds[p]))
                part = np.repeat(pj[sel[p:q]] - base[gi], r)
                x, y, z = (x_a[c][pos] for c in range(3))
                for nx, ny, nz, off in planes:                 # certainly outside a plane: dropped
                    keep = x * nx[part] + y * ny[part] + z * nz[part] - off[part] <= margin
                    pos, part, x, y, z = pos[keep], part[keep], x[keep], y[keep], z[keep]
                for c in others:                               # the box along the other axes
                    v = x_a[c][pos]
                    keep = (v >= lo[part + base[gi], c]) & (v <= hi[part + base[gi], c])
                    pos, part = pos[keep], part[keep]
                s_idx = order[a, pos]
                inside = np.all(np.einsum("spx,sx->sp", g.normals[part], pts[s_idx]) <= g.offsets[part], axis=1)
                np.add.at(k, s_idx[inside], 1.0)
                p = q
    return k
