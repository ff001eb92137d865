"""Volume of a union of convex parts by Monte-Carlo quadrature (the reference of the volume check)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from .boxes import _box_pairs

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


def _hulls_of(point_sets):
    """Convex hulls of point sets (scipy/qhull), padded to a common number of planes and tetrahedra.

    Each hull is tiled by the tetrahedra from the mean of its vertices to its facets (qhull's simplices);
    the padding is the empty half-space ``0 . x <= 1`` and empty tetrahedra, never drawn.
    """
    hulls = [ConvexHull(p) for p in point_sets]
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


def _part_groups(bottom, top, cut, joints):
    """The shell's or hinge's parts as quadrature groups: the prismatoids, the prisms with cut corners, the
    joints (point sets, or their group :func:`_hulls_of` already made)."""
    plain = np.setdiff1d(np.arange(len(bottom)), list(cut))
    groups = [_prismatoids(bottom[plain], top[plain])] if len(plain) else []
    if cut:
        groups.append(_hulls_of([cut[i] for i in sorted(cut)]))
    if isinstance(joints, _Convex) or joints:
        groups.append(joints if isinstance(joints, _Convex) else _hulls_of(joints))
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


def _containing_counts(groups, base, n_i, pts, lo, hi, pi, pj):
    """``k(x)`` of every sample: the number of parts containing it (its own, and each part ``pj`` of a
    candidate pair whose half-spaces all hold it), in chunks of about a million sample-part pairs."""
    start = np.cumsum(n_i) - n_i
    k = np.ones(len(pts))
    for gi, g in enumerate(groups):
        sel = (pj >= base[gi]) & (pj < base[gi + 1])
        qi, qj = pi[sel], pj[sel] - base[gi]
        reps = n_i[qi]
        bounds = np.concatenate([[0], np.cumsum(reps)])
        chunk = 1_000_000                                     # sample-part pairs per step (~100 MB)
        p = 0
        while p < len(qi):
            q = max(int(np.searchsorted(bounds, bounds[p] + chunk, side="right")) - 1, p + 1)
            r = reps[p:q]
            s_idx = np.repeat(start[qi[p:q]], r) + (np.arange(int(r.sum())) - np.repeat(np.cumsum(r) - r, r))
            part = np.repeat(qj[p:q], r)
            x = pts[s_idx]
            near = np.all((x >= lo[part + base[gi]]) & (x <= hi[part + base[gi]]), axis=1)   # cheap first cut
            s_idx, part, x = s_idx[near], part[near], x[near]
            inside = np.all(np.einsum("spx,sx->sp", g.normals[part], x) <= g.offsets[part], axis=1)
            np.add.at(k, s_idx[inside], 1.0)
            p = q
    return k
