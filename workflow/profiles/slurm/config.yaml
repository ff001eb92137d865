# SLURM profile: snakemake --workflow-profile workflow/profiles/slurm
# Needs the executor plugin: pip install -c constraints.txt -e ".[slurm]"  (snakemake-executor-plugin-slurm)
#
# Account and partition: export SBATCH_ACCOUNT=... and/or SBATCH_PARTITION=... before the run; this file
# reads them (YTE template, below) into slurm_account / slurm_partition, which the plugin passes to
# sbatch as -A / -p.  Unset, the plugin takes the cluster's default partition and guesses an account.
# Do not give --default-resources on the command line: it replaces this whole default-resources block
# (runtime, mem_mb, cpus_per_task), it does not add to it.
__use_yte__: true
__definitions__:
  - import os
executor: slurm
jobs: 100                 # SLURM jobs queued at once
latency-wait: 60          # seconds to wait for files on a shared file system
retries: 1
rerun-incomplete: true    # as workflow/profiles/default (which a named profile replaces): resume a killed run
scheduler: greedy         # the default ILP scheduler's cost grows faster than the number of jobs
# Job status from squeue, which needs no accounting database: the plugin's default, sacct, fails on
# every poll on a cluster without slurmdbd (accounting_storage/none) and the run never ends.  With
# slurmdbd the plugin itself switches to sacct when MinJobAge is below 120 s (squeue would miss jobs).
slurm-status-command: squeue
# Up to 25 unconnected parts of group "designs" (a batch of the catalog and the simulations after it)
# in one SLURM job.  Inside it they run side by side on at most `cores` CPUs: the group asks for
# min(jobs, cores) CPUs and as many times each job's mem_mb, for the sum of the rounds' runtimes.
group-components:
  designs: 25
cores: 4
default-resources:
  runtime: 10             # minutes
  mem_mb: 2000
  cpus_per_task: 1
  ?if os.environ.get("SBATCH_ACCOUNT"):
    slurm_account: ?os.environ["SBATCH_ACCOUNT"]
  ?if os.environ.get("SBATCH_PARTITION"):
    slurm_partition: ?os.environ["SBATCH_PARTITION"]
