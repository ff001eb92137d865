"""Benchmark suite: seconds per fabrication output against design size ``m x n``.

Designs: the figure 8(a) hyperboloid ``R(z) = 3 sqrt(1 + 3 z^2 / 25)``
solved non-developably (a strip per layer, solids by default) and the
figure 10(a) hyperboloid solved developably (one sheet).  For each size,
the median over repeated runs of each step of :func:`cko.fabricate_design`
with its verification (crease pattern, DXF with line and perforated
creases, FOLD, previews, each solid mode), and of one whole default
``cko fabricate``.  Every file is re-read and verified inside the timed
step; the record says how many of its checks passed.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from ..fabrication.crease_pattern import crease_pattern
from ..design import solve
from ..fabrication.exchange.dxf import DxfOptions, write_dxf
from ..errors import FabricationError
from ..fabrication.fabricate import FabricationOptions, default_workers, fabricate_design
from ..fabrication.exchange.fold import fold_document, write_fold
from ..fabrication.exchange.pdf import write_print_pdf
from ..fabrication.exchange.svg import write_cutter_svg
from ..design.mesh import facet_mesh
from .plots import loglog_plot
from .problems import FIG8A, FIG10A, surface_spec
from .records import Record, Section, median_time

__all__ = ["fabrication_section", "SIZES", "QUICK_SIZES"]

SIZES = ((6, 10), (10, 20), (20, 40))
QUICK_SIZES = ((6, 10),)
#: Large enough for every design of the sweep at its scale (the layout is timed, not the nesting's refusals).
SHEET_MM = (4000.0, 3000.0)
SCALES_MM = (5.0, 10.0, 20.0, 40.0, 80.0)
CHECKS = "every file re-read and verified inside the timed step (checks passed / checks)"
#: The step of the perforated DXF as a user makes it (crease pattern included, sheets shared out over the workers).
PERFORATED_TOTAL = "total: cko fabricate --outputs dxf --crease perforated"


def _spec(m, n, developable):
    if developable:
        return surface_spec("f10a", FIG10A, m, n, developable=True)
    return surface_spec("f8a", FIG8A, m, n)


def _scale(t, solids):
    """The smallest scale (mm per unit) of :data:`SCALES_MM` at which every solid mode fits."""
    from ..fabrication.solid import SolidOptions, resolve_options

    if not solids:
        return SCALES_MM[0]
    mesh = facet_mesh(t)
    for scale in SCALES_MM:
        try:
            for mode in solids:
                resolve_options(mesh, scale_mm=scale, options=SolidOptions(mode=mode))
            return scale
        except FabricationError:
            continue
    return SCALES_MM[-1]


def _passed(checks):
    checks = list(checks)
    return {"checks_passed": sum(bool(c.passed) for c in checks), "checks": len(checks)}


def _size(m, n, developable, repeat, out):
    from ..fabrication.exchange.previews import write_previews
    from ..fabrication.solid import SolidOptions, make_solid

    t = solve(_spec(m, n, developable)).tessellation
    solids = () if developable else ("shell", "hinged", "truss")
    scale = _scale(t, solids)
    problem = "developable fig 10a (one sheet)" if developable else "non-developable fig 8a (strips)"
    sizes = {"m": m, "n": n, "cells": m * n, "scale_mm": scale}
    rows = []

    def add(step, fn, checks_of=None):
        result, sec, runs = median_time(fn, repeat)
        extra = {"step": step}
        if checks_of is not None:
            extra.update(_passed(checks_of(result)))
        rows.append(Record("fabrication", problem, step, dict(sizes), sec, runs, None, CHECKS, extra))
        return result

    cp = add("crease pattern", lambda: crease_pattern(t, scale_mm=scale, sheet_mm=SHEET_MM), lambda r: r.checks)
    for style in ("line", "perforated"):
        opts = DxfOptions(crease=style)
        add(f"DXF ({style} creases)", lambda: [c for s in range(cp.sheets) for c in
                                               write_dxf(cp, os.path.join(out, f"s{s}.dxf"), sheet=s, options=opts).checks],
            lambda r: r)
    add("SVG for cutters (line creases)", lambda: [c for s in range(cp.sheets) for c in write_cutter_svg(
        cp, os.path.join(out, f"s{s}.svg"), sheet=s).checks], lambda r: r)
    add("PDF print-and-fold (A4, every sheet)", lambda: write_print_pdf(cp, os.path.join(out, "p.pdf")).checks,
        lambda r: r)
    add("FOLD", lambda: write_fold(fold_document(cp, t), os.path.join(out, "p.fold")).checks, lambda r: r)
    add("previews (pattern.svg, model.svg)", lambda: write_previews(cp, t, out, scale_mm=scale).checks,
        lambda r: r)
    mesh = facet_mesh(t)
    for mode in solids:
        add(f"solid ({mode})", lambda: make_solid(mesh, scale_mm=scale, options=SolidOptions(mode=mode)),
            lambda r: r.checks)
    opts = FabricationOptions(scale_mm=scale, sheet_mm=SHEET_MM)
    add("total: default cko fabricate", lambda: fabricate_design(t, os.path.join(out, "all"),
                                                                 developable=developable, options=opts),
        lambda r: r.checks)
    opts = FabricationOptions.from_spec({}, scale_mm=scale, sheet_mm=SHEET_MM, outputs="dxf", crease="perforated")
    add(PERFORATED_TOTAL, lambda: fabricate_design(t, os.path.join(out, "perforated"), developable=developable,
                                                   options=opts), lambda r: r.checks)
    for r in rows:
        r.extra["workers"] = default_workers() if r.method.startswith("total") else 1
    return rows


def fabrication_section(out_dir, quick=False, progress=None):
    """Seconds per output type against design size.

    Parameters
    ----------
    out_dir : path
    quick : bool
        6 x 10 only, one run (for CI).

    Returns
    -------
    Section
    """
    say = progress or (lambda msg: None)
    sizes = QUICK_SIZES if quick else SIZES
    repeat = 1 if quick else 3
    records = []
    with tempfile.TemporaryDirectory() as work:
        for developable in (False, True):
            for m, n in sizes:
                say(f"fabrication: {'developable' if developable else 'non-developable'} {m} x {n}")
                records += _size(m, n, developable, repeat, work)
    figures = [_plot(records, out_dir)]
    return Section("Fabrication: seconds per output against design size", records,
                   _markdown(records, figures, sizes, repeat), figures, _headlines(records))


def _headlines(records):
    from .tables import fmt

    out = []
    for problem in dict.fromkeys(r.problem for r in records):
        rs = [r for r in records if r.problem == problem]
        big = max(r.sizes["cells"] for r in rs)
        at = [r for r in rs if r.sizes["cells"] == big]
        total = next(r for r in at if r.method.startswith("total"))
        perforated = next(r for r in at if r.method == PERFORATED_TOTAL)
        slowest = max((r for r in at if not r.method.startswith("total")), key=lambda r: r.seconds)
        out.append(f"Fabrication, {problem}, {at[0].sizes['m']} x {at[0].sizes['n']} at "
                   f"{fmt(at[0].sizes['scale_mm'])} mm per unit: a default `cko fabricate` takes "
                   f"{fmt(total.seconds)} s, all files verified ({total.extra['workers']} process(es)), its "
                   f"perforated DXF (`--outputs dxf --crease perforated`) {fmt(perforated.seconds)} s; of the outputs "
                   f"timed one by one in one process the slowest is {slowest.method} ({fmt(slowest.seconds)} s).")
    return out


def _plot(records, out_dir):
    series = []
    for problem in dict.fromkeys(r.problem for r in records):
        for step in dict.fromkeys(r.method for r in records if r.problem == problem):
            rs = [r for r in records if r.problem == problem and r.method == step]
            series.append((f"{problem.split(' (')[0]}: {step}", [r.sizes["cells"] for r in rs],
                           [r.seconds for r in rs], "o-" if "non-" in problem else "s--"))
    return loglog_plot(os.path.join(out_dir, "fabrication_time_vs_size.png"), series, "cells m x n",
                       "seconds (median)", "Fabrication: seconds per output against design size", floor=1e-6)


def _markdown(records, figures, sizes, repeat):
    from .tables import fmt, md_table

    lines = ["## Fabrication: seconds per output against design size", "",
             f"Medians of {repeat} run(s), seconds; {CHECKS}.  Scale: the smallest of "
             f"{', '.join(f'{s:g}' for s in SCALES_MM)} mm per unit at which every solid mode fits; sheet "
             f"{SHEET_MM[0]:g} x {SHEET_MM[1]:g} mm so that no size is refused for the sheet.  Each output is "
             f"timed alone in one process; the totals are `cko fabricate` as a user runs it, with its default "
             f"{default_workers()} process(es) on this machine (two: the crease pattern and its files are made "
             f"beside the solid, and without a solid the DXF sheets are shared out).", ""]
    for problem in dict.fromkeys(r.problem for r in records):
        rs = [r for r in records if r.problem == problem]
        steps = list(dict.fromkeys(r.method for r in rs))
        head = ["step"] + [f"{m} x {n}" for m, n in sizes]
        table = [["scale (mm per unit)"] + [fmt(next(r.sizes["scale_mm"] for r in rs if
                                                     (r.sizes["m"], r.sizes["n"]) == s)) for s in sizes]]
        for step in steps:
            row = [step]
            for m, n in sizes:
                r = next(r for r in rs if r.method == step and (r.sizes["m"], r.sizes["n"]) == (m, n))
                ok = (f" ({r.extra['checks_passed']}/{r.extra['checks']})" if "checks" in r.extra else "")
                row.append(fmt(r.seconds) + ok)
            table.append(row)
        lines += [f"**{problem}**", "", md_table(head, table), ""]
        if len(sizes) >= 3:
            cells = np.array([m * n for m, n in sizes], float)
            exps = []
            for step in steps:
                sec = [next(r.seconds for r in rs if r.method == step and (r.sizes["m"], r.sizes["n"]) == s)
                       for s in sizes]
                exps.append(f"{step} {fmt(float(np.polyfit(np.log(cells), np.log(sec), 1)[0]), 2)}")
            lines += ["Growth exponent k of seconds ~ (m n)^k: " + "; ".join(exps) + ".", ""]
    lines += [f"![fabrication time against size]({os.path.basename(figures[0])})", ""]
    return "\n".join(lines)
