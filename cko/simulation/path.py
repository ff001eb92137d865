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

the new tangent from the same matrix (its orientation kept).  The matrix is
sparse (LU with its own unknown on each diagonal, threshold pivoting); the
tangent's factorisation serves chord iterations of the next step, and full
Newton takes over when they stall.  The step is limited by the deformation
it makes (:data:`STEP_FRACTION`), not by the rings' common motion.  Every
accepted point's residual force is checked
(:data:`cko.tolerances.SIMULATION_FORCE_RTOL`) and recorded: no point that
is not an equilibrium is reported.  The axial force is
``F / EA = c_1 dU/dz_top`` (negative in compression), as in
:func:`cko.design.compression.compression_path`.

A layer that reaches zero height (folded flat) is landed on flat (regula
falsi on the step) and held flat from then on (the branch with the new
contact is followed the way the test goes, the top moving down): contact, as equality
constraints with Lagrange multipliers (the contact force enters the top's
reaction).  A change of sign of the bordered matrix's determinant between two
points is a branch point (equal force peaks, e.g. mirror layers): the path
leaves it for the bifurcating branch of lowest energy (:func:`_switch_branch`)
and says so.  A change of sign of ``dH/ds`` is a limit point of the height
(the path snaps back): it is located (:func:`_limit_point`) for the energy
peaks along the path.  The path stops at the all-folded height, or after
``max_steps``.  Hinge springs (``K > 0``) are measured on the rest angles'
branch; the path is meant for ``K = 0`` and small ``K``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg

from .. import tolerances as tol
from ..errors import CkoError
from .nodal import Coordinates, NodalModel

__all__ = ["EquilibriumPath", "compression", "PathError", "ZeroForceState", "zero_force_states", "barriers",
           "collapse_groups", "layer_barriers"]


#: The largest relative motion of a bar's two ends in one step, in units of ``c_1``: 80 steps or so for a
#: layer folding from ``h1 = 0.6 c_1`` to flat, enough to draw the path and to bracket every sign change of
#: its force (the load-free states are then solved exactly).
STEP_FRACTION = 1.0 / 100.0

#: Secant iterations that land a folding layer on flat before it is held there.
LANDING_TRIES = 8

#: The sparse LU takes a diagonal pivot if it is at least this fraction of its column's largest entry: far
#: less fill than partial pivoting (threshold 1) on the bordered matrices, and still stable (the residual of
#: every accepted point is checked against SIMULATION_FORCE_RTOL anyway).
PIVOT_THRESHOLD = 0.1

#: Inverse iterations for the bifurcating direction at a branch point.
NULL_ITERATIONS = 4

#: Chord iterations are skipped after this many failures in a row, and tried again every CHORD_RETRY steps.
CHORD_PATIENCE, CHORD_RETRY = 2, 16

#: The step grows by this factor after each accepted point, up to the limit of :data:`STEP_FRACTION`.
STEP_GROWTH = 1.5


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
    bifurcations : list of dict
        The branch points passed and the branch followed (:func:`_switch_branch`).
    limit_points : list of dict
        The limit points of the top height (:func:`_limit_point`): ``{"index", "height", "energy",
        "force", "tangent_z"}``, ``index`` the path point after it.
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
    bifurcations: list = ()
    limit_points: list = ()


def _layers(model, X):
    t = model.tessellation
    V = X.reshape(t.m + 1, t.n, 3)
    z = V[:, :, 2].mean(axis=1)
    twist = np.unwrap(np.arctan2(V[:, 0, 1], V[:, 0, 0]))
    return np.diff(z), np.diff(twist)


def compression(model: NodalModel, *, rings="free", ds=None, max_steps=5000, max_newton=8, branches=True,
                limits=True):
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
        Initial arc-length step (default ``c_1 / 200`` or less, see below).  The step is halved when
        Newton fails (down to ``ds / 1e4``), grows by :data:`STEP_GROWTH` after a success, and never
        exceeds the arc length over which the tangent moves the ends of any bar apart by
        :data:`STEP_FRACTION` ``c_1``: the path resolves each layer's folding, not the rings' common rise.
    max_steps : int
    max_newton : int
        Newton corrections per step before the step is halved.
    branches : bool
        At a branch point (the sign of the bordered matrix's determinant changes between two points with
        the same contacts: a simple bifurcation, not a limit point), leave for the bifurcating branch of
        lowest energy (:func:`_switch_branch`); False stays on the branch the path is on (e.g. mirror layers
        collapsing together on the symmetric branch).
    limits : bool
        Locate every limit point of the top height (where the path snaps back: ``dH/ds`` changes sign) by a
        secant on the step (:func:`_limit_point`), for the energy peaks along the path.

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
    tangent = state.first_tangent()
    ds0 = min(c1 / 200.0, state.step_limit(tangent)) if ds is None else float(ds)
    ds, ds_min = ds0, ds0 * 1e-4
    end = float(np.sum(t.h2))
    never_flat = int(np.sum(t.h2 > 0))                        # layers whose folded state is not flat
    rows = [state.row()]
    stop = f"{max_steps} steps"
    sign, contact, bifurcations, limit_points = 0, (), [], []
    for _ in range(max_steps):
        snapshot = state.snapshot()
        while not state.step(tangent, ds, max_newton):
            ds /= 2.0
            if ds < ds_min:
                raise PathError(f"the continuation stopped at height {rows[-1][0]:.6g}: Newton failed at the "
                                f"smallest step {ds_min:.3g}")
        through = [int(i) for i in np.flatnonzero(state.layer_heights() < 0.0) if i not in state.contact]
        if through and len(state.contact) + len(through) + never_flat >= t.m:
            state.undo()                                      # the last layer reached flat: the path is complete
            stop = "all layers folded"
            break
        if through:                                           # a layer reached flat: land on it, hold it there
            ds = _land(state, snapshot, tangent, ds, through, max_newton)
            state.add_contact(through)
            if not state.step(tangent, ds, 4 * max_newton, restart=True):
                raise PathError(f"the continuation could not hold layer(s) {through} flat at height "
                                f"{rows[-1][0]:.6g}")
        before = tangent
        tangent = state.tangent(tangent)
        if through and tangent[state.iz] > 0.0:           # contact starts a new branch through this point:
            tangent = state.tangent(-tangent)                 # follow it the way the test goes, top down
        if limits and not through and tangent[state.iz] * before[state.iz] < 0.0 and contact == tuple(state.contact):
            limit_points.append(dict(_limit_point(state, snapshot, before, ds, max_newton), index=len(rows)))
        rows.append(state.row())
        if branches and sign and state.det_sign != sign and contact == tuple(state.contact) and not through:
            switched = _switch_branch(state, tangent, ds, max_newton)    # a branch point since the last point
            if switched is not None:
                tangent, record = switched
                bifurcations.append(record)
                rows.append(state.row())
        sign, contact = state.det_sign, tuple(state.contact)
        ds = min(ds * STEP_GROWTH, state.step_limit(tangent))
        folded = len(state.contact) + never_flat >= t.m
        if folded and rows[-1][0] <= end + tol.SIMULATION_FORCE_RTOL * c1:
            stop = "all layers folded"
            break
        if rows[-1][0] < end - 0.5 * ds0:
            stop = "below the all-folded height"
            break
    cols = list(zip(*rows))
    return EquilibriumPath(np.array(cols[0]), np.array(cols[1]), np.array(cols[2]), np.array(cols[4]),
                           np.array(cols[5]), np.array(cols[3]), stop, list(cols[6]), list(cols[7]), rings,
                           bifurcations, limit_points)


def _parting(dh):
    """The layers whose height changes ``dh`` are at least half the largest: those a branch point parts."""
    return [int(i) for i in np.flatnonzero(np.abs(dh) > 0.5 * np.max(np.abs(dh)))]


def _switch_branch(state, tangent, ds, max_newton):
    """Leave the current branch at the branch point just passed for the bifurcating branch of lowest energy.

    The bifurcating direction is the null vector of the bordered matrix at the current point (inverse
    iteration on its LU: near a simple branch point it is nearly singular), made orthogonal to the
    tangent.  One corrected step along each of its two senses (pseudo-arclength along that direction);
    the one of lower energy is followed; two of equal energy (:data:`cko.tolerances.SIMULATION_MIRROR_RTOL`,
    mirror images, e.g. identical layers) are ordered by which layer folds first, the lowest index.

    Returns
    -------
    (tangent, record) or None
        The new branch's tangent and ``{"height", "layers", "first", "energies"}``: the top height at the
        branch point, the layers whose heights part there, the one that folds first on the branch
        followed, the energies of the two trial points.  None (the path stays on its branch) if neither
        sense converged to a point with every free layer above flat, or if the direction moves one layer
        alone (no symmetry between layers is broken: not a branch point of this kind).
    """
    size, D = state.coords.size, state.D
    v = np.random.default_rng(0).standard_normal(state._lu.shape[0])
    for _ in range(NULL_ITERATIONS):
        v = state._solve(state._lu, v)
        if v is None:
            return None
        v /= np.linalg.norm(v)
    phi = v[:size] - ((D * v[:size]) @ (D * tangent)) * tangent
    phi /= np.linalg.norm(D * phi)
    start = state.snapshot()
    trials = []
    for sense in (1.0, -1.0):
        state.restore(start)
        if state._newton(sense * phi, ds, 2 * max_newton, None):
            h = state.layer_heights()
            if np.any(np.delete(h, state.contact) < 0.0):   # through flat: not a branch of this contact set
                continue
            energy = state.evaluate(state.y, hessian=False)[0]
            trials.append((energy, sense, state.snapshot(), h - start[3]))
    state.restore(start)
    if not trials:
        return None
    if len(_parting(trials[0][3])) < 2:
        return None                                           # one layer alone: no symmetry broken here
    energies = [e for e, *_ in trials]
    if len(trials) == 2 and abs(energies[0] - energies[1]) <= tol.SIMULATION_MIRROR_RTOL * max(map(abs, energies)):
        def first_down(trial):                                # the lowest layer that parts, going down first
            parting = _parting(trial[3])
            return (0 if trial[3][parting[0]] < 0 else 1) if parting else 0
        chosen = min(trials, key=first_down)
    else:
        chosen = min(trials, key=lambda trial: trial[0])
    state.restore(chosen[2])
    dh = chosen[3]
    parting = _parting(dh)
    X = state.coords.positions(start[0], state.base)
    record = {"height": float(X[-1, 2] - X[0, 2]), "layers": parting,
              "first": int(parting[int(np.argmin(dh[parting]))]) if parting else None, "energies": energies}
    tangent = state.tangent(chosen[1] * phi)
    if tangent[state.iz] > 0.0:                               # along the new branch the way the test goes, top down
        tangent = -tangent
    return state.tangent(tangent), record                    # the determinant's sign along the new tangent


def _regula_falsi(state, snapshot, tangent, hi, f_lo, f_hi, value, limit, max_newton):
    """A zero of ``value()`` (a number of the point ``state`` is at) along the step from ``snapshot``.

    Regula falsi on the step's arc length, ``0`` at ``snapshot`` (value ``f_lo``) and ``hi`` at the current
    point (value ``f_hi``), each trial a corrected step from ``snapshot``; :data:`LANDING_TRIES` at most,
    fewer once ``|value| <= limit``.  The state is left at the point of smallest ``|value|`` found; returns
    ``(its arc length, its |value|)``.
    """
    lo = 0.0
    best = (abs(f_hi), hi, state.snapshot())
    for _ in range(LANDING_TRIES):
        if best[0] <= limit or np.sign(f_lo) == np.sign(f_hi):
            break
        trial = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        state.restore(snapshot)
        if not state.step(tangent, trial, max_newton):
            break
        f = value()
        if abs(f) < best[0]:
            best = (abs(f), trial, state.snapshot())
        if np.sign(f) == np.sign(f_hi):
            hi, f_hi = trial, f
        else:
            lo, f_lo = trial, f
    state.restore(best[2])
    return best[1], best[0]


def _limit_point(state, snapshot, tangent, ds, max_newton):
    """The limit point of the top height between ``snapshot`` and the current point (``dH/ds = 0``, by
    :func:`_regula_falsi`); the state is left at the current point.  The energy is stationary along the
    path there, so it is accurate to second order in the location.  Returns ``{"height", "energy",
    "force", "tangent_z"}`` (``tangent_z``: how close to zero the secant brought ``dH/ds``)."""
    iz = state.iz
    end = state.snapshot()

    def tangent_z():                                          # the top's component of the unit tangent
        return float(state.tangent(tangent)[iz])

    _, residual = _regula_falsi(state, snapshot, tangent, ds, tangent[iz], tangent_z(), tangent_z,
                                tol.SIMULATION_ARCLENGTH_RTOL, max_newton)
    e, g, _ = state.evaluate(state.y, hessian=False)
    X = state.coords.positions(state.y, state.base)
    point = {"height": float(X[-1, 2] - X[0, 2]), "energy": float(e),
             "force": float(state.model.c_ref * (g + state.C.T @ state.lam)[iz]), "tangent_z": float(residual)}
    state.restore(end)
    return point


def _land(state, snapshot, tangent, ds, layers, max_newton):
    """Redo the step from ``snapshot`` with the arc length at which ``layers`` reach flat (:func:`_regula_falsi`
    on their lowest height), so that holding them flat then moves the point by little.  Returns the arc
    length of the point ``state`` is left at."""
    def lowest():
        return float(np.min(state.layer_heights()[layers]))

    at, _ = _regula_falsi(state, snapshot, tangent, ds, float(np.min(snapshot[3][layers])), lowest(), lowest,
                          tol.SIMULATION_LANDING_RTOL * state.model.c_ref, max_newton)
    return at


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
        self._last = None
        self._lu = None                                       # LU of the bordered matrix at the current point
        self._steps, self._chord_failures = 0, 0
        self.det_sign = 0

    def _z(self, ring, j):
        """``(index of z in y, 0)`` of node ``j`` of ``ring``, or ``(None, z)`` on the fixed bottom ring."""
        if ring == 0:
            return None, float(self.base[j, 2])
        for r, iz, _ in self.coords._layout[1]:
            if r == ring:
                return iz, 0.0
        k = int(np.flatnonzero(self.coords._layout[0] == ring * self.model.n + j)[0])
        return 3 * k + 2, 0.0

    def snapshot(self):
        """What :meth:`restore` needs to come back to this point (and its layer heights, index 3)."""
        return (self.y, self.y_prev, self.lam, self.layer_heights(), self._lu, self.det_sign)

    def restore(self, snapshot):
        self.y, self.y_prev, self.lam, _, self._lu, self.det_sign = snapshot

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
        self._lu = None

    def evaluate(self, y, hessian=True):
        """``(energy, gradient, sparse Hessian or None)`` at ``y``; the last evaluation is kept (the converged
        point's serves the tangent and the row)."""
        if self._last is not None and self._last[0] is y and (self._last[1][2] is not None or not hessian):
            return self._last[1]
        out = self.coords.energy(y, self.base, hessian=hessian)
        self._last = (y, out)
        return out

    def _bordered(self, H, w):
        """The bordered matrix ``[H_(free, :) C_free^T ; C 0 ; w^T 0]`` (sparse CSC) with its unknowns
        ``(y, lambda)`` ordered ``(y_free, lambda, z_top)``: each equation's own unknown on the diagonal,
        which the LU prefers as pivot (little fill)."""
        size, iz, nc = self.coords.size, self.iz, len(self.d)
        col = self._columns()
        Hc = H.tocoo()
        keep = Hc.row != iz
        ci, cj = np.nonzero(self.C)
        cv = self.C[ci, cj]
        up = cj != iz                                         # C^T's rows of the free coordinates
        rows = [Hc.row[keep] - (Hc.row[keep] > iz), cj[up] - (cj[up] > iz), size - 1 + ci, np.full(size, size - 1 + nc)]
        cols = [col[Hc.col[keep]], col[size + ci[up]], col[cj], col[np.arange(size)]]
        vals = [Hc.data[keep], cv[up], cv, w]
        n = size + nc
        return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))

    def _columns(self):
        """The column of each unknown ``(y, lambda)`` in :meth:`_bordered`."""
        size, iz, nc = self.coords.size, self.iz, len(self.d)
        j = np.arange(size)
        return np.concatenate([np.where(j == iz, size - 1 + nc, j - (j > iz)), size - 1 + np.arange(nc)])

    @staticmethod
    def _factor(A):
        """The sparse LU of ``A``, or None where ``A`` is singular."""
        try:
            return scipy.sparse.linalg.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=PIVOT_THRESHOLD)
        except RuntimeError:                                  # "Factor is exactly singular"
            return None

    def _solve(self, lu, r):
        """The unknowns ``(y, lambda)`` of :meth:`_bordered`'s system ``A x = r``; None if not finite."""
        x = lu.solve(r)[self._columns()]
        return x if np.all(np.isfinite(x)) else None

    def first_tangent(self):
        _, _, H = self.evaluate(self.y)
        tangent = np.zeros(self.coords.size)
        tangent[self.iz] = -1.0                               # compress: the top goes down
        Hff = H[self.free, :][:, self.free].tocsc()
        tangent[self.free] = scipy.sparse.linalg.spsolve(Hff, H[self.free, :][:, [self.iz]].toarray().ravel())
        return tangent / np.linalg.norm(self.D * tangent)

    def step_limit(self, tangent):
        """The arc length over which the tangent deforms any bar by :data:`STEP_FRACTION` ``c_1``: the
        relative motion of its two ends, less the rotation of its first end's ring about the axis (a layer
        turning with the layers below it is not deforming)."""
        X = self.coords.positions(self.y, self.base)
        V = (self.coords.jacobian(self.y) @ tangent).reshape(-1, 3)
        r2 = np.maximum(X[:, 0] ** 2 + X[:, 1] ** 2, 1e-300)
        omega = ((X[:, 0] * V[:, 1] - X[:, 1] * V[:, 0]) / r2).reshape(self.model.m + 1, -1).mean(axis=1)
        p, q = self.model.bars.T
        d = X[q] - X[p]
        w = omega[p // self.model.n]
        rel = V[q] - V[p] - np.stack([-w * d[:, 1], w * d[:, 0], np.zeros_like(w)], axis=1)
        rate = np.max(np.linalg.norm(rel, axis=1))
        return STEP_FRACTION * self.model.c_ref / max(rate, 1e-300)

    def step(self, tangent, ds, max_newton, restart=False):
        """Newton from the predictor ``y + ds t`` (``restart``: from the current point, same arc length from
        the previous one) on the bordered system; True and the point moved on success.

        First chord iterations with the factorised matrix of the current point (from :meth:`tangent`: only
        gradients are evaluated), then, if they have not converged in ``2 max_newton`` or stop halving the
        residual, full Newton from the predictor again.  After :data:`CHORD_PATIENCE` failures in a row
        (stiff rings make the Hessian change too fast along the path) chords are tried only every
        :data:`CHORD_RETRY` steps.
        """
        self._steps += 1
        if self._lu is not None and not restart and (self._chord_failures < CHORD_PATIENCE
                                                      or self._steps % CHORD_RETRY == 0):
            if self._newton(tangent, ds, max_newton, self._lu):
                self._chord_failures = 0
                return True
            self._chord_failures += 1
        return self._newton(tangent, ds, max_newton, None, restart)

    def _newton(self, tangent, ds, max_newton, lu, restart=False):
        y0 = self.y_prev if restart else self.y
        y = self.y.copy() if restart else self.y + ds * tangent
        lam = self.lam.copy()
        w = self.D * self.D * tangent
        limit = tol.SIMULATION_FORCE_RTOL / self.model.c_ref
        size, chord = self.coords.size, lu is not None
        contact = tol.SIMULATION_CONSTRAINT_RTOL * self.model.c_ref
        previous = np.inf
        for _ in range((2 if chord else 1) * max_newton + 1):
            _, g, H = self.evaluate(y, hessian=not chord)
            force = g + self.C.T @ lam
            r = np.concatenate([force[self.free], self.C @ y - self.d, [w @ (y - y0) - ds]])
            size_r = np.max(np.abs(r))
            if chord and size_r > 0.5 * previous:
                return False                                  # chords converge linearly or not at all
            previous = size_r
            if np.max(np.abs(force[self.free] / self.D[self.free]), initial=0.0) <= limit \
                    and np.max(np.abs(r[len(self.free):-1]), initial=0.0) <= contact \
                    and abs(r[-1]) <= tol.SIMULATION_ARCLENGTH_RTOL * ds:
                if not restart:
                    self.y_prev = self.y
                self.y, self.lam = y, lam
                return True
            if not chord:
                lu = self._factor(self._bordered(H, w))
                if lu is None:
                    return False
            delta = self._solve(lu, r)
            if delta is None or (chord and np.linalg.norm(self.D * delta[:size]) > ds):
                return False                                  # a chord update longer than the step: diverging
            y, lam = y - delta[:size], lam - delta[size:]
        return False

    def tangent(self, previous):
        """The unit tangent at the current point, oriented along ``previous``; keeps the factorised bordered
        matrix for the next step's chord iterations and the sign of its determinant (a change of sign
        between two points is a branch point between them)."""
        _, _, H = self.evaluate(self.y)
        rhs = np.zeros(len(self.free) + len(self.d) + 1)
        rhs[-1] = 1.0
        lu = self._factor(self._bordered(H, self.D * self.D * previous))
        sol = None if lu is None else self._solve(lu, rhs)
        if sol is None:
            raise PathError("the path's tangent is undefined (singular bordered matrix): a branch point")
        self._lu, self.det_sign = lu, _det_sign(lu)
        sol = sol[:self.coords.size]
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
            J = np.vstack([np.hstack([H.toarray(), self.C.T]), np.hstack([self.C, np.zeros((nc, nc))])])
            delta = np.linalg.lstsq(J, r, rcond=None)[0]
            y, lam = y - delta[:size], lam - delta[size:]
        return y, residual

    def layer_heights(self):
        return _layers(self.model, self.coords.positions(self.y, self.base))[0]

    def row(self):
        """``(height, F/EA, energy, residual, layer heights, layer twists)`` of the current point."""
        e, g, _ = self.evaluate(self.y)
        X = self.coords.positions(self.y, self.base)
        h, twist = _layers(self.model, X)
        force = g + self.C.T @ self.lam
        residual = float(np.max(np.abs(force[self.free] / self.D[self.free]), initial=0.0))
        return (float(X[-1, 2] - X[0, 2]), float(self.model.c_ref * force[self.iz]), float(e), residual, h, twist,
                self.y.copy(), tuple(self.contact))


def _permutation_sign(p):
    """``+1`` or ``-1``: the parity of permutation ``p`` (its cycles)."""
    p = np.asarray(p)
    seen = np.zeros(len(p), bool)
    sign = 1
    for i in range(len(p)):
        if not seen[i]:
            j, length = i, 0
            while not seen[j]:
                seen[j], j, length = True, p[j], length + 1
            sign *= -1 if length % 2 == 0 else 1
    return sign


def _det_sign(lu):
    """The sign of the determinant of the matrix ``lu`` factorises (``P_r A P_c = L U``, ``L`` unit lower)."""
    return _permutation_sign(lu.perm_r) * _permutation_sign(lu.perm_c) * int(np.prod(np.sign(lu.U.diagonal())))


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
    linear interpolation between the two path points.  Forces within
    round-off (:data:`cko.tolerances.SIMULATION_FORCE_RTOL` ``c_1`` times the
    path's largest force, in ``EA``: surface designs' forces are ~1e-7 EA)
    have no sign.  A stable state with a layer not yet held flat but within
    :data:`STEP_FRACTION` ``c_1`` of flat is solved again with that layer
    held flat: a folded-flat layer's force vanishes to high order as it
    reaches flat, so the round-off of the force puts its zero a little above.

    Returns
    -------
    list of ZeroForceState
        In path order; the start (all deployed, zero force) is not included.
    """
    F = path.force
    coords = Coordinates(model, path.rings, height=True)
    base = model.positions(1)
    out = []
    noise = tol.SIMULATION_FORCE_RTOL * model.c_ref * min(1.0, float(np.max(np.abs(F), initial=0.0)))
    signed = np.flatnonzero(np.abs(F) > noise)               # the rest is round-off
    for a, b in zip(signed[:-1], signed[1:]):
        if np.sign(F[a]) == np.sign(F[b]):
            continue
        if b == a + 1:                                        # between two points: interpolate
            f = F[a] / (F[a] - F[b])
            y, i = (1 - f) * path.coordinates[a] + f * path.coordinates[b], b
        else:                                                 # points at zero force between: the nearest one
            i = a + 1 + int(np.argmin(np.abs(F[a + 1:b])))
            y = path.coordinates[i]
        kind = "stable" if F[a] > 0 else "saddle"
        state = _State(model, coords, base)
        if path.contact[i]:
            state.add_contact(path.contact[i])
        y, residual = state.load_free(y, max_newton)
        X = coords.positions(y, base)
        h = _layers(model, X)[0]
        near = [int(k) for k in np.flatnonzero(h < STEP_FRACTION * model.c_ref) if k not in state.contact]
        if kind == "stable" and near:                         # a folded-flat layer's force vanishes to high
            state.add_contact(near)                           # order at flat: the state is the flat one
            y, residual = state.load_free(y, max_newton)
            X = coords.positions(y, base)
            h = _layers(model, X)[0]
        e = coords.energy(y, base, hessian=False)[0]
        out.append(ZeroForceState(kind, float(X[-1, 2] - X[0, 2]), float(e), h, tuple(state.contact), int(a),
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


#: A layer is snapping at a saddle when its height is further than this fraction of ``h1 - h2`` from both of
#: its states (a layer on a stable branch at zero force sits exactly at one of them).
SNAPPING_FRACTION = 0.05


def collapse_groups(t, states):
    """The snapping layers of each saddle, in path order: ``[[layer], [layer, layer], ...]``.

    A saddle with more than one snapping layer is a simultaneous collapse (layers with equal force
    peaks, e.g. mirror layers, on the branch that keeps them equal): its energy is not one layer's barrier.
    A saddle with none (every layer at one of its states: e.g. where contact takes over from hinge springs
    that hold a folded layer a little open) is no layer's snap: its group is empty.
    """
    groups, seen = [], set()
    for s in states:
        if s.kind == "saddle":
            h = s.layer_heights
            far = np.minimum(np.abs(h - t.h1), np.abs(h - t.h2)) / (t.h1 - t.h2)
            snapping = [int(i) for i in np.argsort(-far) if far[i] > SNAPPING_FRACTION and i not in seen]
            seen.update(snapping)
            groups.append(snapping)
    return groups


def layer_barriers(t, states):
    """Each layer's barrier in the full model, from the load-free states of a path.

    Returns
    -------
    groups : list of list of int
        :func:`collapse_groups`: the layers snapping at each saddle, in path order.
    per_layer : list of float or None
        Bottom first: the barrier of the saddle where the layer snaps alone, None where it snaps with
        others (their saddle is not one layer's) or not at all.
    together : list of (list of int, float)
        The groups of more than one layer, sorted, with their saddle's barrier.
    """
    groups = collapse_groups(t, states)
    per_layer, together = [None] * t.m, []
    for group, b in zip(groups, barriers(states)):
        if not group:
            continue
        if len(group) == 1:
            per_layer[group[0]] = float(b)
        else:
            together.append((sorted(group), float(b)))
    return groups, per_layer, together
