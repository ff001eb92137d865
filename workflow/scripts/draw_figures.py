"""Rule draw_figures: the figures 4-7 of the paper into outputs/figures/."""
import os
import sys

with open(snakemake.log[0], "w") as log:  # noqa: F821 (snakemake is injected)
    sys.stdout = sys.stderr = log
    from cko.pipeline.figures import write_figures

    for path in write_figures(os.path.dirname(snakemake.output[0]), progress=print):  # noqa: F821
        print(path)
