"""``cko.fabricate``: from a solved design to the files a maker takes to a machine.

Data flows one way: the design (``design.json`` of ``cko design``, or a
:class:`~cko.design.DesignResult`) -> tessellation -> crease pattern / facet
mesh / solid -> files.  Each output builds only the geometry it uses: the DXF
and FOLD files the flat pattern (built once; its mountain/valley from the fold
angles of one state), the FOLD folded form the 3D vertices of that state,
``model.png`` the deployed and folded facet meshes, the STL/3MF the manifold
solid (only when a solid is wanted) from the facet mesh of its state.  The 3D
geometry lives in one :class:`~cko.mesh.LazyGeometry`: each piece is built on
first use and shared, never built twice.

Files written into the design's directory:

``crease_pattern.dxf`` (or ``crease_pattern_<k>.dxf``, one per sheet)
    Laser-cutter DXF, mm (:mod:`cko.dxf`).
``pattern.fold``
    FOLD 1.2 crease pattern + folded form (:mod:`cko.fold`).
``pattern.png``, ``model.png``
    Previews (:mod:`cko.preview`).
``model.stl`` (and ``model.3mf``)
    3D-printable solid, mm (:mod:`cko.solid`): by default for non-developable
    designs, which cannot be folded from one sheet.

Every file is built in a temporary directory, verified, and only then moved
into place; the verifications are added to ``design.json``'s checks (tagged
``"stage": "fabrication"``, replaced on every run) with a ``fabrication``
record of options, files, notes and timings.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field, fields, replace

from .crease_pattern import A3_MM, crease_pattern, is_one_sheet
from .dxf import DxfOptions, write_dxf
from .errors import FabricationError
from .files import atomic_path, remove_stale_temporaries
from .fold import fold_document, write_fold
from .mesh import LazyGeometry
from .tessellation import Tessellation

__all__ = ["FabricationOptions", "FabricationResult", "fabricate", "fabricate_design", "DEFAULT_SCALE_MM",
           "SHEETS_MM", "parse_sheet"]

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
    """A sheet size from ``"WxH"`` (mm) or a name in :data:`SHEETS_MM`."""
    if isinstance(text, (tuple, list)):
        return tuple(float(x) for x in text)
    key = {k.lower(): k for k in SHEETS_MM}.get(str(text).strip().lower())
    if key:
        return SHEETS_MM[key]
    try:
        w, h = (float(x) for x in str(text).lower().split("x"))
    except ValueError:
        raise FabricationError(f"sheet size must be WxH in mm (e.g. 420x297) or one of {sorted(SHEETS_MM)}, "
                               f"got {text!r}") from None
    return (w, h)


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
        Crease style, perforation, kerf, colours (:class:`cko.dxf.DxfOptions`).
    solid_parameters : dict
        Panel thickness, hinge gap and web, bar radius: keyword arguments of
        :class:`cko.solid.SolidOptions` other than ``mode``.

    :meth:`from_spec` and :meth:`flat` use one flat namespace of option names
    (``scale_mm``, ``crease``, ``kerf_mm``, ``thickness_mm``, ...), the names of
    the spec's ``fabrication`` block and of ``cko fabricate``'s flags.
    """

    scale_mm: float = None
    solid: str = None
    sheet_mm: tuple = A3_MM
    tab_mm: float = 5.0
    state: str = "deployed"
    dxf: DxfOptions = DxfOptions()
    solid_parameters: dict = field(default_factory=dict)

    @staticmethod
    def _groups():
        from .solid import SolidOptions

        own = {f.name for f in fields(FabricationOptions)} - {"dxf", "solid_parameters"}
        return own, {f.name for f in fields(DxfOptions)}, {f.name for f in fields(SolidOptions)} - {"mode"}

    @classmethod
    def from_spec(cls, spec, **overrides):
        """Options from a spec's ``fabrication`` block, then ``overrides`` (``None`` values ignored)."""
        flat = dict(spec.get("fabrication", {}) if spec else {})
        if "sheet" in flat:
            flat["sheet_mm"] = flat.pop("sheet")
        flat.update({k: v for k, v in overrides.items() if v is not None})
        own, dxf, solid = cls._groups()
        unknown = set(flat) - own - dxf - solid
        if unknown:
            raise FabricationError(f"unknown fabrication option(s): {', '.join(sorted(unknown))}")
        if "sheet_mm" in flat:
            flat["sheet_mm"] = parse_sheet(flat["sheet_mm"])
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

        return SolidOptions(mode=mode, **self.solid_parameters)


@dataclass
class FabricationResult:
    """What :func:`fabricate` made: files (paths), checks, notes and seconds per output."""

    files: list
    checks: list
    notes: list
    seconds: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)

    @property
    def passed(self):
        return all(c.passed for c in self.checks)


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
        A written file failed its verification; nothing is moved into place.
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
    dxf_opts = options.dxf
    solid_opts = options.solid_options(solid_mode) if solid_mode != "none" else None
    seconds, checks, names, notes = {}, [], [], []
    os.makedirs(directory, exist_ok=True)
    remove_stale_temporaries(directory)                       # left by a killed run
    work = tempfile.mkdtemp(dir=directory, prefix=".fabricate-")
    geometry = LazyGeometry(t)                                # 3D geometry, built on first use, shared
    try:
        clock = time.perf_counter()
        say("crease pattern")
        cp = crease_pattern(t, scale_mm=scale, states=states, tab_mm=options.tab_mm, sheet_mm=options.sheet_mm,
                            geometry=geometry)
        checks += cp.checks
        notes += cp.notes
        seconds["crease pattern"] = time.perf_counter() - clock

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
            from .solid import make_solid, write_solid

            solid = make_solid(geometry.facet_mesh(states), scale_mm=scale, options=solid_opts)
            checks += solid.checks
            if solid_mode == "truss" and solid.options.bar_radius_mm < PRINTABLE_BAR_RADIUS_MM:
                notes.append(f"truss bars of radius {solid.options.bar_radius_mm:.3g} mm (limited by the design's "
                             f"clearances at {scale:g} mm per unit) are thinner than {PRINTABLE_BAR_RADIUS_MM:g} mm, "
                             "which most printers need: use a larger scale")
            names += [os.path.basename(p) for p in write_solid(solid, work)]
            seconds["solid"] = time.perf_counter() - clock
        # everything verified: move into place, replacing what an earlier run left
        files = []
        for fname in names:
            final = os.path.join(directory, fname)
            os.replace(os.path.join(work, fname), final)
            files.append(final)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    opts = replace(options, scale_mm=scale, solid=solid_mode).flat()
    return FabricationResult(files, checks, notes, seconds, opts)


def _tagged(check, fname):
    return replace(check, name=f"{fname}: {check.name}")


def fabricate(directory, *, options=None, progress=None, **overrides):
    """Fabricate the design in ``directory`` (written by ``cko design``) and update its ``design.json``.

    Options come from the spec's ``fabrication`` block, overridden by
    ``options`` or keyword ``overrides`` (names of :class:`FabricationOptions`).
    Files from an earlier run that this run does not write again (for
    example ``crease_pattern_2.dxf`` after a rescale) are removed.

    Returns
    -------
    FabricationResult
    """
    path = os.path.join(directory, "design.json")
    try:
        with open(path) as f:
            design = json.load(f)
        if design.get("status") in ("infeasible", "invalid"):
            raise FabricationError(f"design {design.get('name')!r} was not made ({design['status']}: "
                                   f"{design.get('reason', '')}): nothing to fabricate")
        t = Tessellation.from_dict(design)
    except FileNotFoundError:
        raise FabricationError(f"{path} not found: run `cko design SPEC --out {directory}` first") from None
    except FabricationError:
        raise
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise FabricationError(f"{path} is not a cko design.json ({type(exc).__name__}: {exc})") from None
    if options is None:
        options = FabricationOptions.from_spec(design.get("spec", {}), **overrides)
    elif any(v is not None for v in overrides.values()):
        options = FabricationOptions.from_spec({"fabrication": {**options.flat(), **overrides}})
    previous = design.get("fabrication", {}).get("files", [])
    result = fabricate_design(t, directory, name=design.get("name", "design"),
                              developable=bool(design.get("developable", False)), options=options, progress=progress)
    for fname in previous:
        stale = os.path.join(directory, fname)
        if fname not in {os.path.basename(p) for p in result.files} and os.path.isfile(stale):
            os.remove(stale)
    design["checks"] = [c for c in design.get("checks", []) if c.get("stage") != "fabrication"] + [
        {**c.to_dict(), "stage": "fabrication"} for c in result.checks]
    design["fabrication"] = {"options": result.options, "files": [os.path.basename(p) for p in result.files],
                             "notes": result.notes, "seconds": result.seconds}
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(design, f, indent=1)
    return result
