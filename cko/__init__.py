"""cko: design and fabrication of conical Kresling origami (CKO).

The science follows L. Lu et al., "Conical Kresling origami and its
applications to curvature and energy programming" (the paper, in
``shared/paper``); equation numbers in docstrings are the paper's.

Conventions, stated once: lengths in any consistent unit (results scale with
them), angles in radians, energies dimensionless ``Ubar = U / (EA c)``.
"""

from .errors import CkoError, InvalidParameterError, InvalidUnitError
from .unit import Units, flat_cell, is_valid_unit, ring_radius, valley_length
from .energy import (bar_balance, crease_lengths, crease_lengths_sq, energy, energy_bar,
                     energy_gradient, energy_hessian)
from .folded_flat import folded_flat_stationary_points, folded_flat_twist
from .states import KINDS, StateSet, balance_height, saddle_point, stable_states, zero_energy_states
from .classify import CASES, PHASES, case_code, classification_label, phase_code, self_locking
from .analysis import State, Transition, UnitAnalysis, analyze_unit, transitions
from .landscape import EnergySurface, Path, energy_surface, tension_paths, torsion_paths
from .phase import BarrierMap, PhaseDiagram, barrier_map, phase_diagram
from .errors import FabricationError, InfeasibleDesignError, SpecError, VerificationError
from .surface import TargetSurface
from .tessellation import Tessellation
from .design import DesignResult, solve
from .compression import CompressionPath, compression_path, reduced_energy

__version__ = "0.1.0"

__all__ = [
    "CkoError",
    "InvalidParameterError",
    "InvalidUnitError",
    "Units",
    "flat_cell",
    "is_valid_unit",
    "ring_radius",
    "valley_length",
    "bar_balance",
    "crease_lengths",
    "crease_lengths_sq",
    "energy",
    "energy_bar",
    "energy_gradient",
    "energy_hessian",
    "folded_flat_stationary_points",
    "folded_flat_twist",
    "KINDS",
    "StateSet",
    "balance_height",
    "saddle_point",
    "stable_states",
    "zero_energy_states",
    "CASES",
    "PHASES",
    "case_code",
    "classification_label",
    "phase_code",
    "self_locking",
    "State",
    "Transition",
    "UnitAnalysis",
    "analyze_unit",
    "transitions",
    "EnergySurface",
    "Path",
    "energy_surface",
    "tension_paths",
    "torsion_paths",
    "BarrierMap",
    "PhaseDiagram",
    "barrier_map",
    "phase_diagram",
    "InfeasibleDesignError",
    "FabricationError",
    "VerificationError",
    "SpecError",
    "TargetSurface",
    "Tessellation",
    "DesignResult",
    "solve",
    "CompressionPath",
    "compression_path",
    "reduced_energy",
]
