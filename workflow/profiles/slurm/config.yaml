# SLURM profile: snakemake --workflow-profile workflow/profiles/slurm
# Needs the executor plugin: pip install snakemake-executor-plugin-slurm  (or pip install -e ".[slurm]")
# Each rule states its own runtime (minutes) and mem_mb; set your account/partition here or with
#   --default-resources slurm_account=... slurm_partition=...
executor: slurm
jobs: 100                 # jobs queued at once
latency-wait: 60          # seconds to wait for files on a shared file system
retries: 1
default-resources:
  runtime: 10
  mem_mb: 2000
  cpus_per_task: 1
  # slurm_account: my_account
  # slurm_partition: my_partition
set-resources:
  fabricate_design:
    runtime: 60           # large hinged/truss solids
    mem_mb: 8000
