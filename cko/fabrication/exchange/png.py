"""The previews' format: ``pattern.png`` (the crease pattern) and ``model.png`` (the model), verified.

The drawings are :func:`cko.fabrication.preview.plot_pattern` and
:func:`cko.fabrication.preview.plot_model`; each file is read back (its PNG
signature and header) before it counts as written.
"""

from __future__ import annotations

import os
import struct

from ...check import Check
from ...errors import VerificationError
from ...files import atomic_path
from .formats import Written

__all__ = ["write", "png_size"]

_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path):
    """``(width, height)`` in pixels of the PNG file ``path``, or ``None`` if it is not a PNG.

    Reads the signature and the IHDR chunk (the first 24 bytes).
    """
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != _SIGNATURE or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def write(job, directory):
    """The previews' writer (:mod:`~cko.fabrication.exchange.formats`): ``pattern.png`` and ``model.png``.

    Returns
    -------
    Written
        The two files and, for each, a check that it reads back as a non-empty PNG.

    Raises
    ------
    VerificationError
        A file is not a PNG with a positive size (it is removed).
    """
    from ..preview import plot_model, plot_pattern

    drawings = {"pattern.png": lambda path: plot_pattern(job.pattern, path),
                "model.png": lambda path: plot_model(job.tessellation, path, scale_mm=job.scale_mm,
                                                     geometry=job.geometry)}
    out = Written([], [])
    for fname, draw in drawings.items():
        final = os.path.join(directory, fname)
        with atomic_path(final) as tmp:
            draw(tmp)
            size = png_size(tmp)
            check = Check(f"{fname}: a PNG image (pixels)", size is not None and min(size) > 0,
                          0 if size is None else size[0] * size[1], 1)
            if not check.passed:
                raise VerificationError(f"{fname}: the preview is not a PNG image")
        out = out + Written([final], [check])
    return out
