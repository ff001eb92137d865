"""The SLURM profile on a real cluster: the example catalog through ``workflow/profiles/slurm`` on a
single-node SLURM on localhost (tests/slurm_cluster.py: munged, slurmctld and slurmd as processes of
the test, no accounting database) gives the files a local run gives.

Files are compared byte for byte, except the fields that legitimately differ between two runs:
timings (JSON keys ``seconds``, ``seconds_by_output``; the summary's ``*_seconds`` columns and
``... s`` cells; benchmark rows; the seconds and the run's progress in the logs), time stamps (the
progress file's ``t``/``start``; a DXF's creation and update dates, its GUIDs and ezdxf's
written-at stamp), random ids (a 3MF's UUIDs) and orders that mean nothing (the progress file's
lines, in finishing order; a DXF's CLASSES records, in an order that changes with Python's string
hashing from process to process).  Neither run writes an absolute path.

That the jobs went through SLURM is read from the controller's own log: every job Snakemake says it
submitted was accepted, allocated in the partition asked for and completed with exit status 0; the
per-design jobs of group ``designs`` went as one SLURM job (group-components), so there are fewer
SLURM jobs than rule jobs.  The account and partition come from ``SBATCH_ACCOUNT`` and
``SBATCH_PARTITION`` (read by the profile), the partition a non-default one, so the plugin's own
choice (the default partition) would show.

Skipped when SLURM or munge is not installed or the test is not root; failed instead when
``CKO_REQUIRE_SLURM=1`` (set by ``.ci/run``, which installs slurm-wlm and munge).
"""

import csv
import io
import json
import os
import re
import signal
import subprocess
import zipfile
from collections import Counter
from html.parser import HTMLParser
from importlib.util import find_spec
from pathlib import Path

import pytest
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

def _is_timing(key):
    return key == "seconds" or key.startswith("seconds_") or key.endswith("_seconds")


def _without_timings(value):
    """A JSON value with every timing key (:func:`_is_timing`) dropped, at any depth."""
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if not _is_timing(k)}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


#: DXF header variables that hold the time of writing or random GUIDs.
DXF_VOLATILE = {"$TDCREATE", "$TDUCREATE", "$TDUPDATE", "$TDUUPDATE", "$TDINDWG", "$TDUSRTIMER",
                "$FINGERPRINTGUID", "$VERSIONGUID"}
#: ezdxf's "<version> @ <UTC time>" stamp of when the file was written.
EZDXF_STAMP = re.compile(r"^\d+\.\d+\.\d+\S* @ \d{4}-\d\d-\d\dT[\d:.]+\+00:00$")


def _dxf_tags(data):
    """A DXF's (group code, value) tags, the volatile header variables and ezdxf's stamp masked, and the
    records of its CLASSES section sorted: their order follows Python's string hashing, which differs
    from process to process (``PYTHONHASHSEED``), and means nothing (classes are referred to by name)."""
    lines = data.decode("utf-8").splitlines()
    tags, masked = [], False
    for code, value in zip(lines[0::2], lines[1::2]):
        code, value = code.strip(), value.strip()
        if code == "9":
            masked = value in DXF_VOLATILE
        elif code == "0":
            masked = False
        elif masked or EZDXF_STAMP.match(value):
            value = "<volatile>"
        tags.append((code, value))
    if ("2", "CLASSES") not in tags:
        return tags
    start = tags.index(("2", "CLASSES")) + 1
    end = tags.index(("0", "ENDSEC"), start)
    records = []
    for tag in tags[start:end]:
        if tag == ("0", "CLASS") or not records:
            records.append([])
        records[-1].append(tag)
    return tags[:start] + sorted(records) + tags[end:]


class _Table(HTMLParser):
    """The summary page as a token list, the cells of the timing columns (headers ending in ' s') masked."""

    def __init__(self):
        super().__init__()
        self.tokens, self.headers, self.column, self.cell = [], [], -1, None

    def handle_starttag(self, tag, attrs):
        self.tokens.append(("<", tag, tuple(attrs)))
        if tag == "tr":
            self.column = -1
        elif tag in ("td", "th"):
            self.column += 1
            self.cell = tag

    def handle_endtag(self, tag):
        self.tokens.append((">", tag))
        if tag in ("td", "th"):
            self.cell = None

    def handle_data(self, data):
        if self.cell == "th":
            self.headers.append(data)
        elif self.cell == "td" and 0 <= self.column < len(self.headers) and self.headers[self.column].endswith(" s"):
            data = "<seconds>"
        self.tokens.append(("data", data))


def comparable(path):
    """What must be equal in two runs' copies of ``path``: its bytes, or for the file kinds that hold
    timings, time stamps or random ids, its content with those masked."""
    data = path.read_bytes()
    if path.suffix == ".json":
        return _without_timings(json.loads(data))
    if path.suffix == ".jsonl":                   # the progress file: one line per entry, in finishing order
        lines = [json.loads(line) for line in data.splitlines() if line.strip()]
        return sorted(json.dumps({k: v for k, v in line.items() if k not in ("t", "start")}, sort_keys=True)
                      for line in lines)
    if path.suffix == ".csv":
        rows = csv.DictReader(io.StringIO(data.decode()))
        return [{k: v for k, v in row.items() if not _is_timing(k)} for row in rows]
    if path.suffix == ".html":
        table = _Table()
        table.feed(data.decode())
        return table.tokens
    if path.suffix == ".dxf":
        return _dxf_tags(data)
    if path.suffix == ".3mf":
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            return {n: re.sub(rb'UUID="[0-9a-f-]{36}"', b'UUID=""', z.read(n)) for n in sorted(z.namelist())}
    if path.suffix == ".tsv" and "benchmarks" in path.parts:     # measurements only: the columns, the rows
        lines = data.decode().splitlines()
        return lines[0], len(lines)
    if path.suffix == ".log":                     # seconds and the whole run's progress masked
        return [re.sub(r"\d+(\.\d+)?", "N", line.split("; run:")[0]) for line in data.decode().splitlines()]
    return data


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
