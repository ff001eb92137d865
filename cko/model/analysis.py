"""One unit, analysed: classification, stable states, saddle and barrier.

:func:`analyze_unit` is the Python API behind ``cko analyze``; its
:meth:`UnitAnalysis.to_dict` is the JSON contract of the CLI.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from .classify import CASES, case_code, classification_label, self_locking
from .states import KINDS, StateSet, stable_states
from .unit import Units

__all__ = ["State", "Transition", "UnitAnalysis", "analyze_unit", "transitions"]


@dataclass(frozen=True)
class State:
    """A state ``(h, phi)``: height (length units), twist (radians), ``Ubar`` and kind."""

    h: float
    phi: float
    energy: float
    kind: str = "saddle"

    def to_dict(self, kind=True):
        d = {"h": self.h, "phi": self.phi, "energy": self.energy}
        if kind:
            d["kind"] = self.kind
        return d


@dataclass(frozen=True)
class Transition:
    """Two stable states (indices) joined over a saddle of energy ``saddle.energy``."""

    first: int
    second: int
    saddle: State


@dataclass(frozen=True)
class UnitAnalysis:
    """Everything section 2 says about one unit.

    Attributes
    ----------
    n, a, b, c, beta, d, lam : the unit and its derived ``d`` (2.1) and ``lambda``.
    classification : str
        e.g. ``"bistable: two zero-energy states"`` (see
        :func:`cko.model.classify.classification_label`).
    case : str or None
        ``"1"``, ``"2"``, ``"3(i)"``, ``"3(ii)"``, ``"3(iii)"``; None when the
        unit has no zero-energy state.
    flags : dict
        ``flat_foldable`` (``c = c_fs``), ``isosceles_trapezoid``,
        ``self_locking`` (remark 2.1).
    stable_states : list of State
        Sorted by twist.
    saddle : State or None
        ``(h0, phi0)`` when it is a saddle point.
    barrier : float or None
        For a bistable unit: the energy of the lowest pass between the two
        states minus the lower state's energy (``U/(EA c)``); it equals
        ``Ubar(h0, phi0)`` for two zero-energy states (figure 7).
    transitions : list of Transition
        Neighbouring stable states and the pass between them.
    """

    n: int
    a: float
    b: float
    c: float
    beta: float
    d: float
    lam: float
    classification: str
    case: str | None
    flags: dict
    stable_states: list
    saddle: State | None
    barrier: float | None
    transitions: list = field(default_factory=list)

    def to_dict(self):
        """The JSON object of ``cko analyze --json`` (angles radians, energies ``U/(EA c)``)."""
        return {
            "n": self.n, "a": self.a, "b": self.b, "c": self.c, "beta": self.beta,
            "d": self.d, "lambda": self.lam,
            "classification": self.classification, "case": self.case,
            "flags": dict(self.flags),
            "stable_states": [s.to_dict() for s in self.stable_states],
            "saddle": None if self.saddle is None else self.saddle.to_dict(kind=False),
            "barrier": self.barrier,
        }


def transitions(states: StateSet):
    """Neighbouring stable states (by twist) and the lowest pass between them.

    The pass is exact (see :func:`cko.model.states._passes`).  Returns a list of
    :class:`Transition` for one unit.
    """
    out = []
    for k in range(int(states.count) - 1):
        e = float(states.pass_energy[k])
        if np.isnan(e):
            continue
        p = float(states.pass_phi[k])
        # the pass is the saddle (h0, phi0) or a folded-flat point (h = 0)
        h = float(states.saddle_h) if p == float(states.saddle_phi) else 0.0
        out.append(Transition(k, k + 1, State(h, p, e)))
    return out


def analyze_unit(n, a, b, c, beta) -> UnitAnalysis:
    """Analyse one CKO unit (section 2 of the paper).

    Parameters
    ----------
    n : int
        Cells per layer (>= 3).
    a, b, c : float
        Top edge, bottom edge, mountain crease (length units).
    beta : float
        Angle between bottom edge and mountain crease (radians).

    Returns
    -------
    UnitAnalysis

    Raises
    ------
    InvalidUnitError
        For an invalid unit (also a ``ValueError``).

    Examples
    --------
    >>> r = analyze_unit(6, 1.0, 2.0, 5.0, 1.5)   # figure 5
    >>> r.classification, r.case
    ('bistable: two zero-energy states', '2')
    >>> round(r.saddle.h, 4), round(r.barrier, 6)
    (4.6216, 0.001111)
    """
    units = Units(n, a, b, c, beta)
    s = stable_states(units)
    stable = [State(float(h), float(p), float(e), KINDS[k])
              for h, p, e, k in zip(s.h, s.phi, s.energy, s.kind) if k >= 0]
    case = int(case_code(units))
    saddle = None if np.isnan(s.saddle_h) else State(float(s.saddle_h), float(s.saddle_phi), float(s.saddle_energy))
    trans = transitions(s)
    barrier = None if np.isnan(s.barrier) else float(s.barrier)
    return UnitAnalysis(
        n=int(units.n), a=float(units.a), b=float(units.b), c=float(units.c), beta=float(units.beta),
        d=float(units.d), lam=float(units.lam),
        classification=classification_label([x.kind for x in stable]),
        case=None if case < 0 else CASES[case],
        flags={
            "flat_foldable": bool(units.is_flat_foldable),
            "isosceles_trapezoid": bool(units.is_trapezoid),
            "self_locking": bool(self_locking(units, s)),
        },
        stable_states=stable, saddle=saddle, barrier=barrier, transitions=trans,
    )
