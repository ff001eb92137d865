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
for a job, whether it draws the crease pattern).  A format's module is imported
only when the format is written, so a job that writes no solid never imports
trimesh or manifold3d.  A job writes the formats of its ``outputs``
(:func:`default_outputs` unless the user chose, ``cko fabricate --outputs``);
the crease pattern is built only when one of them draws it, so a pattern too
big for the sheet does not stop ``--outputs stl``.

Examples
--------
>>> list(FORMATS)
['dxf', 'svg', 'pdf', 'fold', 'preview', 'stl', '3mf']
>>> FORMATS["dxf"].owns("crease_pattern_2.dxf"), FORMATS["3mf"].owns("model.3mf")
(True, True)
>>> parse_outputs("default,pdf")
('dxf', 'svg', 'pdf', 'fold', 'preview', 'stl', '3mf')
>>> is_output_name("../model.stl")
False
"""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass, field

__all__ = ["FabricationJob", "Written", "Format", "FORMATS", "default_outputs", "parse_outputs", "is_output_name"]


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
    outputs : tuple of str
        The formats asked for (names of :data:`FORMATS`): ``options.outputs`` when the user chose them
        (then a format that cannot be written is an error, not skipped), else :func:`default_outputs`.
    workers : int
        Processes a format may share its files out over (:func:`~cko.fabrication.workers.ordered_map`: the DXF and
        SVG sheets); 1 while another process makes the solid.
    cache : dict
        What several formats of the job share (the solid of ``stl`` and ``3mf``), made by the first.

    ``pattern`` is None when no format of ``outputs`` draws the crease pattern.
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
    outputs: tuple = ()
    workers: int = 1
    cache: dict = field(default_factory=dict, compare=False, repr=False)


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
    regular expression of the file ``names`` it writes, a ``description``, ``wanted(job)`` (besides
    being among the job's outputs), ``after_design``: the extension of a file named after the design it
    also writes (``"fold"``: ``<design>.fold``), or None, ``draws_pattern``: whether it needs the crease
    pattern, ``function``: the name of its writer in ``module``, ``default``: whether it is written
    when the user does not choose the outputs, and ``prepare``: the name of the function of ``module``
    that builds, once per job, what this format shares with others (the solid of ``stl`` and ``3mf``, in
    ``job.cache``), returning its :class:`Written` (the checks of what it built), or None.  Formats that
    share it may then be written side by side (:func:`~cko.fabrication.fabricate.fabricate_design`)."""

    name: str
    module: str
    names: str
    description: str
    wanted: object = None
    after_design: str = None
    draws_pattern: bool = True
    function: str = "write"
    default: bool = True
    prepare: str = None

    def write(self, job, directory):
        """Write this format's files of ``job`` into ``directory``: :class:`Written`."""
        return getattr(importlib.import_module(self.module), self.function)(job, directory)

    def prepared(self, job):
        """Build what this format shares (its ``prepare``) for ``job``: :class:`Written`, the checks of what
        was built (nothing when it was built already or the format shares nothing)."""
        if self.prepare is None:
            return Written([], [])
        return getattr(importlib.import_module(self.module), self.prepare)(job)

    def is_wanted(self, job):
        """Whether ``job`` asks for this format: among its ``outputs`` and, if the format says when it is
        wanted, wanted."""
        return self.name in job.outputs and (self.wanted is None or bool(self.wanted(job)))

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
    Format("pdf", "cko.fabrication.exchange.pdf", r"crease_pattern\.pdf",
           "print-and-fold PDF, 1:1, every sheet tiled onto A4 or Letter pages", default=False),
    Format("fold", "cko.fabrication.exchange.fold", r"pattern\.fold",
           "FOLD 1.2 crease pattern and folded form, mm (pattern.fold and <design>.fold)", after_design="fold"),
    Format("preview", "cko.fabrication.exchange.previews", r"pattern\.svg|model\.svg",
           "SVG previews of the pattern and of the model, mm"),
    Format("stl", "cko.fabrication.exchange.stl", r"model\.stl",
           "3D-printable solid, binary STL, mm", _solid_wanted, draws_pattern=False, prepare="prepare_solid"),
    Format("3mf", "cko.fabrication.exchange.stl", r"model\.3mf",
           "3D-printable solid, 3MF named after the design, mm", _solid_wanted, draws_pattern=False,
           function="write_3mf", prepare="prepare_solid"),
)}

def default_outputs():
    """The formats ``cko fabricate`` writes unless told otherwise: every format of :data:`FORMATS` but the
    print-and-fold PDF (the solid's only when a solid is made, the 3MF only where trimesh can re-read it)."""
    return tuple(name for name, f in FORMATS.items() if f.default)


def _output_groups():
    """Words of ``outputs`` that stand for several formats."""
    return {"default": default_outputs(), "all": tuple(FORMATS)}


def parse_outputs(value):
    """The formats of the fabrication option ``outputs``: a tuple of names of :data:`FORMATS`, in their order.

    ``value`` is a comma-separated string (``"dxf,stl"``) or a list of names; ``"default"``
    (:func:`default_outputs`) and ``"all"`` stand for several; ``None`` is :func:`default_outputs`.

    Raises
    ------
    FabricationError
        Not a string or list of strings, empty, or a name that is no format.
    """
    from ...errors import FabricationError
    from ...inputs import shorten

    if value is None:
        return default_outputs()
    groups = _output_groups()
    choices = ", ".join(list(FORMATS) + list(groups))
    words = value.split(",") if isinstance(value, str) else value
    if not isinstance(words, (list, tuple)) or not all(isinstance(w, str) for w in words):
        raise FabricationError(f"fabrication option 'outputs' must be a comma-separated list of {choices}; got "
                               f"{shorten(value)}")
    chosen = set()
    for word in (w.strip().lower() for w in words):
        if word in groups:
            chosen.update(groups[word])
        elif word in FORMATS:
            chosen.add(word)
        elif word:
            raise FabricationError(f"fabrication option 'outputs': {shorten(word)} is not an output (choose from "
                                   f"{choices})")
    if not chosen:
        raise FabricationError(f"fabrication option 'outputs' is empty (choose from {choices})")
    return tuple(name for name in FORMATS if name in chosen)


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
