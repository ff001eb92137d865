"""The SLURM profile on a real cluster: the example catalog through ``workflow/profiles/slurm`` on a
single-node SLURM on localhost (tests/slurm_cluster.py: munged, slurmctld and slurmd as processes of
the test, no accounting database) gives the files a local run gives.

Files are compared byte for byte, except the fields that legitimately differ between two runs
(timings, time stamps, random ids, orders that mean nothing: tests/comparable.py).  Neither run
writes an absolute path.

That the jobs went through SLURM is read from the controller's own log: every job Snakemake says it
submitted was accepted, allocated in the partition asked for and completed with exit status 0; the
per-design jobs of group ``designs`` went as one SLURM job (group-components), so there are fewer
SLURM jobs than rule jobs.  The account and partition come from ``SBATCH_ACCOUNT`` and
``SBATCH_PARTITION`` (read by the profile), the partition a non-default one, so the plugin's own
choice (the default partition) would show.

Skipped when SLURM or munge is not installed or the test is not root; failed instead when
``CKO_REQUIRE_SLURM=1`` (set by ``.ci/run``, which installs slurm-wlm and munge).
"""

import os
import re
import signal
import subprocess
from collections import Counter
from importlib.util import find_spec
from pathlib import Path

import pytest
from comparable import comparable
from slurm_cluster import LocalCluster, missing_programs
from test_workflow import EXAMPLE, EXAMPLE_RUN, copy_project

pytestmark = [pytest.mark.slow, pytest.mark.slurm]

#: The README's SLURM command on the example catalog.
SLURM_RUN = f"snakemake --workflow-profile workflow/profiles/slurm --config catalog={EXAMPLE}"
#: Added for the test only: status checks 2 s after a job ends, not 40 s (and ``--cores`` the node's CPUs:
#: the width of a group job; the profile's ``cores: 4`` would ask more CPUs than this one node may have).
TEST_ONLY = "--slurm-init-seconds-before-status-checks 2"
#: Account and partition the run asks for through the environment ("other" is not the default).
ACCOUNT, PARTITION = "cko-test", "other"
#: A bound on each Snakemake run (seconds): a cluster that misbehaves fails the test, never hangs it.
RUN_SECONDS = 900


def _unavailable():
    """Why this machine cannot run the cluster (a sentence), or None."""
    missing = missing_programs()
    if missing:
        return f"SLURM/munge not installed ({', '.join(missing)} missing: apt-get install slurm-wlm munge)"
    if os.geteuid() != 0:
        return "slurmd must run as root"
    if find_spec("snakemake_executor_plugin_slurm") is None:
        return "snakemake-executor-plugin-slurm not installed (pip install -e '.[slurm]')"
    return None


@pytest.fixture(scope="module")
def cluster():
    reason = _unavailable()
    if reason:
        if os.environ.get("CKO_REQUIRE_SLURM") == "1":
            pytest.fail(f"CKO_REQUIRE_SLURM=1 but {reason}")
        pytest.skip(reason)
    with LocalCluster() as c:
        yield c


def run_bounded(command, cwd, env):
    """Run ``command`` (a str, split on spaces) in ``cwd``, output to ``cwd/run.log``; at most
    :data:`RUN_SECONDS`, then its whole process group is killed.  Returns (exit code, output)."""
    log = Path(cwd) / "run.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(command.split(), cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        try:
            proc.wait(timeout=RUN_SECONDS)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=60)
            pytest.fail(f"{command} did not finish in {RUN_SECONDS} s:\n{log.read_text()[-3000:]}")
    return proc.returncode, log.read_text()


@pytest.fixture(scope="module")
def runs(cluster, tmp_path_factory):
    """The example catalog through the SLURM profile, then locally: (slurm dir, local dir, their logs)."""
    on_slurm = copy_project(tmp_path_factory.mktemp("slurm"))
    env = {**cluster.env, "SBATCH_ACCOUNT": ACCOUNT, "SBATCH_PARTITION": PARTITION}
    code, slurm_log = run_bounded(f"{SLURM_RUN} --cores {cluster.node_cpus()} {TEST_ONLY}", on_slurm, env)
    assert code == 0, slurm_log[-3000:] + "\n--- slurmctld.log:\n" + cluster.log_tail()
    local = copy_project(tmp_path_factory.mktemp("local"))
    code, local_log = run_bounded(EXAMPLE_RUN, local, {k: v for k, v in os.environ.items() if k != "SLURM_CONF"})
    assert code == 0, local_log[-3000:]
    return on_slurm, local, slurm_log, local_log


# -- what may differ between two runs ------------------------------------------------------------

def files(directory):
    return sorted(str(p.relative_to(directory)) for p in (directory / "outputs").rglob("*") if p.is_file())


# -- the tests ------------------------------------------------------------------------------------

def test_the_cluster_has_no_accounting(cluster):
    """The situation of the issue: sacct, the plugin's default status command, fails on every call."""
    p = cluster.run("sacct", check=False)
    assert p.returncode != 0 and "accounting storage is disabled" in p.stderr


def test_the_slurm_run_writes_the_files_of_a_local_run(runs):
    on_slurm, local, _, _ = runs
    names = files(local)
    assert files(on_slurm) == names
    suffixes = Counter(Path(n).suffix for n in names)
    assert all(suffixes[s] for s in (".json", ".dxf", ".fold", ".stl", ".3mf", ".svg", ".png", ".csv", ".html"))
    differ = [n for n in names if comparable(on_slurm / n) != comparable(local / n)]
    assert differ == []


def _submissions(snakemake_log):
    """SLURM job id -> the plugin's log path for it (``.../group_<group>_.../`` or ``.../rule_<rule>/...``)."""
    found = re.findall(r"submitted with SLURM jobid (\d+) \(log: (\S+?)\)\.?$", snakemake_log, flags=re.M)
    return {int(i): Path(p) for i, p in found}


def _finished_rules(snakemake_log):
    """How many jobs of each rule Snakemake finished (the local rule ``all`` left out): a Counter."""
    rules = re.findall(r"^Finished jobid: \d+ \(Rule: (\S+)\)", snakemake_log, flags=re.M)
    return Counter(r for r in rules if r != "all")


def test_every_job_ran_on_the_cluster_grouped_in_the_partition_and_account_asked_for(cluster, runs):
    _, _, slurm_log, local_log = runs
    jobs = _submissions(slurm_log)
    assert jobs and set(jobs) == set(cluster.submitted_job_ids())          # the controller accepted each one
    log = cluster.log()
    for i in jobs:
        assert re.search(rf"_job_complete: JobId={i} WEXITSTATUS 0\b", log), i
    # the partition and account each job ran in, as the controller keeps them (squeue names the partition
    # whichever scheduler started the job; the log's wording differs between the main one and backfill)
    queue = cluster.run("squeue", "--states=all", "--noheader", "--format=%i|%P|%a|%T").stdout.split()
    assert {row.split("|")[0]: row.split("|")[1:] for row in queue} == {str(i): [PARTITION, ACCOUNT, "COMPLETED"]
                                                                        for i in jobs}
    # the same rule jobs as the local run, fewer SLURM jobs: the group's jobs went in one
    assert _finished_rules(slurm_log) == _finished_rules(local_log)
    assert len(jobs) < sum(_finished_rules(local_log).values())
    assert [p for p in jobs.values() if p.parent.name.startswith("group_designs")]
