"""Rule simulate_design: outputs/<design>/ -> simulation.json, compression.png, compression.gif (placeholders when not simulated)."""
import os
import sys

with open(snakemake.log[0], "w") as log:  # noqa: F821 (snakemake is injected)
    sys.stdout = sys.stderr = log
    from cko.pipeline.batch import simulate_entry

    r = simulate_entry(os.path.dirname(snakemake.output.record))  # noqa: F821
    print(f"{r['name']}: {r['status']}{': ' + r['reason'] if r.get('reason') else ''}")
