"""The shell or hinged solid of an n-fold symmetric design from one wedge: a small union, n copies stitched.

A tessellation has ``n`` cells a ring and is symmetric under the rotation by
``2 pi / n`` about its axis, so is its set of parts (the same up to rounding:
:func:`symmetry_order` checks it on the parts themselves).  The union of all
parts costs manifold3d about a millisecond a part (2,440 parts, 2.4-3.0 s on a
20 x 40 design); the solid is instead built from the wedge
``W = {theta0 <= theta <= theta0 + 2 pi / n}`` (:func:`wedge_solid`):

1. the parts that meet ``W`` (their angular intervals, :func:`_angular_intervals`;
   a part that meets the axis stops it) are clipped exactly to ``W``: a convex
   part cut by a half-space is the hull of its points inside and of the
   crossings of its segments from inside to outside (:func:`_clip`);
2. ``Q``, their union cut to the end planes, is the solid inside ``W``
   (clipping commutes with the union, and the end cut with the rotation);
3. ``Q``'s two cut faces lie in ``W``'s half-planes, where consecutive copies
   meet.  They are removed, and their boundary loops -- the same polygons up
   to rounding and up to vertices one side has inside an edge of the other --
   are matched in the half-plane's ``(r, z)`` coordinates (:func:`_seam`):
   vertices within :data:`~cko.tolerances.SOLID_SEAM_SNAP_ATOL_MM` (and a
   quarter of the shortest loop edge) are one, every other one is inserted
   into the one edge of the other loop it lies on, and the triangles along
   the split edges become fans;
4. the ``n`` copies are assembled by index (:func:`_assemble`): copy ``k``'s
   right seam is copy ``k + 1``'s left seam, the same vertices, so no rounding
   of a rotation can open a slit; then the seams' extra vertices are
   simplified away (manifold3d ``simplify(0)``: the union's triangle count).

Every step that finds something it does not expect (a vertex on both
half-planes, a cut face facing inwards, loops that do not match edge for
edge) raises :class:`WedgeFailed`, and :func:`~cko.fabrication.solid.build.make_solid`
builds the union of every part instead; both are verified by the same checks.
The wedge's half-planes are placed in the middle of the widest angular gap
between the parts' points (modulo the wedge), away from every vertex.
"""

from __future__ import annotations

import math

import manifold3d as m3
import numpy as np
from scipy.spatial import cKDTree

from ... import tolerances as tol
from ...errors import VerificationError
from .manifolds import _ok, _precise, _trim, _union


class WedgeFailed(Exception):
    """The wedge construction met a case it does not handle; the caller builds the union of every part."""


def _padded(points):
    """Point sets as one array ``(P, L, 3)``, each padded by repeating its first point, and their sizes."""
    size = np.array([len(p) for p in points], np.intp)
    X = np.empty((len(points), int(size.max()), 3))
    for i, p in enumerate(points):
        X[i, :len(p)] = p
        X[i, len(p):] = p[0]
    return X, size


def _centres(X, size):
    """The mean point ``(P, 3)`` of each padded point set ``X (P, L, 3)`` of ``size (P,)`` points."""
    return (X.sum(axis=1) - (X.shape[1] - size)[:, None] * X[:, 0]) / size[:, None]


def _gap_middle(angles, step):
    """The angle (rad, modulo ``step``) in the middle of the widest gap between ``angles`` modulo ``step``."""
    a = np.sort(angles % step)
    gaps = np.diff(np.concatenate([a, [a[0] + step]]))
    g = int(np.argmax(gaps))
    return float((a[g] + gaps[g] / 2) % step)


def _rotation(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def symmetry_order(points, vertices):
    """``n`` if the parts' point sets ``points`` (list of ``(k, 3)`` arrays, mm) are invariant under the
    rotation by ``2 pi / n`` about the z axis, ``n`` the number of ``vertices`` ``(V, 3)`` (mm) on the lowest
    ring; else 1.

    Invariant: the rotated vertices are the vertices and every rotated point set is one of the point sets
    (as a set), each within :data:`~cko.tolerances.SOLID_SYMMETRY_RTOL` of the design's extent.

    Examples
    --------
    >>> import numpy as np
    >>> a = 2 * np.pi * np.arange(4) / 4
    >>> ring = np.stack([np.cos(a), np.sin(a), np.zeros(4)], axis=1)
    >>> V = np.concatenate([ring, ring + [0, 0, 1]])
    >>> symmetry_order([V[[i, (i + 1) % 4, 4 + i]] for i in range(4)], V)
    4
    >>> symmetry_order([V[[0, 1, 4]], V[[1, 2, 5]]], V)              # two of the four facets: not symmetric
    1
    """
    V = np.asarray(vertices, float)
    eps = tol.SOLID_SYMMETRY_RTOL * float(np.max(np.ptp(V, axis=0)))
    n = int(np.sum(V[:, 2] - V[:, 2].min() <= eps))
    if n < 3 or len(points) % n:
        return 1
    R = _rotation(2 * math.pi / n)
    d, j = cKDTree(V).query(V @ R.T)
    if float(d.max()) > eps or np.unique(j).size != len(V):
        return 1
    X, size = _padded(points)
    centre = _centres(X, size)
    d, j = cKDTree(centre).query(centre @ R.T)
    if float(d.max()) > eps or np.unique(j).size != len(points) or np.any(size[j] != size):
        return 1
    return n if _same_sets(X @ R.T, X[j], eps) else 1


def _same_sets(A, B, eps):
    """Whether each padded point set ``A[i]`` is ``B[i]`` as a set (``(P, L, 3)`` each), within ``eps``."""
    for lo in range(0, len(A), 512):                 # pairwise, in blocks of ~1e6 distances
        dist = np.linalg.norm(A[lo:lo + 512, :, None, :] - B[lo:lo + 512, None, :, :], axis=3)
        if max(float(dist.min(axis=2).max(initial=0.0)), float(dist.min(axis=1).max(initial=0.0))) > eps:
            return False
    return True


def first_sector(points, n):
    """Which of the points ``(k, 3)`` (mm) lie in one sector ``theta0 <= theta < theta0 + 2 pi / n`` about the z
    axis (boolean ``(k,)``), ``theta0`` in the middle of the widest gap between their angles modulo the
    sector: of points that are ``n``-fold symmetric, exactly one of each orbit (a representative).

    Examples
    --------
    >>> import numpy as np
    >>> a = 2 * np.pi * np.arange(8) / 8 + 0.1
    >>> int(first_sector(np.stack([np.cos(a), np.sin(a), np.zeros(8)], axis=1), 4).sum())     # 2 orbits of 4
    2
    """
    return sectors(points, n) == 0


def sectors(points, n):
    """The sector ``0 .. n - 1`` of each point ``(k, 3)`` about the z axis, sector ``s`` the angles
    ``theta0 + s 2 pi / n <= theta < theta0 + (s + 1) 2 pi / n``, ``theta0`` as :func:`first_sector`'s."""
    step = 2 * math.pi / n
    angle = np.arctan2(points[:, 1], points[:, 0])
    theta0 = _gap_middle(angle, step)
    return np.minimum(((angle - theta0) % (2 * math.pi)) // step, n - 1).astype(np.intp)


def orbits(points, vertices):
    """``(n, rep, k)`` for point sets ``points`` (list of ``(m, 3)`` arrays, mm) that are n-fold symmetric
    (:func:`symmetry_order`): set ``j`` is set ``rep[j]`` (one of the first sector) rotated ``k[j]`` times by
    ``2 pi / n``, as a set, to :data:`~cko.tolerances.SOLID_SYMMETRY_RTOL` of the design's extent; None
    where they are not."""
    n = symmetry_order(points, vertices)
    if n < 2:
        return None
    X, size = _padded(points)
    centre = _centres(X, size)
    k = sectors(centre, n)
    first = np.flatnonzero(k == 0)
    back = np.einsum("jxy,jy->jx", np.stack([_rotation(-2 * math.pi * s / n) for s in range(n)])[k], centre)
    _, r = cKDTree(centre[first]).query(back)
    rep = first[r]
    eps = tol.SOLID_SYMMETRY_RTOL * float(np.max(np.ptp(np.asarray(vertices, float), axis=0)))
    turned = np.einsum("jxy,jpy->jpx", np.stack([_rotation(2 * math.pi * s / n) for s in range(n)])[k], X[rep])
    if np.any(size[rep] != size) or not _same_sets(turned, X, eps):
        return None
    return n, rep, k


def _angular_intervals(X):
    """``(start, length, margin)`` of each padded point set ``X (P, L, 3)``: its angular interval about the
    z axis, ``[start, start + length]`` (rad), and by how much its largest angular gap exceeds ``pi`` (a
    convex part misses the axis iff it does, margin > 0)."""
    a = np.sort(np.arctan2(X[..., 1], X[..., 0]), axis=1)
    gaps = np.diff(np.concatenate([a, a[:, :1] + 2 * math.pi], axis=1), axis=1)
    g = np.argmax(gaps, axis=1)
    rows = np.arange(len(a))
    widest = gaps[rows, g]
    return a[rows, (g + 1) % a.shape[1]], 2 * math.pi - widest, widest - math.pi


def _clip(p, normal):
    """Points whose hull is ``conv(p)`` cut to ``{normal . x >= 0}``: those inside and the crossings of every
    segment from one inside to one outside (each lies in ``conv(p)``; they include its edges' crossings)."""
    d = p @ normal
    inside = d >= 0
    if inside.all():
        return p
    a, b, da, db = p[inside], p[~inside], d[inside], d[~inside]
    w = da[:, None] / (da[:, None] - db[None, :])
    return np.concatenate([a, (a[:, None, :] + w[..., None] * (b[None, :, :] - a[:, None, :])).reshape(-1, 3)])


def _wedge_pieces(points, X, n, theta0):
    """The hulls of the parts ``points`` (padded: ``X``) clipped to the wedge at ``theta0`` (empty pieces
    left out)."""
    step = 2 * math.pi / n
    start, length, margin = _angular_intervals(X)
    if float(margin.min()) <= 0:
        raise WedgeFailed("a part meets the axis")
    s = (start - theta0) % (2 * math.pi)
    slack = tol.SOLID_SYMMETRY_RTOL
    meet = np.flatnonzero((s <= step + slack) | (s + length >= 2 * math.pi - slack))
    left = np.array([-math.sin(theta0), math.cos(theta0), 0.0])
    right = np.array([math.sin(theta0 + step), -math.cos(theta0 + step), 0.0])
    pieces = []
    for i in meet:
        p = _clip(_clip(np.asarray(points[i], float), left), right)
        if len(p) >= 4:
            hull = _precise(m3.Manifold.hull_points(np.ascontiguousarray(p)))
            if hull.status() != m3.Error.NoError:
                raise WedgeFailed(f"manifold3d failed on the clipped part {i}: {hull.status().name}")
            if not hull.is_empty():
                pieces.append(hull)
    if not pieces:
        raise WedgeFailed("no part meets the wedge")
    return pieces


def _directed_edges(tris):
    return tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)


def _cut_faces(P, T, theta0, step):
    """The vertices on the left and right half-planes (boolean ``(N,)`` each) and the triangles of the two cut
    faces (boolean ``(M,)`` each), checked: no vertex on both, every cut triangle facing out of the wedge."""
    eps = tol.SOLID_SYMMETRY_RTOL * float(np.max(np.ptp(P, axis=0)))
    out = []
    for angle, sign in ((theta0, 1.0), (theta0 + step, -1.0)):
        inward = sign * np.array([-math.sin(angle), math.cos(angle), 0.0])      # into the wedge
        on = (np.abs(P @ inward) <= eps) & (P @ np.array([math.cos(angle), math.sin(angle), 0.0]) > 0)
        cut = on[T].all(axis=1)
        c = np.cross(P[T[cut, 1]] - P[T[cut, 0]], P[T[cut, 2]] - P[T[cut, 0]])
        area = np.linalg.norm(c, axis=1)
        big = area > tol.SOLID_RELATIVE_PRECISION * float(area.max(initial=0.0))    # normals above rounding
        if np.any(c[big] @ inward >= 0):
            raise WedgeFailed("a cut-face triangle does not face out of the wedge")
        out.append((on, cut))
    (onL, cutL), (onR, cutR) = out
    if np.any(onL & onR):
        raise WedgeFailed("a vertex on both half-planes of the wedge")
    return onL, onR, cutL, cutR


def _loop(T, N, cut, on, side_keys, on_side):
    """The boundary of a cut face as the side triangles' directed edges ``(k, 2)``, checked to be exactly the
    side triangles' edges in the half-plane."""
    e = _directed_edges(T[cut])
    key = e[:, 0] * N + e[:, 1]
    b = e[~np.isin(e[:, 1] * N + e[:, 0], key)][:, ::-1]
    if not np.array_equal(np.sort(side_keys[on_side]), np.sort(b[:, 0] * N + b[:, 1])):
        raise WedgeFailed("the side triangles' edges in a half-plane are not a cut face's boundary")
    return b


def _point_segment(p, a, b):
    """Distances ``(P, S)`` of the points ``p (P, 2)`` to the segments ``a b`` ``(S, 2)``, and the parameters
    of the points' projections on the segments' lines."""
    ab = b - a
    t = np.einsum("psx,sx->ps", p[:, None, :] - a[None], ab) / np.einsum("sx,sx->s", ab, ab)[None]
    q = a[None] + np.clip(t, 0, 1)[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - q, axis=2), t


def _insertions(S, seg, cand, snap):
    """``{edge index: [seam vertices in order along it]}``: each candidate seam vertex ``cand`` placed inside
    the one edge ``seg`` (rows of seam indices, ``S (K, 2)`` coordinates) within ``snap`` of it."""
    out = {}
    if len(cand) == 0:
        return out
    dist, par = _point_segment(S[cand], S[seg[:, 0]], S[seg[:, 1]])
    ok = (dist <= snap) & (par > 0) & (par < 1)
    for c in range(len(cand)):
        hits = np.flatnonzero(ok[c])
        if len(hits) != 1:
            raise WedgeFailed(f"a seam vertex lies on {len(hits)} edges of the other side's loop")
        out.setdefault(int(hits[0]), []).append((float(par[c, hits[0]]), int(cand[c])))
    return {k: [s for _, s in sorted(v)] for k, v in out.items()}


def _split_edges(seg, ins):
    """The loop's edges ``seg`` with the inserted vertices ``ins`` (:func:`_insertions`): elementary edges."""
    keep = np.ones(len(seg), bool)
    extra = []
    for k, mids in ins.items():
        keep[k] = False
        chain = [seg[k, 0]] + mids + [seg[k, 1]]
        extra += list(zip(chain[:-1], chain[1:]))
    return np.concatenate([seg[keep], np.array(extra, np.int64).reshape(-1, 2)])


def _seam(Q, theta0, step):
    """The wedge solid ``Q`` as one copy's pieces: ``(interior (I, 3), seam (K, 2), triangles (M, 3))``.

    ``seam`` holds the ``(r, z)`` of the seam vertices, shared by the left loop (at ``theta0``) and by the
    right one (the next copy's left); triangle indices are local codes: ``j < I`` interior vertex ``j``,
    ``I + s`` seam vertex ``s`` on the left, ``I + K + s`` on the right.  :class:`WedgeFailed` if the loops
    do not match edge for edge.
    """
    mesh = Q.to_mesh64()
    P = np.asarray(mesh.vert_properties)[:, :3]
    T = np.asarray(mesh.tri_verts).astype(np.int64)
    N = len(P)
    onL, onR, cutL, cutR = _cut_faces(P, T, theta0, step)
    side = ~(cutL | cutR)
    se = _directed_edges(T[side])
    side_keys = se[:, 0] * N + se[:, 1]
    bL = _loop(T, N, cutL, onL, side_keys, onL[se].all(axis=1))
    bR = _loop(T, N, cutR, onR, side_keys, onR[se].all(axis=1))
    vL, vR = np.unique(bL), np.unique(bR)
    if len(vL) < 3 or len(vR) < 3:
        raise WedgeFailed("a cut face without a boundary loop")
    radial = [np.array([math.cos(a), math.sin(a), 0.0]) for a in (theta0, theta0 + step)]
    A = np.stack([P[vL] @ radial[0], P[vL, 2]], axis=1)
    B = np.stack([P[vR] @ radial[1], P[vR, 2]], axis=1)
    eL, eR = np.searchsorted(vL, bL), np.searchsorted(vR, bR)
    shortest = min(float(np.linalg.norm(A[eL[:, 0]] - A[eL[:, 1]], axis=1).min()),
                   float(np.linalg.norm(B[eR[:, 0]] - B[eR[:, 1]], axis=1).min()))
    snap = min(tol.SOLID_SEAM_SNAP_ATOL_MM, 0.25 * shortest)
    d, j = cKDTree(A).query(B)
    match = d <= snap
    if np.unique(j[match]).size != int(match.sum()):
        raise WedgeFailed("two seam vertices of one side match one of the other")
    extra_b = np.flatnonzero(~match)
    S = np.concatenate([A, B[extra_b]])                          # the seam: the left loop, then the right's own
    seam_of_b = np.empty(len(vR), np.int64)
    seam_of_b[match] = j[match]
    seam_of_b[extra_b] = len(A) + np.arange(len(extra_b))
    hit = np.zeros(len(A), bool)
    hit[j[match]] = True
    segL, segR = eL, seam_of_b[eR]
    insL = _insertions(S, segL, len(A) + np.arange(len(extra_b)), snap)
    insR = _insertions(S, segR, np.flatnonzero(~hit), snap)
    K = len(S)
    left, right = _split_edges(segL, insL), _split_edges(segR, insR)
    kl, kr = np.sort(left[:, 0] * K + left[:, 1]), np.sort(right[:, 1] * K + right[:, 0])
    if np.unique(kl).size != kl.size or not np.array_equal(kl, kr):
        raise WedgeFailed("the two sides' seam loops do not match edge for edge")
    ts = T[side]
    used = np.unique(ts)
    if np.setdiff1d(used[onL[used]], vL).size or np.setdiff1d(used[onR[used]], vR).size:
        raise WedgeFailed("a vertex in a half-plane off the cut faces' boundaries")
    interior = used[~(onL[used] | onR[used])]
    I = len(interior)
    code = np.full(N, -1, np.int64)
    code[interior] = np.arange(I)
    code[vL] = I + np.arange(len(vL))
    code[vR] = I + K + seam_of_b
    return P[interior], S, _fans(ts, code, N, ((bL, insL, I), (bR, insR, I + K)))


def _fans(ts, code, N, loops):
    """The side triangles ``ts`` in local codes, those with a split seam edge replaced by fans to its
    opposite corner."""
    key, mids = [], []
    for b, ins, offset in loops:
        for k, m in ins.items():
            key.append(int(b[k, 0] * N + b[k, 1]))
            mids.append([offset + s for s in m])
    if not key:
        return code[ts]
    edge_keys = _directed_edges(ts)
    edge_keys = (edge_keys[:, 0] * N + edge_keys[:, 1]).reshape(-1, 3)
    split = np.isin(edge_keys, np.array(key, np.int64))
    rows = np.flatnonzero(split.any(axis=1))
    lookup = dict(zip(key, mids))
    fans = []
    for r in rows:
        if int(split[r].sum()) != 1:
            raise WedgeFailed("a triangle with two split seam edges")
        slot = int(np.flatnonzero(split[r])[0])
        x, y, z = ts[r, slot], ts[r, (slot + 1) % 3], ts[r, (slot + 2) % 3]
        chain = [code[x]] + lookup[int(x * N + y)] + [code[y]]
        fans += [(p, q, code[z]) for p, q in zip(chain[:-1], chain[1:])]
    keep = np.ones(len(ts), bool)
    keep[rows] = False
    return np.concatenate([code[ts[keep]], np.array(fans, np.int64).reshape(-1, 3)])


def _assemble(interior, seam, tris, theta0, n):
    """The ``n`` copies as one mesh ``(vertices, triangles)``: copy ``k`` rotated by ``k 2 pi / n``, its
    right seam the vertices of copy ``k + 1``'s left seam (placed at ``theta0 + (k + 1) 2 pi / n``)."""
    I, K = len(interior), len(seam)
    angle = 2 * math.pi * np.arange(n) / n
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    X = np.empty((n, I, 3))
    X[:, :, 0] = c * interior[None, :, 0] - s * interior[None, :, 1]
    X[:, :, 1] = s * interior[None, :, 0] + c * interior[None, :, 1]
    X[:, :, 2] = interior[None, :, 2]
    Y = np.empty((n, K, 3))
    Y[:, :, 0] = np.cos(theta0 + angle)[:, None] * seam[None, :, 0]
    Y[:, :, 1] = np.sin(theta0 + angle)[:, None] * seam[None, :, 0]
    Y[:, :, 2] = seam[None, :, 1]
    k = np.arange(n)[:, None, None]
    t = tris[None]
    out = np.where(t < I, t + k * I,
                   np.where(t < I + K, n * I + k * K + (t - I), n * I + ((k + 1) % n) * K + (t - I - K)))
    return np.concatenate([X.reshape(-1, 3), Y.reshape(-1, 3)]), out.reshape(-1, 3)


def wedge_solid(points, n, slab, what):
    """The union of the convex parts ``points`` (point sets, mm; invariant under the rotation by
    ``2 pi / n``, :func:`symmetry_order`) cut to ``slab``, from one wedge (module docstring).

    Returns
    -------
    manifold3d.Manifold
    Raises
    ------
    WedgeFailed
        Where the construction meets what it does not handle (the caller unions every part instead).
    """
    if n < 3:
        raise WedgeFailed("a wedge needs n >= 3")
    step = 2 * math.pi / n
    try:
        X, _ = _padded(points)
        theta0 = _gap_middle(np.arctan2(X[..., 1], X[..., 0]).ravel(), step)    # padding repeats a point
        Q = _trim(_union(_wedge_pieces(points, X, n, theta0), f"{what} in one wedge"), slab,
                  f"{what} wedge cut to its ends")
        interior, seam, tris = _seam(Q, theta0, step)
        verts, tris = _assemble(interior, seam, tris, theta0, n)
        man = _precise(m3.Manifold(m3.Mesh64(np.ascontiguousarray(verts),
                                             np.ascontiguousarray(tris.astype(np.uint64)))))
        if man.status() != m3.Error.NoError or man.is_empty():
            raise WedgeFailed(f"the stitched copies are not a manifold ({man.status().name})")
        return _ok(man.simplify(0.0), f"{what} (stitched wedges, simplified)")
    except (ValueError, IndexError, VerificationError) as exc:     # e.g. empty seams: the union instead
        raise WedgeFailed(f"{type(exc).__name__}: {exc}") from exc
