"""Profile of ``cko design`` + ``cko fabricate`` on a 20 x 40 design: where the time goes.

:func:`profile_section` runs the Python equivalents of

    cko design f8a-20x40.yaml --out DIR && cko fabricate DIR --scale-mm 40

(``cko.solve``, ``design.json`` written as ``cko design`` writes it, then
:func:`cko.fabrication.fabricate.fabricate` with the default options: line creases, shell
solid) on the figure 8(a) hyperboloid with 20 layers of 40 cells, twice:
once plain, for the stage times, and once under :mod:`cProfile`, for the
functions.  During both runs the stage functions are timed (exclusive time:
a stage's time excludes the stages it calls) and every geometry builder is
counted, attributed to the output being made when it was called, so the
report shows from measured counts which output builds which geometry.

Stages are the pipeline's own functions (``crease_pattern``, ``write_dxf``,
``verify_dxf``, ``pattern_svg``, ``facet_mesh``, the solid's plan, hulls,
booleans and verification, ``write_solid``, ...); the rest of a fabrication
section (between two of ``fabricate``'s progress messages) is that section's
"other".  Imports of the libraries happen once, before the runs, and are
reported apart (a ``cko`` command pays them once per process).
"""

from __future__ import annotations

import contextlib
import cProfile
import functools
import inspect
import io
import json
import os
import pstats
import sys
import tempfile
import time
from collections import Counter, defaultdict
from dataclasses import dataclass

from .problems import FIG8A, surface_spec
from .records import Record, Section, machine_info

__all__ = ["profile_section", "GeometryInstrument", "instrumented", "FULL", "QUICK", "BUILDERS", "STAGES",
           "ALLOWED"]

#: The profiled design: figure 8(a) hyperboloid, 20 layers x 40 cells, at 40 mm per unit.  The strips
#: are 1.65 m long at that scale, so the sheet is a large laser bed (1700 x 1000 mm) rather than A3.
FULL = {"spec": surface_spec("f8a", FIG8A, 20, 40),
        "scale_mm": 40.0, "sheet_mm": (1700.0, 1000.0)}
#: Quick mode: 6 layers x 10 cells at 5 mm per unit on the default A3 sheet.
QUICK = {"spec": surface_spec("f8a", FIG8A, 6, 10),
         "scale_mm": 5.0, "sheet_mm": None}

TITLE = "Profile: cko design + cko fabricate, 20 x 40"
PROBLEM = "fig 8a hyperboloid 20 x 40"


def _state_name(states):
    return {1: "deployed", 2: "folded", "deployed": "deployed", "folded": "folded"}.get(
        states if isinstance(states, (int, str)) else None, "mixed")


def _arg(args, kwargs, i, name, default):
    return args[i] if len(args) > i else kwargs.get(name, default)


#: Geometry builders counted: (module or class path, attribute, label of a call).
#: ``label`` is a string or a function of the call's ``(args, kwargs)``.
BUILDERS = [
    ("cko.design.tessellation:Tessellation", "vertices",
     lambda a, k: f"3D vertices ({_state_name(_arg(a, k, 1, 'states', 1))})"),
    ("cko.design.mesh", "fold_angles", "fold angles"),
    ("cko.design.mesh", "facet_mesh", lambda a, k: f"facet mesh ({_state_name(_arg(a, k, 1, 'states', 1))})"),
    ("cko.fabrication.crease_pattern", "crease_pattern", "crease pattern"),
    ("cko.fabrication.crease_pattern", "_block_layout", "flat fans"),
    ("cko.fabrication.crease_pattern:Piece", "_union_outline", "outline unions"),
    ("cko.fabrication.solid.build", "_plan", "solid plan"),
    ("cko.fabrication.solid.volume", "_part_groups", "quadrature groups"),
    ("manifold3d:Manifold", "hull_points", "manifold3d objects"),
    ("manifold3d:Manifold", "sphere", "manifold3d objects"),
    ("manifold3d:Manifold", "batch_boolean", "manifold3d objects"),
    ("manifold3d", "Mesh64", "manifold3d objects"),
    ("cko.fabrication.solid.build", "make_solid", "solid"),
]

#: Timed stages: (module or class path, attribute, stage label, output or None to inherit the caller's).
STAGES = [
    ("cko.design.checks", "design_checks", "checks", None),
    ("cko.design.checks", "surface_checks", "checks", None),
    ("cko.design.checks", "energy_targets_met", "checks", None),
    ("cko.fabrication.fabricate", "fabricate", "design.json read + update (fabricate)", "design.json (fabrication record)"),
    ("cko.fabrication.fabricate", "fabricate_design", "fabricate: setup, moving files", "design.json (fabrication record)"),
    ("cko.fabrication.crease_pattern", "crease_pattern", "crease pattern", "crease pattern (shared)"),
    ("cko.fabrication.exchange.dxf", "write_dxf", "DXF write", "crease_pattern.dxf"),
    ("cko.fabrication.exchange.dxf", "verify_dxf", "DXF verify (re-read)", "crease_pattern.dxf"),
    ("cko.fabrication.exchange.svg", "cutter_svg", "SVG cutter file write", "crease_pattern.svg"),
    ("cko.fabrication.exchange.svg", "verify_cutter_svg", "SVG cutter file verify (re-read)", "crease_pattern.svg"),
    ("cko.fabrication.exchange.fold", "fold_document", "FOLD (document, write, re-read)", "pattern.fold"),
    ("cko.fabrication.exchange.fold", "write_fold", "FOLD (document, write, re-read)", "pattern.fold"),
    ("cko.fabrication.preview", "pattern_svg", "previews: pattern.svg", "pattern.svg"),
    ("cko.fabrication.preview", "model_svg", "previews: model.svg (drawing)", "model.svg"),
    ("cko.design.mesh", "facet_mesh", "facet mesh", None),
    ("cko.fabrication.solid.build", "_plan", "solid plan (facets, joints, corner cuts)", None),
    ("cko.fabrication.solid.build", "_parts", "solid parts (convex hulls)", None),
    ("cko.fabrication.solid.manifolds", "_union", "solid booleans (union, end cut)", None),
    ("cko.fabrication.solid.manifolds", "_trim", "solid booleans (union, end cut)", None),
    ("cko.fabrication.solid.truss", "_truss_manifold", "solid booleans (union, end cut)", None),
    ("cko.fabrication.solid.verify", "_checks", "solid verification", None),
    ("cko.fabrication.exchange.stl", "write_solid", "STL/3MF write + re-read", None),
]

#: Sections of ``fabricate_design`` by its progress messages: (prefix, label of its own time, output).
SECTIONS = [
    ("crease pattern", "crease pattern", "crease pattern (shared)"),
    ("DXF", "DXF write", "crease_pattern.dxf"),
    ("SVG", "SVG cutter file write", "crease_pattern.svg"),
    ("FOLD", "FOLD (document, write, re-read)", "pattern.fold"),
    ("PREVIEW", "previews: read-back, other", "pattern.svg + model.svg"),
    ("STL", "solid: other (volume bound, trimesh)", "model.stl + model.3mf"),
    ("3MF", "solid: other (volume bound, trimesh)", "model.stl + model.3mf"),     # the STL's solid, shared
]

#: Stage order of the report (pipeline order).
ORDER = ["spec + solve", "checks", "design.json write", "design.json read + update (fabricate)",
         "fabricate: setup, moving files", "crease pattern", "DXF write", "DXF verify (re-read)",
         "SVG cutter file write", "SVG cutter file verify (re-read)",
         "FOLD (document, write, re-read)", "previews: pattern.svg", "previews: model.svg (drawing)", "facet mesh",
         "previews: read-back, other", "solid plan (facets, joints, corner cuts)",
         "solid parts (convex hulls)", "solid booleans (union, end cut)", "solid verification",
         "STL/3MF write + re-read", "solid: other (volume bound, trimesh)"]

#: What each output needs (the design of the pipeline); the report checks the measured counts against it.
ALLOWED = {
    "design.json": {"3D vertices (deployed)"},
    "crease pattern (shared)": {"crease pattern", "3D vertices (deployed)", "fold angles", "flat fans",
                                "outline unions"},
    "crease_pattern.dxf": set(),
    "crease_pattern.svg": set(),
    # the folded-form frame: the tube's facet mesh, from the shared vertices and fold angles
    "pattern.fold": {"3D vertices (deployed)", "fold angles", "facet mesh (deployed)"},
    "pattern.svg": set(),
    "model.svg": {"3D vertices (deployed)", "3D vertices (folded)", "fold angles", "facet mesh (deployed)",
                  "facet mesh (folded)"},
    # the previews' writer itself: the facet meshes whose triangles it counts in model.svg
    "pattern.svg + model.svg": {"3D vertices (deployed)", "3D vertices (folded)", "fold angles",
                                "facet mesh (deployed)", "facet mesh (folded)"},
    "model.stl + model.3mf": {"facet mesh (deployed)", "solid plan", "quadrature groups", "manifold3d objects",
                              "solid"},
    "design.json (fabrication record)": set(),
}
#: Column order of the output -> geometry table.
COLUMNS = ["3D vertices (deployed)", "3D vertices (folded)", "fold angles", "facet mesh (deployed)",
           "facet mesh (folded)", "crease pattern", "flat fans", "outline unions", "solid plan", "quadrature groups",
           "manifold3d objects", "solid"]
#: Output shown for stages that run inside another output's stage.
SHOWN_OUTPUT = {"facet mesh": "model.svg (shared with the solid)",
                "solid plan (facets, joints, corner cuts)": "model.stl + model.3mf",
                "solid parts (convex hulls)": "model.stl + model.3mf",
                "solid booleans (union, end cut)": "model.stl + model.3mf",
                "solid verification": "model.stl + model.3mf", "STL/3MF write + re-read": "model.stl + model.3mf"}
#: Builders that may be called more than once by one output (one call per part or per piece).
MANY = {"flat fans", "outline unions", "manifold3d objects"}


def _resolve(path):
    import importlib

    mod, _, cls = path.partition(":")
    obj = importlib.import_module(mod)
    return getattr(obj, cls) if cls else obj


class GeometryInstrument:
    """Exclusive stage times and geometry-builder counts of whatever runs inside :func:`instrumented`.

    Attributes
    ----------
    seconds : dict of str to float
        Exclusive wall time per stage label.
    counts : dict of str to Counter
        Output -> builder label -> calls.
    """

    def __init__(self):
        self.seconds = defaultdict(float)
        self.counts = defaultdict(Counter)
        self._stack = []
        #: progress messages no prefix of SECTIONS matched (an output renamed without updating SECTIONS)
        self.unmatched = []

    # frames: [label, output, segment start, child time in segment, start]
    def _output(self):
        for f in reversed(self._stack):
            if f[1] is not None:
                return f[1]
        return "(outside any output)"

    def count(self, label):
        self.counts[self._output()][label] += 1

    @contextlib.contextmanager
    def frame(self, label, output=None):
        """Time the enclosed code as stage ``label`` (exclusive of stages inside it)."""
        now = time.perf_counter()
        f = [label, output, now, 0.0, now]
        self._stack.append(f)
        try:
            yield f
        finally:
            end = time.perf_counter()
            self._stack.pop()
            self.seconds[f[0]] += end - f[2] - f[3]
            if self._stack:
                self._stack[-1][3] += end - f[4]

    def progress(self, msg):
        """``fabricate``'s progress callback: a new section of the innermost stage."""
        if not self._stack:
            return
        f = self._stack[-1]
        now = time.perf_counter()
        self.seconds[f[0]] += now - f[2] - f[3]
        match = [(lab, out) for prefix, lab, out in SECTIONS if msg.startswith(prefix)]
        label, output = match[0] if len(match) == 1 else (msg, msg)
        if len(match) != 1:
            self.unmatched.append(msg)  # a renamed output, measured under no stage: the profile refuses it
        f[0], f[1], f[2], f[3] = label, output, now, 0.0

    def totals(self):
        """Builder label -> calls, over all outputs."""
        out = Counter()
        for c in self.counts.values():
            out.update(c)
        return out


def _wrap(fn, instrument, count=None, stage=None):
    if isinstance(fn, (staticmethod, classmethod)):
        return type(fn)(_wrap(fn.__func__, instrument, count, stage))

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if count is not None:
            instrument.count(count(args, kwargs) if callable(count) else count)
        if stage is None:
            return fn(*args, **kwargs)
        with instrument.frame(*stage):
            return fn(*args, **kwargs)

    wrapper.__wrapped_by_cko_profile__ = True
    return wrapper


@contextlib.contextmanager
def instrumented():
    """Count the geometry builders and time the stages while the block runs; yields a :class:`GeometryInstrument`.

    Every reference to a wrapped function in the loaded ``cko`` modules is
    replaced (modules import functions by name), class attributes on their
    class; everything is restored on exit.

    Raises
    ------
    AttributeError
        A builder of :data:`BUILDERS` or a stage of :data:`STAGES` does not
        exist (renamed): counting nothing would report "builds only what it
        uses" without measuring.
    """
    import cko.fabrication.fabricate  # noqa: F401  (load every module whose functions are wrapped)
    import cko.fabrication.preview  # noqa: F401
    import cko.fabrication.solid  # noqa: F401

    inst = GeometryInstrument()
    specs = defaultdict(dict)                 # (path, attr) -> {"count": ..., "stage": ...}
    for path, attr, label in BUILDERS:
        specs[(path, attr)]["count"] = label
    for path, attr, label, output in STAGES:
        specs[(path, attr)]["stage"] = (label, output)
    undo = []
    try:
        for (path, attr), how in specs.items():
            owner = _resolve(path)
            if not hasattr(owner, attr):                  # renamed or removed: a count of 0 would be a false pass
                kind = "geometry builder" if "count" in how else "stage"
                raise AttributeError(f"cko.bench.profile: the {kind} {path}.{attr} it counts does not exist; "
                                     "update BUILDERS / STAGES to the new name")
            raw = owner.__dict__[attr] if isinstance(owner, type) and attr in owner.__dict__ else getattr(owner, attr)
            wrapped = _wrap(raw, inst, how.get("count"), how.get("stage"))
            if isinstance(owner, type) and not isinstance(raw, (staticmethod, classmethod)) \
                    and not inspect.isfunction(raw):
                wrapped = staticmethod(wrapped)           # a static method of an extension type
            if isinstance(owner, type) or not path.startswith("cko"):
                undo.append((owner, attr, raw))
                setattr(owner, attr, wrapped)
                continue
            original = getattr(owner, attr)
            for name, mod in list(sys.modules.items()):
                if (name == "cko" or name.startswith("cko.")) and mod is not None:
                    for key, value in list(vars(mod).items()):
                        if value is original:
                            undo.append((mod, key, value))
                            setattr(mod, key, wrapped)
        yield inst
    finally:
        for owner, attr, raw in reversed(undo):
            setattr(owner, attr, raw)


def _import_libraries():
    t0 = time.perf_counter()
    import cko.fabrication.exchange.dxf  # noqa: F401
    import cko.fabrication.fabricate  # noqa: F401
    import cko.fabrication.exchange.fold  # noqa: F401
    import cko.fabrication.preview  # noqa: F401
    import cko.fabrication.solid  # noqa: F401
    return time.perf_counter() - t0


def _run(case, work, inst):
    """``cko design`` + ``cko fabricate`` of ``case`` in ``work``; returns the wall time (s)."""
    import cko
    from cko.fabrication.fabricate import fabricate
    from cko.files import atomic_path

    t0 = time.perf_counter()
    with inst.frame("spec + solve", "design.json"):
        result = cko.solve(dict(case["spec"]))
    with inst.frame("design.json write", "design.json"):       # as cko design writes it
        os.makedirs(work, exist_ok=True)
        with atomic_path(os.path.join(work, "design.json")) as tmp, open(tmp, "w") as f:
            json.dump(result.to_dict(), f, indent=1)
    extra = {} if case["sheet_mm"] is None else {"sheet_mm": case["sheet_mm"]}
    fab = fabricate(work, scale_mm=case["scale_mm"], progress=inst.progress, workers=1, **extra)   # one process: profiled
    total = time.perf_counter() - t0
    if inst.unmatched:
        raise RuntimeError(f"cko.bench.profile: fabricate's progress message(s) {inst.unmatched} match no prefix "
                           "of SECTIONS: update SECTIONS, or the profile would measure them under no stage")
    failed = [c.name for c in list(result.checks) + list(fab.checks) if not c.passed]
    return total, fab, failed


def _short(func):
    file, line, name = func
    if file == "~":
        return name
    for marker in ("site-packages/", "/cko/", "lib/python3"):
        if marker in file:
            file = ("cko/" if marker == "/cko/" else "") + file.split(marker, 1)[1]
            break
    return f"{file}:{line}({name})"


def _top(stats, key, k=15):
    rows = []
    for func, (cc, nc, tt, ct, _) in stats.stats.items():
        if func[0].endswith(os.path.join("bench", "profile.py")):
            continue
        rows.append((func, nc, tt, ct))
    rows.sort(key=lambda r: -r[3] if key == "cumulative" else -r[2])
    return rows[:k]


def _plot(path, stages, prof_seconds, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = [s for s, _ in stages]
    plain = np.array([v for _, v in stages])
    prof = np.array([prof_seconds.get(s, 0.0) for s in labels])
    y = np.arange(len(labels))[::-1]
    fig, ax = plt.subplots(figsize=(9, 0.32 * len(labels) + 1.4))
    ax.barh(y + 0.2, plain, height=0.4, color="tab:blue", label="plain run")
    ax.barh(y - 0.2, prof, height=0.4, color="0.7", label="under cProfile")
    total = plain.sum()
    for yi, v in zip(y, plain):
        ax.text(v, yi + 0.2, f" {v:.2f} s ({100 * v / total:.0f} %)", va="center", fontsize=7)
    ax.set_yticks(y)
    ax.set_yticklabels(labels, fontsize=8)
    ax.set_xlabel("seconds (exclusive)")
    ax.set_xlim(0, max(plain.max(), prof.max()) * 1.25)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _geometry_table(counts):
    builders = list(COLUMNS)
    for c in counts.values():
        for lab in c:
            if lab not in builders:
                builders.append(lab)
    outputs = list(ALLOWED) + [o for o in counts if o not in ALLOWED]
    lines = ["| output | " + " | ".join(builders) + " | verdict |",
             "|---|" + "---:|" * len(builders) + "---|"]
    all_ok = True
    for out in outputs:
        c = counts.get(out, Counter())
        extra = sorted(b for b in c if b not in ALLOWED.get(out, set()))
        twice = sorted(b for b in c if c[b] > 1 and b not in MANY)
        verdict = "only what it uses" if not extra else "builds unused: " + ", ".join(extra)
        if twice:
            verdict += "; built more than once: " + ", ".join(f"{b} x{c[b]}" for b in twice)
        all_ok &= not extra
        lines.append(f"| {out} | " + " | ".join(str(c.get(b, 0)) or "0" for b in builders) + f" | {verdict} |")
    return "\n".join(lines), all_ok


def profile_section(out_dir: str, quick: bool = False, progress=None) -> Section:
    """Profile ``cko design`` + ``cko fabricate`` (default options) on the 20 x 40 design (quick: 6 x 10).

    Writes ``profile_stages.png`` (bar chart of the stage times),
    ``profile.pstats`` and ``profile.txt`` (the cProfile run) into
    ``out_dir``; all other files live in a temporary directory.
    ``progress``, if given, is called with a short message as the runs start.

    Returns
    -------
    Section
        One :class:`Record` per stage (``seconds``: exclusive wall time of the
        plain run; ``extra``: share of the total, seconds under cProfile,
        output) and one for the total.
    """
    case = QUICK if quick else FULL
    spec = case["spec"]
    m, n = spec["layers"], spec["n"]
    os.makedirs(out_dir, exist_ok=True)
    if progress:
        progress(f"profile: cko design + cko fabricate, {m} x {n}, plain and under cProfile")
    imports = _import_libraries()
    run = _profile_runs(case, quick, imports)
    stats = _write_profile(run.prof, out_dir)
    records = _records(run)
    png = os.path.join(out_dir, "profile_stages.png")
    _plot(png, run.stages, run.pinst.seconds, f"cko design + cko fabricate, {run.size}, {case['scale_mm']:g} mm "
                                              f"per unit: {run.total:.2f} s")
    md, ok = _markdown(run, stats, png)
    total = run.total
    top = sorted(run.stages, key=lambda sv: -sv[1])[:3]
    headline = (f"Profile of `cko design` + `cko fabricate` at {run.size}: {total:.2f} s in all; the largest stages "
                + ", ".join(f"{s} {v:.2f} s ({100 * v / total:.0f} %)" for s, v in top) + "; "
                + ("no output builds geometry it does not use." if ok else
                   "some output builds geometry it does not use."))
    return Section(title=TITLE, records=records, markdown="\n".join(md), figures=[png], headlines=[headline])


@dataclass
class _Profile:
    """The two runs of :func:`profile_section`, plain and under cProfile, and what they ran."""

    case: dict                   # FULL or QUICK
    quick: bool
    imports: float               # s: the libraries' imports, before the runs
    inst: GeometryInstrument     # the plain run's stage times and geometry counts
    total: float                 # s: the plain run
    files: list                  # base names of the files it made
    failed: list                 # names of its failed checks
    pinst: GeometryInstrument    # the run under cProfile
    ptotal: float                # s: the run under cProfile
    prof: cProfile.Profile

    @property
    def sizes(self):
        return {"m": self.case["spec"]["layers"], "n": self.case["spec"]["n"]}

    @property
    def size(self):
        return "{m} x {n}".format(**self.sizes)

    @property
    def problem(self):
        return PROBLEM if not self.quick else f"fig 8a hyperboloid {self.size}"

    @property
    def sheet(self):
        return "A3 (default)" if self.case["sheet_mm"] is None else "{:g} x {:g} mm".format(*self.case["sheet_mm"])

    @functools.cached_property
    def stages(self):
        """``(stage, seconds)`` of the plain run, the stages of :data:`ORDER` first, in that order."""
        stages = [(s, self.inst.seconds[s]) for s in ORDER if s in self.inst.seconds]
        stages += [(s, v) for s, v in self.inst.seconds.items() if s not in ORDER]
        return stages

    @property
    def attributed(self):
        """Seconds of the plain run spent in the stages."""
        return sum(v for _, v in self.stages)


def _profile_runs(case, quick, imports):
    """Run ``case`` (:func:`_run`) plainly, then under cProfile, in a temporary directory: a :class:`_Profile`."""
    with tempfile.TemporaryDirectory(prefix="cko-profile-") as tmp:
        with instrumented() as inst:
            total, fab, failed = _run(case, os.path.join(tmp, "plain"), inst)
        with instrumented() as pinst:
            prof = cProfile.Profile()
            prof.enable()
            try:
                ptotal, _, _ = _run(case, os.path.join(tmp, "profiled"), pinst)
            finally:
                prof.disable()
        files = sorted(os.path.basename(p) for p in fab.files)
    return _Profile(case, quick, imports, inst, total, files, failed, pinst, ptotal, prof)


def _write_profile(prof, out_dir):
    """Write ``profile.pstats`` and ``profile.txt`` (top 60 by cumulative time) into ``out_dir``; the stats."""
    stats = pstats.Stats(prof)
    stats.dump_stats(os.path.join(out_dir, "profile.pstats"))
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(60)
    with open(os.path.join(out_dir, "profile.txt"), "w") as f:
        f.write(buf.getvalue())
    return stats


def _stage_outputs():
    """Stage label -> the output it makes (``design.json``, ``DXF``, ...)."""
    stage_output = {lab: out for _, _, lab, out in STAGES if out}
    stage_output.update({lab: out for _, lab, out in SECTIONS})
    stage_output.update({"spec + solve": "design.json", "checks": "design.json", "design.json write": "design.json"})
    stage_output.update(SHOWN_OUTPUT)
    return stage_output


def _records(run):
    """One :class:`Record` per stage of ``run`` (a :class:`_Profile`) and one for the total."""
    stage_output = _stage_outputs()
    total = run.total
    records = []
    for s, v in run.stages:
        records.append(Record(section="profile", problem=run.problem,
                              method=s, sizes=run.sizes, seconds=v, runs=[v], error=None,
                              error_definition="", extra={"share": v / total, "seconds_under_cprofile":
                                                          run.pinst.seconds.get(s, 0.0),
                                                          "output": stage_output.get(s, "")}))
    records.append(Record(section="profile", problem=run.problem,
                          method="total", sizes=run.sizes, seconds=total, runs=[total], error=None,
                          error_definition="", extra={"seconds_under_cprofile": run.ptotal,
                                                      "attributed": run.attributed,
                                                      "imports_seconds": run.imports, "quick": run.quick,
                                                      "scale_mm": run.case["scale_mm"], "sheet": run.sheet,
                                                      "files": run.files, "failed_checks": run.failed,
                                                      "geometry_calls": {o: dict(c) for o, c in run.inst.counts.items()},
                                                      "machine": machine_info()}))
    return records


def _markdown(run, stats, png):
    """The section's markdown lines (the run, its stage times, the top functions, the geometry each output
    builds) and whether every output builds only what it uses."""
    case, total, ptotal, attributed = run.case, run.total, run.ptotal, run.attributed
    where = (f"{run.size} (quick mode: the full profile is 20 x 40)" if run.quick else run.size)
    md = [f"## {TITLE}", ""]
    md.append(f"Profiled size: **{where}** layers x cells (figure 8(a) hyperboloid, non-developable), "
              f"fabricated at {case['scale_mm']:g} mm per unit with the default options (line creases, shell "
              f"solid) on a {run.sheet} sheet: `cko.solve(spec)`, `design.json` written as `cko design` writes it, "
              f"then `cko.fabrication.fabricate.fabricate(dir, scale_mm={case['scale_mm']:g}, workers=1)` (one "
              f"process, so that the profile sees every stage; `cko fabricate` on two CPUs makes the solid "
              f"beside the rest). Files made: "
              f"{', '.join(run.files)}. "
              + ("Every check passed." if not run.failed else f"Failed checks: {'; '.join(run.failed)}."))
    md.append("")
    md.append(f"Total wall time {total:.2f} s (plain run; {ptotal:.2f} s under cProfile); the stages below "
              f"account for {attributed:.2f} s ({100 * attributed / total:.1f} %). Imports of the libraries "
              f"(ezdxf, trimesh, manifold3d, shapely), paid once per process before the runs: "
              f"{run.imports:.2f} s. Times are exclusive (a stage excludes the stages it calls); the facet mesh is "
              "timed wherever it is built.")
    md += _stage_table(run)
    md += ["", f"![stage times]({os.path.basename(png)})", ""]
    md += _top_functions(stats)
    table, ok = _geometry_table(run.inst.counts)
    md += ["Output -> geometry it builds: calls of each geometry builder during the plain run, counted by "
           "wrapping the builders and attributed to the output being made (the crease pattern is shared by the "
           "DXF, the FOLD file and pattern.svg; later outputs reuse what earlier ones built, so they build "
           "nothing again). The verdict compares the counts with what each output needs "
           "(`cko.bench.profile.ALLOWED`).", "", table, "",
           ("No output builds geometry it does not use." if ok else
            "**Some output builds geometry it does not use** (see the verdicts)."), ""]
    return md, ok


def _stage_table(run):
    """Markdown lines: the table of the stages' seconds, shares and seconds under cProfile, and the total."""
    stage_output = _stage_outputs()
    total = run.total
    md = ["", "| stage | output | seconds | share | seconds under cProfile |", "|---|---|---:|---:|---:|"]
    for s, v in run.stages:
        md.append(f"| {s} | {stage_output.get(s, '')} | {v:.3f} | {100 * v / total:.1f} % | "
                  f"{run.pinst.seconds.get(s, 0.0):.3f} |")
    md.append(f"| **total** | | **{total:.3f}** | 100 % | {run.ptotal:.3f} |")
    return md


def _top_functions(stats):
    """Markdown lines: the top 15 functions of the cProfile run by cumulative and by own time."""
    md = []
    for key, what in (("cumulative", "cumulative"), ("tottime", "own")):
        md += [f"Top 15 functions by {what} time (cProfile run):", "",
               "| function | calls | own s | cumulative s |", "|---|---:|---:|---:|"]
        for func, nc, tt, ct in _top(stats, key):
            md.append(f"| `{_short(func)}` | {nc} | {tt:.3f} | {ct:.3f} |")
        md.append("")
    return md


if __name__ == "__main__":  # pragma: no cover
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    sec = profile_section(out, quick="--quick" in sys.argv)
    print(sec.markdown)
