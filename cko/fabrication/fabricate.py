"""``cko.fabrication.fabricate``: from a solved design to the files a maker takes to a machine.

Data flows one way: the design (``design.json`` of ``cko design``, or a
:class:`~cko.design.DesignResult`) -> tessellation -> crease pattern / facet
mesh / solid -> files.  Each output builds only the geometry it uses: the DXF
and FOLD files the flat pattern (built once; its mountain/valley from the fold
angles of one state), the FOLD folded form the 3D vertices of that state,
``model.png`` the deployed and folded facet meshes, the STL/3MF the manifold
solid (only when a solid is wanted) from the facet mesh of its state.  The 3D
geometry lives in one :class:`~cko.design.mesh.LazyGeometry`: each piece is built on
first use and shared, never built twice.

Files written into the design's directory:

``crease_pattern.dxf`` (or ``crease_pattern_<k>.dxf``, one per sheet)
    Laser-cutter DXF, mm (:mod:`cko.fabrication.exchange.dxf`).
``pattern.fold``
    FOLD 1.2 crease pattern + folded form (:mod:`cko.fabrication.exchange.fold`).
``pattern.png``, ``model.png``
    Previews (:mod:`cko.fabrication.preview`).
``model.stl`` (and ``model.3mf``)
    3D-printable solid, mm (:mod:`cko.fabrication.solid`): by default for non-developable
    designs, which cannot be folded from one sheet.

``fabrication.json``
    The record of the run: ``files`` (the authoritative list of what
    fabricate wrote), ``options``, ``notes``, ``seconds`` (total) and
    ``seconds_by_output``, ``status``, ``reason``, ``checks_failed``.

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
(:func:`is_output_name`: plain basenames, regular files inside the
directory), and that this run did not write again.  A ``design.json`` is
checked before it is used (:mod:`cko.design.record`).
"""

from __future__ import annotations

import os
import re
import stat
import time
from dataclasses import asdict, dataclass, field, fields, replace

from .crease_pattern import A3_MM, crease_pattern, is_one_sheet
from .exchange.dxf import DxfOptions, write_dxf
from ..errors import FabricationError, VerificationError
from ..files import (OutputError, directory_lock, output_error, remove_stale_temporaries, work_directory,
                    write_json)
from .exchange.fold import fold_document, write_fold
from ..design.mesh import LazyGeometry

__all__ = ["FabricationOptions", "FabricationResult", "fabricate", "fabricate_design", "DEFAULT_SCALE_MM",
           "SHEETS_MM", "parse_sheet", "is_output_name", "remove_outputs"]

#: Every name ``cko fabricate`` writes: the only names it ever removes.
_OUTPUT_NAME = re.compile(r"^(crease_pattern(_[1-9][0-9]{0,5})?\.dxf|pattern\.fold|pattern\.png|model\.png|"
                          r"model\.stl|model\.3mf)$")

#: Millimetres per design length unit when neither the option nor the spec's
#: ``fabrication.scale_mm`` gives one.
DEFAULT_SCALE_MM = 10.0

#: Named sheet sizes, landscape (mm).
SHEETS_MM = {"A2": (594.0, 420.0), "A3": A3_MM, "A4": (297.0, 210.0), "letter": (279.4, 215.9),
             "tabloid": (431.8, 279.4)}

SOLID_CHOICES = ("shell", "hinged", "truss", "none")

#: Bars thinner than this radius (mm) are noted as hard to print: 0.8 mm
#: diameter is about two extrusion widths of a 0.4 mm FDM nozzle.
PRINTABLE_BAR_RADIUS_MM = 0.4


def parse_sheet(text):
    """A sheet size ``(width, height)`` mm from ``"WxH"`` (mm), a name in :data:`SHEETS_MM` or two numbers.

    Each side is checked by :func:`cko.fabrication.crease_pattern.positive_number` (a
    number, positive, at most 100 m); whether the design fits is
    :func:`cko.fabrication.crease_pattern.crease_pattern`'s question.
    """
    from .crease_pattern import positive_number
    from ..inputs import shorten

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

    :meth:`from_spec` and :meth:`flat` use one flat namespace of option names
    (``scale_mm``, ``crease``, ``kerf_mm``, ``thickness_mm``, ...), the names of
    the spec's ``fabrication`` block and of ``cko fabricate``'s flags.

    Every option is checked on construction (:class:`~cko.errors.FabricationError`
    naming it): each number by :func:`cko.fabrication.crease_pattern.positive_number` (a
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

    def __post_init__(self):
        """Check every option (FabricationError naming it): numbers by :func:`cko.fabrication.crease_pattern.positive_number`."""
        from .crease_pattern import MIN_FEATURE_MM, positive_number
        from ..inputs import shorten

        if self.scale_mm is not None:               # its range depends on the design: crease_pattern checks it
            object.__setattr__(self, "scale_mm", positive_number(self.scale_mm, "scale_mm", at_most=None,
                                                                 unit="mm per unit"))
        object.__setattr__(self, "sheet_mm", parse_sheet(self.sheet_mm))
        object.__setattr__(self, "tab_mm", positive_number(self.tab_mm, "tab_mm", at_least=MIN_FEATURE_MM))
        if not isinstance(self.state, str) or self.state not in ("deployed", "folded"):
            raise FabricationError(f"fabrication option 'state' must be 'deployed' or 'folded', got "
                                   f"{shorten(self.state)}")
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


def is_output_name(name):
    """Whether ``name`` is a plain basename ``cko fabricate`` writes (``crease_pattern.dxf``,
    ``crease_pattern_<k>.dxf``, ``pattern.fold``, ``pattern.png``, ``model.png``, ``model.stl``, ``model.3mf``).

    Examples
    --------
    >>> [is_output_name(x) for x in ("model.stl", "crease_pattern_2.dxf", "../model.stl", "/tmp/pattern.png")]
    [True, True, False, False]
    """
    return isinstance(name, str) and _OUTPUT_NAME.match(name) is not None


def remove_outputs(directory, names):
    """Remove the files ``directory/<name>`` of ``names`` that are outputs of ``cko fabricate``; return their names.

    Names that are not :func:`is_output_name` (absolute paths, ``../``,
    anything else) are ignored, as are entries that are not regular files
    (a directory or a symbolic link cko did not make).
    """
    removed = []
    for name in dict.fromkeys(names):
        if not is_output_name(name):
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
                     progress=None):
    """Write the fabrication files of tessellation ``t`` into ``directory``.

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

    Returns
    -------
    FabricationResult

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
    """
    say = progress or (lambda msg: None)
    states = _states(options.state)
    scale = DEFAULT_SCALE_MM if options.scale_mm is None else options.scale_mm
    if developable is None:
        developable = is_one_sheet(t)
    solid_mode = options.solid or ("none" if developable else "shell")
    if solid_mode not in SOLID_CHOICES:
        raise FabricationError(f"fabrication option 'solid' must be one of {', '.join(SOLID_CHOICES)}, "
                               f"got {solid_mode!r}")
    solid_opts = options.solid_options(solid_mode) if solid_mode != "none" else None
    directory = os.fspath(directory)
    with directory_lock(directory, create=True):
        remove_stale_temporaries(directory)                   # left by a killed run
        try:
            with work_directory(directory, "fabricate") as work:
                try:
                    checks, names, notes, seconds = _build(t, work, name, options, scale, states, solid_mode,
                                                           solid_opts, say)
                except VerificationError as exc:              # name the file, not the work directory
                    raise VerificationError(str(exc).replace(work + os.sep, "")) from None
                _require_passed(checks)
                for fname in names:                           # nothing in the way: no move fails half-way
                    final = os.path.join(directory, fname)
                    if os.path.isdir(final) and not os.path.islink(final):
                        raise OutputError(f"{final}: cannot write: a directory is in the way")
                # everything verified: move into place, replacing what an earlier run left
                files = []
                for fname in names:
                    final = os.path.join(directory, fname)
                    os.replace(os.path.join(work, fname), final)
                    files.append(final)
        except OSError as exc:
            raise output_error(directory, exc) from None
    opts = replace(options, scale_mm=scale, solid=solid_mode).flat()
    return FabricationResult(files, checks, notes, seconds, opts)


def _build(t, work, name, options, scale, states, solid_mode, solid_opts, say):
    """Write and verify every output in ``work``; return ``(checks, names, notes, seconds)``."""
    dxf_opts = options.dxf
    seconds, checks, names, notes = {}, [], [], []
    geometry = LazyGeometry(t)                                # 3D geometry, built on first use, shared
    clock = time.perf_counter()
    say("crease pattern")
    cp = crease_pattern(t, scale_mm=scale, states=states, tab_mm=options.tab_mm, sheet_mm=options.sheet_mm,
                        geometry=geometry)
    checks += cp.checks
    notes += cp.notes
    seconds["crease pattern"] = time.perf_counter() - clock
    _require_passed(checks)                                   # a wrong pattern: stop before writing files

    clock = time.perf_counter()
    say(f"DXF ({cp.sheets} sheet{'s' if cp.sheets > 1 else ''})")
    for s in range(cp.sheets):
        fname = "crease_pattern.dxf" if cp.sheets == 1 else f"crease_pattern_{s + 1}.dxf"
        title = f"cko {name}: sheet {s + 1} of {cp.sheets}, {scale:g} mm per unit, {dxf_opts.crease} creases"
        for c in write_dxf(cp, os.path.join(work, fname), sheet=s, options=dxf_opts, title=title):
            checks.append(_tagged(c, fname))
        names.append(fname)
    seconds["dxf"] = time.perf_counter() - clock

    clock = time.perf_counter()
    say("FOLD")
    checks.append(write_fold(fold_document(cp, t, states=states, title=f"cko {name}", geometry=geometry),
                             os.path.join(work, "pattern.fold")))
    names.append("pattern.fold")
    seconds["fold"] = time.perf_counter() - clock

    clock = time.perf_counter()
    say("previews")
    from .preview import plot_model, plot_pattern

    plot_pattern(cp, os.path.join(work, "pattern.png"))
    plot_model(t, os.path.join(work, "model.png"), scale_mm=scale, geometry=geometry)
    names += ["pattern.png", "model.png"]
    seconds["previews"] = time.perf_counter() - clock

    if solid_opts is not None:
        clock = time.perf_counter()
        say(f"solid ({solid_mode})")
        from .exchange.stl import write_solid
        from .solid import make_solid

        solid = make_solid(geometry.facet_mesh(states), scale_mm=scale, options=solid_opts)
        checks += solid.checks
        if solid_mode == "truss" and solid.options.bar_radius_mm < PRINTABLE_BAR_RADIUS_MM:
            notes.append(f"truss bars of radius {solid.options.bar_radius_mm:.3g} mm (limited by the design's "
                         f"clearances at {scale:g} mm per unit) are thinner than {PRINTABLE_BAR_RADIUS_MM:g} mm, "
                         "which most printers need: use a larger scale")
        names += [os.path.basename(p) for p in write_solid(solid, work)]
        seconds["solid"] = time.perf_counter() - clock
    unexpected = [x for x in names if not is_output_name(x)]
    if unexpected:                                            # pragma: no cover (a new output: name it above)
        raise FabricationError(f"internal: output name(s) {unexpected} are not in cko.fabrication.fabricate's list")
    return checks, names, notes, seconds


def _require_passed(checks):
    """Raise :class:`VerificationError` (with the ``checks``) naming every failed check."""
    failed = [c for c in checks if not c.passed]
    if failed:
        exc = VerificationError(f"{len(failed)} fabrication check{'s' if len(failed) > 1 else ''} failed: "
                                + "; ".join(f"{c.name}: {c.value:.6g} (tolerance {c.tolerance:.6g})" for c in failed)
                                + "; nothing moved into place")
        exc.checks = list(checks)
        raise exc


def _tagged(check, fname):
    return replace(check, name=f"{fname}: {check.name}")


def fabricate(directory, *, options=None, progress=None, **overrides):
    """Fabricate the design in ``directory`` (written by ``cko design``); record the run in ``fabrication.json``.

    Options come from the spec's ``fabrication`` block, overridden by
    ``options`` or keyword ``overrides`` (names of :class:`FabricationOptions`).
    ``design.json`` is checked first (:mod:`cko.design.record`).  Files from an
    earlier run that this run does not write again (for example
    ``crease_pattern_2.dxf`` after a rescale, or ``model.stl`` of another
    design) are removed: the names ``fabrication.json`` lists that are
    outputs of this command (:func:`is_output_name`), nothing else.
    ``design.json`` gets the fabrication checks and a ``fabrication`` record.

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
    BusyError
        Another cko process is writing ``directory``.
    OutputError
        ``directory`` cannot be written.
    """
    from ..design.record import (RECORD_FILE, check_design, design_path, design_tessellation, not_made,
                                read_fabrication_record, read_json_object)

    t0 = time.perf_counter()
    directory = os.fspath(directory)
    path = design_path(directory)

    def prepare(options):
        design = read_json_object(path)
        if not_made(design):
            raise FabricationError(f"design {design.get('name')!r} was not made ({design['status']}: "
                                   f"{design.get('reason', '')}): nothing to fabricate")
        check_design(design, path)
        t = design_tessellation(design, path)
        previous = read_fabrication_record(directory)
        if previous is None:                                  # a directory fabricated before fabrication.json
            legacy = design.get("fabrication", {}).get("files")
            previous = {"files": [f for f in legacy if isinstance(f, str)] if isinstance(legacy, list) else []}
        if options is None:
            options = FabricationOptions.from_spec(design.get("spec", {}), **overrides)
        elif any(v is not None for v in overrides.values()):
            options = FabricationOptions.from_spec({"fabrication": {**options.flat(), **overrides}})
        return design, t, previous, options

    prepare(options)                      # refuse a bad input before touching the directory (not even its mtime)
    with directory_lock(directory):
        design, t, previous, options = prepare(options)       # again under the lock: what this run uses
        result = fabricate_design(t, directory, name=design.get("name", "design"),
                                  developable=bool(design.get("developable", False)), options=options,
                                  progress=progress)
        made = [os.path.basename(p) for p in result.files]
        remove_outputs(directory, [f for f in previous.get("files", []) if f not in made])
        result.record = {"name": design.get("name", os.path.basename(os.path.normpath(directory))), "status": "ok",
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
