"""Hinge stiffness: the designed states relaxed to equilibrium, and the largest stiffness they survive.

With rotational springs (``K = k / EA > 0``, rest angles of the deployed
state) a folded state is no longer an equilibrium: the springs push it back
towards the deployed shape.  :func:`relax` finds the equilibrium the design
settles into from a designed state (a trust-region Newton method on the
closed-form gradient and Hessian, every returned point checked for its
residual force), :func:`relaxed_stability` its stability
(:func:`~cko.simulation.stability.state_stability`), and
:func:`hinge_robustness` the largest ``K`` at which every one of the
tessellation's ``m + 1`` designed states still settles into a stable
equilibrium of its own (each layer nearer its designed height than its
other state's): "bistable up to ``K``".

A crease that folds flat passes through ``theta = 0`` (or ``2 pi``), where
the angle's two values are one configuration.  The angles of a folded state
are therefore followed by continuity from the deployed state along the
layers' straight path in ``(h, phi)`` (:func:`continuous_angles`), and the
springs measure ``theta - theta0`` on that branch.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import scipy.optimize

from .. import tolerances as tol
from ..errors import CkoError
from .hinges import dihedral_angles
from .nodal import Coordinates, NodalModel
from .stability import designed_states, state_stability

__all__ = ["continuous_angles", "relax", "Relaxed", "relaxed_stability", "hinge_robustness", "Robustness",
           "parameter_sweep", "RING_RATIOS"]

#: The ring stiffness ratios of :func:`parameter_sweep`: from rings barely stiffer than creases to nearly rigid.
RING_RATIOS = (1e1, 1e2, 1e3, 1e4)

#: Steps of the straight path in ``(h, phi)`` along which the hinge angles are followed.
CONTINUATION_STEPS = 64


class RelaxationError(CkoError, RuntimeError):
    """The relaxation found no equilibrium (its residual force is above the tolerance)."""


def continuous_angles(model: NodalModel, states):
    """Hinge angles ``(H,)`` of a designed state, on the branch reached continuously from the deployed state.

    Each layer moves from its deployed ``(h1, phi1)`` to the state's ``(h, phi)`` in
    :data:`CONTINUATION_STEPS` straight steps; every step takes the branch nearest the previous one.
    """
    t = model.tessellation
    s = np.broadcast_to(np.asarray(states), (t.m,))
    h_end, p_end = np.where(s == 1, t.h1, t.h2), np.where(s == 1, t.phi1, t.phi2)
    coords = Coordinates(model, "rigid")
    base = model.positions(1)
    theta = dihedral_angles(base, model.hinges)
    for f in np.linspace(0.0, 1.0, CONTINUATION_STEPS + 1)[1:]:
        h = (1 - f) * t.h1 + f * h_end
        phi = (1 - f) * t.phi1 + f * p_end
        q = np.empty(2 * t.m)
        q[0::2], q[1::2] = t.z0 + np.cumsum(h), np.cumsum(phi)
        theta = dihedral_angles(coords.positions(q, base), model.hinges, reference=theta)
    return theta


@dataclass(frozen=True)
class Relaxed:
    """An equilibrium found by :func:`relax`: node ``positions`` ``(N, 3)``, hinge ``angles`` ``(H,)`` (on the
    followed branch), ``energy`` ``U/(EA c_1)``, the largest residual ``force`` (``F/EA``, per length),
    the largest node ``displacement`` from the start over ``c_1``, and the Newton ``iterations``."""

    positions: np.ndarray
    angles: np.ndarray
    energy: float
    force: float
    displacement: float
    iterations: int


def relax(model: NodalModel, states, *, rings="free", max_iterations=200):
    """The equilibrium the designed state ``states`` settles into under ``model``'s springs.

    Parameters
    ----------
    model : NodalModel
    states : int or (m,) array
        1 deployed / 2 folded per layer.
    rings : {"rigid", "free"}
        The ring condition; the top ring is load-free (its height a coordinate).

    Returns
    -------
    Relaxed

    Raises
    ------
    RelaxationError
        No point with a residual force below :data:`cko.tolerances.SIMULATION_FORCE_RTOL` ``/ c_1``.
    """
    coords = Coordinates(model, rings, height=True)
    base = model.positions(states)
    reference = continuous_angles(model, states)
    q0 = coords.from_positions(base)

    def fun(q):
        e, g, _ = coords.energy(q, base, hessian=False, reference=reference)
        return e, g

    def hess(q):
        return coords.energy(q, base, reference=reference)[2].toarray()

    res = scipy.optimize.minimize(fun, q0, jac=True, hess=hess, method="trust-exact",
                                  options={"maxiter": max_iterations, "gtol": 1e-3 * tol.SIMULATION_FORCE_RTOL
                                           / model.c_ref,
                                           # small trust regions: the nearest equilibrium, not one past a barrier
                                           "initial_trust_radius": 1e-2 * model.c_ref,
                                           "max_trust_radius": 0.1 * model.c_ref})
    X = coords.positions(res.x, base)
    energy, g, _ = coords.energy(res.x, base, hessian=False, reference=reference)
    force = _force(coords, g)
    if not force <= tol.SIMULATION_FORCE_RTOL / model.c_ref:
        raise RelaxationError(f"no equilibrium near the designed state {np.asarray(states).tolist()}: residual "
                              f"force {force:.3g} EA per length after {res.nit} iterations")
    angles = dihedral_angles(X, model.hinges, reference=reference)
    disp = float(np.max(np.linalg.norm(X - base, axis=1)) / model.c_ref)
    return Relaxed(X, angles, float(energy), force, disp, int(res.nit))


def _force(coords, g):
    """The largest residual force component of gradient ``g`` (twists as tangential forces at their radius)."""
    return float(np.max(np.abs(g / coords.scale), initial=0.0))


def relaxed_stability(model: NodalModel, states, *, rings="free"):
    """``(Relaxed, StateStability)`` of the equilibrium a designed state settles into."""
    r = relax(model, states, rings=rings)
    return r, state_stability(model, states, rings=rings, positions=r.positions, reference=r.angles)


def _settles(model, states, rings):
    """Whether every layer of the relaxed state is stable and nearer its designed height than its other state's."""
    t = model.tessellation
    try:
        r, s = relaxed_stability(model, states, rings=rings)
    except RelaxationError:
        return False
    if s.stable is not True:
        return False
    z = r.positions.reshape(t.m + 1, t.n, 3)[:, :, 2].mean(axis=1)
    h = np.diff(z)
    st = np.broadcast_to(np.asarray(states), (t.m,))
    own, other = np.where(st == 1, t.h1, t.h2), np.where(st == 1, t.h2, t.h1)
    return bool(np.all(np.abs(h - own) < np.abs(h - other)))


@dataclass(frozen=True)
class Robustness:
    """The result of :func:`hinge_robustness`: ``robust_up_to_k`` (the largest ``K`` tested at which every
    designed state settles stably, ``None`` if not even the smallest), ``first_failure`` (the smallest tested
    ``K`` at which one does not, ``None`` if none fails up to ``k_max``), ``rings`` and the ``tested`` values
    ``[(K, passed), ...]``."""

    robust_up_to_k: float | None
    first_failure: float | None
    rings: str
    tested: list

    def to_dict(self):
        return asdict(self)


def hinge_robustness(t, *, rings="free", k_min=1e-6, k_max=1.0, ratio=None, refine=4, states=None):
    """The largest hinge stiffness ``K = k / EA`` at which every designed state of ``t`` is still stable.

    ``K`` runs up a geometric grid from ``k_min`` to ``k_max`` (factor ``sqrt(10)``) until a designed
    state no longer settles into a stable equilibrium near itself (:func:`relax`, each layer nearer its
    designed height than its other state's), then ``refine`` bisection steps (geometric) narrow the
    bracket.  The ring stiffness ratio is ``ratio`` (default
    :data:`~cko.simulation.nodal.DEFAULT_RING_STIFFNESS_RATIO`); ``states`` the designed states
    (default :func:`~cko.simulation.stability.designed_states`).

    Returns
    -------
    Robustness
    """
    from .nodal import DEFAULT_RING_STIFFNESS_RATIO

    ratio = DEFAULT_RING_STIFFNESS_RATIO if ratio is None else ratio
    states = designed_states(t) if states is None else states
    tested = []

    def passes(k):
        model = NodalModel(t, ring_stiffness_ratio=ratio, hinge_stiffness=k)
        ok = all(_settles(model, s, rings) for s in states)
        tested.append((float(k), ok))
        return ok

    grid = k_min * np.sqrt(10.0) ** np.arange(int(np.ceil(2 * np.log10(k_max / k_min))) + 1)
    good, bad = None, None
    for k in grid:
        if passes(k):
            good = float(k)
        else:
            bad = float(k)
            break
    if good is not None and bad is not None:
        for _ in range(refine):
            mid = float(np.sqrt(good * bad))
            good, bad = (mid, bad) if passes(mid) else (good, mid)
    return Robustness(good, bad, rings, tested)


def _sweep_row(t, model, rings, states, parameter, value, branches):
    """One row of :func:`parameter_sweep`: the relaxed designed heights and the path's barriers of ``model``."""
    from .path import PathError, compression, layer_barriers, zero_force_states

    heights, errors = [], []
    for s in states:
        try:
            X = relax(model, s, rings=rings).positions
            heights.append(float(X[-1, 2] - X[0, 2]))
        except RelaxationError as e:
            heights.append(None)
            errors.append(str(e))
    try:
        path = compression(model, rings=rings, branches=branches)
        barriers = layer_barriers(t, zero_force_states(model, path))[1]
    except PathError as e:
        barriers = [None] * t.m
        errors.append(str(e))
    return {"parameter": parameter, "value": float(value), "stable_heights": heights, "barriers": barriers,
            "errors": errors}


def parameter_sweep(t, *, rings="free", hinge_stiffnesses=(), ring_stiffness_ratios=RING_RATIOS,
                    hinge_stiffness=0.0, ring_stiffness_ratio=None, states=None, branches=True):
    """How the designed states' heights and the layers' barriers move with the hinge stiffness and the
    ring stiffness ratio (item 4 of the nodal model: robustness).

    For each ``K`` of ``hinge_stiffnesses`` (ring ratio ``ring_stiffness_ratio``) and each ratio of
    ``ring_stiffness_ratios`` (hinge stiffness ``hinge_stiffness``; skipped with rigid rings, which no
    ratio changes): the height of the equilibrium each designed state relaxes into (:func:`relax`; top
    ring load-free) and each layer's barrier on the compression path
    (:func:`~cko.simulation.path.layer_barriers`).

    Returns
    -------
    list of dict
        ``{"parameter": "hinge_stiffness" | "ring_stiffness_ratio", "value", "stable_heights": [one per
        designed state, None where it relaxes to no equilibrium], "barriers": [one per layer, bottom first,
        None where not one layer's], "errors": [why a value is missing]}``.
    """
    from .nodal import DEFAULT_RING_STIFFNESS_RATIO

    ratio = DEFAULT_RING_STIFFNESS_RATIO if ring_stiffness_ratio is None else ring_stiffness_ratio
    states = designed_states(t) if states is None else states
    rows = [_sweep_row(t, NodalModel(t, ring_stiffness_ratio=ratio, hinge_stiffness=k), rings, states,
                       "hinge_stiffness", k, branches) for k in hinge_stiffnesses]
    if rings == "free":
        rows += [_sweep_row(t, NodalModel(t, ring_stiffness_ratio=r, hinge_stiffness=hinge_stiffness), rings,
                            states, "ring_stiffness_ratio", r, branches) for r in ring_stiffness_ratios]
    return rows
