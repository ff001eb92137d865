"""``cko.fabrication.fabricate``: from a solved design to the files a maker takes to a machine.

Data flows one way: the design (``design.json`` of ``cko design``, or a
:class:`~cko.design.DesignResult`) -> tessellation -> crease pattern / facet
mesh / solid -> files.  Each output builds only the geometry it uses: the DXF
and FOLD files the flat pattern (built once; its mountain/valley from the fold
angles of one state), the FOLD folded form the 3D vertices of that state,
``model.svg`` the deployed and folded facet meshes, the STL/3MF the manifold
solid (only when a solid is wanted) from the facet mesh of its state.  The 3D
geometry lives in one :class:`~cko.design.mesh.LazyGeometry`: each piece is built on
first use and shared, never built twice.

Each file format is a module of :mod:`cko.fabrication.exchange` with one
signature, ``write(job, directory) -> Written`` (paths, checks, notes), and
one line in :data:`~cko.fabrication.exchange.formats.FORMATS`;
:func:`fabricate_design` builds the crease pattern once and loops over the
formats the job wants.  Files written into the design's directory:

``crease_pattern.dxf`` (or ``crease_pattern_<k>.dxf``, one per sheet)
    Laser-cutter DXF, mm (format ``dxf``, :mod:`cko.fabrication.exchange.dxf`).
``crease_pattern.svg`` (or ``crease_pattern_<k>.svg``)
    The same for SVG-driven cutters, true size (format ``svg``, :mod:`cko.fabrication.exchange.svg`).
``crease_pattern.pdf``
    Print-and-fold PDF, 1:1 on A4 or Letter pages (format ``pdf``, :mod:`cko.fabrication.exchange.pdf`):
    only when asked for (``outputs``).
``pattern.fold``, ``<design>.fold``
    FOLD 1.2 crease pattern + folded form (format ``fold``, :mod:`cko.fabrication.exchange.fold`).
``pattern.svg``, ``model.svg``
    SVG previews (format ``preview``, :mod:`cko.fabrication.exchange.previews`, drawn by :mod:`cko.fabrication.preview`).
``model.stl``, ``model.3mf``
    3D-printable solid, mm (formats ``stl`` and ``3mf``, :mod:`cko.fabrication.exchange.stl`, built by
    :mod:`cko.fabrication.solid`): by default for non-developable
    designs, which cannot be folded from one sheet.

The option ``outputs`` (``cko fabricate --outputs dxf,stl``) chooses the
formats; by default every one but the PDF
(:func:`~cko.fabrication.exchange.formats.default_outputs`).  The crease
pattern is laid out only when a chosen format draws it, so ``--outputs
stl,3mf`` makes the solid of a design whose pattern does not fit the sheet;
asking for ``stl`` or ``3mf`` of a developable design makes a shell unless
``solid`` says otherwise (``solid = "none"`` with them is refused).

``fabrication.json``
    The record of the run: ``files`` (the authoritative list of what
    fabricate wrote), ``options``, ``notes``, ``seconds`` (total) and
    ``seconds_by_output`` (``"crease pattern"`` and one entry per format), ``status``, ``reason``,
    ``checks_failed``.

Every file is built in a work directory (``DIR/.cko-tmp.<random>.fabricate``),
verified, and only when every check passed moved into place (a failed check
raises :class:`~cko.errors.VerificationError` and moves nothing); the
verifications are added to ``design.json``'s checks (tagged ``"stage":
"fabrication"``, replaced on every run) with a ``fabrication`` record of
options, files, notes and timings.  The run holds the directory's lock
(:func:`cko.files.directory_lock`): a second writer is refused with
:class:`~cko.errors.BusyError`.

Files are removed only if they are outputs of an earlier run: names listed
in ``fabrication.json`` that are outputs of this command
(:func:`~cko.fabrication.exchange.formats.is_output_name`, from the formats'
own file names: plain basenames, regular files inside the directory), and that this run did not write again.  A ``design.json`` is
checked before it is used (:mod:`cko.design.record`).
"""

from __future__ import annotations

import os
import stat
import time
from dataclasses import asdict, dataclass, field, fields, replace

from .crease_pattern import A3_MM, check_scale, crease_pattern, is_one_sheet
from ..check import failed
from .exchange.dxf import DxfOptions
from ..errors import FabricationError, VerificationError
from ..files import (OutputError, directory_lock, output_error, remove_stale_temporaries, work_directory,
                    write_json)
from .exchange.formats import FORMATS, FabricationJob, Written, is_output_name, parse_outputs
from ..design.mesh import LazyGeometry
from .workers import Forked, available_cpus, can_fork, ordered_map

__all__ = ["FabricationOptions", "FabricationResult", "fabricate", "fabricate_design", "DEFAULT_SCALE_MM",
           "SHEETS_MM", "parse_sheet", "is_output_name", "remove_outputs"]

#: Millimetres per design length unit when neither the option nor the spec's
#: ``fabrication.scale_mm`` gives one.
DEFAULT_SCALE_MM = 10.0

#: Named sheet sizes, landscape (mm).
SHEETS_MM = {"A2": (594.0, 420.0), "A3": A3_MM, "A4": (297.0, 210.0), "letter": (279.4, 215.9),
             "tabloid": (431.8, 279.4)}

SOLID_CHOICES = ("shell", "hinged", "truss", "none")

#: Paper of the print-and-fold PDF (:mod:`cko.fabrication.exchange.pdf`): the sizes of :data:`SHEETS_MM`.
PAPER_CHOICES = ("A4", "letter")

#: The formats that are a solid's files.
SOLID_OUTPUTS = ("stl", "3mf")

def parse_paper(text, what="fabrication option"):
    """The name in :data:`PAPER_CHOICES` of the paper ``text`` (any case, spaces around ignored).

    Raises
    ------
    FabricationError
        ``"<what> 'paper' must be one of A4, letter"``.
    """
    from ..inputs import shorten

    name = {k.lower(): k for k in PAPER_CHOICES}.get(text.strip().lower()) if isinstance(text, str) else None
    if name is None:
        raise FabricationError(f"{what} 'paper' must be one of {', '.join(PAPER_CHOICES)}, got {shorten(text)}")
    return name


def parse_sheet(text):
    """A sheet size ``(width, height)`` mm from ``"WxH"`` (mm), a name in :data:`SHEETS_MM` or two numbers.

    Each side is checked by :func:`cko.inputs.positive_number` (a
    number, positive, at most 100 m); whether the design fits is
    :func:`cko.fabrication.crease_pattern.crease_pattern`'s question.
    """
    from ..inputs import positive_number, shorten

    bad = FabricationError(f"fabrication option 'sheet_mm': sheet size must be WxH in mm (e.g. 420x297) or one of "
                           f"{sorted(SHEETS_MM)}, got {shorten(text)}")
    if isinstance(text, (tuple, list)):
        if len(text) != 2:
            raise bad
        w, h = text
    elif isinstance(text, str):
        key = {k.lower(): k for k in SHEETS_MM}.get(text.strip().lower())
        if key:
            return SHEETS_MM[key]
        try:
            w, h = (float(x) for x in text.lower().split("x"))
        except ValueError:
            raise bad from None
    else:
        raise bad
    return (positive_number(w, "sheet width"), positive_number(h, "sheet height"))


@dataclass(frozen=True)
class FabricationOptions:
    """Every fabrication option (lengths mm); ``None`` means the spec's value or the default.

    Parameters
    ----------
    scale_mm : float or None
        One design length unit in mm (default: spec ``fabrication.scale_mm``,
        else :data:`DEFAULT_SCALE_MM`).
    solid : {"shell", "hinged", "truss", "none"} or None
        ``None``: ``shell`` for non-developable designs, ``none`` for developable ones.
    sheet_mm : (float, float)
        Sheet width and height (default A3 landscape, 420 x 297).
    tab_mm : float
        Glue tab width.
    state : {"deployed", "folded"}
        State of the solid and of the FOLD folded form.
    dxf : DxfOptions
        Crease style, perforation, kerf, colours (:class:`cko.fabrication.exchange.dxf.DxfOptions`).
    solid_parameters : dict
        Panel thickness, hinge gap and web, bar radius: keyword arguments of
        :class:`cko.fabrication.solid.SolidOptions` other than ``mode``.
    outputs : tuple of str or None
        The formats to write (names of :data:`~cko.fabrication.exchange.formats.FORMATS`; a
        comma-separated string or a list, ``"default"`` and ``"all"`` allowed:
        :func:`~cko.fabrication.exchange.formats.parse_outputs`); ``None``: the default ones.
    paper : {"A4", "letter"}
        Paper of the print-and-fold PDF (pages portrait or landscape, whichever needs fewer).

    :meth:`from_spec` and :meth:`flat` use one flat namespace of option names
    (``scale_mm``, ``crease``, ``kerf_mm``, ``thickness_mm``, ...), the names of
    the spec's ``fabrication`` block and of ``cko fabricate``'s flags.

    Every option is checked on construction (:class:`~cko.errors.FabricationError`
    naming it): each number by :func:`cko.inputs.positive_number` (a
    number, not a bool or string; ``sheet_mm`` may also be ``"WxH"`` or a name
    of :data:`SHEETS_MM`).  The limits that depend on the design (the scale's
    range, a sheet or kerf too big for the pattern) are checked where the
    pattern is built (:func:`cko.fabrication.crease_pattern.crease_pattern`,
    :func:`cko.fabrication.exchange.dxf.write_dxf`), before any file is written.
    """

    scale_mm: float = None
    solid: str = None
    sheet_mm: tuple = A3_MM
    tab_mm: float = 5.0
    state: str = "deployed"
    dxf: DxfOptions = DxfOptions()
    solid_parameters: dict = field(default_factory=dict)
    outputs: tuple = None
    paper: str = "A4"

    def __post_init__(self):
        """Check every option (FabricationError naming it): numbers by :func:`cko.inputs.positive_number`."""
        from .crease_pattern import MIN_FEATURE
        from ..inputs import positive_number, shorten

        if self.scale_mm is not None:               # its range depends on the design: crease_pattern checks it
            object.__setattr__(self, "scale_mm", positive_number(self.scale_mm, "scale_mm", at_most=None,
                                                                 unit="mm per unit"))
        object.__setattr__(self, "sheet_mm", parse_sheet(self.sheet_mm))
        object.__setattr__(self, "tab_mm", positive_number(self.tab_mm, "tab_mm", at_least=MIN_FEATURE))
        if not isinstance(self.state, str) or self.state not in ("deployed", "folded"):
            raise FabricationError(f"fabrication option 'state' must be 'deployed' or 'folded', got "
                                   f"{shorten(self.state)}")
        if self.outputs is not None:
            object.__setattr__(self, "outputs", parse_outputs(self.outputs))
        object.__setattr__(self, "paper", parse_paper(self.paper))
        if self.solid is not None and (not isinstance(self.solid, str) or self.solid not in SOLID_CHOICES):
            raise FabricationError(f"fabrication option 'solid' must be one of {', '.join(SOLID_CHOICES)}, "
                                   f"got {shorten(self.solid)}")
        if not isinstance(self.dxf, DxfOptions):
            raise FabricationError(f"fabrication option 'dxf' must be a cko.fabrication.exchange.dxf.DxfOptions, got {shorten(self.dxf)}")
        if not isinstance(self.solid_parameters, dict):
            raise FabricationError(f"fabrication option 'solid_parameters' must be a dict, got "
                                   f"{shorten(self.solid_parameters)}")
        if self.solid_parameters:
            self.solid_options("shell")             # checks the solid's numbers whatever the mode

    @staticmethod
    def _groups():
        from .solid import SolidOptions

        own = {f.name for f in fields(FabricationOptions)} - {"dxf", "solid_parameters"}
        return own, {f.name for f in fields(DxfOptions)}, {f.name for f in fields(SolidOptions)} - {"mode"}

    @classmethod
    def from_spec(cls, spec, **overrides):
        """Options from a spec's ``fabrication`` block, then ``overrides`` (``None`` values ignored)."""
        from ..inputs import shorten

        block = spec.get("fabrication") if isinstance(spec, dict) else None
        block = {} if block is None else block
        if not isinstance(block, dict):
            raise FabricationError(f"the spec's 'fabrication' must be a mapping of options, got {shorten(block)}")
        flat = dict(block)
        if "sheet" in flat:
            flat["sheet_mm"] = flat.pop("sheet")
        flat.update({k: v for k, v in overrides.items() if v is not None})
        own, dxf, solid = cls._groups()
        unknown = set(flat) - own - dxf - solid
        if unknown:
            names = ", ".join(sorted(" ".join(str(k).split())[:40] for k in unknown))
            raise FabricationError(f"unknown fabrication option(s): {names[:300]}")
        return cls(**{k: v for k, v in flat.items() if k in own},
                   dxf=DxfOptions(**{k: v for k, v in flat.items() if k in dxf}),
                   solid_parameters={k: v for k, v in flat.items() if k in solid})

    def flat(self):
        """The options as one flat dict (the ``fabrication`` record of design.json)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("dxf", "solid_parameters")}
        if self.outputs is not None:
            out["outputs"] = list(self.outputs)
        out.update(asdict(self.dxf))
        out.update(self.solid_parameters)
        return out

    def solid_options(self, mode):
        from .solid import SolidOptions

        try:
            return SolidOptions(mode=mode, **self.solid_parameters)
        except TypeError:                           # a key that is not a solid option
            raise FabricationError(f"unknown solid option(s) in {sorted(map(str, self.solid_parameters))}") from None


@dataclass
class FabricationResult:
    """What :func:`fabricate` made: files (paths), checks, notes, seconds per output; ``record`` the
    ``fabrication.json`` object (:func:`fabricate` only)."""

    files: list
    checks: list
    notes: list
    seconds: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    record: dict = field(default_factory=dict)

    @property
    def passed(self):
        return all(c.passed for c in self.checks)


def remove_outputs(directory, names, design=None):
    """Remove the files ``directory/<name>`` of ``names`` that are outputs of ``cko fabricate`` (of the design
    named ``design``: its ``<design>.fold`` too); return their names.

    Names that are not :func:`is_output_name` (absolute paths, ``../``,
    anything else) are ignored, as are entries that are not regular files
    (a directory or a symbolic link cko did not make).
    """
    removed = []
    for name in dict.fromkeys(names):
        if not is_output_name(name, design):
            continue
        path = os.path.join(directory, name)
        try:
            if stat.S_ISREG(os.lstat(path).st_mode):
                os.remove(path)
                removed.append(name)
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise output_error(path, exc, "cannot remove an earlier output") from None
    return removed


def _states(state):
    if state not in ("deployed", "folded"):
        raise FabricationError(f"fabrication option 'state' must be 'deployed' or 'folded', got {state!r}")
    return 1 if state == "deployed" else 2


def fabricate_design(t, directory, *, name="design", developable=None, options=FabricationOptions(),
                     progress=None, workers=None):
    """Write the fabrication files of tessellation ``t`` into ``directory``.

    The crease pattern is built and checked once; then every format of
    :data:`~cko.fabrication.exchange.formats.FORMATS` the job wants writes
    and verifies its files in a work directory (:func:`_write_formats`), and
    the files are moved into place only when every check passed.

    Parameters
    ----------
    t : Tessellation
    directory : path
    name : str
        Design name, for titles.
    developable : bool or None
        Whether the design was solved as developable (decides the default
        solid); ``None``: from the geometry (3.9).
    options : FabricationOptions
    progress : callable or None
        Called with a short message before each output.
    workers : int or None
        Processes to use: 2 makes the crease pattern and its files in a
        forked worker while this process makes the solid (the same files);
        None: 2 where this process may run on two CPUs or more
        (:func:`default_workers`), else 1.

    Returns
    -------
    FabricationResult
        ``seconds`` per output: ``"crease pattern"`` and one entry per format written (each in the
        process that made it, so with two workers they add up to more than the wall time).

    Raises
    ------
    FabricationError
        Bad options or an impossible request; nothing is written.
    VerificationError
        A written file failed its verification or a check failed (its
        ``checks`` attribute holds them); nothing is moved into place.
    BusyError
        Another cko process is writing ``directory``.
    OutputError
        ``directory`` cannot be written.

    Examples
    --------
    >>> import os, shutil, tempfile, cko
    >>> spec = {"name": "one", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}
    >>> d = tempfile.mkdtemp()
    >>> r = fabricate_design(cko.solve(spec).tessellation, d, options=FabricationOptions(scale_mm=40.0, solid="none"))
    >>> sorted(os.listdir(d)), r.passed
    (['crease_pattern.dxf', 'crease_pattern.svg', 'design.fold', 'model.svg', 'pattern.fold', 'pattern.svg'], True)
    >>> shutil.rmtree(d)
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise FabricationError(f"workers must be a whole number of processes, 1 or more; got {workers!r}")
    say = progress or (lambda msg: None)
    scale = DEFAULT_SCALE_MM if options.scale_mm is None else options.scale_mm
    outputs = parse_outputs(options.outputs)
    solid_mode = _solid_mode(t, developable, options, outputs)
    settings = dict(name=name, scale_mm=scale, states=_states(options.state), options=options,
                    solid_mode=solid_mode, outputs=outputs,
                    solid_options=options.solid_options(solid_mode) if solid_mode != "none" else None)
    directory = os.fspath(directory)
    with directory_lock(directory, create=True):
        remove_stale_temporaries(directory)                   # left by a killed run
        try:
            with work_directory(directory, "fabricate") as work:
                try:
                    written, seconds = _write_formats(t, work, settings, say,
                                                      default_workers() if workers is None else workers)
                except VerificationError as exc:              # name the file, not the work directory
                    plain = VerificationError(str(exc).replace(work + os.sep, ""))
                    plain.checks = getattr(exc, "checks", [])
                    raise plain from None
                _require_passed(written.checks)
                files = _move_into_place([os.path.basename(p) for p in written.paths], work, directory)
        except OSError as exc:
            raise output_error(directory, exc) from None
    opts = replace(options, scale_mm=scale, solid=solid_mode).flat()
    return FabricationResult(files, written.checks, written.notes, seconds, opts)


def default_workers():
    """Processes :func:`fabricate_design` uses unless told: 2 where this process may run on two CPUs or
    more (:func:`~cko.fabrication.workers.available_cpus`; the outputs split into two groups), else 1."""
    return 2 if available_cpus() >= 2 else 1


def _solid_mode(t, developable, options, outputs):
    """The solid to make: the option's; else none for a developable design (``developable`` None: from
    the geometry, 3.9) unless the user asked for a solid's file (then a shell), a shell otherwise."""
    asked = options.outputs is not None and any(x in outputs for x in SOLID_OUTPUTS)
    if options.solid == "none" and asked:
        raise FabricationError(f"fabrication option 'outputs' asks for {'/'.join(x for x in SOLID_OUTPUTS if x in outputs)}"
                               f" but option 'solid' is 'none' (choose shell, hinged or truss)")
    if options.solid is not None:
        return options.solid
    if asked:
        return "shell"
    if developable is None:
        developable = is_one_sheet(t)
    return "none" if developable else "shell"


def _write_formats(t, work, settings, say, workers=1):
    """Build the crease pattern, then write and verify every wanted format in ``work``.

    With ``workers >= 2`` and both a format that draws the crease pattern and
    one that does not (the solid's), the pattern and its formats are made in
    a forked worker (:class:`~cko.fabrication.workers.Forked`) while this process makes
    the solid: the same files, checks and notes in the same order, and the
    error a serial run would raise first (the pattern's); once the solid is
    built, its STL and 3MF are written side by side (:func:`_write_each`).
    Without a solid, the sheets of the DXF and SVG are shared out over the
    workers (:func:`~cko.fabrication.exchange.dxf.write_sheets`).

    Returns
    -------
    (Written, dict)
        Everything written (the crease pattern's checks and notes first) and
        the seconds per output.
    """
    geometry = LazyGeometry(t)                                # 3D geometry, built on first use, shared
    job = FabricationJob(t, None, geometry, workers=workers, **settings)
    wanted = [f for f in FORMATS.values() if f.is_wanted(job)]
    drawn = [f for f in wanted if f.draws_pattern]
    solid = [f for f in wanted if not f.draws_pattern]        # after the drawn ones in FORMATS' order
    if not drawn:                                             # the solid's own checks say what is too small
        check_scale(t, settings["scale_mm"], cut=False)
        parts = [_write_each(job, solid, work, say, workers)]
    elif workers >= 2 and solid and can_fork():
        with Forked(_write_drawn, replace(job, workers=1), drawn, work, say) as child:
            try:
                mine = _write_each(job, solid, work, say, workers)
            except Exception:
                child.result()                                # the pattern's error comes first, as in a serial run
                raise
            parts = [child.result(), mine]
    else:
        parts = [_write_drawn(job, drawn, work, say), _write_each(job, solid, work, say)]
    written, seconds = _joined(parts)
    unexpected = [x for x in map(os.path.basename, written.paths) if not is_output_name(x, job.name)]
    if unexpected:                                            # pragma: no cover (a format writing a name not its own)
        raise FabricationError(f"internal: output name(s) {unexpected} are not the names of their formats")
    return written, seconds


def _write_drawn(job, formats, work, say):
    """The crease pattern of ``job`` (built and checked once), then the ``formats`` that draw it: ``(Written,
    seconds)``, the pattern's checks and notes first."""
    options = job.options
    clock = time.perf_counter()
    say("crease pattern")
    cp = crease_pattern(job.tessellation, scale_mm=job.scale_mm, states=job.states, tab_mm=options.tab_mm,
                        sheet_mm=options.sheet_mm, geometry=job.geometry)
    seconds = {"crease pattern": time.perf_counter() - clock}
    _require_passed(cp.checks)                                # a wrong pattern: stop before writing files
    return _joined([(Written([], list(cp.checks), list(cp.notes)), seconds),
                    _write_each(replace(job, pattern=cp), formats, work, say)])


def _write_each(job, formats, work, say, workers=1):
    """Write and verify ``formats`` of ``job`` in ``work``: ``(Written, seconds per format)``, in their order.

    With ``workers >= 2`` and formats that share what one ``prepare`` builds
    (the STL and the 3MF: the solid), that is built first, then the formats
    are shared out (:func:`~cko.fabrication.workers.ordered_map`; the forked
    writer only reads the solid's mesh, never manifold3d); the build's time
    is the first format's, as in a serial run.
    """
    shared = {(f.module, f.prepare) for f in formats}
    if workers < 2 or len(formats) < 2 or len(shared) != 1 or formats[0].prepare is None or not can_fork():
        return _joined([_write_one(job, f, work, say) for f in formats])
    clock = time.perf_counter()
    say(f"{' and '.join(f.name.upper() for f in formats)}: building what they share")
    built = (formats[0].prepared(job), {formats[0].name: time.perf_counter() - clock})
    return _joined([built] + ordered_map(lambda f: _write_one(job, f, work, say), formats, workers))


def _write_one(job, fmt, work, say):
    """Write and verify one format of ``job`` in ``work``: ``(Written, {format: seconds})``."""
    clock = time.perf_counter()
    say(f"{fmt.name.upper()} ({fmt.description})")
    written = fmt.write(job, work)
    return written, {fmt.name: time.perf_counter() - clock}


def _joined(parts):
    """``(Written, seconds)`` pairs as one, in order: the files, checks and notes one after the other, the
    seconds of an output named twice added (a shared build's and its first format's own)."""
    seconds = {}
    for _, part in parts:
        for name, sec in part.items():
            seconds[name] = seconds.get(name, 0.0) + sec
    return sum((w for w, _ in parts), Written([], [])), seconds


def _move_into_place(names, work, directory):
    """Move the verified files ``names`` from ``work`` into ``directory``; return their final paths.

    Checked first that no directory is in the way, so no move fails half-way.
    """
    for fname in names:
        final = os.path.join(directory, fname)
        if os.path.isdir(final) and not os.path.islink(final):
            raise OutputError(f"{final}: cannot write: a directory is in the way")
    files = []
    for fname in names:                                       # replacing what an earlier run left
        final = os.path.join(directory, fname)
        os.replace(os.path.join(work, fname), final)
        files.append(final)
    return files


def _require_passed(checks):
    """Raise :class:`VerificationError` (with the ``checks``) naming every failed check."""
    bad = failed(checks)
    if bad:
        exc = VerificationError(f"{len(bad)} fabrication check{'s' if len(bad) > 1 else ''} failed: "
                                + "; ".join(f"{c.name}: {c.value:.6g} (tolerance {c.tolerance:.6g})" for c in bad)
                                + "; nothing moved into place")
        exc.checks = list(checks)
        raise exc


def fabricate(directory, *, options=None, progress=None, workers=None, **overrides):
    """Fabricate the design in ``directory`` (written by ``cko design``); record the run in ``fabrication.json``.

    Options come from the spec's ``fabrication`` block, overridden by
    ``options`` or keyword ``overrides`` (names of :class:`FabricationOptions`).
    ``design.json`` is checked first (:mod:`cko.design.record`).  Files from an
    earlier run that this run does not write again (for example
    ``crease_pattern_2.dxf`` after a rescale, or ``model.stl`` of another
    design) are removed: the names ``fabrication.json`` lists that are
    outputs of this command (:func:`is_output_name`), nothing else.
    ``design.json`` gets the fabrication checks and a ``fabrication`` record.
    ``workers``: as :func:`fabricate_design`.

    Returns
    -------
    FabricationResult

    Raises
    ------
    FabricationError
        ``directory`` or its ``design.json`` is missing or malformed (the
        message names the file and the field), or the request is impossible.
    VerificationError
        A file or a check failed: nothing moved into place, no record changed.
    BusyError, OutputError
        As :func:`fabricate_design`.

    Examples
    --------
    >>> import os, shutil, tempfile, cko
    >>> from cko.files import write_json
    >>> d = tempfile.mkdtemp()
    >>> write_json(os.path.join(d, "design.json"), cko.solve(
    ...     {"name": "one", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}).to_dict())
    >>> r = fabricate(d, scale_mm=40.0, solid="none")
    >>> r.record["files"], r.record["status"]
    (['crease_pattern.dxf', 'crease_pattern.svg', 'pattern.fold', 'one.fold', 'pattern.svg', 'model.svg'], 'ok')
    >>> shutil.rmtree(d)
    """
    from ..design.record import RECORD_FILE, design_path
    from ..status import Status

    t0 = time.perf_counter()
    directory = os.fspath(directory)
    path = design_path(directory)
    _prepare(directory, path, options, overrides)  # refuse a bad input before touching the directory (not its mtime)
    with directory_lock(directory):
        design, t, previous, options = _prepare(directory, path, options, overrides)   # again under the lock
        result = fabricate_design(t, directory, name=design.get("name", "design"),
                                  developable=bool(design.get("developable", False)), options=options,
                                  progress=progress, workers=workers)
        made = [os.path.basename(p) for p in result.files]
        remove_outputs(directory, [f for f in previous.get("files", []) if f not in made], design.get("name"))
        result.record = {"name": design.get("name", os.path.basename(os.path.normpath(directory))), "status": Status.OK,
                         "reason": "", "files": made, "notes": result.notes, "checks_failed": [],
                         "options": result.options, "seconds": time.perf_counter() - t0,
                         "seconds_by_output": result.seconds}
        write_json(os.path.join(directory, RECORD_FILE), result.record)
        design["checks"] = [c for c in design.get("checks", []) if c.get("stage") != "fabrication"] + [
            {**c.to_dict(), "stage": "fabrication"} for c in result.checks]
        design["fabrication"] = {"options": result.options, "files": made, "notes": result.notes,
                                 "seconds": result.seconds}
        write_json(path, design)
    return result


def _prepare(directory, path, options, overrides):
    """Read and check what a run of :func:`fabricate` uses: ``(design, tessellation, previous record, options)``.

    ``previous`` is the earlier run's ``fabrication.json`` (or, for a
    directory fabricated before that file existed, design.json's list of
    files); ``options`` those given, else the spec's with ``overrides``.
    """
    from ..design.record import (check_design, design_tessellation, not_made, read_fabrication_record,
                                 read_json_object)

    design = read_json_object(path)
    if not_made(design):
        raise FabricationError(f"design {design.get('name')!r} was not made ({design['status']}: "
                               f"{design.get('reason', '')}): nothing to fabricate")
    check_design(design, path)
    t = design_tessellation(design, path)
    previous = read_fabrication_record(directory)
    if previous is None:                                      # a directory fabricated before fabrication.json
        legacy = design.get("fabrication", {}).get("files")
        previous = {"files": [f for f in legacy if isinstance(f, str)] if isinstance(legacy, list) else []}
    if options is None:
        options = FabricationOptions.from_spec(design.get("spec", {}), **overrides)
    elif any(v is not None for v in overrides.values()):
        options = FabricationOptions.from_spec({"fabrication": {**options.flat(), **overrides}})
    return design, t, previous, options
