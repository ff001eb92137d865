"""Stability classification of section 2(b) and figure 4.

The *classification* counts and names the stable states actually found by
:func:`cko.model.states.stable_states`; the *case* (1, 2, 3(i), 3(ii), 3(iii)) is
the paper's geometric criterion, comparing the folded-flat twist ``phi_f``
(the stationary point of the folded-flat energy (2.10),
:func:`cko.model.folded_flat.folded_flat_twist` with ``stationary=True``; see
``docs/model.md``) with ``phi_s``, ``phi0``, ``phi1`` and ``phi2``.  The
cases presuppose a zero-energy state; where there is none the case is
``None`` and the classification says the paper's cases do not apply.
"""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from .folded_flat import folded_flat_twist
from .states import FOLDED, KINDS, ZERO, StateSet, zero_energy_states
from .unit import Units

__all__ = [
    "PHASES",
    "CASES",
    "phase_code",
    "case_code",
    "classification_label",
    "self_locking",
]

#: Phase codes of :func:`phase_code` (the regions of figure 4).
PHASES = (
    "invalid cell",
    "monostable (one zero-energy state)",
    "bistable (two zero-energy states)",
    "bistable (zero-energy and folded-flat states)",
    "other, with a zero-energy state",
    "no zero-energy state",
)

#: Case labels of :func:`case_code`; code -1 is "does not apply".
CASES = ("1", "2", "3(i)", "3(ii)", "3(iii)")


def phase_code(states: StateSet):
    """Region of figure 4 for each unit, as an index into :data:`PHASES` (>= 1).

    Code 0 (invalid cell) is assigned by callers that mask invalid cells.
    """
    nz = states.count_kind(ZERO)
    nf = states.count_kind(FOLDED)
    count = states.count
    code = np.full(count.shape, 4, dtype=np.int8)
    code[nz == 0] = 5
    code[(nz == 1) & (count == 1)] = 1
    code[(nz == 2) & (count == 2)] = 2
    code[(nz == 1) & (nf == 1) & (count == 2)] = 3
    return code


def case_code(units: Units):
    """The paper's case for each unit, as an index into :data:`CASES` (-1: none).

    Case 1: ``c = c_fs`` (to ``GEOMETRY_RTOL``); case 2: ``c > c_fs``; case 3:
    ``c < c_fs``, split by ``phi_f`` against ``phi0``, ``phi1``, ``phi2``:
    3(i) ``phi2 <= phi_f``, 3(ii) ``phi0 < phi_f < phi2``, 3(iii)
    ``phi1 <= phi_f <= phi0`` (ties within ``CASE_TWIST_ATOL`` go to 3(i) and 3(iii)).  ``-1`` where no
    zero-energy state exists.
    """
    units = units.normalized             # dimensionless result: compare in the natural length unit
    h, phi = zero_energy_states(units)
    has_zero = ~np.isnan(h[..., 0])
    pf = folded_flat_twist(units, stationary=True)
    p1 = np.where(np.isnan(phi[..., 0]), units.phi0, phi[..., 0])
    p2 = np.where(np.isnan(phi[..., 1]), p1, phi[..., 1])  # merged (lambda = 1): phi2 = phi1
    # phi2 may exist as an angle while h2^2 < 0; use the angle from (2.17) itself.
    p2 = np.where(np.isnan(phi[..., 1]) & has_zero, units.phi_s - p1, p2)
    atol = tol.CASE_TWIST_ATOL
    code = np.full(units.shape, -1, dtype=np.int8)
    ff = units.is_flat_foldable
    code = np.where(units.c > units.c_fs, 1, code)
    code = np.where((units.c < units.c_fs) & (pf >= p2 - atol), 2, code)
    code = np.where((units.c < units.c_fs) & (pf > units.phi0 + atol) & (pf < p2 - atol), 3, code)
    code = np.where((units.c < units.c_fs) & (pf <= units.phi0 + atol), 4, code)
    code = np.where(ff, 0, code)
    return np.where(has_zero, code, -1).astype(np.int8)


def self_locking(units: Units, states: StateSet):
    """A stable state sits at the locked twist ``phi_s`` (remark 2.1)."""
    at_lock = (states.kind >= 0) & (np.abs(states.phi - units.phi_s[..., None]) <= tol.ANGLE_ATOL)
    return np.any(at_lock, axis=-1)


def classification_label(kinds):
    """Sentence classifying one unit from the kinds of its stable states.

    Parameters
    ----------
    kinds : sequence of str
        Kinds of the unit's stable states (see :data:`cko.model.states.KINDS`).

    Examples
    --------
    >>> classification_label(["zero-energy", "zero-energy"])
    'bistable: two zero-energy states'
    >>> classification_label(["prestressed"])
    "monostable: one prestressed state (no zero-energy state: the paper's cases do not apply)"
    """
    count = len(kinds)
    word = {1: "monostable", 2: "bistable"}.get(count, f"multistable ({count} states)")
    numbers = {1: "one", 2: "two", 3: "three", 4: "four"}
    parts = []
    for kind in KINDS:
        k = sum(1 for x in kinds if x == kind)
        if k:
            parts.append(f"{numbers.get(k, str(k))} {kind} state{'s' if k > 1 else ''}")
    text = f"{word}: " + " and ".join(parts) if len(parts) <= 2 else f"{word}: " + ", ".join(parts)
    if "zero-energy" not in kinds:
        text += " (no zero-energy state: the paper's cases do not apply)"
    return text
