"""Run the benchmark suites and write ``bench.json`` and ``REPORT.md``."""

from __future__ import annotations

import datetime
import importlib
import json
import os
import sys
import time

from ..errors import CkoError
from ..files import atomic_path
from .records import machine_info

__all__ = ["SUITES", "run_bench", "REGENERATE"]

#: Suite name -> (module, function): run in this order.
SUITES = {
    "solvers": ("cko.bench.solvers", "solvers_section"),
    "units": ("cko.bench.units", "units_section"),
    "surfaces": ("cko.bench.surfaces", "surfaces_section"),
    "fabrication": ("cko.bench.fabrication", "fabrication_section"),
    "conditioning": ("cko.bench.conditioning", "conditioning_section"),
    "simulate": ("cko.bench.simulation", "simulation_section"),
    "workflow": ("cko.bench.workflow", "workflow_section"),
    "profile": ("cko.bench.profile", "profile_section"),
}

#: The command that regenerates the committed report (stated at its top).
REGENERATE = "cko bench --out bench/report"


def run_bench(out, quick=False, suites=None, progress=None):
    """Run the benchmark and write ``out/bench.json``, ``out/REPORT.md`` and the plots.

    Parameters
    ----------
    out : path
        Output directory (created).
    quick : bool
        Smaller sizes and fewer repeats: the whole run takes under two
        minutes (CI runs it; no timing is asserted).
    suites : list of str or None
        Names of :data:`SUITES` to run (default: all, in order).
    progress : callable or None
        Called with a short message as each measurement starts.

    Returns
    -------
    dict
        The ``bench.json`` document.

    Raises
    ------
    CkoError
        An unknown suite name (nothing is run or written).
    """
    names = list(SUITES) if suites is None else list(suites)
    unknown = [s for s in names if s not in SUITES]
    if unknown:
        raise CkoError(f"unknown benchmark suite(s) {', '.join(map(repr, unknown))}; choose from "
                       f"{', '.join(SUITES)}")
    os.makedirs(out, exist_ok=True)
    start = time.perf_counter()
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    say = progress or (lambda msg: None)

    def timed_say(msg):
        say(f"[{time.perf_counter() - start:6.1f} s] {msg}")

    sections = []
    for name in names:
        module, func = SUITES[name]
        timed_say(f"suite {name}")
        fn = getattr(importlib.import_module(module), func)
        t0 = time.perf_counter()
        section = fn(out, quick=quick, progress=timed_say)
        sections.append((name, section, time.perf_counter() - t0))
    total = time.perf_counter() - start
    command = "cko bench" + (" --quick" if quick else "") + f" --out {out}" + \
        ("" if suites is None else f" --suites {','.join(names)}")
    doc = {"command": command, "quick": bool(quick), "date": stamp, "seconds": total, "machine": machine_info(),
           "python_executable": sys.executable,
           "suites": {name: {"title": s.title, "seconds": sec, "figures": [os.path.basename(f) for f in s.figures],
                             "headlines": list(s.headlines)} for name, s, sec in sections},
           "records": [r.to_dict() for _, s, _ in sections for r in s.records]}
    with atomic_path(os.path.join(out, "bench.json")) as tmp, open(tmp, "w") as f:
        json.dump(doc, f, indent=1, default=float)
    with atomic_path(os.path.join(out, "REPORT.md")) as tmp, open(tmp, "w") as f:
        f.write(_report(doc, sections, quick))
    timed_say(f"wrote {os.path.join(out, 'REPORT.md')} and bench.json ({len(doc['records'])} records)")
    return doc


def _report(doc, sections, quick):
    m = doc["machine"]
    libs = ", ".join(f"{k} {v}" for k, v in m["libraries"].items() if v)
    lines = [f"<!-- regenerate: {REGENERATE} -->",
             "# cko benchmark: speed against error", "",
             f"Regenerate with `{REGENERATE}` (about {doc['seconds'] / 60:.0f} min on the machine below); "
             "`cko bench --quick --out DIR` is the two-minute version that CI runs." if not quick else
             f"Quick run (`{doc['command']}`): smaller sizes and fewer repeats; the full report is "
             f"`{REGENERATE}`.", "",
             f"Measured {doc['date']} in {doc['seconds']:.0f} s on {m['cpu']} ({m['cores']} cores), {m['system']}, "
             f"Python {m['python']}; {libs}.  Times are medians of repeated runs (wall clock, "
             "`time.perf_counter`) on a shared machine: compare ratios within this run.  Every record is in "
             "`bench.json` with its error's definition.", "", "## Headlines", ""]
    for name, s, _ in sections:
        for h in s.headlines:
            lines.append(f"- {h}")
    lines += ["", "## Contents", ""]
    for name, s, sec in sections:
        anchor = s.title.lower().replace(" ", "-")
        anchor = "".join(ch for ch in anchor if ch.isalnum() or ch in "-_")
        lines.append(f"- [{s.title}](#{anchor}) ({sec:.0f} s)")
    lines.append("")
    for _, s, _ in sections:
        lines += [s.markdown.rstrip(), ""]
    return "\n".join(lines)
