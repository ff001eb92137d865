"""Stability of a tessellation's designed states in the nodal model.

At each of the tessellation's ``m + 1`` stable states (all layers deployed,
then the layers folded one by one in the order they collapse,
:func:`cko.design.compression.compression_path`), the Hessian of the energy in
the coordinates of the ring condition (:class:`~cko.simulation.nodal.Coordinates`,
top ring load-free) decides stability to second order:

* ``"stable"``: every eigenvalue above :data:`cko.tolerances.SIMULATION_EIGEN_RTOL`
  times the crease stiffness ``1 / c_1^2``;
* ``"unstable"``: an eigenvalue below minus that;
* a state that is not an equilibrium (a residual force) gets no verdict;
* otherwise the Hessian is singular: the state has first-order mechanisms
  (its kernel), and second order cannot decide.  A singular state whose
  energy is zero (every bar at its rest length, no hinge stiffness) is a
  global minimum of a non-negative energy, hence stable: ``"stable (zero
  energy)"``, and the energy along each sampled kernel direction is reported
  (it rises at fourth order for an unstressed flat layer).  Any other
  singular state is ``"undecided"``: contact between layers or hinge
  stiffness decides, never the Hessian.

Plate coordinates (twists) are scaled by their ring's radius before the
eigenvalues are taken, so every eigenvalue is an energy per length squared.
The lowest mode's angular wavenumber (0 axisymmetric .. ``n // 2``) is the
discrete Fourier component around the ring with the most of its displacement
(radial, tangential and axial, every ring).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from .. import tolerances as tol
from .nodal import Coordinates, NodalModel

__all__ = ["StateStability", "state_stability", "designed_states", "mode_wavenumber"]


@dataclass(frozen=True)
class StateStability:
    """The stability of one state.

    Attributes
    ----------
    layers_folded : list of int
        Layers in their folded state (bottom = 0); the others deployed.
    height : float
        Total height (design length unit).
    energy : float
        ``U / (EA c_1)`` at the state.
    verdict : str
        ``"stable"``, ``"unstable"``, ``"stable (zero energy)"``, ``"undecided"`` (see the module) or
        ``"not an equilibrium"`` (a residual force above :data:`cko.tolerances.SIMULATION_FORCE_RTOL`
        ``/ c_1``: no verdict on stability; e.g. a folded state once the hinges are stiff).
    force : float
        The largest residual force component, per length (``F / EA``).
    lowest_eigenvalues : list of float
        The lowest few eigenvalues of the scaled Hessian, per length squared, ascending.
    kernel : int
        Eigenvalues within the tolerance of zero (first-order mechanisms).
    mode_wavenumber : int
        Angular wavenumber of the lowest mode.
    kernel_quartic : float or None
        For a singular zero-energy state: the smallest ``U(q + s v) / s^4`` over the sampled unit
        kernel directions ``v`` (``s`` = 1e-3 ``c_1``), per length to the fourth: positive means the
        energy rises at fourth order along every sampled direction.
    """

    layers_folded: list
    height: float
    energy: float
    verdict: str
    lowest_eigenvalues: list
    kernel: int
    mode_wavenumber: int
    force: float
    kernel_quartic: float | None = None

    @property
    def stable(self):
        """True, False, or None (undecided at second order, or not an equilibrium)."""
        return {"stable": True, "stable (zero energy)": True, "unstable": False}.get(self.verdict)

    def to_dict(self):
        return asdict(self)


def designed_states(t, order=None):
    """The tessellation's ``m + 1`` designed stable states: per-layer state arrays (1 deployed, 2 folded),
    all deployed first, then the layers folded one by one in the order of :func:`cko.compression_path`
    (or ``order``, when the caller has it)."""
    if order is None:
        from ..design.compression import compression_path

        order = compression_path(t).order
    states = np.ones(t.m, int)
    out = [states.copy()]
    for i in order:
        states[i] = 2
        out.append(states.copy())
    return out


def mode_wavenumber(displacement):
    """Angular wavenumber (``0 .. n // 2``) holding the most of ``displacement`` ``(m + 1, n, 3)``."""
    power = np.abs(np.fft.fft(displacement, axis=1)) ** 2                 # (m + 1, n, 3) over wavenumber
    per_k = power.sum(axis=(0, 2))
    n = len(per_k)
    folded = np.array([per_k[k] + (per_k[n - k] if 0 < k < n - k else 0.0) for k in range(n // 2 + 1)])
    return int(np.argmax(folded))


def _scaled_hessian(coords, q, H):
    """``D^-1 H D^-1`` with ``D`` :attr:`~cko.simulation.nodal.Coordinates.scale`."""
    scale = coords.scale
    Dinv = sp.diags(1.0 / scale)
    return (Dinv @ H @ Dinv).toarray(), scale


def state_stability(model: NodalModel, states, *, rings="free", count=6, samples=24, seed=0, positions=None,
                    reference=None):
    """The second-order stability of one designed state of ``model``'s tessellation (load-free top ring).

    Parameters
    ----------
    model : NodalModel
    states : int or (m,) array
        1 deployed / 2 folded, per layer.
    rings : {"rigid", "free"}
    count : int
        How many of the lowest eigenvalues to report.
    samples : int
        Random kernel directions sampled for the fourth-order test of a singular zero-energy state.
    positions : (N, 3) array or None
        Node positions to test instead of the designed state's (``states`` then only labels the
        result; the top height reported is that of ``positions``).
    reference : (H,) array or None
        Hinge angles on the branch to measure the springs on (default the rest angles);
        :func:`cko.simulation.robustness.continuous_angles` gives a folded state's.

    Returns
    -------
    StateStability
    """
    t = model.tessellation
    coords = Coordinates(model, rings, height=True)
    base = model.positions(states) if positions is None else np.asarray(positions, float)
    q = coords.from_positions(base)
    energy, g, H = coords.energy(q, base, reference=reference)
    A, scale = _scaled_hessian(coords, q, H)
    force = float(np.max(np.abs(g * (1.0 / scale)), initial=0.0))      # per length, twists as tangential forces
    w, V = scipy.linalg.eigh(A)
    crease = 1.0 / t.c[0] ** 2
    limit = tol.SIMULATION_EIGEN_RTOL * crease
    kernel = int(np.sum(np.abs(w) <= limit))
    wave = mode_wavenumber(coords.displacement_modes((V[:, :1] / scale[:, None]), q)[0])
    quartic = None
    if force > tol.SIMULATION_FORCE_RTOL / t.c[0]:
        verdict = "not an equilibrium"
    elif w[0] > limit:
        verdict = "stable"
    elif w[0] < -limit:
        verdict = "unstable"
    elif energy <= tol.ENERGY_ATOL:
        verdict = "stable (zero energy)"
        quartic = _kernel_quartic(coords, q, base, V[:, np.abs(w) <= limit] / scale[:, None], samples, seed,
                                  reference)
    else:
        verdict = "undecided"
    folded = [int(i) for i in np.flatnonzero(np.broadcast_to(states, (t.m,)) == 2)]
    height = float(base[-1, 2] - base[0, 2])
    return StateStability(folded, height, float(energy), verdict,
                          [float(x) for x in w[:count]], kernel, wave, force, quartic)


def _kernel_quartic(coords, q, base, K, samples, seed, reference=None):
    """Smallest ``U(q + s v) / s^4`` over random unit directions ``v`` of the kernel ``K`` (and its basis)."""
    rng = np.random.default_rng(seed)
    dirs = np.concatenate([K, K @ rng.normal(size=(K.shape[1], samples))], axis=1)
    dirs /= np.linalg.norm(dirs, axis=0)
    s = 1e-3 * coords.model.c_ref
    values = [coords.energy(q + s * v, base, hessian=False, reference=reference)[0] / s ** 4 for v in dirs.T]
    return float(min(values))
