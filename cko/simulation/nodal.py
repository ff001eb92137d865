"""The nodal bar-and-hinge model of a tessellation, and its coordinates under the ring conditions.

Nodes are the ``(m + 1) n`` vertices of the tessellation, node ``i n + j``
vertex ``j`` of ring ``i`` (:meth:`cko.design.tessellation.Tessellation.vertices`).
Every edge is a bar (:mod:`~cko.simulation.bars`): the mountain creases
``c_i`` and valley creases ``d_i`` with the paper's stiffness ``EA / L0``
((2.2)-(2.5)), the ring edges ``b_i`` with ``ring_stiffness_ratio`` times it.
Every fold line is a rotational spring (:mod:`~cko.simulation.hinges`): the
creases and the ring edges between two layers, energy ``k L0 (theta -
theta0)^2 / 2`` with ``k`` per unit length; ``K = k / EA`` is the
dimensionless ``hinge_stiffness`` (``0``, the paper's truss model, by
default), ``theta0`` the deployed state's angle (``rest="deployed"``) or flat
(``rest="flat"``).  Energies are ``U / (EA c_1)`` as everywhere in cko.

The ring conditions (:class:`Coordinates`) say which nodes move and how:

``"rigid"``
    Every ring above the bottom stays a regular polygon of its radius, level
    and centred on the axis: coordinates ``(z_i, phi_i)`` per ring (height
    and twist).  With ``K = 0`` this is the paper's reduced model exactly.
``"free"``
    Only the end rings are rigid plates: the bottom ring fixed, the top ring
    free to rise (unless ``height`` is prescribed) and to twist; every node
    of the rings between is free in 3D.

The energy in those coordinates, its gradient and Hessian follow from the
nodal ones by the chain rule (``g_q = J^T g_X``, ``H_q = J^T H_X J +`` the
curvature of the plates' rotation), all in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..design.mesh import grid_topology
from ..errors import InvalidParameterError
from .bars import bar_energy, compatibility_matrix, pair_pattern

__all__ = ["NodalModel", "Coordinates", "RING_MODES", "DEFAULT_RING_STIFFNESS_RATIO"]

#: The ring conditions of :class:`Coordinates`.
RING_MODES = ("rigid", "free")

#: Ring edges are this many times stiffer (per unit rest length) than a crease by default: the paper's
#: rings are rigid polygons, and 1e3 keeps the free-ring model well conditioned (condition ~1e3 x the
#: crease stiffness) while a ring edge stretches a thousandth of what a crease would under the same force.
DEFAULT_RING_STIFFNESS_RATIO = 1.0e3


@dataclass(frozen=True, eq=False)
class NodalModel:
    """Bars and hinges of a tessellation's nodes.

    Parameters
    ----------
    tessellation : cko.design.tessellation.Tessellation
    ring_stiffness_ratio : float
        Axial stiffness of a ring edge over that of a crease of the same length.
    hinge_stiffness : float
        ``K = k / EA`` (dimensionless): the rotational stiffness per unit length of every fold line.
    rest : {"deployed", "flat"}
        The hinges' rest angles: the deployed state's, or the flat sheet's (``pi``).

    Attributes
    ----------
    bars : (B, 2) int
        Ring edges first (``(m + 1) n``), then the mountain creases (``m n``), then the valleys (``m n``).
    kind : (B,) int
        0 ring, 1 mountain, 2 valley (:data:`cko.design.mesh.EDGE_KINDS`).
    layer : (B,) int
        The ring of a ring edge, the layer of a crease.
    rest_length : (B,) float
    hinges : (H, 4) int
        ``(i, j, k, l)``: axis ``j -> k``, wings ``i`` and ``l`` (:mod:`~cko.simulation.hinges`).
    hinge_length : (H,) float
        Rest length of each hinge's axis.
    """

    tessellation: object
    ring_stiffness_ratio: float = DEFAULT_RING_STIFFNESS_RATIO
    hinge_stiffness: float = 0.0
    rest: str = "deployed"

    def __post_init__(self):
        from ..inputs import positive_number

        for name, zero in (("ring_stiffness_ratio", False), ("hinge_stiffness", True)):
            object.__setattr__(self, name, positive_number(getattr(self, name), name, allow_zero=zero, at_most=None,
                                                           unit="EA (dimensionless)", error=InvalidParameterError,
                                                           prefix="simulation option"))
        if self.rest not in ("deployed", "flat"):
            raise InvalidParameterError(f"simulation option 'rest' must be 'deployed' or 'flat', got {self.rest!r}")

    # ------------------------------------------------------------------ topology
    @property
    def m(self):
        return self.tessellation.m

    @property
    def n(self):
        return self.tessellation.n

    @property
    def nodes(self):
        return (self.m + 1) * self.n

    @cached_property
    def _topology(self):
        return grid_topology(self.m, self.n, closed=True)

    @property
    def bars(self):
        return self._topology.edges

    @property
    def kind(self):
        return self._topology.kind

    @property
    def layer(self):
        return self._topology.edge_ring

    @property
    def faces(self):
        return self._topology.faces

    @cached_property
    def rest_length(self):
        t = self.tessellation
        lengths = (np.asarray(t.b, float), np.asarray(t.c, float), np.asarray(t.d, float))
        return np.choose(self.kind, [np.take(x, self.layer, mode="clip") for x in lengths])

    @cached_property
    def weight(self):
        return np.where(self.kind == 0, float(self.ring_stiffness_ratio), 1.0)

    @property
    def c_ref(self):
        return float(self.tessellation.c[0])

    @cached_property
    def _hinge_data(self):
        """Hinges of every interior edge: the two faces' opposite vertices and the edge, oriented by the first face."""
        faces = self.faces
        F = len(faces)
        corner = np.arange(3)
        a, b = faces[:, corner], faces[:, (corner + 1) % 3]            # edge a -> b of each face, (F, 3)
        opposite = faces[:, (corner + 2) % 3]
        key = np.minimum(a, b) * self.nodes + np.maximum(a, b)
        order = np.argsort(key.ravel(), kind="stable")
        k = key.ravel()[order]
        pair = np.flatnonzero(k[1:] == k[:-1])                         # interior edges: two faces each
        first, second = order[pair], order[pair + 1]
        j, kk = a.ravel()[first], b.ravel()[first]
        i, l = opposite.ravel()[first], opposite.ravel()[second]
        hinges = np.stack([i, j, kk, l], axis=1)
        edge_of = {int(x): e for e, x in enumerate(np.minimum(*self.bars.T) * self.nodes + np.maximum(*self.bars.T))}
        bar = np.array([edge_of[int(x)] for x in k[pair]], dtype=int)
        assert len(hinges) == F * 3 // 2 - self.n, "every interior edge has two faces"
        return hinges, bar

    @property
    def hinges(self):
        return self._hinge_data[0]

    @property
    def hinge_bar(self):
        """The bar (index into :attr:`bars`) along each hinge's axis."""
        return self._hinge_data[1]

    @cached_property
    def hinge_length(self):
        return self.rest_length[self.hinge_bar]

    @cached_property
    def rest_angle(self):
        """``theta0`` of every hinge (radians, ``pi`` flat)."""
        if self.rest == "flat":
            return np.full(len(self.hinges), np.pi)
        from .hinges import dihedral_angles

        return dihedral_angles(self.positions(1), self.hinges)

    # ------------------------------------------------------------------ states and energy
    def positions(self, states=1):
        """Node positions ``(N, 3)`` of the tessellation's designed state (1, 2 or one per layer)."""
        return self.tessellation.vertices(states).reshape(-1, 3)

    def energy(self, X, *, hessian=True, reference=None):
        """``U / (EA c_1)`` at node positions ``X`` ``(N, 3)``, its gradient ``(N, 3)`` and sparse Hessian ``(3N, 3N)``.

        ``reference``: hinge angles ``(H,)`` to follow through a flat fold (the
        branch of each angle closest to it; default the rest angles).
        """
        energy, grad, hess = bar_energy(X, self.bars, self.rest_length, self.weight, self.c_ref, hessian=hessian,
                                        pattern=self._patterns[0] if hessian else None)
        if self.hinge_stiffness > 0:
            from .hinges import hinge_energy

            stiffness = self.hinge_stiffness * self.hinge_length / self.c_ref
            he, hg, hh = hinge_energy(X, self.hinges, self.rest_angle, stiffness,
                                      reference=self.rest_angle if reference is None else reference,
                                      pattern=self._patterns[1] if hessian else None)
            energy, grad = energy + he, grad + hg
            hess = hess + hh if hessian else None
        return energy, grad, hess

    @cached_property
    def _patterns(self):
        """The Hessian's sparsity patterns of the bars and of the hinges (assembled at every Newton step)."""
        return pair_pattern(self.bars, 3 * self.nodes), pair_pattern(self.hinges, 3 * self.nodes, per=4)

    def compatibility(self, X):
        """The bars' compatibility matrix at ``X`` (:func:`~cko.simulation.bars.compatibility_matrix`)."""
        return compatibility_matrix(X, self.bars)


@dataclass(frozen=True, eq=False)
class Coordinates:
    """The coordinates ``q`` of a :class:`NodalModel` under a ring condition, and the map ``q -> X``.

    Parameters
    ----------
    model : NodalModel
    rings : {"rigid", "free"}
    height : bool
        Whether the top ring's height is a coordinate (``True``: load-free top;
        ``False``: the height is prescribed, as in a displacement-controlled test).

    Notes
    -----
    ``q`` holds, in order, the coordinates of the free nodes (``"free"``:
    rings ``1 .. m-1``, 3 per node) and then ``(z, phi)`` of each plate ring
    (``"rigid"``: rings ``1 .. m``; ``"free"``: ring ``m``), ``z`` omitted
    for the top ring when ``height`` is False.  A plate ring ``i`` has nodes
    ``(R_i cos(2 pi j / n + phi), R_i sin(2 pi j / n + phi), z)``.
    """

    model: NodalModel
    rings: str = "free"
    height: bool = True

    def __post_init__(self):
        if self.rings not in RING_MODES:
            raise InvalidParameterError(f"simulation option 'rings' must be one of {', '.join(RING_MODES)}, "
                                        f"got {self.rings!r}")

    @property
    def plates(self):
        """Rings that move as rigid plates."""
        m = self.model.m
        return list(range(1, m + 1)) if self.rings == "rigid" else [m]

    @property
    def free_rings(self):
        m = self.model.m
        return [] if self.rings == "rigid" else list(range(1, m))

    @cached_property
    def _layout(self):
        """``(free node ids, [(ring, z index or None, phi index)], size)``."""
        n = self.model.n
        free = np.concatenate([np.arange(i * n, (i + 1) * n) for i in self.free_rings]) if self.free_rings \
            else np.zeros(0, int)
        k = 3 * len(free)
        plates = []
        for i in self.plates:
            has_z = self.height or i != self.model.m
            plates.append((i, k if has_z else None, k + 1 if has_z else k))
            k += 2 if has_z else 1
        return free, plates, k

    @property
    def size(self):
        return self._layout[2]

    @cached_property
    def scale(self):
        """``(size,)``: each coordinate's length scale, the ring's radius for a twist, 1 for a length.

        Dividing a gradient by it gives forces (a twist's torque as the tangential force at its ring),
        scaling a Hessian by it on both sides gives every eigenvalue per length squared.
        """
        s = np.ones(self.size)
        R = self.model.tessellation.radii
        for ring, _, ip in self._layout[1]:
            s[ip] = R[ring]
        return s

    def from_positions(self, X):
        """The coordinates ``q`` of node positions ``X`` (plates read from their first node)."""
        free, plates, size = self._layout
        q = np.empty(size)
        q[:3 * len(free)] = X[free].ravel()
        n = self.model.n
        for i, iz, ip in plates:
            x = X[i * n]
            if iz is not None:
                q[iz] = x[2]
            q[ip] = np.arctan2(x[1], x[0])
        return q

    def positions(self, q, base):
        """Node positions for coordinates ``q``; the nodes ``q`` does not move (and a prescribed top
        height) are those of ``base`` ``(N, 3)``."""
        free, plates, _ = self._layout
        X = np.array(base, float, copy=True)
        X[free] = q[:3 * len(free)].reshape(-1, 3)
        n = self.model.n
        R = self.model.tessellation.radii
        ang = 2.0 * np.pi * np.arange(n) / n
        for i, iz, ip in plates:
            z = q[iz] if iz is not None else base[i * n, 2]
            X[i * n:(i + 1) * n] = np.stack([R[i] * np.cos(ang + q[ip]), R[i] * np.sin(ang + q[ip]),
                                             np.full(n, z)], axis=1)
        return X

    def jacobian(self, q):
        """``dX / dq`` as a sparse ``(3N, size)`` matrix."""
        free, plates, size = self._layout
        rows = [3 * free[:, None] + np.arange(3)]
        cols = [np.arange(3 * len(free)).reshape(-1, 3)]
        vals = [np.ones((len(free), 3))]
        n = self.model.n
        R = self.model.tessellation.radii
        ang = 2.0 * np.pi * np.arange(n) / n
        for i, iz, ip in plates:
            node = i * n + np.arange(n)
            a = ang + q[ip]
            rows.append(np.stack([3 * node, 3 * node + 1], axis=1))
            cols.append(np.full((n, 2), ip))
            vals.append(np.stack([-R[i] * np.sin(a), R[i] * np.cos(a)], axis=1))
            if iz is not None:
                rows.append((3 * node + 2)[:, None])
                cols.append(np.full((n, 1), iz))
                vals.append(np.ones((n, 1)))
        cat = lambda parts: np.concatenate([p.ravel() for p in parts])                 # noqa: E731
        return sp.csr_matrix((cat(vals), (cat(rows), cat(cols))), shape=(3 * self.model.nodes, size))

    def _plate_curvature(self, q, grad):
        """``sum_X g_X . d2X/dq2``: only ``phi phi`` of each plate, ``-sum_j g_j . (x_j, y_j, 0)``."""
        _, plates, size = self._layout
        n = self.model.n
        R = self.model.tessellation.radii
        ang = 2.0 * np.pi * np.arange(n) / n
        diag = np.zeros(size)
        for i, _, ip in plates:
            a = ang + q[ip]
            g = grad[i * n:(i + 1) * n]
            diag[ip] = -np.sum(g[:, 0] * R[i] * np.cos(a) + g[:, 1] * R[i] * np.sin(a))
        return sp.diags(diag)

    def energy(self, q, base, *, hessian=True, reference=None):
        """``U / (EA c_1)`` at coordinates ``q``, its gradient ``(size,)`` and Hessian (sparse ``(size, size)``)."""
        X = self.positions(q, base)
        e, g, H = self.model.energy(X, hessian=hessian, reference=reference)
        J = self.jacobian(q)
        gq = J.T @ g.ravel()
        if not hessian:
            return e, gq, None
        Hq = (J.T @ H @ J + self._plate_curvature(q, g)).tocsr()
        return e, gq, Hq

    def displacement_modes(self, vectors, q):
        """Node displacements ``(k, m + 1, n, 3)`` of coordinate directions ``vectors`` ``(size, k)``, in
        cylindrical components ``(radial, tangential, axial)`` at each node's position."""
        J = self.jacobian(q)
        U = (J @ vectors).T.reshape(-1, self.model.m + 1, self.model.n, 3)
        X = self.positions(q, self.model.positions(1)).reshape(self.model.m + 1, self.model.n, 3)
        theta = np.arctan2(X[..., 1], X[..., 0])
        c, s = np.cos(theta), np.sin(theta)
        return np.stack([c * U[..., 0] + s * U[..., 1], -s * U[..., 0] + c * U[..., 1], U[..., 2]], axis=-1)
