"""The previews' format: ``pattern.svg`` (the crease pattern) and ``model.svg`` (the model), verified.

The drawings are :func:`cko.fabrication.preview.pattern_svg` and
:func:`cko.fabrication.preview.model_svg`.  Each file is read back with an
XML parser before it counts as written: an ``<svg>`` root with a positive
view box, and every crease (pattern) or facet triangle (model) drawn once.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET

from ...check import Check
from ...errors import VerificationError
from ...files import atomic_path
from .formats import Written

__all__ = ["write", "write_previews", "read_svg", "drawn_counts"]

_NS = "{http://www.w3.org/2000/svg}"


def read_svg(path):
    """The root element of the SVG file ``path``, or ``None`` if it is not an SVG with a positive view box."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return None
    try:
        box = [float(x) for x in root.get("viewBox", "").split()]
    except ValueError:
        return None
    if root.tag != _NS + "svg" or len(box) != 4 or min(box[2:]) <= 0:
        return None
    return root


def drawn_counts(root):
    """``(creases, facets)`` drawn in an SVG preview: subpaths of its crease paths, and its polygons."""
    creases = sum(len(re.findall("M", p.get("d", ""))) for p in root.iter(_NS + "path")
                  if "crease" in p.get("class", "").split())
    return creases, sum(1 for _ in root.iter(_NS + "polygon"))


def write(job, directory):
    """The previews' writer (:mod:`~cko.fabrication.exchange.formats`): ``pattern.svg`` and ``model.svg``.

    :func:`write_previews` of the job's pattern, tessellation and shared geometry.
    """
    return write_previews(job.pattern, job.tessellation, directory, scale_mm=job.scale_mm, geometry=job.geometry)


def write_previews(pattern, t, directory, *, scale_mm, geometry=None):
    """Write ``pattern.svg`` (crease pattern ``pattern``) and ``model.svg`` (tessellation ``t``) into ``directory``.

    Parameters
    ----------
    pattern : CreasePattern
    t : Tessellation
    directory : path
    scale_mm : float
        Millimetres per design length unit (the model; the pattern is in mm already).
    geometry : LazyGeometry or None
        The shared 3D geometry of ``t`` (default: a private one).

    Returns
    -------
    Written
        The two files and, for each, a check that it reads back as an SVG drawing every crease
        (``pattern.svg``) or every facet triangle of both states (``model.svg``) exactly once.

    Raises
    ------
    VerificationError
        A file is not such an SVG (it is removed).
    """
    from ...design.mesh import LazyGeometry
    from ..preview import model_svg, pattern_svg

    geometry = LazyGeometry(t) if geometry is None else geometry
    drawings = {"pattern.svg": lambda: pattern_svg(pattern),
                "model.svg": lambda: model_svg(t, scale_mm=scale_mm, geometry=geometry)}
    expected = {"pattern.svg": (sum(int(p.crease.sum()) for p in pattern.pieces), 0),
                "model.svg": (0, sum(len(geometry.facet_mesh(s).faces) for s in (1, 2)))}
    out = Written([], [])
    for fname, draw in drawings.items():
        final = os.path.join(directory, fname)
        with atomic_path(final) as tmp:
            with open(tmp, "w") as f:
                f.write(draw())
            root = read_svg(tmp)
            want = expected[fname]
            drawn = None if root is None else drawn_counts(root)
            what = "creases" if want[0] else "facet triangles"
            off = float("inf") if drawn is None else float(abs(drawn[0] - want[0]) + abs(drawn[1] - want[1]))
            check = Check(f"{fname}: {what} not drawn exactly once (count)", off == 0, off, 0)
            if not check.passed:
                raise VerificationError(f"{fname}: the preview does not read back as an SVG drawing its "
                                        f"{want[0] + want[1]} {what} once each")
        out = out + Written([final], [check])
    return out
