"""The project's error hierarchy.

Every error raised on purpose by ``cko`` derives from :class:`CkoError`; each
subclass also inherits the matching builtin, so callers may catch either
``cko.InvalidUnitError`` or plain ``ValueError`` (the pattern of ezdxf's
``DXFValueError``).
"""

from __future__ import annotations

__all__ = ["CkoError", "InvalidUnitError", "InvalidParameterError", "SpecError", "InfeasibleDesignError",
           "FabricationError", "VerificationError", "BusyError", "OutputError"]


class CkoError(Exception):
    """Root of all errors raised by ``cko``."""


class InvalidParameterError(CkoError, ValueError):
    """A parameter has a value outside its documented range.

    The message names the parameter, its value and the violated condition.
    """


class InvalidUnitError(InvalidParameterError):
    """The parameters ``(n, a, b, c, beta)`` do not describe a valid CKO unit.

    Raised when ``n < 3``, a length is not positive, ``beta`` is outside
    ``(0, pi)``, or the flat quadrilateral cell does not exist or is not
    convex.
    """


class SpecError(CkoError, ValueError):
    """A design spec is malformed; the message names the design and the field."""


class InfeasibleDesignError(CkoError, ValueError):
    """No design satisfies the spec; the message names the layer and the condition."""


class FabricationError(CkoError, ValueError):
    """A fabrication request cannot be met (a bad option, a piece larger than the sheet).

    The message names the option or piece and says what would work.
    """


class VerificationError(CkoError, RuntimeError):
    """A written fabrication file failed its verification (it is removed, not left behind)."""


class BusyError(CkoError, RuntimeError):
    """Another ``cko`` process holds the lock of the output directory (nothing was written)."""


class OutputError(CkoError, OSError):
    """An output directory or file cannot be written (read-only, a file where a directory should be, full disk).

    The message names the path and the system's reason.
    """
