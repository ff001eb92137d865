"""Rule solve_design: one catalog entry -> outputs/<design>/design.json (never fails for a design problem)."""
import os
import sys

with open(snakemake.log[0], "w") as log:  # noqa: F821 (snakemake is injected)
    sys.stdout = sys.stderr = log
    from cko.pipeline.batch import solve_entry

    r = solve_entry(snakemake.params.spec, os.path.dirname(snakemake.output[0]))  # noqa: F821
    print(f"{r['name']}: {r['status']}{': ' + r['reason'] if r.get('reason') else ''} ({r['seconds']:.3f} s)")
