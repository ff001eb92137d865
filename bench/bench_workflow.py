"""Batch throughput of the workflow on a seeded catalog of mixed designs (the `workflow` suite of `cko bench`).

    python bench/bench_workflow.py [--entries 200] [--cores 2] [--seed 0] [--no-rerun] [--no-in-process]

Generates the catalog (cko.bench.catalog.mixed_catalog), runs `snakemake --cores N` on it in a temporary
copy of the project from an empty outputs/, and prints the suite's report: entries per second, the share
of each rule and of each output, peak memory per job, the in-process time of the same entries, and a
rerun after one entry changed.  `cko bench --suites workflow` runs the same with 200 entries.
"""

from __future__ import annotations

import argparse
import json

from cko.bench.workflow import ENTRIES, _markdown, run_catalog


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--entries", type=int, default=ENTRIES, help="catalog entries (default %(default)s)")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-rerun", action="store_true", help="skip the rerun after one changed entry")
    ap.add_argument("--no-in-process", action="store_true", help="skip the in-process timing")
    ap.add_argument("--json", help="also write the measurements to this file")
    args = ap.parse_args(argv)
    if args.entries < 1 or args.cores < 1:
        ap.error("--entries and --cores must be at least 1")
    r = run_catalog(args.entries, cores=args.cores, seed=args.seed, in_process=not args.no_in_process,
                    rerun=not args.no_rerun, progress=print)
    print("\n".join(_markdown(r)))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(r, f, indent=1)


if __name__ == "__main__":
    main()
