"""Rule fabricate_design: outputs/<design>/ -> DXF, FOLD, STL where wanted, previews, fabrication.json."""
import os
import sys

with open(snakemake.log[0], "w") as log:  # noqa: F821 (snakemake is injected)
    sys.stdout = sys.stderr = log
    from cko.pipeline.batch import fabricate_entry

    r = fabricate_entry(os.path.dirname(snakemake.output.record))  # noqa: F821
    print(f"{r['name']}: {r['status']}{': ' + r['reason'] if r.get('reason') else ''}; files: {', '.join(r['files'])}")
