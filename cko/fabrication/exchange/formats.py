"""The registry of file formats and the one signature every format's writer has.

Every format is one module of :mod:`cko.fabrication.exchange` with a function

``write(job, directory) -> Written``

that writes the format's files for a :class:`FabricationJob` into
``directory`` (an existing, private work directory), verifies each file by
reading it back, and returns what it wrote: the paths, the verifications
(:class:`cko.check.Check`, every one passed, or the writer raised
:class:`~cko.errors.VerificationError`) and notes for the maker.
:func:`cko.fabrication.fabricate.fabricate_design` loops over
:data:`FORMATS` and moves the files into place only when every check of every
format passed.

Adding a format is one module with ``write`` and one line in :data:`FORMATS`
(its name, its module, the names of the files it writes, whether it is wanted
for a job).  A format's module is imported only when the format is written,
so a job that writes no solid never imports trimesh or manifold3d.

Examples
--------
>>> list(FORMATS)
['dxf', 'svg', 'fold', 'preview', 'stl']
>>> FORMATS["dxf"].owns("crease_pattern_2.dxf"), FORMATS["stl"].owns("model.3mf")
(True, True)
>>> is_output_name("../model.stl")
False
"""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass, field

__all__ = ["FabricationJob", "Written", "Format", "FORMATS", "is_output_name"]


@dataclass(frozen=True)
class FabricationJob:
    """Everything a format's writer may use: one design at one scale and state.

    Parameters
    ----------
    tessellation : cko.design.tessellation.Tessellation
        The design.
    pattern : cko.fabrication.crease_pattern.CreasePattern
        Its crease pattern (mm), built and checked once for all formats.
    geometry : cko.design.mesh.LazyGeometry
        The shared 3D geometry of ``tessellation`` (each piece built on first use).
    name : str
        Design name, for titles.
    scale_mm : float
        Millimetres per design length unit.
    states : int
        State of the FOLD folded form and of the solid (1 deployed, 2 folded).
    options : cko.fabrication.fabricate.FabricationOptions
        Every fabrication option (``options.dxf`` for the DXF writer).
    solid_mode : str
        ``"shell"``, ``"hinged"``, ``"truss"`` or ``"none"``.
    solid_options : cko.fabrication.solid.SolidOptions or None
        The solid's options (``None``: no solid is made).
    """

    tessellation: object
    pattern: object
    geometry: object
    name: str
    scale_mm: float
    states: int
    options: object
    solid_mode: str = "none"
    solid_options: object = None


@dataclass(frozen=True)
class Written:
    """What a writer made: ``paths`` (str, in order), ``checks`` (every :class:`~cko.check.Check`
    of the files, all passed) and ``notes`` (str: advice for the maker)."""

    paths: list
    checks: list
    notes: list = field(default_factory=list)

    def __add__(self, other):
        return Written(self.paths + other.paths, self.checks + other.checks, self.notes + other.notes)


@dataclass(frozen=True)
class Format:
    """One file format: its ``name``, the ``module`` whose ``write(job, directory)`` writes it, the
    regular expression of the file ``names`` it writes, a ``description``, ``wanted(job)`` and
    ``after_design``: the extension of a file named after the design it also writes (``"fold"``:
    ``<design>.fold``), or None."""

    name: str
    module: str
    names: str
    description: str
    wanted: object = None
    after_design: str = None

    def write(self, job, directory):
        """Write this format's files of ``job`` into ``directory``: :class:`Written`."""
        return importlib.import_module(self.module).write(job, directory)

    def is_wanted(self, job):
        """Whether ``job`` asks for this format (default: always)."""
        return True if self.wanted is None else bool(self.wanted(job))

    def owns(self, name, design=None):
        """Whether the plain file name ``name`` is one this format writes (for the design named ``design``:
        only that design's own ``<design>.<after_design>``, never another file of that extension)."""
        if not isinstance(name, str):
            return False
        if design is not None and self.after_design and name == f"{design}.{self.after_design}":
            return True
        return re.fullmatch(self.names, name) is not None


def _solid_wanted(job):
    return job.solid_options is not None


#: Every format ``cko fabricate`` writes, in the order it writes them.
FORMATS = {f.name: f for f in (
    Format("dxf", "cko.fabrication.exchange.dxf", r"crease_pattern(_[1-9][0-9]{0,5})?\.dxf",
           "laser-cutter crease pattern, one file per sheet, mm"),
    Format("svg", "cko.fabrication.exchange.svg", r"crease_pattern(_[1-9][0-9]{0,5})?\.svg",
           "SVG crease pattern for SVG-driven cutters, one file per sheet, true size in mm"),
    Format("fold", "cko.fabrication.exchange.fold", r"pattern\.fold",
           "FOLD 1.2 crease pattern and folded form, mm (pattern.fold and <design>.fold)", after_design="fold"),
    Format("preview", "cko.fabrication.exchange.previews", r"pattern\.svg|model\.svg",
           "SVG previews of the pattern and of the model, mm"),
    Format("stl", "cko.fabrication.exchange.stl", r"model\.stl|model\.3mf",
           "3D-printable solid, binary STL and 3MF, mm", _solid_wanted),
)}


def is_output_name(name, design=None):
    """Whether ``name`` is a plain file name some format of :data:`FORMATS` writes (for the design named
    ``design``, whose ``<design>.fold`` is one).

    Examples
    --------
    >>> [is_output_name(x) for x in ("model.stl", "crease_pattern_2.dxf", "../model.stl", "/tmp/pattern.png")]
    [True, True, False, False]
    >>> is_output_name("vase.fold"), is_output_name("vase.fold", design="vase"), is_output_name("x.fold", "vase")
    (False, True, False)
    """
    return any(f.owns(name, design) for f in FORMATS.values())
