"""The facet mesh of a tessellation: triangles, creases and signed fold angles.

Each cell is two triangles split along its valley crease ``d``.  Vertex ``k``
of ring ``i`` is ``B_k`` of layer ``i`` and ``A_k`` of layer ``i - 1``
(:meth:`cko.design.tessellation.Tessellation.vertices`).  Cell ``k`` of a layer has
corners ``B_k, B_{k+1}, A_{k+1}, A_k``; its mountain creases are ``B_k A_k``
and ``B_{k+1} A_{k+1}`` (length ``c``) and its valley crease is
``B_k A_{k+1}`` (length ``d``, (2.1)).  Triangles run counter-clockwise seen
from outside the tube, so face normals point outward: the *top* of the paper
is the outside of the tube, the side from which the paper calls ``c`` a
mountain and ``d`` a valley.

Fold angles follow FOLD: degrees, positive valley, negative mountain, 0 flat,
seen from the top side.  One grid builder (:func:`grid_topology`) serves the
closed 3D tube and the open flat pieces of the crease pattern.

:class:`LazyGeometry` holds the 3D geometry of one tessellation for the
outputs of one fabrication run: the vertices, fold angles and facet mesh of a
state are each built on first use and then shared, so an output that needs
none of them builds none, and none is built twice.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol

__all__ = ["GridTopology", "grid_topology", "FacetMesh", "facet_mesh", "fold_angles",
           "assignment_from_fold_angle", "EDGE_KINDS", "LazyGeometry"]

#: Edge kinds, in the paper's words: ring edges (``a``/``b``), mountain creases
#: ``c``, valley creases ``d``.
EDGE_KINDS = ("ring", "mountain", "valley")


@dataclass(frozen=True)
class GridTopology:
    """Faces and edges of a block of cells, ``rows`` layers by ``cols`` cells.

    Attributes
    ----------
    ring, column : (V,) int
        Grid position of each vertex (ring index from the block's bottom,
        column from its left).
    faces : (F, 3) int
        Triangles, counter-clockwise seen from the top side; face ``2 q`` is
        the bottom triangle ``B_k B_{k+1} A_{k+1}`` of cell ``q``, face
        ``2 q + 1`` the top triangle ``B_k A_{k+1} A_k``.
    edges : (E, 2) int
    kind : (E,) int
        Index into :data:`EDGE_KINDS`.
    edge_ring, edge_column : (E,) int
        Address of each edge: ring edges by their ring and left column,
        creases by their layer (the ring below) and bottom column.
    """

    ring: np.ndarray
    column: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    kind: np.ndarray
    edge_ring: np.ndarray
    edge_column: np.ndarray


def grid_topology(rows, cols, *, closed):
    """Topology of ``rows`` layers of ``cols`` cells.

    ``closed=True``: the columns wrap (a tube, ``cols`` vertices per ring);
    ``closed=False``: an open strip with ``cols + 1`` vertices per ring.
    """
    W = cols if closed else cols + 1
    ring, column = np.divmod(np.arange((rows + 1) * W), W)

    def vid(i, k):
        return i * W + (k % W if closed else k)

    i, k = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    i, k = i.ravel(), k.ravel()
    bottom = np.stack([vid(i, k), vid(i, k + 1), vid(i + 1, k + 1)], axis=1)
    top = np.stack([vid(i, k), vid(i + 1, k + 1), vid(i + 1, k)], axis=1)
    faces = np.stack([bottom, top], axis=1).reshape(-1, 3)

    ri, rk = (a.ravel() for a in np.meshgrid(np.arange(rows + 1), np.arange(cols), indexing="ij"))
    mi, mk = (a.ravel() for a in np.meshgrid(np.arange(rows), np.arange(W), indexing="ij"))
    edges = np.concatenate([np.stack([vid(ri, rk), vid(ri, rk + 1)], 1),
                            np.stack([vid(mi, mk), vid(mi + 1, mk)], 1),
                            np.stack([vid(i, k), vid(i + 1, k + 1)], 1)])
    kind = np.repeat([0, 1, 2], [ri.size, mi.size, i.size])
    return GridTopology(ring, column, faces, edges, kind,
                        np.concatenate([ri, mi, i]), np.concatenate([rk, mk, k]))


def fold_angles(vertices, reference=None):
    """Signed fold angles of every crease of a tube, degrees (valley positive).

    Parameters
    ----------
    vertices : (m + 1, n, 3) array
        Ring vertices (:meth:`~cko.design.tessellation.Tessellation.vertices`).
    reference : dict of arrays, optional
        The fold angles of the same tube in a state none of whose creases is
        folded flat (the deployed state): where a crease of ``vertices`` is
        folded flat, within :data:`~cko.tolerances.FOLDED_FLAT_ANGLE_ATOL_DEG`
        of +-180 degrees, its sign is the reference's.

    Returns
    -------
    dict of arrays
        ``"mountain"`` and ``"valley"``: ``(m, n)``, indexed by layer and
        bottom vertex; ``"ring"``: ``(m + 1, n)`` indexed by ring and left
        vertex, NaN on the bottom and top rings (boundary).

    Notes
    -----
    For an edge with faces ``f1``, ``f2`` (outward normals ``n1``, ``n2``) and
    unit direction ``e`` as traversed by ``f1`` counter-clockwise, the angle
    is ``-atan2((n1 x n2) . e, n1 . n2)``: exact signs at any magnitude, no
    ``acos`` near 0 or 180 degrees.  At exactly 180 degrees (a layer folded
    flat, ``h2 = 0``, the paper's default) ``n1 x n2`` is rounding and so is
    the sign: mountains and valleys alike come out as -180 or +180.  The
    assignment of a crease does not change between the stable states, so
    the deployed state's sign is the folded one's (``reference``).

    Examples
    --------
    >>> import cko
    >>> t = cko.solve({"name": "c", "kind": "surface", "n": 6, "layers": 2, "developable": True,
    ...                "surface": {"radius": "(18 - z)/2", "z": [0, 12]}}).tessellation
    >>> folded = fold_angles(t.vertices(2), reference=fold_angles(t.vertices(1)))
    >>> [float(folded[k][0, 0]) for k in ("mountain", "valley")]
    [-180.0, 180.0]
    """
    V = np.asarray(vertices, float)
    B, A = V[:-1], V[1:]
    B1, A1 = np.roll(B, -1, axis=1), np.roll(A, -1, axis=1)
    n_bot = np.cross(B1 - B, A1 - B)               # cell k, triangle B_k B_{k+1} A_{k+1}
    n_top = np.cross(A1 - B, A - B)                # cell k, triangle B_k A_{k+1} A_k
    valley = _signed_angle(n_bot, n_top, B - A1)
    mountain = _signed_angle(n_top, np.roll(n_bot, 1, axis=1), B - A)
    ring = np.full(V.shape[:2], np.nan)
    if V.shape[0] > 2:
        ring[1:-1] = _signed_angle(n_bot[1:], n_top[:-1], np.roll(V[1:-1], -1, axis=1) - V[1:-1])
    out = {"ring": ring, "mountain": mountain, "valley": valley}
    if reference is not None:
        for k, a in out.items():
            flat = np.abs(180.0 - np.abs(a)) <= tol.FOLDED_FLAT_ANGLE_ATOL_DEG
            a[flat] = np.copysign(a[flat], np.asarray(reference[k], float)[flat])
    return out


def _signed_angle(n1, n2, e):
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    s = np.sum(np.cross(n1, n2) * e, axis=-1)
    c = np.sum(n1 * n2, axis=-1)
    return -np.degrees(np.arctan2(s, c))


def assignment_from_fold_angle(angle, flat_deg=tol.FLAT_FOLD_ANGLE_ATOL_DEG):
    """FOLD assignment of creases from fold angles (degrees): ``"M"``, ``"V"``, ``"F"`` (within ``flat_deg``
    of 0); NaN -> ``"B"``."""
    angle = np.asarray(angle, float)
    out = np.full(angle.shape, "F", dtype="<U1")
    out[angle > flat_deg] = "V"
    out[angle < -flat_deg] = "M"
    out[np.isnan(angle)] = "B"
    return out


@dataclass(frozen=True)
class FacetMesh:
    """Triangle mesh of a tessellation in one state.

    Attributes
    ----------
    vertices : (V, 3) float
        ``V = (m + 1) n``; vertex ``i n + k`` is vertex ``k`` of ring ``i``.
    faces : (F, 3) int
        ``F = 2 m n`` triangles, counter-clockwise seen from outside.
    edges : (E, 2) int
    kind : (E,) int
        Index into :data:`EDGE_KINDS`.
    fold_angle : (E,) float
        Degrees, valley positive; NaN on the boundary rings.
    """

    vertices: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    kind: np.ndarray
    fold_angle: np.ndarray

    @property
    def assignment(self):
        """``"M"``/``"V"``/``"F"``/``"B"`` of every edge, from the fold angles."""
        return assignment_from_fold_angle(self.fold_angle)


def facet_mesh(t, states=1, *, vertices=None, angles=None):
    """The facet mesh of tessellation ``t`` with every layer in ``states`` (1 deployed, 2 folded).

    ``vertices`` (``t.vertices(states)``) and ``angles`` (their
    :func:`fold_angles`) may be passed when already computed
    (:meth:`LazyGeometry.facet_mesh`).
    """
    V = t.vertices(states) if vertices is None else vertices
    topo = grid_topology(t.m, t.n, closed=True)
    if angles is None:
        angles = fold_angles(V, reference=None if _all_deployed(t, states) else fold_angles(t.vertices(1)))
    fold = np.empty(len(topo.edges))
    for code, name in enumerate(EDGE_KINDS):
        sel = topo.kind == code
        fold[sel] = angles[name][topo.edge_ring[sel], topo.edge_column[sel]]
    return FacetMesh(V.reshape(-1, 3), topo.faces, topo.edges, topo.kind, fold)


def _all_deployed(t, states):
    """Whether every layer of ``t`` is in state 1 (deployed) in ``states``."""
    return all(int(x) == 1 for x in t._states(states))


def _state_label(states):
    """``"deployed"``/``"folded"`` when every layer is in state 1/2, else ``"states 1,2,..."``."""
    if len(set(states)) == 1 and states[0] in (1, 2):
        return "deployed" if states[0] == 1 else "folded"
    return "states " + ",".join(map(str, states))


def _readonly(a):
    a = np.asarray(a)
    a.setflags(write=False)
    return a


class LazyGeometry:
    """The 3D geometry of tessellation ``t``, each piece built on first use and then shared.

    One per fabrication run: the crease pattern asks for the fold angles of
    its state (mountain/valley), the FOLD file for the vertices of its folded
    form, ``model.svg`` for the deployed and folded facet meshes, the solid
    for the facet mesh of its state.  Each of :meth:`vertices`,
    :meth:`fold_angles` and :meth:`facet_mesh` is computed at most once per
    state (the facet mesh from the shared vertices and fold angles), and only
    when an output asks.  The arrays are shared, so they are read-only.

    Parameters
    ----------
    t : Tessellation

    Attributes
    ----------
    tessellation : Tessellation
    builds : collections.Counter
        Piece name -> number of times built: ``"vertices (deployed)"``,
        ``"fold angles (folded)"``, ``"facet mesh (deployed)"``, ... (the
        state ``deployed`` or ``folded`` when every layer is in it, else
        ``states 1,2,...`` per layer).  Incremented where a piece is built,
        never when a built one is returned, so it records what the outputs
        of a run made them build; the public way to count (tests, profiles).

    Examples
    --------
    >>> from cko import solve
    >>> t = solve({"name": "h", "kind": "surface", "n": 6, "layers": 2,
    ...            "surface": {"radius": "2 + z**2", "z": [0, 1]}}).tessellation
    >>> g = LazyGeometry(t)
    >>> g.facet_mesh(1) is g.facet_mesh("deployed")
    True
    >>> sorted(g.builds.items())
    [('facet mesh (deployed)', 1), ('fold angles (deployed)', 1), ('vertices (deployed)', 1)]
    >>> _ = g.vertices(2); g.builds["vertices (folded)"]
    1
    """

    def __init__(self, t):
        self.tessellation = t
        self.builds = Counter()
        self._cache = {}

    def _get(self, what, states, build):
        s = tuple(int(x) for x in self.tessellation._states(states))
        key = (what, s)
        if key not in self._cache:
            self._cache[key] = build()
            self.builds[f"{what} ({_state_label(s)})"] += 1
        return self._cache[key]

    def vertices(self, states=1):
        """:meth:`Tessellation.vertices` of ``states``, ``(m + 1, n, 3)``, built once."""
        return self._get("vertices", states, lambda: _readonly(self.tessellation.vertices(states)))

    def fold_angles(self, states=1):
        """:func:`fold_angles` of the vertices of ``states``, built once; the signs of creases folded flat
        from the deployed state's (its fold angles built too)."""
        def build():
            reference = None if _all_deployed(self.tessellation, states) else self.fold_angles(1)
            return {k: _readonly(v) for k, v in fold_angles(self.vertices(states), reference).items()}
        return self._get("fold angles", states, build)

    def facet_mesh(self, states=1):
        """:func:`facet_mesh` of ``states`` from the shared vertices and fold angles, built once."""
        return self._get("facet mesh", states, lambda: facet_mesh(self.tessellation, states,
                                                                   vertices=self.vertices(states),
                                                                   angles=self.fold_angles(states)))
