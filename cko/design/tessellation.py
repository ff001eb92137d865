"""A CKO tessellation: ``m`` layers of ``n`` cells stacked ring on ring.

Every solver returns one (section 3 and 4 of the paper).  Layers are numbered
from the bottom: layer ``i`` has bottom edge ``b_i``, top edge
``a_i = b_{i+1}``, bottom ring radius ``R_i``, top ring radius ``R_{i+1}``.
Each layer has two designed zero-energy states, ``(h1, phi1)`` (deployed) and
``(h2, phi2)`` (folded), and the saddle ``(h0, phi0)`` between them; twists
accumulate from layer to layer.  Lengths in the spec's unit, angles radians,
energies ``U / (EA c_1)`` (4.1).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import InvalidParameterError
from ..model.energy import energy_bar
from ..model.states import saddle_point
from ..model.unit import Units, ring_radius

__all__ = ["Tessellation"]

_LAYER_FIELDS = ("b", "a", "c", "beta", "d", "h1", "phi1", "h2", "phi2", "h0", "phi0", "barrier")


@dataclass(frozen=True, eq=False)
class Tessellation:
    """Geometry and designed states of every layer.

    Parameters
    ----------
    n : int
        Cells per layer.
    b : (m + 1,) array
        Ring edge lengths, bottom ring first: layer ``i`` has ``b = b[i]``,
        ``a = b[i + 1]``.
    c, beta : (m,) arrays
        Mountain crease and cell angle of each layer.
    h1, phi1, h2, phi2 : (m,) arrays
        The designed deployed and folded states of each layer.
    z0 : float
        Height of the bottom ring in the deployed state.
    """

    n: int
    b: np.ndarray
    c: np.ndarray
    beta: np.ndarray
    h1: np.ndarray
    phi1: np.ndarray
    h2: np.ndarray
    phi2: np.ndarray
    z0: float = 0.0

    @classmethod
    def from_dict(cls, design, label="design.json", *, max_cells=None):
        """The tessellation of a ``design.json`` object (:meth:`cko.design.DesignResult.to_dict`), checked first.

        ``n`` must be an integer in the schema's range, every layer's numbers
        finite and in range, consecutive layers and the rings consistent
        (:func:`cko.design.record.design_tessellation`); ``max_cells`` bounds
        ``m x n``.

        Raises
        ------
        FabricationError
            ``"<label>: field '<field>': <reason>"`` for the first problem found.
        """
        from .record import design_tessellation

        return design_tessellation(design, label, max_cells=max_cells)

    @property
    def m(self):
        """Number of layers."""
        return len(self.c)

    @cached_property
    def units(self) -> Units:
        """The layers as an array of units (validated: invalid cells raise)."""
        return Units(self.n, self.b[1:], self.b[:-1], self.c, self.beta)

    @property
    def a(self):
        return self.b[1:]

    @cached_property
    def d(self):
        return self.units.d

    @cached_property
    def radii(self):
        """Ring radii ``R_1 .. R_{m+1}`` (2.3)."""
        return ring_radius(self.b, self.n)

    @cached_property
    def _saddle(self):
        return saddle_point(self.units)

    @property
    def h0(self):
        return self._saddle[0]

    @property
    def phi0(self):
        return np.broadcast_to(self._saddle[1], self.c.shape)

    @cached_property
    def barrier(self):
        """Energy at ``(h0, phi0)`` above the designed zero-energy states, ``U/(EA c_1)``."""
        u = self.units
        ubar = energy_bar(u, np.nan_to_num(self.h0), self.phi0)   # U / (EA c_i)
        return np.where(np.isnan(self.h0), np.nan, ubar * self.c / self.c[0])

    # ------------------------------------------------------------------ rings
    def ring_heights(self, states=1):
        """Heights of the ``m + 1`` rings for a choice of state per layer (1 or 2)."""
        s = self._states(states)
        h = np.where(s == 1, self.h1, self.h2)
        return self.z0 + np.concatenate([[0.0], np.cumsum(h)])

    def ring_twists(self, states=1):
        """Cumulative twists of the rings (radians), bottom ring at 0."""
        s = self._states(states)
        p = np.where(s == 1, self.phi1, self.phi2)
        return np.concatenate([[0.0], np.cumsum(p)])

    def _states(self, states):
        if isinstance(states, str):
            states = {"deployed": 1, "folded": 2}[states]
        s = np.broadcast_to(np.asarray(states), (self.m,))
        if not np.all((s == 1) | (s == 2)):
            raise InvalidParameterError("states must be 1 (deployed) or 2 (folded) for every layer")
        return s

    def vertices(self, states=1):
        """3D vertices of every ring, shape ``(m + 1, n, 3)``.

        Vertex ``j`` of ring ``i`` sits at polar angle ``2 pi j / n + twist_i``
        and radius ``R_i``, at the ring's height; ``states`` is 1 (all
        deployed), 2 (all folded), ``"deployed"``, ``"folded"`` or one value
        per layer.  Mountain creases join vertex ``j`` of ring ``i`` to vertex
        ``j`` of ring ``i + 1``; valley creases join vertex ``j`` of ring
        ``i + 1`` to vertex ``j - 1`` of ring ``i`` (``docs/model.md``, "Chirality").
        """
        z = self.ring_heights(states)
        t = self.ring_twists(states)
        ang = 2.0 * np.pi * np.arange(self.n)[None, :] / self.n + t[:, None]
        R = self.radii[:, None]
        return np.stack([R * np.cos(ang), R * np.sin(ang), np.broadcast_to(z[:, None], ang.shape)], axis=-1)

    def layer_dicts(self):
        """Per-layer records of the design JSON (bottom layer first)."""
        cols = {name: np.asarray(getattr(self, name), float) for name in _LAYER_FIELDS}
        return [{name: _json_float(cols[name][i]) for name in _LAYER_FIELDS} for i in range(self.m)]

    def ring_dicts(self):
        z, t = self.ring_heights(1), self.ring_twists(1)
        return [{"z": float(z[i]), "radius": float(self.radii[i]), "twist": float(t[i])} for i in range(self.m + 1)]


def _json_float(x):
    x = float(x)
    return None if np.isnan(x) else x
