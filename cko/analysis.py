"""One unit, analysed: classification, stable states, saddle and barrier.

:func:`analyze_unit` is the Python API behind ``cko analyze``; its
:meth:`UnitAnalysis.to_dict` is the JSON contract of the CLI.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from .classify import CASES, case_code, classification_label, self_locking
from .energy import energy_bar, energy_gradient, energy_hessian
from .states import KINDS, StateSet, folded_flat_stationary_points, stable_states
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
        :func:`cko.classify.classification_label`).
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
        For a bistable unit: lowest saddle energy on a path joining the two
        states minus the lower state's energy (``U/(EA c)``); it equals
        ``Ubar(h0, phi0)`` for two zero-energy states (figure 7).
    transitions : list of Transition
        Every pair of stable states joined directly over a saddle.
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


def _index_one_points(units: Units, states: StateSet):
    """Saddles whose unstable direction can join two different stable states.

    ``(h0, phi0)`` when it is a saddle, and roots of (2.10) on ``h = 0`` that
    are maxima along ``phi`` but minima along ``h``.  Folded-flat points that
    are unstable along ``h`` only join a state with its mirror image at
    ``-h``, the same physical state, and are left out.
    """
    pts = []
    if not np.isnan(states.saddle_h):
        pts.append((float(states.saddle_h), float(states.saddle_phi)))
    for p in np.ravel(folded_flat_stationary_points(units)):
        if np.isnan(p):
            continue
        hh, _, pp = energy_hessian(units, 0.0, p)
        if hh > 0 and pp < 0:
            pts.append((0.0, float(p)))
    return pts


def _descend(units: Units, x0, hmax):
    """Bounded quasi-Newton descent of ``Ubar`` from ``x0 = (h, phi)``."""
    c = float(units.c)

    def fun(x):
        h, p = x[0] * c, x[1]
        gh, gp = energy_gradient(units, h, p)
        return float(energy_bar(units, h, p)), np.array([float(gh) * c, float(gp)])

    res = minimize(fun, [x0[0] / c, x0[1]], jac=True, method="L-BFGS-B",
                   bounds=[(0.0, hmax / c), (0.0, float(units.phi_s))],
                   options=dict(ftol=1e-300, gtol=1e-14, maxiter=20_000))
    return res.x[0] * c, res.x[1]


def transitions(units: Units, states: StateSet):
    """Pairs of stable states joined by the unstable manifold of a saddle.

    From each saddle of :func:`_index_one_points` the energy is descended on
    both sides of its unstable eigenvector; the two ends are matched to the
    stable states.  Returns a list of :class:`Transition`.
    """
    c = float(units.c)
    hmax = 1.1 * max(c, float(units.d))
    stable = [(float(h), float(p)) for h, p, k in zip(states.h, states.phi, states.kind) if k >= 0]
    out = []
    for hs, ps in _index_one_points(units, states):
        hh, hp, pp = (float(x) for x in energy_hessian(units, hs, ps))
        # Hessian in scaled coordinates (h/c, phi); eigenvector of the negative eigenvalue.
        w, V = np.linalg.eigh(np.array([[hh * c * c, hp * c], [hp * c, pp]]))
        v = V[:, 0]
        ends = []
        for sign in (1.0, -1.0):
            step = 1e-3 * sign * v
            x0 = (max(hs + step[0] * c, 1e-6 * c), min(max(ps + step[1], 0.0), float(units.phi_s)))
            h, p = _descend(units, x0, hmax)
            dist = [abs(h - hk) / c + abs(p - pk) for hk, pk in stable]
            ends.append(int(np.argmin(dist)) if dist and min(dist) < 1e-4 else None)
        if None not in ends and ends[0] != ends[1]:
            i, j = sorted(ends)
            out.append(Transition(i, j, State(hs, ps, float(energy_bar(units, hs, ps)))))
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
    trans = transitions(units, s) if len(stable) >= 2 else []
    barrier = None
    if len(stable) == 2:
        joins = [t.saddle.energy for t in trans if (t.first, t.second) == (0, 1)]
        if joins:
            barrier = min(joins) - min(x.energy for x in stable)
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
