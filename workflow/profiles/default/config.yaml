# Default workflow profile: Snakemake reads it on every run from this folder (unless
# --workflow-profile names another, e.g. workflow/profiles/slurm, which repeats these keys).
#
# rerun-incomplete: a batch job's declared files are update() files (left in place when the batch
# reruns; cko.pipeline.jobs rebuilds only the entries whose build key is stale or missing), so a run
# that was killed leaves them marked incomplete; rerunning their batch is always safe: an entry
# killed mid-build has no build key and is built again, the others are kept.
rerun-incomplete: true
