"""Rule analyze_unit: a kind: unit entry -> outputs/<unit>/analysis.json and landscape.png."""
import os
import sys

with open(snakemake.log[0], "w") as log:  # noqa: F821 (snakemake is injected)
    sys.stdout = sys.stderr = log
    from cko.pipeline.batch import analyze_entry

    r = analyze_entry(snakemake.params.spec, os.path.dirname(snakemake.output.analysis))  # noqa: F821
    print(f"{r['name']}: {r['status']} {r.get('classification', r.get('reason', ''))}")
