"""Wall time of the main job on the default catalog, from a clean copy, and each rule's share.

    python bench/bench_workflow.py [--cores 2] [--catalog PATH]

Copies ``Snakefile``, ``config/`` and ``workflow/`` into a temporary directory,
runs ``snakemake --cores N`` there (outputs/ empty), and reads the per-job
``benchmark:`` files the rules write (wall seconds of each job, Python start-up
and imports included) to say where the time goes.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--catalog", default=None, help="catalog path relative to the project (default: config.yaml's)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        for name in ("Snakefile", "config", "workflow"):
            src = ROOT / name
            (shutil.copytree if src.is_dir() else shutil.copy)(src, Path(d) / name)
        cmd = ["snakemake", "--cores", str(args.cores), "--quiet"]
        if args.catalog:
            cmd += ["--config", f"catalog={args.catalog}"]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, cwd=d, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if p.returncode:
            sys.exit(p.stderr[-3000:])
        per_rule, jobs = defaultdict(float), defaultdict(int)
        for tsv in Path(d, "outputs/benchmarks").rglob("*.tsv"):
            rule = tsv.parent.name if tsv.parent.name != "benchmarks" else tsv.stem
            with open(tsv) as f:
                row = next(csv.DictReader(f, delimiter="\t"))
            per_rule[rule] += float(row["s"])
            jobs[rule] += 1
        total = sum(per_rule.values())
        print(f"# main job: `{' '.join(cmd)}` from a clean outputs/ on {os.cpu_count()} cores")
        print(f"\nwall time {wall:.1f} s; job time summed over jobs {total:.1f} s\n")
        print("| rule | jobs | seconds (sum) | share |\n|---|---:|---:|---:|")
        for rule in sorted(per_rule, key=per_rule.get, reverse=True):
            print(f"| {rule} | {jobs[rule]} | {per_rule[rule]:.1f} | {per_rule[rule] / total:.0%} |")


if __name__ == "__main__":
    main()
