"""The statuses of a batch's records: one enumeration, :class:`Status`.

Every record a batch writes -- ``design.json`` (:func:`cko.pipeline.batch.solve_entry`),
``fabrication.json`` (:func:`cko.fabrication.fabricate.fabricate`,
:func:`cko.pipeline.batch.fabricate_entry`), ``analysis.json``
(:func:`cko.pipeline.batch.analyze_entry`) -- and every row of a summary
(:mod:`cko.pipeline.summary`) has a ``status``, one of these.  A member is a
``str`` and renders as its value everywhere (``json.dumps``, ``str``, ``format``,
``repr``, CSV, HTML), so the files hold the plain strings they always did.

Examples
--------
>>> import json
>>> json.dumps({"status": Status.CHECK_FAILED})
'{"status": "check failed"}'
>>> Status("ok") is Status.OK, Status.OK == "ok", f"{Status.SKIPPED}"
(True, True, 'skipped')
>>> [s.value for s in Status]
['ok', 'check failed', 'infeasible', 'invalid', 'fabrication refused', 'error', 'skipped']
"""

from __future__ import annotations

import enum

__all__ = ["Status", "NOT_MADE"]


class Status(str, enum.Enum):
    """What became of one entry of a batch; iteration order is the order a summary lists them.

    ``OK`` (``"ok"``)
        Made, and every check passed.  Set by ``solve_entry``, ``analyze_entry``,
        ``fabricate_entry`` and ``fabricate`` (its ``fabrication.json``).
    ``CHECK_FAILED`` (``"check failed"``)
        Made, but a check failed (the record's ``reason`` names it): ``solve_entry``
        (a design check), ``fabricate_entry`` (a file failed its verification; nothing
        was moved into place).
    ``INFEASIBLE`` (``"infeasible"``)
        No design satisfies the spec (:class:`~cko.errors.InfeasibleDesignError`):
        ``solve_entry``.
    ``INVALID`` (``"invalid"``)
        The spec or unit is refused (any other :class:`~cko.errors.CkoError`):
        ``solve_entry``, ``analyze_entry``.
    ``FABRICATION_REFUSED`` (``"fabrication refused"``)
        The files cannot be made as asked (a fabrication option out of range, a piece
        larger than the sheet, an unreadable ``design.json``): ``fabricate_entry``.
    ``ERROR`` (``"error"``)
        An unexpected exception, a bug in cko (the reason names it; the traceback is in
        the entry's log): any of the entry functions.
    ``SKIPPED`` (``"skipped"``)
        Nothing to fabricate: the design was not made (:data:`NOT_MADE`):
        ``fabricate_entry``; a summary row of a design never fabricated.
    """

    OK = "ok"
    CHECK_FAILED = "check failed"
    INFEASIBLE = "infeasible"
    INVALID = "invalid"
    FABRICATION_REFUSED = "fabrication refused"
    ERROR = "error"
    SKIPPED = "skipped"

    # the value in every rendering: a record holds a status where it held the string
    def __str__(self):
        return self.value

    def __format__(self, spec):
        return format(self.value, spec)

    def __repr__(self):
        return repr(self.value)


#: Statuses of a ``design.json`` whose design was not made (nothing to fabricate).
NOT_MADE = (Status.INFEASIBLE, Status.INVALID, Status.ERROR)
