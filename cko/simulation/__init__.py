"""Stage 3b, simulation: the nodal bar-and-hinge model of a tessellation (after design, beside fabrication).

Every vertex of the tessellation is a node free in 3D (or its ring a rigid
plate), every edge a bar, every fold line a rotational spring:

* :mod:`~cko.simulation.bars`: axial bars, energy, gradient, sparse Hessian, compatibility matrix;
* :mod:`~cko.simulation.hinges`: dihedral angles and rotational springs, closed-form derivatives;
* :mod:`~cko.simulation.nodal`: :class:`NodalModel` (the tessellation's bars and hinges) and
  :class:`Coordinates` (the ring conditions ``"rigid"`` and ``"free"``);
* :mod:`~cko.simulation.stability`: the second-order stability of the designed states.

Still to come (issue 13): the quasi-static compression path with arc-length
continuation, the barriers of the full model, the hinge-stiffness sweep,
``cko simulate`` and its workflow rule.
"""

from .nodal import DEFAULT_RING_STIFFNESS_RATIO, RING_MODES, Coordinates, NodalModel
from .stability import StateStability, designed_states, state_stability

__all__ = ["NodalModel", "Coordinates", "RING_MODES", "DEFAULT_RING_STIFFNESS_RATIO", "StateStability",
           "designed_states", "state_stability"]
