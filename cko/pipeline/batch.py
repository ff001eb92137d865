"""One catalog entry at a time, never stopping a batch: solve, fabricate, analyse.

The functions behind the workflow's rules.  Each writes its files into the
entry's directory and returns a record; a design problem (an infeasible or
invalid spec, a fabrication request that cannot be met, a failed check or
verification) becomes the record's ``status`` and ``reason``, not an
exception, so one bad design does not stop the others.  Files are written
atomically; placeholders say why a preview is missing.

Statuses: :class:`cko.status.Status` (:data:`STATUSES`: their values, in the order a summary lists them).
"""

from __future__ import annotations

import json
import os
import sys
import time

from ..errors import BusyError, CkoError, FabricationError, InfeasibleDesignError, SpecError, VerificationError
from ..files import atomic_path, directory_lock, remove_stale_temporaries, write_json
from ..status import Status

__all__ = ["STATUSES", "solve_entry", "fabricate_entry", "simulate_entry", "analyze_entry", "write_placeholder", "read_json"]

#: The values of :class:`cko.status.Status` (what each means and who sets it), in the order a summary lists
#: them: ``ok``, ``check failed``, ``infeasible``, ``invalid``, ``fabrication refused``, ``error``, ``skipped``.
STATUSES = tuple(s.value for s in Status)


def _unexpected(exc):
    """Status ``error`` for an exception no stage raises on purpose: the reason names it, the traceback goes to
    stderr (the job's log), and the batch goes on."""
    import traceback

    traceback.print_exception(exc, file=sys.stderr)
    from ..inputs import shorten

    return {"status": Status.ERROR, "reason": f"unexpected {type(exc).__name__}: {shorten(str(exc), 200)[1:-1]} "
                                         "(a bug in cko: the traceback is in this entry's log)"}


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
    from ..design import solve

    with directory_lock(directory, create=True):
        return _solve_entry(solve, spec, directory)


def _solve_entry(solve, spec, directory):
    remove_stale_temporaries(directory)
    t0 = time.perf_counter()
    try:
        result = solve(spec)
    except InfeasibleDesignError as exc:
        record = {"name": spec.get("name"), "kind": spec.get("kind"), "status": Status.INFEASIBLE, "reason": str(exc),
                  "spec": spec}
    except CkoError as exc:
        record = {"name": spec.get("name"), "kind": spec.get("kind"), "status": Status.INVALID, "reason": str(exc),
                  "spec": spec}
    except Exception as exc:                                  # a bug: this entry fails, the batch goes on
        record = {"name": spec.get("name"), "kind": spec.get("kind"), **_unexpected(exc), "spec": spec}
    else:
        record = result.to_dict()
        failed = [c.name for c in result.checks if not c.passed]
        record["status"] = Status.CHECK_FAILED if failed else Status.OK
        record["reason"] = "; ".join(failed)
    record["seconds"] = time.perf_counter() - t0
    write_json(os.path.join(directory, "design.json"), record)
    return record


def write_placeholder(path, title, text, format="png"):
    """A picture saying why there is no picture (for reports and summaries): an SVG, a PNG, or a one-frame GIF.

    ``format="svg"`` is drawn as text (:func:`cko.fabrication.preview.placeholder_svg`); PNG and
    GIF with matplotlib.
    """
    if format == "svg":
        from ..fabrication.preview import placeholder_svg

        with atomic_path(path) as tmp, open(tmp, "w") as f:
            f.write(placeholder_svg(title, text))
        return
    import io
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(6, 2.4))
    fig.text(0.5, 0.7, title, ha="center", va="center", fontsize=12, weight="bold")
    fig.text(0.5, 0.35, "\n".join(textwrap.wrap(text, 80)[:6]), ha="center", va="center", fontsize=8)
    with atomic_path(path) as tmp:
        if format == "gif":
            from PIL import Image

            buffer = io.BytesIO()
            fig.savefig(buffer, dpi=100, format="png")
            buffer.seek(0)
            with Image.open(buffer) as im:
                im.convert("P", palette=Image.ADAPTIVE).save(tmp, format="GIF")
        else:
            fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


#: The previews every fabricated design directory has afterwards (drawings, or placeholders saying why not).
PREVIEWS = ("pattern.svg", "model.svg")


def fabricate_entry(directory, **options):
    """Fabricate the design in ``directory`` (see :func:`cko.fabrication.fabricate.fabricate`); record in ``fabrication.json``.

    Holds the directory's lock (:func:`cko.files.directory_lock`) throughout.
    ``fabrication.json`` is the record :func:`~cko.fabrication.fabricate.fabricate` wrote
    (files, options, notes, seconds by output) with this entry's ``status``,
    ``reason`` and total ``seconds``.  When nothing is fabricated (a design
    not made, a refused request, a failed check) the outputs an earlier run
    recorded are removed, so the record's ``files`` (empty) is true.
    ``pattern.svg`` and ``model.svg`` always exist afterwards: the previews,
    or placeholders saying why there are none.

    Returns
    -------
    dict
        ``{"status", "reason", "files", "notes", "seconds", "checks_failed", ...}``.

    Raises
    ------
    BusyError
        Another cko process is writing ``directory``.
    """
    from ..design.record import DESIGN_FILE, RECORD_FILE, not_made, read_fabrication_record, read_json_object
    from ..fabrication.fabricate import fabricate, remove_outputs

    directory = os.fspath(directory)
    t0 = time.perf_counter()
    with directory_lock(directory):
        name = os.path.basename(os.path.normpath(directory))
        record = {"name": name, "files": [], "notes": [], "reason": "", "checks_failed": []}
        try:
            design = read_json_object(os.path.join(directory, DESIGN_FILE))
        except CkoError as exc:
            design = None
            record.update(status=Status.FABRICATION_REFUSED, reason=str(exc))
        if design is not None:
            if isinstance(design.get("name"), str):
                record["name"] = name = design["name"]
            if not_made(design):
                record.update(status=Status.SKIPPED, reason=f"design {design['status']}: {design.get('reason', '')}")
            else:
                try:
                    result = fabricate(directory, workers=1, **options)   # the batch runs jobs side by side
                except (FabricationError, SpecError) as exc:
                    record.update(status=Status.FABRICATION_REFUSED, reason=str(exc))
                except VerificationError as exc:
                    record.update(status=Status.CHECK_FAILED, reason=f"verification failed: {exc}",
                                  checks_failed=[c.name for c in getattr(exc, "checks", []) if not c.passed])
                except BusyError:
                    raise
                except Exception as exc:                  # a bug: this entry fails, the batch goes on
                    record.update(_unexpected(exc))
                else:
                    record = {**result.record, "status": Status.OK, "reason": ""}
        if record["status"] != Status.OK:                     # nothing made: no earlier output stays claimed
            try:
                earlier = (read_fabrication_record(directory) or {}).get("files", [])
            except CkoError:
                earlier = []
            remove_outputs(directory, earlier, name)
        for picture in PREVIEWS:
            if picture not in record["files"]:
                why = record["reason"] or ("not among the outputs asked for (fabrication option 'outputs')"
                                           if record["status"] == Status.OK else record["status"])
                write_placeholder(os.path.join(directory, picture), f"{name}: no {picture[:-4]} preview", why,
                                  format="svg")
        record["seconds"] = time.perf_counter() - t0
        write_json(os.path.join(directory, RECORD_FILE), record)
    return record


def simulate_entry(directory, **options):
    """Simulate the design in ``directory`` (:func:`cko.pipeline.simulation_files.simulate_directory`); never raise.

    ``simulation.json``, ``compression.png`` and ``compression.gif`` always exist afterwards (the
    report shows both pictures): the simulation with ``status`` ``ok``, or a record ``{"name",
    "status", "reason"}`` with placeholder pictures saying why (the GIF a single frame, never an
    earlier run's animation): ``skipped`` (the design was not made), ``invalid`` (a bad
    design.json or option), ``check failed`` (no equilibrium path), ``error`` (a bug).

    Raises
    ------
    BusyError
        Another cko process is writing ``directory``.
    """
    from ..design.record import DESIGN_FILE, not_made, read_json_object
    from ..simulation.path import PathError
    from .simulation_files import GIF_FILE, PLOT_FILE, SIMULATION_FILE, simulate_directory

    directory = os.fspath(directory)
    name = os.path.basename(os.path.normpath(directory))
    try:
        design = read_json_object(os.path.join(directory, DESIGN_FILE))
        name = design["name"] if isinstance(design.get("name"), str) else name
        if not_made(design):
            record = {"name": name, "status": Status.SKIPPED,
                      "reason": f"design {design['status']}: {design.get('reason', '')}"}
        else:
            ok = {"name": name, "status": Status.OK, "reason": ""}
            return {**simulate_directory(directory, extra=ok, **options).to_dict(), **ok}
    except BusyError:
        raise
    except PathError as exc:
        record = {"name": name, "status": Status.CHECK_FAILED, "reason": f"no equilibrium path: {exc}"}
    except CkoError as exc:
        record = {"name": name, "status": Status.INVALID, "reason": str(exc)}
    except Exception as exc:                                  # a bug: this entry fails, the batch goes on
        record = {"name": name, **_unexpected(exc)}
    with directory_lock(directory):
        write_json(os.path.join(directory, SIMULATION_FILE), record)
        why = record["reason"] or record["status"]
        write_placeholder(os.path.join(directory, PLOT_FILE), f"{name}: no simulation", why)
        write_placeholder(os.path.join(directory, GIF_FILE), f"{name}: no simulation", why, format="gif")
    return record


def analyze_entry(spec, directory):
    """Analyse a ``kind: unit`` entry: ``analysis.json`` (as ``cko analyze --json``) and ``landscape.png``."""
    from ..model.analysis import analyze_unit
    from .figures import figure_energy_landscape

    with directory_lock(directory, create=True):
        return _analyze_entry(analyze_unit, figure_energy_landscape, spec, directory)


def _analyze_entry(analyze_unit, figure_energy_landscape, spec, directory):
    t0 = time.perf_counter()
    args = (spec["n"], spec["a"], spec["b"], spec["c"], spec["beta"])
    try:
        record = {"name": spec["name"], "kind": "unit", **analyze_unit(*args).to_dict()}
        record["status"], record["reason"] = Status.OK, ""
    except CkoError as exc:
        record = {"name": spec["name"], "kind": "unit", "status": Status.INVALID, "reason": str(exc)}
    except Exception as exc:                                  # a bug: this entry fails, the batch goes on
        record = {"name": spec["name"], "kind": "unit", **_unexpected(exc)}
    png = os.path.join(directory, "landscape.png")
    if record["status"] == Status.OK:
        try:
            with atomic_path(png) as tmp:
                figure_energy_landscape(tmp, *args)
        except Exception as exc:                              # the analysis stands; the picture says why not
            failure = _unexpected(exc)
            record.update(status=Status.ERROR, reason=f"landscape: {failure['reason']}")
    if record["status"] != Status.OK:
        write_placeholder(png, f"{spec['name']}: no landscape", record["reason"])
    record["seconds"] = time.perf_counter() - t0
    write_json(os.path.join(directory, "analysis.json"), record)
    return record
