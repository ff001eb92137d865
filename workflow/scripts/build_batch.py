"""Rules build_batch_<k>: a batch of catalog entries -> outputs/<entry>/ (never fails for a design problem).

One line per entry in the batch's log and on stderr: its status, built or kept, seconds, and the whole
run's progress (entries done, entries/s, time left).
"""
import os
import sys

with open(snakemake.log[0], "w") as log:  # noqa: F821 (snakemake is injected)
    from cko.pipeline.jobs import build_batch

    def say(line):
        print(line, file=log, flush=True)
        print(line, file=sys.__stderr__, flush=True)

    sys.stdout = sys.stderr = log
    build_batch(snakemake.params.specs, "outputs", progress=snakemake.params.progress,  # noqa: F821
                rebuild=snakemake.params.rebuild, say=say)  # noqa: F821
