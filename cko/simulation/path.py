"""Quasi-static compression of the nodal model: pseudo-arclength continuation of the equilibrium path.

The bottom ring is fixed and the top ring a rigid plate; its height ``H`` is
lowered from the deployed state.  Layers in series snap back: while one layer
collapses the others extend, so ``H`` is not monotone along the equilibrium
path and displacement control alone stops at the limit points.  The path is
followed in the coordinates ``y = (q, z_top)`` of
:class:`~cko.simulation.nodal.Coordinates` (height free), as the curve
``g(y) = 0`` of every gradient component but the top height's, by
pseudo-arclength continuation: a predictor along the unit tangent ``t``
(twists scaled by their ring's radius), then Newton corrections of the
bordered system

``[ H_(free, :) ; t^T ] dy = -[ g_free ; t^T (y - y_prev) - ds ]``,

the new tangent from the same matrix (its orientation kept).  Every accepted
point's residual force is checked (:data:`cko.tolerances.SIMULATION_FORCE_RTOL`)
and recorded: no point that is not an equilibrium is reported.  The axial
force is ``F / EA = c_1 dU/dz_top`` (negative in compression), as in
:func:`cko.design.compression.compression_path`.

A layer that reaches zero height (folded flat) is held flat from then on:
contact, as equality constraints with Lagrange multipliers (the contact
force enters the top's reaction).  The path stops at the all-folded height,
or after ``max_steps``.  Hinge springs (``K > 0``) are measured on the rest
angles' branch; the path is meant for ``K = 0`` and small ``K``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .. import tolerances as tol
from ..errors import CkoError
from .nodal import Coordinates, NodalModel

__all__ = ["EquilibriumPath", "compression", "PathError", "ZeroForceState", "zero_force_states", "barriers"]


class PathError(CkoError, RuntimeError):
    """The continuation could not go on (Newton failed at the smallest step)."""


@dataclass(frozen=True)
class EquilibriumPath:
    """The equilibrium path of :func:`compression`.

    Attributes
    ----------
    height, force, energy : (k,) ndarray
        Top height above the bottom ring, ``F / EA`` (negative: compression), ``U / (EA c_1)``.
    layer_heights, layer_twists : (k, m) ndarray
        Mean height and twist of each layer (rings' mean height and node-0 twist differences).
    residual : (k,) ndarray
        Largest residual force component of each point (``F / EA`` per length).
    stop : str
        Why the path ended.
    coordinates : list of (size,) ndarray
        Each point's coordinates ``y`` (:class:`~cko.simulation.nodal.Coordinates`, height free).
    contact : list of tuple
        The layers held flat at each point.
    rings : str
    """

    height: np.ndarray
    force: np.ndarray
    energy: np.ndarray
    layer_heights: np.ndarray
    layer_twists: np.ndarray
    residual: np.ndarray
    stop: str
    coordinates: list
    contact: list
    rings: str


def _layers(model, X):
    t = model.tessellation
    V = X.reshape(t.m + 1, t.n, 3)
    z = V[:, :, 2].mean(axis=1)
    twist = np.unwrap(np.arctan2(V[:, 0, 1], V[:, 0, 0]))
    return np.diff(z), np.diff(twist)


def compression(model: NodalModel, *, rings="free", ds=None, max_steps=5000, max_newton=8):
    """Follow the equilibrium path of ``model`` from all layers deployed to all folded.

    A layer whose height reaches zero (folded flat) is held flat from then on
    (contact: every node of its upper ring at the height of the node below it;
    with rigid rings, the two rings' heights equal), the contact force carried
    by Lagrange multipliers.

    Parameters
    ----------
    model : NodalModel
    rings : {"rigid", "free"}
    ds : float or None
        Initial arc-length step (default ``c_1 / 200``); it adapts between ``ds / 1e4`` and ``4 ds``.
    max_steps : int
    max_newton : int
        Newton corrections per step before the step is halved.

    Returns
    -------
    EquilibriumPath

    Raises
    ------
    PathError
        Newton failed at the smallest step.
    """
    t = model.tessellation
    c1 = model.c_ref
    state = _State(model, Coordinates(model, rings, height=True), model.positions(1))
    ds0 = c1 / 200.0 if ds is None else float(ds)
    ds, ds_min, ds_max = ds0, ds0 * 1e-4, 4.0 * ds0
    end = float(np.sum(t.h2))
    tangent = state.first_tangent()
    rows = [state.row()]
    stop = f"{max_steps} steps"
    for _ in range(max_steps):
        while not state.step(tangent, ds, max_newton):
            ds /= 2.0
            if ds < ds_min:
                raise PathError(f"the continuation stopped at height {rows[-1][0]:.6g}: Newton failed at the "
                                f"smallest step {ds_min:.3g}")
        through = [int(i) for i in np.flatnonzero(state.layer_heights() < 0.0) if i not in state.contact]
        if through and len(state.contact) + len(through) + int(np.sum(t.h2 > 0)) >= t.m:
            state.undo()                                      # the last layer reached flat: the path is complete
            stop = "all layers folded"
            break
        if through:                                           # a layer reached flat: hold it there, solve again
            state.add_contact(through)
            if not state.step(tangent, ds, 4 * max_newton, restart=True):
                raise PathError(f"the continuation could not hold layer(s) {through} flat at height "
                                f"{rows[-1][0]:.6g}")
        tangent = state.tangent(tangent)
        rows.append(state.row())
        ds = min(ds * 1.3, ds_max)
        folded = len(state.contact) + int(np.sum(t.h2 > 0)) >= t.m
        if folded and rows[-1][0] <= end + tol.SIMULATION_FORCE_RTOL * c1:
            stop = "all layers folded"
            break
        if rows[-1][0] < end - 0.5 * ds0:
            stop = "below the all-folded height"
            break
    cols = list(zip(*rows))
    return EquilibriumPath(np.array(cols[0]), np.array(cols[1]), np.array(cols[2]), np.array(cols[4]),
                           np.array(cols[5]), np.array(cols[3]), stop, list(cols[6]), list(cols[7]), rings)


class _State:
    """The continuation's current point ``y``, its contact constraints ``C y = d`` with multipliers, and the
    bordered systems of the corrector and the tangent."""

    def __init__(self, model, coords, base):
        self.model, self.coords, self.base = model, coords, base
        self.y = coords.from_positions(base)
        self.y_prev = self.y.copy()
        _, self.iz, _ = coords._layout[1][-1]
        self.free = np.setdiff1d(np.arange(coords.size), [self.iz])
        self.D = coords.scale
        self.contact = []
        self.C = np.zeros((0, coords.size))
        self.d = np.zeros(0)
        self.lam = np.zeros(0)

    def _z(self, ring, j):
        """``(index of z in y, 0)`` of node ``j`` of ``ring``, or ``(None, z)`` on the fixed bottom ring."""
        if ring == 0:
            return None, float(self.base[j, 2])
        for r, iz, _ in self.coords._layout[1]:
            if r == ring:
                return iz, 0.0
        k = int(np.flatnonzero(self.coords._layout[0] == ring * self.model.n + j)[0])
        return 3 * k + 2, 0.0

    def undo(self):
        """Back to the previous accepted point (its multipliers are those of the current contacts)."""
        self.y = self.y_prev

    def add_contact(self, layers):
        """Hold ``layers`` flat: each node of the upper ring at its lower neighbour's height."""
        rows, d = [self.C], [self.d]
        for i in layers:
            self.contact.append(int(i))
            for j in ([0] if self.coords.rings == "rigid" else range(self.model.n)):
                row = np.zeros(self.coords.size)
                up, _ = self._z(i + 1, j)
                down, const = self._z(i, j)
                row[up] = 1.0
                if down is not None:
                    row[down] -= 1.0
                rows.append(row[None, :])
                d.append([const])
        self.C, self.d = np.vstack(rows), np.concatenate(d)
        self.lam = np.zeros(len(self.d))

    def evaluate(self, y):
        e, g, H = self.coords.energy(y, self.base)
        return e, g, H.toarray()

    def _jacobian(self, H, w):
        nc, free = len(self.d), self.free
        return np.vstack([np.hstack([H[free, :], self.C.T[free, :]]),
                          np.hstack([self.C, np.zeros((nc, nc))]),
                          np.append(w, np.zeros(nc))[None, :]])

    def first_tangent(self):
        _, _, H = self.evaluate(self.y)
        tangent = np.zeros(self.coords.size)
        tangent[self.iz] = -1.0                               # compress: the top goes down
        tangent[self.free] = scipy.linalg.solve(H[np.ix_(self.free, self.free)], H[self.free, self.iz])
        return tangent / np.linalg.norm(self.D * tangent)

    def step(self, tangent, ds, max_newton, restart=False):
        """Newton from the predictor ``y + ds t`` (``restart``: from the current point, same arc length from
        the previous one) on the bordered system; True and the point moved on success."""
        y0 = self.y_prev if restart else self.y
        y = self.y.copy() if restart else self.y + ds * tangent
        lam = self.lam.copy()
        w = self.D * self.D * tangent
        limit = tol.SIMULATION_FORCE_RTOL / self.model.c_ref
        size = self.coords.size
        for _ in range(max_newton + 1):
            _, g, H = self.evaluate(y)
            force = g + self.C.T @ lam
            r = np.concatenate([force[self.free], self.C @ y - self.d, [w @ (y - y0) - ds]])
            if np.max(np.abs(force[self.free] / self.D[self.free]), initial=0.0) <= limit \
                    and np.max(np.abs(r[len(self.free):]), initial=0.0) <= tol.SIMULATION_CONSTRAINT_RTOL * max(ds, self.model.c_ref):
                if not restart:
                    self.y_prev = self.y
                self.y, self.lam = y, lam
                return True
            try:
                delta = np.linalg.solve(self._jacobian(H, w), r)
            except np.linalg.LinAlgError:
                return False
            y, lam = y - delta[:size], lam - delta[size:]
            if not np.all(np.isfinite(y)):
                return False
        return False

    def tangent(self, previous):
        """The unit tangent at the current point, oriented along ``previous``."""
        _, _, H = self.evaluate(self.y)
        rhs = np.zeros(len(self.free) + len(self.d) + 1)
        rhs[-1] = 1.0
        sol = np.linalg.solve(self._jacobian(H, self.D * self.D * previous), rhs)[:self.coords.size]
        return sol / np.linalg.norm(self.D * sol)

    def load_free(self, y, max_newton):
        """Newton on the load-free equilibrium with the current contacts; ``(y, residual force)``."""
        lam = np.zeros(len(self.d))
        size, nc = self.coords.size, len(self.d)
        limit = tol.SIMULATION_FORCE_RTOL / self.model.c_ref
        residual = np.inf
        for _ in range(max_newton):
            _, g, H = self.evaluate(y)
            force = g + self.C.T @ lam
            residual = float(np.max(np.abs(force / self.D)))
            r = np.concatenate([force, self.C @ y - self.d])
            if residual <= 1e-3 * limit and np.max(np.abs(r[size:]), initial=0.0) <= tol.SIMULATION_CONSTRAINT_RTOL * self.model.c_ref:
                break
            J = np.vstack([np.hstack([H, self.C.T]), np.hstack([self.C, np.zeros((nc, nc))])])
            delta = np.linalg.lstsq(J, r, rcond=None)[0]
            y, lam = y - delta[:size], lam - delta[size:]
        return y, residual

    def layer_heights(self):
        return _layers(self.model, self.coords.positions(self.y, self.base))[0]

    def row(self):
        """``(height, F/EA, energy, residual, layer heights, layer twists)`` of the current point."""
        e, g, _ = self.coords.energy(self.y, self.base, hessian=False)
        X = self.coords.positions(self.y, self.base)
        h, twist = _layers(self.model, X)
        force = g + self.C.T @ self.lam
        residual = float(np.max(np.abs(force[self.free] / self.D[self.free]), initial=0.0))
        return (float(X[-1, 2] - X[0, 2]), float(self.model.c_ref * force[self.iz]), float(e), residual, h, twist,
                self.y.copy(), tuple(self.contact))


@dataclass(frozen=True)
class ZeroForceState:
    """A load-free equilibrium on the path, refined by Newton: ``kind`` ``"stable"`` (the force turns from
    tension to compression: a state the tessellation rests in) or ``"saddle"`` (from compression to
    tension: the top of a layer's snap), its ``height``, ``energy`` (``U/(EA c_1)``), ``layer_heights``,
    the layers in ``contact`` (held flat), the path ``index`` it follows and its ``residual`` force."""

    kind: str
    height: float
    energy: float
    layer_heights: np.ndarray
    contact: tuple
    index: int
    residual: float


def zero_force_states(model: NodalModel, path: EquilibriumPath, *, max_newton=30):
    """Every point of ``path`` where the force changes sign, solved exactly at zero force.

    Newton on the load-free equilibrium (every gradient component, the top
    height's included, plus the contacts of the bracketing point) from the
    linear interpolation between the two path points.

    Returns
    -------
    list of ZeroForceState
        In path order; the start (all deployed, zero force) is not included.
    """
    F = path.force
    coords = Coordinates(model, path.rings, height=True)
    base = model.positions(1)
    out = []
    for i in np.flatnonzero(np.sign(F[1:]) * np.sign(F[:-1]) < 0):
        if i == 0:
            continue
        f = F[i] / (F[i] - F[i + 1])
        y = (1 - f) * path.coordinates[i] + f * path.coordinates[i + 1]
        state = _State(model, coords, base)
        if path.contact[i + 1]:
            state.add_contact(path.contact[i + 1])
        y, residual = state.load_free(y, max_newton)
        X = coords.positions(y, base)
        h = _layers(model, X)[0]
        e = coords.energy(y, base, hessian=False)[0]
        kind = "stable" if F[i] > 0 else "saddle"
        out.append(ZeroForceState(kind, float(X[-1, 2] - X[0, 2]), float(e), h, path.contact[i + 1], int(i),
                                  residual))
    return out


def barriers(states):
    """The full model's mountain-pass barriers: each saddle's energy minus that of the stable state before it.

    ``states`` from :func:`zero_force_states`; the tessellation starts at energy 0 (all deployed).
    Returns one barrier per saddle, in collapse order.
    """
    before, out = 0.0, []
    for s in states:
        if s.kind == "saddle":
            out.append(s.energy - before)
        else:
            before = s.energy
    return out
