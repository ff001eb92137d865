"""The :class:`Check` record: one named, measured verification, used by every stage.

Design checks (:mod:`cko.design.checks`), the crease pattern's checks
(:mod:`cko.fabrication.crease_pattern`), every file format's verification
(:mod:`cko.fabrication.exchange`) and the solids' checks
(:mod:`cko.fabrication.solid.verify`) all return ``Check`` records, and
``design.json`` stores them as ``{"name", "passed", "value", "tolerance"}``.
This module depends on nothing else in cko.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

__all__ = ["Check", "failed", "tagged"]


@dataclass(frozen=True)
class Check:
    """One verification: its ``name``, whether it ``passed``, the measured ``value`` and its ``tolerance``.

    Parameters
    ----------
    name : str
        What was checked, with the unit of ``value`` where it has one
        (e.g. ``"max crease length error (mm)"``).
    passed : bool
    value : float
        The measured worst case.
    tolerance : float
        The bound ``value`` must not exceed (for a margin: fall below).

    Examples
    --------
    >>> c = Check("max ring error (mm)", 3e-9 < 1e-6, 3e-9, 1e-6)
    >>> c.passed, c.to_dict()["tolerance"]
    (True, 1e-06)
    """

    name: str
    passed: bool
    value: float
    tolerance: float

    def __post_init__(self):
        object.__setattr__(self, "passed", bool(self.passed))
        object.__setattr__(self, "value", float(self.value))
        object.__setattr__(self, "tolerance", float(self.tolerance))

    def to_dict(self):
        """The record as design.json stores it: ``{"name", "passed", "value", "tolerance"}``."""
        return asdict(self)


def failed(checks):
    """The checks of ``checks`` that did not pass, in order."""
    return [c for c in checks if not c.passed]


def tagged(check, prefix):
    """``check`` renamed ``"<prefix>: <name>"`` (e.g. the file a verification is of)."""
    return replace(check, name=f"{prefix}: {check.name}")
