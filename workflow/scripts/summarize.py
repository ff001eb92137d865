"""Rule summarize: every entry's records -> outputs/summary.csv and outputs/summary.html."""
import os
import sys

with open(snakemake.log[0], "w") as log:  # noqa: F821 (snakemake is injected)
    sys.stdout = sys.stderr = log
    from cko.pipeline.summary import summary_rows, write_summary_csv, write_summary_html

    root = os.path.dirname(snakemake.output.csv)  # noqa: F821
    rows = summary_rows(root, snakemake.params.names)  # noqa: F821
    write_summary_csv(rows, snakemake.output.csv)  # noqa: F821
    write_summary_html(rows, snakemake.output.html, root=".")  # noqa: F821
    print(f"{len(rows)} entries: " + ", ".join(f"{r['design']} {r['status']}" for r in rows))
