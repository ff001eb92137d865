"""Benchmark suite: batch throughput of the Snakemake workflow on a seeded catalog of mixed designs.

A catalog of ``N`` entries (:func:`cko.bench.catalog.mixed_catalog`, seed 0:
units, non-developable and developable surfaces, energy targets, sized like
the paper's) is run end to end by ``snakemake --cores C`` in a temporary copy
of the project (``config/``, ``workflow/``; figures off), from
an empty ``outputs/``.  Reported: entries per second, wall time, the share of
each rule (from the jobs' ``benchmark:`` files, Python start-up and imports
included), the share of each output (the records' own seconds: solve, unit
analysis, crease pattern, DXF, FOLD, previews, solid), peak memory per job,
the in-process time of the same entries (:func:`cko.pipeline.jobs.build_batch`
in this process: what Snakemake and the job processes add is the
difference), and a rerun after one entry changed (how many entries it
rebuilt, and its wall time).  Every file is verified by its writer as in any
run; the suite counts the statuses.

Needs the source tree (the workflow is not part of the wheel): from an
installed wheel without it the suite reports that it was skipped.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

from .records import Record, Section

__all__ = ["workflow_section", "run_catalog", "project_root", "ENTRIES", "QUICK_ENTRIES", "TITLE"]

#: Catalog size of the full and the quick suite.
ENTRIES, QUICK_ENTRIES = 200, 20
TITLE = "Batch throughput: the workflow on a seeded mixed catalog"
_TIMEOUT_S = 3600                       # a bound on a hung run, not a timing assumption


def project_root():
    """The source tree holding ``workflow/Snakefile`` above the cko package, or ``None``."""
    root = Path(__file__).resolve().parents[2]
    return root if (root / "workflow" / "Snakefile").is_file() else None


def _copy_project(root, work):
    for name in ("config", "workflow"):
        src = root / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, work / name)


def _write_catalog(path, count, seed):
    import yaml

    from .catalog import mixed_catalog

    catalog = mixed_catalog(count, seed=seed)
    path.write_text(yaml.safe_dump(catalog, sort_keys=False))
    return catalog


def _snakemake(work, cores, extra=()):
    cmd = [sys.executable, "-m", "snakemake", "--cores", str(cores), "--quiet", "--config",
           "catalog=catalog.yaml", "figures=False", *extra]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=_TIMEOUT_S)
    wall = time.perf_counter() - t0
    if p.returncode:
        raise RuntimeError(f"snakemake failed (exit {p.returncode}): {p.stderr[-2000:]}")
    return wall, p.stderr


def _jobs(out):
    """Per-job rows of the ``benchmark:`` files: ``[(rule, seconds, max_rss MB)]``."""
    rows = []
    for tsv in sorted((out / "benchmarks").rglob("*.tsv")):
        rule = tsv.parent.name if tsv.parent.name != "benchmarks" else tsv.stem
        with open(tsv) as f:
            row = next(csv.DictReader(f, delimiter="\t"))
        rss = row.get("max_rss", "NA")
        rows.append((rule, float(row["s"]), float(rss) if rss not in ("NA", "") else None))
    return rows


def _outputs(out, names):
    """Seconds by output summed over entries, and the entries' statuses."""
    seconds, status = defaultdict(float), Counter()
    for name in names:
        d = out / name
        if (d / "analysis.json").is_file():
            rec = json.loads((d / "analysis.json").read_text())
            seconds["unit analysis + landscape"] += float(rec.get("seconds") or 0.0)
            status[rec["status"]] += 1
            continue
        design = json.loads((d / "design.json").read_text())
        seconds["solve + checks"] += float(design.get("seconds") or 0.0)
        fab = json.loads((d / "fabrication.json").read_text())
        for key, sec in (fab.get("seconds_by_output") or {}).items():
            seconds[key] += float(sec)
        status[design["status"] if fab["status"] == "skipped" else fab["status"]] += 1
    return dict(seconds), status


def _in_process(catalog_path, names):
    """Seconds to build every entry in this process (no Snakemake, no job processes), into a fresh folder."""
    from ..pipeline.catalog import load_catalogs
    from ..pipeline.jobs import build_batch

    entries = load_catalogs([str(catalog_path)])
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        build_batch([entries[n] for n in names], d, say=lambda line: None)
        return time.perf_counter() - t0


def run_catalog(count=ENTRIES, *, cores=2, seed=0, in_process=True, rerun=True, progress=None):
    """Run a seeded catalog of ``count`` entries through the workflow; return the measurements (a dict).

    Parameters
    ----------
    count : int
        Entries of :func:`cko.bench.catalog.mixed_catalog`.
    cores : int
        ``snakemake --cores``.
    seed : int
        The catalog's seed.
    in_process : bool
        Also time the same entries in this process.
    rerun : bool
        Also change one entry and run again (how many entries are rebuilt, and the wall time).
    progress : callable or None

    Returns
    -------
    dict
        ``wall_s, entries_per_s, jobs, rules {rule: {"jobs", "seconds"}}, outputs {output: seconds},
        statuses, max_rss_mb, median_rss_mb, in_process_s, rerun {...}``.

    Raises
    ------
    RuntimeError
        No source tree (see :func:`project_root`), or snakemake failed.
    """
    root = project_root()
    if root is None:
        raise RuntimeError("the workflow suite needs the source tree (workflow/Snakefile); not found above "
                           f"{Path(__file__).resolve().parents[1]}")
    say = progress or (lambda msg: None)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        _copy_project(root, work)
        catalog = _write_catalog(work / "catalog.yaml", count, seed)
        names = list(catalog["designs"])
        say(f"workflow: snakemake --cores {cores} on a seeded catalog of {count} entries")
        wall, log = _snakemake(work, cores)
        jobs = _jobs(work / "outputs")
        rules = defaultdict(lambda: {"jobs": 0, "seconds": 0.0})
        for rule, sec, _ in jobs:
            key = "build_batch_<k>" if rule == "batches" else rule
            rules[key]["jobs"] += 1
            rules[key]["seconds"] += sec
        rss = [r for _, _, r in jobs if r is not None]
        outputs, statuses = _outputs(work / "outputs", names)
        result = {"entries": count, "seed": seed, "cores": cores, "wall_s": wall, "entries_per_s": count / wall,
                  "jobs": len(jobs), "rules": dict(rules), "outputs": outputs, "statuses": dict(statuses),
                  "max_rss_mb": max(rss) if rss else None, "median_rss_mb": statistics.median(rss) if rss else None}
        if rerun:
            say("workflow: one entry changed, rerun")
            changed = next(n for n in names if catalog["designs"][n]["kind"] == "energy")
            catalog["designs"][changed]["n"] = 12 if catalog["designs"][changed]["n"] != 12 else 10
            import yaml

            (work / "catalog.yaml").write_text(yaml.safe_dump(catalog, sort_keys=False))
            again, log = _snakemake(work, cores)
            lines = (work / "outputs/logs/progress.jsonl").read_text().splitlines()[1:]   # this run's entries
            built = sorted(e["name"] for e in map(json.loads, lines) if e["built"])
            result["rerun"] = {"changed": changed, "wall_s": again, "rebuilt": built}
        if in_process:
            say(f"workflow: the same {count} entries in one process")
            result["in_process_s"] = _in_process(work / "catalog.yaml", names)
    return result


def _markdown(r):
    total_jobs = sum(v["seconds"] for v in r["rules"].values())
    md = [f"## {TITLE}", "",
          f"A seeded catalog of {r['entries']} entries (`cko.bench.catalog.mixed_catalog({r['entries']}, "
          f"seed={r['seed']})`: units, non-developable and developable surfaces, energy targets, sized like the "
          f"paper's) run by `snakemake --cores {r['cores']} --config catalog=catalog.yaml figures=False` from an "
          "empty `outputs/`, every file verified by its writer. Statuses: "
          + ", ".join(f"{v} {k}" for k, v in sorted(r["statuses"].items(), key=lambda kv: -kv[1])) + ".", "",
          f"- **{r['entries_per_s']:.2f} entries/s**: {r['wall_s']:.1f} s wall for {r['entries']} entries "
          f"({1000 / r['entries_per_s']:.0f} s for 1000 at this rate), {r['jobs']} jobs.",
          f"- Peak memory per job: {r['max_rss_mb']:.0f} MB (median {r['median_rss_mb']:.0f} MB)."
          if r.get("max_rss_mb") else "- Peak memory per job: not reported by Snakemake on this system."]
    if "in_process_s" in r:
        md.append(f"- The same entries built in one Python process: {r['in_process_s']:.1f} s; Snakemake and the job "
                  f"processes (start-up, imports, scheduling) add {r['cores'] * r['wall_s'] - r['in_process_s']:.1f} "
                  f"core-seconds ({max(0.0, 1 - r['in_process_s'] / (r['cores'] * r['wall_s'])):.0%} of "
                  f"{r['cores']} cores x wall).")
    if "rerun" in r:
        rr = r["rerun"]
        md.append(f"- Rerun after changing one entry (`{rr['changed']}`): {rr['wall_s']:.1f} s wall, rebuilt "
                  f"{len(rr['rebuilt'])} entr{'y' if len(rr['rebuilt']) == 1 else 'ies'} "
                  f"({', '.join(rr['rebuilt']) or 'none'}); the others of its batch were kept by their build key.")
    md += ["", "| rule | jobs | job seconds (sum) | share |", "|---|---:|---:|---:|"]
    for rule, v in sorted(r["rules"].items(), key=lambda kv: -kv[1]["seconds"]):
        md.append(f"| {rule} | {v['jobs']} | {v['seconds']:.1f} | {v['seconds'] / total_jobs:.0%} |")
    total_out = sum(r["outputs"].values())
    md += ["", "Seconds by output, summed over entries (each record's own clock; job start-up and imports are "
           "the rules' remainder):", "", "| output | seconds (sum) | per entry | share |", "|---|---:|---:|---:|"]
    for key, sec in sorted(r["outputs"].items(), key=lambda kv: -kv[1]):
        md.append(f"| {key} | {sec:.1f} | {sec / r['entries']:.3f} | {sec / total_out:.0%} |")
    return md


def _plot(path, r):
    """Bar charts: core-seconds per entry by output (the records' clocks) and by rule (the jobs' clocks)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plots import save

    fig, (a, b) = plt.subplots(1, 2, figsize=(11.0, 4.2))        # categories of their own on each axis
    outs = sorted(r["outputs"].items(), key=lambda kv: kv[1])
    a.barh([k for k, _ in outs], [v / r["entries"] for _, v in outs], color="tab:orange")
    a.set_xlabel("seconds per entry (sum over entries / entries)")
    a.set_title("by output (inside the jobs)", fontsize=9)
    rules = sorted(r["rules"].items(), key=lambda kv: kv[1]["seconds"])
    b.barh([k for k, _ in rules], [v["seconds"] / r["entries"] for _, v in rules], color="tab:blue")
    wall = r["cores"] * r["wall_s"] / r["entries"]
    b.axvline(wall, color="k", ls="--", lw=1)
    b.text(wall, len(rules) - 0.5, f" {r['cores']} cores x wall", fontsize=8, va="top")
    b.set_xlabel("core-seconds per entry")
    b.set_title("by rule (jobs' wall time, start-up and imports included)", fontsize=9)
    fig.suptitle(f"workflow: {r['entries']} mixed entries, {r['entries_per_s']:.2f} entries/s on {r['cores']} cores",
                 fontsize=10)
    return save(fig, path)


def workflow_section(out_dir, quick=False, progress=None):
    """The suite: :func:`run_catalog` of :data:`ENTRIES` (quick: :data:`QUICK_ENTRIES`) entries on 2 cores.

    Returns
    -------
    Section
        One record (``seconds`` the wall time; ``extra`` every measurement), or a record saying why the
        suite was skipped (no source tree).
    """
    count = QUICK_ENTRIES if quick else ENTRIES
    problem = f"seeded mixed catalog, {count} entries"
    try:
        r = run_catalog(count, cores=2, progress=progress)
    except RuntimeError as exc:
        if project_root() is not None:
            raise
        rec = Record("workflow", problem, "snakemake --cores 2", {"entries": count}, None, [], None, "", {"skipped": str(exc)})
        return Section(TITLE, [rec], f"## {TITLE}\n\nSkipped: {exc}.\n", headlines=[f"Batch throughput: skipped ({exc})."])
    rec = Record("workflow", problem, "snakemake --cores 2", {"entries": count}, r["wall_s"], [r["wall_s"]], None,
                 "none (every file verified by its writer; statuses in extra)", r)
    os.makedirs(out_dir, exist_ok=True)
    png = _plot(os.path.join(out_dir, "workflow_throughput.png"), r)
    headline = (f"Batch throughput: {r['entries_per_s']:.2f} entries/s end to end with `snakemake --cores 2` on a "
                f"seeded catalog of {count} mixed designs ({r['wall_s']:.0f} s; {1000 / r['entries_per_s']:.0f} s "
                "per 1000 at that rate), every file verified.")
    md = _markdown(r) + ["", f"![throughput]({os.path.basename(png)})"]
    return Section(TITLE, [rec], "\n".join(md) + "\n", figures=[png], headlines=[headline])
