"""cko: design and fabrication of conical Kresling origami (CKO).

The science follows L. Lu et al., "Conical Kresling origami and its
applications to curvature and energy programming"; equation numbers in
docstrings are the paper's, and ``docs/model.md`` derives every closed form
the code uses from them.

The package is laid out by stage of the data flow (``docs/architecture.md``)::

    spec -> cko.design -> Tessellation -> checks -> cko.fabrication -> files
             (uses cko.model, the unit)                  (exchange/: formats)
    cko.pipeline: catalogs, batch entries, summary, the CLI

and every public name is also here, in one flat namespace (``cko.solve``,
``cko.analyze_unit``, ``cko.fabricate``, ...).  The fabrication names are
imported on first use, so ``import cko`` does not load matplotlib, ezdxf,
trimesh or manifold3d.

Conventions, stated once: lengths in any consistent unit (results scale with
them), angles in radians, energies dimensionless ``Ubar = U / (EA c)``.
"""

from .errors import CkoError, InvalidParameterError, InvalidUnitError
from .model.unit import Units, flat_cell, is_valid_unit, ring_radius, valley_length
from .model.energy import (bar_balance, crease_lengths, crease_lengths_sq, energy, energy_bar,
                     energy_gradient, energy_hessian)
from .model.folded_flat import folded_flat_stationary_points, folded_flat_twist
from .model.states import KINDS, StateSet, balance_height, saddle_point, stable_states, zero_energy_states
from .model.classify import CASES, PHASES, case_code, classification_label, phase_code, self_locking
from .model.analysis import State, Transition, UnitAnalysis, analyze_unit, transitions
from .model.landscape import EnergySurface, Path, energy_surface, tension_paths, torsion_paths
from .model.phase import BarrierMap, PhaseDiagram, barrier_map, phase_diagram
from .errors import FabricationError, InfeasibleDesignError, SpecError, VerificationError
from .design.surface import TargetSurface
from .design.tessellation import Tessellation
from .design import DesignResult, solve
from .design.compression import CompressionPath, compression_path, reduced_energy

__version__ = "0.1.0"

#: Public names of the fabrication and pipeline stages, imported on first use (PEP 562).
_LAZY = {
    "fabricate": "cko.fabrication.fabricate",
    "fabricate_design": "cko.fabrication.fabricate",
    "FabricationOptions": "cko.fabrication.fabricate",
    "FabricationResult": "cko.fabrication.fabricate",
    "CreasePattern": "cko.fabrication.crease_pattern",
    "crease_pattern": "cko.fabrication.crease_pattern",
    "Solid": "cko.fabrication.solid",
    "SolidOptions": "cko.fabrication.solid",
    "make_solid": "cko.fabrication.solid",
    "FORMATS": "cko.fabrication.exchange.formats",
    "write_dxf": "cko.fabrication.exchange.dxf",
    "DxfOptions": "cko.fabrication.exchange.dxf",
    "write_fold": "cko.fabrication.exchange.fold",
    "write_solid": "cko.fabrication.exchange.stl",
    "load_catalogs": "cko.pipeline.catalog",
    "simulate": "cko.simulation.simulate",
    "NodalModel": "cko.simulation",
    "state_stability": "cko.simulation",
}


def __getattr__(name):
    """The fabrication and pipeline names of :data:`_LAZY`, imported on first use."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cko' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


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
] + list(_LAZY)
