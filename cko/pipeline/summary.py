"""The summary of a batch: one row per catalog entry, as CSV and as an HTML page.

Reads what :mod:`cko.pipeline.batch` wrote into ``ROOT/<name>/`` (``design.json``,
``fabrication.json`` and, when the batch simulates, ``simulation.json``; ``analysis.json`` for
units) and nothing else.
Lengths in design units, barriers ``U/(EA c_1)``, times in seconds.
"""

from __future__ import annotations

import csv
import html
import os
from collections import Counter

from .batch import read_json
from ..files import atomic_path
from ..status import Status

__all__ = ["COLUMNS", "summary_rows", "write_summary_csv", "write_summary_html"]

#: Columns of ``summary.csv``, in order.
COLUMNS = ("design", "kind", "status", "reason", "layers", "cells_per_layer", "cells", "developable",
           "max_ring_error", "max_facet_error", "barriers", "solve_seconds", "fabricate_seconds", "files",
           "thumbnail", "stable_full_model", "collapse_as_designed", "robust_up_to_k")


def _fmt(x, spec=".3g"):
    return "" if x is None else format(x, spec)


def _design_row(name, directory):
    d = read_json(os.path.join(directory, "design.json"))
    fab_path = os.path.join(directory, "fabrication.json")
    fab = read_json(fab_path) if os.path.exists(fab_path) else {"status": Status.SKIPPED, "reason": "not fabricated"}
    status, reason = d.get("status", Status.OK), d.get("reason", "")
    if status in (Status.OK, Status.CHECK_FAILED) and fab["status"] != Status.OK:
        if fab["status"] != Status.SKIPPED or status == Status.OK:
            status, reason = fab["status"], fab.get("reason", "")
    layers = d.get("layers") or []
    fit = d.get("fit") or {}
    n = d.get("n") or d.get("spec", {}).get("n")
    return {
        "design": name, "kind": d.get("kind", ""), "status": status, "reason": reason,
        "layers": len(layers) if layers else "", "cells_per_layer": n if layers else "",
        "cells": len(layers) * n if layers else "", "developable": d.get("developable", ""),
        "max_ring_error": _fmt(fit.get("max_ring_error")), "max_facet_error": _fmt(fit.get("max_facet_error")),
        "barriers": ";".join(_fmt(L.get("barrier"), ".4g") for L in layers),
        "solve_seconds": _fmt(d.get("seconds"), ".3f"), "fabricate_seconds": _fmt(fab.get("seconds"), ".3f"),
        "files": ";".join(["design.json"] + fab.get("files", []) + _simulation_files(directory)),
        "thumbnail": "pattern.svg",
        **_simulation_columns(directory),
    }


#: The simulation's columns and their headings in ``summary.html`` (shown when the batch simulated).
SIMULATION_HEADS = {"stable_full_model": "stable in the full model", "collapse_as_designed": "collapse as designed",
                    "robust_up_to_k": "bistable up to K"}


def _simulation_files(directory):
    """The nodal simulation's files in ``directory`` (``simulation.json`` and its pictures), for ``files``."""
    names = ("simulation.json", "compression.png", "compression.gif")
    return [f for f in names if os.path.isfile(os.path.join(directory, f))] \
        if os.path.isfile(os.path.join(directory, names[0])) else []


def _simulation_columns(directory):
    """The nodal simulation's columns (``simulation.json`` of ``cko simulate`` or the batch), blank without one."""
    path = os.path.join(directory, "simulation.json")
    sim = read_json(path) if os.path.exists(path) else {}
    if sim.get("status", Status.OK) != Status.OK or "states" not in sim:
        return {"stable_full_model": "", "collapse_as_designed": "", "robust_up_to_k": ""}
    full = [s.get("stable_full") for s in sim["states"]]
    reduced = [s.get("stable_reduced") for s in sim["states"]]
    if all(x is True for x in full):
        stable = "yes"
    elif any(x is None for x in full):
        stable = "undecided"
    elif all(x is True for x in reduced) and sim.get("rings") == "free":
        stable = "only with rigid rings"
    else:
        stable = "no"
    as_designed = "yes" if sim.get("collapse_order") == sim.get("designed_order") else "no"
    return {"stable_full_model": stable, "collapse_as_designed": as_designed,
            "robust_up_to_k": _fmt(sim.get("robust_up_to_k"))}


def _unit_row(name, directory):
    a = read_json(os.path.join(directory, "analysis.json"))
    ok = a.get("status") == Status.OK
    return {
        "design": name, "kind": "unit", "status": a.get("status", ""),
        "reason": a.get("classification", "") if ok else a.get("reason", ""),
        "layers": 1 if ok else "", "cells_per_layer": a.get("n", "") if ok else "", "cells": a.get("n", "") if ok else "",
        "developable": "", "max_ring_error": "", "max_facet_error": "",
        "barriers": _fmt(a.get("barrier"), ".4g"), "solve_seconds": _fmt(a.get("seconds"), ".3f"),
        "fabricate_seconds": "", "files": "analysis.json;landscape.png", "thumbnail": "landscape.png",
        "stable_full_model": "", "collapse_as_designed": "", "robust_up_to_k": "",
    }


def summary_rows(root, names):
    """One row per entry (in ``names`` order); paths in ``files``/``thumbnail`` relative to the entry's directory."""
    rows = []
    for name in names:
        directory = os.path.join(root, name)
        unit = os.path.exists(os.path.join(directory, "analysis.json"))
        rows.append(_unit_row(name, directory) if unit else _design_row(name, directory))
    return rows


def write_summary_csv(rows, path):
    """``summary.csv``: :data:`COLUMNS`, one row per entry."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 4px 8px; vertical-align: top; }
th { background: #f3f3f3; position: sticky; top: 0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.reason { max-width: 28em; font-size: 12px; }
.ok { background: #e3f4e1; } .check-failed { background: #fff3cd; }
.infeasible, .invalid, .fabrication-refused { background: #f8d7da; } .error { background: #f1b0b7; }
.skipped { background: #eee; }
img { width: 150px; border: 1px solid #ddd; }
"""


def write_summary_html(rows, path, *, title="cko batch summary", root="."):
    """``summary.html``: counts by status, then the table with links to every file and preview thumbnails.

    ``root`` is the directory of the entries relative to the page.
    """
    counts = Counter(r["status"] for r in rows)
    parts = [f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             f"<style>{_STYLE}</style></head><body>", f"<h1>{html.escape(title)}</h1>",
             "<p>" + ", ".join(f"<b>{counts[s]}</b> {s}" for s in Status if counts[s]) +
             f" &mdash; {len(rows)} entries. Lengths in design units, barriers U/(EA c<sub>1</sub>), "
             "times in seconds.</p>", "<table><thead><tr>"]
    simulated = any(r.get("stable_full_model") for r in rows)       # the batch ran the nodal simulation
    head = ["design", "preview", "kind", "status", "reason", "layers", "cells / layer", "ring error",
            "facet error", "barriers", "solve s", "fabricate s"]
    head += list(SIMULATION_HEADS.values()) if simulated else []
    head.append("files")
    parts.append("".join(f"<th>{h}</th>" for h in head) + "</tr></thead><tbody>")
    for r in rows:
        base = f"{root}/{r['design']}"
        link = lambda f: f"<a href='{html.escape(base)}/{html.escape(f)}'>{html.escape(f)}</a>"  # noqa: E731
        cls = r["status"].replace(" ", "-")
        cells = [f"<b>{html.escape(r['design'])}</b>",
                 f"<a href='{html.escape(base)}/{r['thumbnail']}'><img src='{html.escape(base)}/{r['thumbnail']}' "
                 f"alt='{html.escape(r['design'])} preview'></a>",
                 html.escape(str(r["kind"])), f"<span>{html.escape(r['status'])}</span>"]
        row = [f"<td>{c}</td>" for c in cells]
        row[3] = f"<td class='{cls}'>{html.escape(r['status'])}</td>"
        row.append(f"<td class='reason'>{html.escape(str(r['reason']))}</td>")
        for key in ("layers", "cells_per_layer", "max_ring_error", "max_facet_error"):
            row.append(f"<td class='num'>{html.escape(str(r[key]))}</td>")
        row.append(f"<td class='num'>{html.escape(r['barriers'].replace(';', ', '))}</td>")
        for key in ("solve_seconds", "fabricate_seconds") + (tuple(SIMULATION_HEADS) if simulated else ()):
            row.append(f"<td class='num'>{html.escape(str(r[key]))}</td>")
        row.append("<td>" + "<br>".join(link(f) for f in r["files"].split(";") if f) + "</td>")
        parts.append(f"<tr class='row-{cls}'>" + "".join(row) + "</tr>")
    parts.append("</tbody></table></body></html>\n")
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write("\n".join(parts))
