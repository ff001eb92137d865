"""``cko.simulate``: everything the nodal model says about one design, as one record.

For a tessellation: the stability of its ``m + 1`` designed states in the
reduced model (rigid rings, no hinges) and in the chosen model (ring
condition and hinge stiffness; with hinges the states are first relaxed to
the equilibrium they settle into), the compression path from all deployed to
all folded with its load-free states refined, the full model's barriers beside
the designed ones, the energy peaks along the path, and (optionally) the
largest hinge stiffness at which every designed state is still stable.
Numbers are non-dimensional as everywhere: heights in design units, forces
``F / EA``, energies ``U / (EA c_1)``, ``K = k / EA``.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from .. import tolerances as tol
from .nodal import DEFAULT_RING_STIFFNESS_RATIO, RING_MODES, Coordinates, NodalModel
from .path import compression, layer_barriers, zero_force_states
from .robustness import hinge_robustness, parameter_sweep, relaxed_stability
from .stability import designed_states, state_stability

__all__ = ["Simulation", "simulate", "max_path_deviation_reduced"]


@dataclass
class Simulation:
    """The record of :func:`simulate` (``to_dict()`` is ``simulation.json``).

    Attributes
    ----------
    rings : str
    hinge_stiffness, ring_stiffness_ratio : float
    states : list of dict
        Per designed state (all deployed, then collapse order): ``layers_folded``, ``height``,
        ``stable_reduced`` and ``stable_full`` (True, False or None: undecided at second order),
        ``verdict_reduced``, ``verdict_full``, ``lowest_eigenvalue``, ``kernel``, ``mode_wavenumber``.
    path : dict
        ``displacement`` (from the deployed height), ``height``, ``force``, ``energy``,
        ``layer_energy`` (per point, per layer: its creases' energy), ``layer_heights``, ``residual``,
        ``stop``, ``load_free_states`` (the stable states and saddles found on the way, each solved at
        zero force: ``kind``, ``height``, ``energy``, ``layer_heights``, ``layers_flat``) and
        ``limit_points`` (where the path snaps back: ``height``, ``energy``, ``force``, ``index``).
    collapse_order : list of int
        Layers (bottom = 0) in the order they snap on the path.
    designed_order : list of int
        The order the reduced model predicts (:func:`cko.compression_path`: ascending peak force).
    barriers_full, barriers_reduced : list of float
        Per layer, bottom first: the full model's mountain-pass barrier on the path, the designed one.
    path_peaks : list of float
        The energy's local maxima along the path, in path order.
    max_path_deviation_reduced : float
        :func:`max_path_deviation_reduced`: how far the path's energy departs from the reduced model's at
        the same layer heights, as a fraction of the largest designed barrier.
    robust_up_to_k : float or None
        The largest hinge stiffness at which every designed state is still stable (None: not computed
        or not even the smallest tested).
    seconds : float
    robustness : dict
        The sweep (:class:`~cko.simulation.robustness.Robustness`).
    notes : list of str
        What the numbers do not say: the branch points passed and the branch followed, layers that
        collapse together, layers that did not snap.
    bifurcations : list of dict
        The branch points of the path (:attr:`cko.simulation.path.EquilibriumPath.bifurcations`).
    sweep : list of dict
        :func:`~cko.simulation.robustness.parameter_sweep`: designed heights and barriers at a tenth, a third
        and all of ``robust_up_to_k``, and at ring stiffness ratios 10 to 1e4 (free rings).

    Besides the record, ``positions`` holds the node positions ``(N, 3)`` of every path point (for
    :func:`cko.pipeline.simulation_files.animate_compression`; not in ``to_dict()``).
    """

    rings: str
    hinge_stiffness: float
    ring_stiffness_ratio: float
    states: list
    path: dict
    collapse_order: list
    designed_order: list
    barriers_full: list
    barriers_reduced: list
    path_peaks: list
    max_path_deviation_reduced: float
    robust_up_to_k: float | None
    seconds: float
    robustness: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    bifurcations: list = field(default_factory=list)
    sweep: list = field(default_factory=list)

    def to_dict(self):
        return asdict(self)


def _state_record(reduced, full):
    return {"layers_folded": full.layers_folded, "height": full.height,
            "stable_reduced": reduced.stable, "verdict_reduced": reduced.verdict,
            "stable_full": full.stable, "verdict_full": full.verdict,
            "lowest_eigenvalue": full.lowest_eigenvalues[0], "kernel": full.kernel,
            "mode_wavenumber": full.mode_wavenumber}


def _layer_energy(model, coords, path):
    """Each point's energy of each layer's creases, ``U/(EA c_1)``."""
    from .bars import bar_lengths

    base = model.positions(1)
    crease = model.kind > 0
    layer = model.layer[crease]
    out = []
    for y in path.coordinates:
        L, _ = bar_lengths(coords.positions(y, base), model.bars[crease])
        L0 = model.rest_length[crease]
        e = (L - L0) ** 2 / (2 * L0 * model.c_ref)
        out.append(np.bincount(layer, weights=e, minlength=model.m).tolist())
    return out


def _ones(layers):
    """Layer indices as people count them, from 1 at the bottom (the record's lists count from 0)."""
    return ", ".join(str(i + 1) for i in layers)


def _bifurcation_note(b, order):
    layers = b["layers"]
    folded = [i for i in order if i in layers]                # which of them the path actually folds first
    first = folded[0] if folded else b["first"]
    energies = b["energies"]
    other = "its other branch did not converge" if len(energies) < 2 else (
        "its other branch (the mirror image) has the same energy" if abs(energies[0] - energies[1]) <=
        tol.SIMULATION_MIRROR_RTOL * max(map(abs, energies)) else
        f"its other branch's energy is higher ({max(energies):.6g} against {min(energies):.6g})")
    return (f"at top height {b['height']:.6g} the path reaches a branch point where layers {_ones(layers)} "
            f"(bottom = 1) part (equal force peaks, e.g. mirror layers); it follows the branch of lowest energy, on "
            f"which layer {'-' if first is None else first + 1} "
            f"folds first; {other}")


def _path_peaks(path, zero):
    """The energy's local maxima along the path, each located exactly: along the path ``dU/ds = F dH/ds``,
    so a maximum is a load-free saddle (the force changes sign: its energy from :func:`zero_force_states`)
    or a limit point of the height where the path snaps back (``path.limit_points``).  In path order."""
    E = path.energy
    at = {s.index: s.energy for s in zero if s.kind == "saddle"}
    at.update({p["index"] - 1: p["energy"] for p in path.limit_points})
    peaks = []
    for i in range(1, len(E) - 1):
        if E[i] > E[i - 1] and E[i] >= E[i + 1]:
            near = [at[j] for j in (i, i - 1) if j in at]
            peaks.append(float(near[0]) if near else float(E[i]))
    return peaks


def max_path_deviation_reduced(t, path):
    """How far the path departs from the reduced model: ``max |U_path - U_reduced(h)| / max(barrier)``.

    ``U_reduced(h) = sum_i (c_i / c_1) min_phi Ubar_i(h_i, phi)`` is the reduced model's energy at the
    path point's layer heights ``h_i`` (each layer twisting freely, :func:`cko.design.compression.
    reduced_energy`, the paper's (2.6) on the tension path); ``U_path`` the nodal model's energy there.
    Rigid rings and no hinges make them equal to round-off; free rings give way (lower), hinge springs
    add their energy.  Dimensionless: a fraction of the largest designed barrier.

    Parameters
    ----------
    t : Tessellation
    path : cko.simulation.path.EquilibriumPath

    Returns
    -------
    float
    """
    from ..design.compression import reduced_energy

    h = np.clip(path.layer_heights.T, 0.0, None)                              # (m, k)
    E, _ = reduced_energy(t.units, h)
    reduced = np.sum(E * (t.c / t.c[0])[:, None], axis=0)
    return float(np.max(np.abs(path.energy - reduced)) / np.max(t.barrier))


def simulate(t, *, rings="free", hinge_stiffness=0.0, ring_stiffness_ratio=DEFAULT_RING_STIFFNESS_RATIO,
             robustness=True, branches=True, max_steps=5000):
    """Simulate tessellation ``t`` in the nodal bar-and-hinge model.

    Parameters
    ----------
    t : Tessellation
    rings : {"free", "rigid"}
    hinge_stiffness : float
        ``K = k / EA`` of every fold line (0: the paper's truss model).
    ring_stiffness_ratio : float
    robustness : bool
        Also find the largest hinge stiffness every designed state survives
        (:func:`~cko.simulation.robustness.hinge_robustness`) and sweep the hinge stiffness up to it and the
        ring stiffness ratio (:func:`~cko.simulation.robustness.parameter_sweep`).
    branches : bool
        Leave the path at branch points for the branch of lowest energy (:func:`~cko.simulation.path.compression`).
    max_steps : int
        The path's largest number of continuation steps.

    Returns
    -------
    Simulation

    Examples
    --------
    >>> import cko
    >>> t = cko.solve({"name": "fig12a", "kind": "energy", "n": 6, "targets": [
    ...     {"h1": 0.6, "h2": 0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0, "barrier": 5e-4}]}).tessellation
    >>> s = simulate(t, rings="rigid", robustness=False)
    >>> s.collapse_order, [round(b, 12) for b in s.barriers_full], [x["stable_full"] for x in s.states]
    ([0, 1], [0.0001, 0.0005], [True, True, True])
    """
    from ..errors import InvalidParameterError

    if rings not in RING_MODES:
        raise InvalidParameterError(f"simulation option 'rings' must be one of {', '.join(RING_MODES)}, got "
                                    f"{rings!r}")
    t0 = time.perf_counter()
    model = NodalModel(t, ring_stiffness_ratio=ring_stiffness_ratio, hinge_stiffness=hinge_stiffness)
    reduced_model = NodalModel(t)
    from ..design.compression import compression_path

    designed_order = [int(i) for i in compression_path(t).order]
    states = designed_states(t, designed_order)
    records = []
    for s in states:
        reduced = state_stability(reduced_model, s, rings="rigid")
        full = relaxed_stability(model, s, rings=rings)[1] if hinge_stiffness > 0 else \
            state_stability(model, s, rings=rings)
        records.append(_state_record(reduced, full))
    path = compression(model, rings=rings, branches=branches, max_steps=max_steps)
    zero = zero_force_states(model, path)
    groups, full_barriers, together = layer_barriers(t, zero)
    order = [i for g in groups for i in g]
    notes = [_bifurcation_note(b, order) for b in path.bifurcations]
    for group, b in together:
        notes.append(f"layers {_ones(group)} (bottom = 1) collapse together on the path (force peaks equal or nearly: a branch point "
                     f"this path did not leave): their saddle's energy {b:.6g} is not one layer's barrier, so their "
                     "barriers_full are null")
    if path.stop != "all layers folded":
        notes.append(f"the path stopped before every layer folded ({path.stop}; raise --steps / max_steps for more)")
    missing = [i for i in range(t.m) if i not in order]
    if missing:
        notes.append(f"layers {_ones(missing)} (bottom = 1) did not snap on the path: their barriers_full are null")
    peaks = _path_peaks(path, zero)
    coords = Coordinates(model, rings, height=True)
    deviation = max_path_deviation_reduced(t, path)
    path_record = {"displacement": (path.height[0] - path.height).tolist(), "height": path.height.tolist(),
                   "force": path.force.tolist(), "energy": path.energy.tolist(),
                   "layer_energy": _layer_energy(model, coords, path), "layer_heights": path.layer_heights.tolist(),
                   "residual": path.residual.tolist(), "stop": path.stop,
                   "load_free_states": [{"kind": z.kind, "height": z.height, "energy": z.energy,
                                         "layer_heights": z.layer_heights.tolist(), "layers_flat": list(z.contact)}
                                        for z in zero],
                   "limit_points": [dict(p) for p in path.limit_points]}
    sweep, rows = None, []
    if robustness:
        sweep = hinge_robustness(t, rings=rings, ratio=ring_stiffness_ratio, states=states)
        k = sweep.robust_up_to_k
        rows = parameter_sweep(t, rings=rings, hinge_stiffnesses=[k / 10, k / 3, k] if k else [sweep.tested[0][0]],
                               ring_stiffness_ratio=ring_stiffness_ratio, hinge_stiffness=hinge_stiffness,
                               states=states, branches=branches)
    sim = Simulation(rings, float(hinge_stiffness), float(ring_stiffness_ratio), records, path_record, order,
                     designed_order, full_barriers, [float(b) for b in t.barrier], peaks, deviation,
                     None if sweep is None else sweep.robust_up_to_k, time.perf_counter() - t0,
                     {} if sweep is None else sweep.to_dict(), notes, list(path.bifurcations), rows)
    base = model.positions(1)
    sim.positions = [coords.positions(y, base) for y in path.coordinates]      # not in the record: for pictures
    return sim
