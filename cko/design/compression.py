"""A tessellation under quasi-static axial compression (figure 12).

The layers act in series and each is free to twist, so each layer follows its
reduced energy ``E_i(h) = min_phi U_i(h, phi)`` (its tension path) and carries
the same axial force ``F = dE_i/dh`` (envelope theorem).  Starting from all
layers deployed, the layer whose compressive peak force is smallest snaps
first: its height runs from ``h1`` to ``h2`` while every other layer sits on
its stable branch at the same force; then the next, and so on.  Between snaps
the tessellation rests at its ``m + 1`` zero-force states.

Energies are ``U / (EA c_1)`` summed over the layers, forces ``F / (EA)``
(``= c_1 dE/dH``), heights in units of the design (``c_1 = 1`` for energy
designs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.energy import energy_bar, energy_gradient
from ..model.roots import golden_section_min
from .tessellation import Tessellation

__all__ = ["CompressionPath", "reduced_energy", "compression_path"]

#: Heights sampled per layer, twists scanned per height.
H_SAMPLES, PHI_SCAN = 801, 256


def reduced_energy(units, h):
    """``min_phi Ubar(h, phi)`` for each unit (axis 0) and height (axis 1), with its ``phi``.

    Dense scan of ``phi`` on ``[0, phi_s]``, then golden-section polishing in
    the cell around the best sample.  ``units`` shape ``(m,)``, ``h`` shape
    ``(m, k)``.  Returns ``(E, phi)`` of shape ``(m, k)``, ``E`` in
    ``U/(EA c_i)``.
    """
    ex = units.expand()                                         # (m, 1)
    ex2 = ex.expand()                                           # (m, 1, 1)
    phis = np.linspace(0.0, 1.0, PHI_SCAN)[None, None, :] * units.phi_s[:, None, None]
    E = energy_bar(ex2, h[:, :, None], phis)
    j = np.argmin(E, axis=-1)
    step = units.phi_s[:, None] / (PHI_SCAN - 1)
    lo = np.clip(j - 1, 0, None) * step
    hi = np.clip(j + 1, None, PHI_SCAN - 1) * step
    phi = golden_section_min(lambda p: energy_bar(ex, h, p), lo, hi)
    return energy_bar(ex, h, phi), phi


@dataclass(frozen=True)
class CompressionPath:
    """Equilibrium path of the series tessellation under compression.

    Attributes
    ----------
    height, energy, force : (k,) ndarray
        Total height, total energy ``U/(EA c_1)`` and axial force ``F/EA``
        along the path (negative force: compression).
    stage : (k,) int ndarray
        Index of the layer snapping at that point.
    order : list of int
        Layers (0 = bottom) in the order they collapse.
    stable_heights, stable_energies : (m + 1,) ndarray
        The zero-force states between snaps (all deployed first).
    peak_forces : (m,) ndarray
        Compressive peak force of each layer (``F/EA``, negative).
    sequential : (m,) bool ndarray
        Per stage: every other layer stays on its stable branch (the force
        never leaves that branch's range).  False means the snapping layer
        drives another across its own peak (that layer would snap too), which
        this sequential model does not follow.
    """

    height: np.ndarray
    energy: np.ndarray
    force: np.ndarray
    stage: np.ndarray
    order: list
    stable_heights: np.ndarray
    stable_energies: np.ndarray
    peak_forces: np.ndarray
    sequential: np.ndarray


def _branches(h, f, h_lo_state, h_hi_state):
    """Stable branches of a layer's force curve: (folded: [h2, h at max f], deployed: [h at min f, end])."""
    i_min = int(np.argmin(np.where(h < h_hi_state, f, np.inf)))        # compressive peak before h1
    i_max = int(np.argmax(np.where((h > h_lo_state) & (h < h[i_min]), f, -np.inf))) if i_min > 0 else 0
    return (slice(0, i_max + 1), slice(i_min, len(h)))


def compression_path(t: Tessellation) -> CompressionPath:
    """Figure 12: energy and force of the tessellation against its total height.

    Parameters
    ----------
    t : Tessellation
        Layers with their designed states ``h1 > h2``.

    Returns
    -------
    CompressionPath

    Examples
    --------
    The bilayer of figure 12(a) (``n = 10``, barriers ``1e-4`` and ``5e-4``,
    ``h1 = 0.6, 0.4``, ``h2 = 0``): the layer with the smaller barrier, and
    the weaker compressive peak, collapses first.

    >>> from cko import solve
    >>> r = solve({"name": "fig12a", "kind": "energy", "n": 10,
    ...            "targets": [{"h1": 0.6, "h2": 0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0, "barrier": 5e-4}]})
    >>> p = compression_path(r.tessellation)
    >>> p.order
    [0, 1]
    >>> p.stable_heights.round(9).tolist()       # both deployed, bottom layer folded, both folded
    [1.0, 0.4, 0.0]
    >>> bool(p.peak_forces[1] < p.peak_forces[0] < 0)
    True
    """
    u = t.units
    m = t.m
    scale = t.c / t.c[0]                                     # U/(EA c_i) -> U/(EA c_1)
    lo, hi = t.h2, t.h1
    span = hi - lo
    s = np.linspace(0.0, 1.0, H_SAMPLES)[None, :]
    h = np.maximum(lo[:, None] - 0.0 * span[:, None], 0.0) + s * (1.08 * span[:, None])
    E, phi = reduced_energy(u, h)
    E = E * scale[:, None]
    f = energy_gradient(u.expand(), h, phi)[0] * scale[:, None] * t.c[0]   # F/EA
    branches = [_branches(h[i], f[i], lo[i], hi[i]) for i in range(m)]
    peak = np.array([f[i][branches[i][1]][0] for i in range(m)])
    order = [int(i) for i in np.argsort(np.abs(peak))]
    collapsed = set()
    H_all, E_all, F_all, S_all, seq = [], [], [], [], []
    stable_h = [float(np.sum(hi))]
    stable_e = [float(np.sum([np.interp(hi[i], h[i], E[i]) for i in range(m)]))]
    for j in order:
        # layer j from h1 down to h2 along its whole curve
        sel = (h[j] <= hi[j]) & (h[j] >= lo[j])
        hj, Ej, fj = h[j][sel][::-1], E[j][sel][::-1], f[j][sel][::-1]
        Htot, Etot = hj.copy(), Ej.copy()
        inside = True
        for i in range(m):
            if i == j:
                continue
            br = branches[i][0] if i in collapsed else branches[i][1]
            fb, hb, Eb = f[i][br], h[i][br], E[i][br]
            o = np.argsort(fb)
            inside &= bool(np.all((fj >= fb.min()) & (fj <= fb.max())))
            hi_i = np.interp(fj, fb[o], hb[o])                 # same force on the stable branch
            Htot += hi_i
            Etot += np.interp(hi_i, hb, Eb)
        H_all.append(Htot)
        E_all.append(Etot)
        F_all.append(fj)
        S_all.append(np.full(hj.size, j))
        seq.append(inside)
        collapsed.add(j)
        stable_h.append(float(np.sum([lo[i] if i in collapsed else hi[i] for i in range(m)])))
        stable_e.append(float(np.sum([np.interp(lo[i] if i in collapsed else hi[i], h[i], E[i]) for i in range(m)])))
    return CompressionPath(np.concatenate(H_all), np.concatenate(E_all), np.concatenate(F_all),
                           np.concatenate(S_all), order, np.array(stable_h), np.array(stable_e), peak,
                           np.array(seq))
