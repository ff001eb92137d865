"""One catalog entry at a time, never stopping a batch: solve, fabricate, analyse.

The functions behind the workflow's rules.  Each writes its files into the
entry's directory and returns a record; a design problem (an infeasible or
invalid spec, a fabrication request that cannot be met, a failed check or
verification) becomes the record's ``status`` and ``reason``, not an
exception, so one bad design does not stop the others.  Files are written
atomically; placeholders say why a preview is missing.

Statuses, in the order a summary sorts them: :data:`STATUSES`.
"""

from __future__ import annotations

import json
import os
import time

from .errors import CkoError, FabricationError, InfeasibleDesignError, SpecError, VerificationError
from .files import atomic_path, remove_stale_temporaries

__all__ = ["STATUSES", "solve_entry", "fabricate_entry", "analyze_entry", "write_placeholder", "read_json"]

#: ``ok``: made and every check passed; ``check failed``: made, a check failed
#: (the record names it); ``infeasible``: no design satisfies the spec;
#: ``invalid``: the spec is refused; ``fabrication refused``: the files cannot
#: be made as asked (e.g. a piece larger than the sheet); ``skipped``: nothing
#: to fabricate (the design was not made).
STATUSES = ("ok", "check failed", "infeasible", "invalid", "fabrication refused", "skipped")


def _write_json(path, record):
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(record, f, indent=1)


def read_json(path):
    with open(path) as f:
        return json.load(f)


def solve_entry(spec, directory):
    """Solve ``spec`` into ``directory/design.json`` (with ``status``, ``reason``, ``seconds``).

    Returns
    -------
    dict
        The design.json record.
    """
    from .design import solve

    os.makedirs(directory, exist_ok=True)
    remove_stale_temporaries(directory)
    t0 = time.perf_counter()
    try:
        result = solve(spec)
    except InfeasibleDesignError as exc:
        record = {"name": spec.get("name"), "kind": spec.get("kind"), "status": "infeasible", "reason": str(exc),
                  "spec": spec}
    except CkoError as exc:
        record = {"name": spec.get("name"), "kind": spec.get("kind"), "status": "invalid", "reason": str(exc),
                  "spec": spec}
    else:
        record = result.to_dict()
        failed = [c.name for c in result.checks if not c.passed]
        record["status"] = "check failed" if failed else "ok"
        record["reason"] = "; ".join(failed)
    record["seconds"] = time.perf_counter() - t0
    _write_json(os.path.join(directory, "design.json"), record)
    return record


def write_placeholder(path, title, text):
    """A PNG saying why there is no picture (for reports and summaries)."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(6, 2.4))
    fig.text(0.5, 0.7, title, ha="center", va="center", fontsize=12, weight="bold")
    fig.text(0.5, 0.35, "\n".join(textwrap.wrap(text, 80)[:6]), ha="center", va="center", fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


PREVIEWS = ("pattern.png", "model.png")


def fabricate_entry(directory, **options):
    """Fabricate the design in ``directory`` (see :func:`cko.fabricate.fabricate`); record in ``fabrication.json``.

    ``pattern.png`` and ``model.png`` always exist afterwards: the previews,
    or placeholders saying why there are none.

    Returns
    -------
    dict
        ``{"status", "reason", "files", "notes", "seconds", "checks_failed"}``.
    """
    from .fabricate import fabricate

    design = read_json(os.path.join(directory, "design.json"))
    name = design.get("name", os.path.basename(os.path.normpath(directory)))
    t0 = time.perf_counter()
    record = {"name": name, "files": [], "notes": [], "reason": "", "checks_failed": []}
    if design.get("status") in ("infeasible", "invalid"):
        record.update(status="skipped", reason=f"design {design['status']}: {design.get('reason', '')}")
    else:
        try:
            result = fabricate(directory, **options)
        except (FabricationError, SpecError) as exc:
            record.update(status="fabrication refused", reason=str(exc))
        except VerificationError as exc:
            record.update(status="check failed", reason=f"verification failed: {exc}")
        else:
            failed = [c.name for c in result.checks if not c.passed]
            record.update(status="check failed" if failed else "ok", reason="; ".join(failed),
                          files=[os.path.basename(p) for p in result.files], notes=result.notes,
                          checks_failed=failed, seconds_by_output=result.seconds)
    for png in PREVIEWS:
        if png not in record["files"]:
            write_placeholder(os.path.join(directory, png), f"{name}: no {png[:-4]} preview",
                              record["reason"] or record["status"])
    record["seconds"] = time.perf_counter() - t0
    _write_json(os.path.join(directory, "fabrication.json"), record)
    return record


def analyze_entry(spec, directory):
    """Analyse a ``kind: unit`` entry: ``analysis.json`` (as ``cko analyze --json``) and ``landscape.png``."""
    from .analysis import analyze_unit
    from .figures import figure_energy_landscape

    os.makedirs(directory, exist_ok=True)
    t0 = time.perf_counter()
    args = (spec["n"], spec["a"], spec["b"], spec["c"], spec["beta"])
    try:
        record = {"name": spec["name"], "kind": "unit", **analyze_unit(*args).to_dict()}
        record["status"], record["reason"] = "ok", ""
    except CkoError as exc:
        record = {"name": spec["name"], "kind": "unit", "status": "invalid", "reason": str(exc)}
    png = os.path.join(directory, "landscape.png")
    if record["status"] == "ok":
        with atomic_path(png) as tmp:
            figure_energy_landscape(tmp, *args)
    else:
        write_placeholder(png, f"{spec['name']}: no landscape", record["reason"])
    record["seconds"] = time.perf_counter() - t0
    _write_json(os.path.join(directory, "analysis.json"), record)
    return record
