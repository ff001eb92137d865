"""Stage 3b, simulation: the nodal bar-and-hinge model of a tessellation (after design, beside fabrication).

Every vertex of the tessellation is a node free in 3D (or its ring a rigid
plate), every edge a bar, every fold line a rotational spring:

* :mod:`~cko.simulation.bars`: axial bars, energy, gradient, sparse Hessian, compatibility matrix;
* :mod:`~cko.simulation.hinges`: dihedral angles and rotational springs, closed-form derivatives;
* :mod:`~cko.simulation.nodal`: :class:`NodalModel` (the tessellation's bars and hinges) and
  :class:`Coordinates` (the ring conditions ``"rigid"`` and ``"free"``);
* :mod:`~cko.simulation.stability`: the second-order stability of the designed states;
* :mod:`~cko.simulation.robustness`: relaxation under hinge springs, the largest stiffness
  every designed state survives ("bistable up to K"), and the sweeps of ``K`` and of the ring
  stiffness ratio;
* :mod:`~cko.simulation.path`: the compression path (pseudo-arclength continuation through
  snap-backs, contact of flat layers, branch switching at branch points, limit points), its
  load-free states and the full model's barriers;
* :mod:`~cko.simulation.simulate`: :func:`simulate`, all of it as one record.

``cko simulate DIR`` (:mod:`cko.pipeline.simulation_files`) writes the record as
``simulation.json`` with ``compression.png`` and ``compression.gif``.
"""

from .nodal import DEFAULT_RING_STIFFNESS_RATIO, RING_MODES, Coordinates, NodalModel
from .stability import StateStability, designed_states, state_stability
from .simulate import Simulation, simulate

__all__ = ["NodalModel", "Coordinates", "RING_MODES", "DEFAULT_RING_STIFFNESS_RATIO", "StateStability",
           "designed_states", "state_stability", "Simulation", "simulate"]
