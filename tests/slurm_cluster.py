"""A single-node SLURM cluster on localhost, for the tests: munged, slurmctld and slurmd as child processes.

Everything lives in one folder (the munge key, socket, seed, pid and log files; ``slurm.conf``; the
controller's state and the node's spool directories; the daemons' logs), nothing in ``/etc`` or ``/run``.
The node is described by ``slurmd -C`` (this machine's CPUs and memory); the controller and node ports
are free ports picked at start; ``proctrack/linuxproc``, ``task/none`` and ``select/cons_tres`` need no
cgroups; there is no accounting (``accounting_storage/none``, no slurmdbd), as on the issue's cluster.
Two partitions: ``debug`` (the default) and ``other``.  ``MinJobAge`` is 30 minutes, so ``squeue``
still lists a test's finished jobs at its end.

The client commands (``sbatch``, ``squeue``, ``scancel``, ``sinfo``) find the cluster through
``SLURM_CONF``: :attr:`LocalCluster.env` is the environment to run them (and Snakemake) with; its
``PATH`` starts with a ``bin/srun`` that keeps ``SLURM_CONF`` for the job steps (see
:meth:`LocalCluster._srun_wrapper`).

The daemons run in the foreground (``--foreground``/``-D``) as processes of the caller and are stopped
by their PIDs: jobs still known to the controller are cancelled first, then each daemon gets SIGTERM,
and SIGKILL if it has not exited within a bound; job step daemons (``slurmstepd``, which detach from
slurmd) whose working directory lies in the cluster's folder are killed by PID as well.  Every wait
is bounded: a cluster that does not come up raises :class:`ClusterError` with the logs' tails.

slurmd must run as root; slurmctld runs as root too (``SlurmUser=root``).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

#: The programs the cluster needs (packages slurm-wlm and munge).
PROGRAMS = ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "srun", "squeue", "scancel", "sinfo", "scontrol")

#: Bounds (seconds) on the waits: daemons coming up, a client command, daemons going down.
START_SECONDS = 60
COMMAND_SECONDS = 30
STOP_SECONDS = 20


class ClusterError(RuntimeError):
    """The local cluster could not be brought up (the message holds the daemons' log tails)."""


def missing_programs():
    """The programs of :data:`PROGRAMS` not on ``PATH`` (or in ``/usr/sbin``): a list of names."""
    path = os.environ.get("PATH", "") + os.pathsep + "/usr/sbin" + os.pathsep + "/sbin"
    return [p for p in PROGRAMS if shutil.which(p, path=path) is None]


def free_port():
    """A TCP port on 127.0.0.1 that nobody listens on now (the kernel's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def node_description(env):
    """This machine as ``slurmd -C`` describes it: the ``NodeName=...`` line, a str."""
    out = subprocess.run(["slurmd", "-C"], env=env, capture_output=True, text=True, timeout=COMMAND_SECONDS,
                         check=True).stdout
    (line,) = [ln for ln in out.splitlines() if ln.startswith("NodeName=")]
    return line


def slurm_conf(folder: Path, node: str, ports: tuple[int, int], munge_socket: Path) -> str:
    """The text of ``slurm.conf`` for a one-node cluster whose files all lie in ``folder``.

    ``node`` is the ``slurmd -C`` line (its ``NodeName`` is this host's short name, which must also
    be the controller's); ``ports`` are (SlurmctldPort, SlurmdPort).
    """
    fields = dict(f.split("=", 1) for f in node.split())
    name = fields["NodeName"]
    hw = " ".join(f"{k}={fields[k]}" for k in ("CPUs", "Boards", "SocketsPerBoard", "CoresPerSocket",
                                                "ThreadsPerCore", "RealMemory") if k in fields)
    return f"""\
ClusterName=ckotest
SlurmctldHost={name}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort={ports[0]}
SlurmdPort={ports[1]}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={munge_socket}
StateSaveLocation={folder / "state"}
SlurmdSpoolDir={folder / "spool"}
SlurmctldPidFile={folder / "slurmctld.pid"}
SlurmdPidFile={folder / "slurmd.pid"}
SlurmctldLogFile={folder / "slurmctld.log"}
SlurmdLogFile={folder / "slurmd.log"}
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SwitchType=switch/none
ReturnToService=2
MinJobAge=1800
NodeName={name} NodeAddr=127.0.0.1 {hw} State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
PartitionName=other Nodes=ALL Default=NO MaxTime=INFINITE State=UP
"""


def _tail(path: Path, lines=30):
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


class LocalCluster:
    """munged + slurmctld + slurmd on localhost, all files in ``folder``; use as a context manager.

    Parameters
    ----------
    folder : pathlib.Path, optional
        An empty directory for all the cluster's files.  munged wants every directory above its socket
        open (execute) to all, which a pytest ``tmp_path`` is not, so by default the cluster makes its
        own folder under the system's temporary directory (``/tmp``) and removes it when it stops.
    """

    def __init__(self, folder: Path | None = None):
        self.owns_folder = folder is None
        if folder is None:
            folder = Path(tempfile.mkdtemp(prefix="cko-slurm-"))
            folder.chmod(0o755)
        self.folder = Path(folder).resolve()
        self.conf = self.folder / "slurm.conf"
        self.munge_socket = self.folder / "munge" / "munge.socket"
        self.bin = self.folder / "bin"
        self.env = {**os.environ, "SLURM_CONF": str(self.conf)}
        self.env["PATH"] = os.pathsep.join([str(self.bin), self.env.get("PATH", ""), "/usr/sbin"])
        self.processes: dict[str, subprocess.Popen] = {}

    # -- start -------------------------------------------------------------------------------

    def __enter__(self):
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc):
        self.stop()

    def start(self):
        """Write the files, start the three daemons, wait until the node is idle (bounded)."""
        munge = self.folder / "munge"
        for d in (self.folder / "state", self.folder / "spool"):
            d.mkdir(mode=0o700, parents=True)
        munge.mkdir(mode=0o755)                  # munged: the socket's folder open to all its clients
        key = munge / "munge.key"
        self.run("mungekey", "--create", f"--keyfile={key}")
        key.chmod(0o400)
        self._srun_wrapper()
        ports = (free_port(), free_port())
        self.conf.write_text(slurm_conf(self.folder, node_description(self.env), ports, self.munge_socket))
        self._spawn("munged", "munged", "--foreground", f"--socket={self.munge_socket}", f"--key-file={key}",
                    f"--pid-file={munge / 'munged.pid'}", f"--log-file={munge / 'munged.log'}",
                    f"--seed-file={munge / 'munged.seed'}")
        self._wait(lambda: self.munge_socket.exists(), "munged", munge / "munged.log")
        self._spawn("slurmctld", "slurmctld", "-D", "-c", "-f", str(self.conf))
        self._wait(lambda: "is UP" in self.run("scontrol", "ping", check=False).stdout,
                   "slurmctld", self.folder / "slurmctld.log")
        self._spawn("slurmd", "slurmd", "-D", "-f", str(self.conf))
        self._wait(lambda: set(self.run("sinfo", "-h", "-N", "-o", "%T", check=False).stdout.split()) == {"idle"},
                   "slurmd", self.folder / "slurmd.log")                    # a line per partition

    def _srun_wrapper(self):
        """``bin/srun``, first on :attr:`env`'s PATH: the real srun with ``SLURM_CONF`` set.

        The executor's job step (snakemake-executor-plugin-slurm-jobstep) starts each rule with
        ``srun`` in an environment stripped of ``SLURM_*`` variables but ``SLURM_JOB_ID`` and a few
        others, so srun looks for the configuration where a real cluster keeps it (``/etc/slurm``,
        or DNS in configless mode).  This cluster's configuration is in its folder: the wrapper
        gives it back to srun, nothing else changes.
        """
        real = shutil.which("srun", path=os.environ.get("PATH", ""))
        if real is None:
            raise ClusterError("srun is not installed (package slurm-client)")
        self.bin.mkdir()
        wrapper = self.bin / "srun"
        wrapper.write_text(f'#!/bin/sh\nSLURM_CONF={shlex.quote(str(self.conf))} exec {shlex.quote(real)} "$@"\n')
        wrapper.chmod(0o755)

    def _spawn(self, name, *argv):
        log = open(self.folder / f"{name}.stdout", "wb")
        with log:
            self.processes[name] = subprocess.Popen(argv, env=self.env, cwd=self.folder, stdout=log,
                                                    stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    def _wait(self, ready, name, log):
        deadline = time.monotonic() + START_SECONDS
        while time.monotonic() < deadline:
            proc = self.processes[name]
            if proc.poll() is not None:
                raise ClusterError(f"{name} exited with {proc.returncode}:\n{_tail(log)}\n"
                                   f"{_tail(self.folder / (name + '.stdout'))}")
            if ready():
                return
            time.sleep(0.2)
        raise ClusterError(f"{name} not ready after {START_SECONDS} s:\n{_tail(log)}")

    def run(self, *argv, check=True, timeout=COMMAND_SECONDS):
        """Run a client command against this cluster (bounded); a CompletedProcess with text output."""
        return subprocess.run(argv, env=self.env, capture_output=True, text=True, timeout=timeout, check=check)

    # -- stop --------------------------------------------------------------------------------

    def stop(self):
        """Cancel the jobs, stop the daemons by PID (SIGTERM, then SIGKILL), kill stray job step daemons,
        remove the folder if the cluster made it."""
        if "slurmctld" in self.processes and self.processes["slurmctld"].poll() is None:
            try:
                self.run("scancel", "--full", "--user=root", check=False)
                deadline = time.monotonic() + STOP_SECONDS
                while time.monotonic() < deadline and self.run("squeue", "-h", check=False).stdout.strip():
                    time.sleep(0.5)
            except (subprocess.TimeoutExpired, OSError):
                pass
        for name in ("slurmd", "slurmctld", "munged"):
            proc = self.processes.get(name)
            if proc is None or proc.poll() is not None:
                continue
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=STOP_SECONDS)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=STOP_SECONDS)
        for pid in self.step_daemons():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if self.owns_folder:
            shutil.rmtree(self.folder, ignore_errors=True)

    def step_daemons(self):
        """PIDs of the ``slurmstepd`` processes of this cluster (their working directory is in its folder)."""
        pids = []
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit():
                continue
            try:
                if not (proc / "cmdline").read_bytes().startswith(b"slurmstepd"):
                    continue
                cwd = Path(os.readlink(proc / "cwd"))
            except OSError:
                continue
            if cwd == self.folder or self.folder in cwd.parents:
                pids.append(int(proc.name))
        return pids

    # -- what the controller saw ---------------------------------------------------------------

    def node_cpus(self):
        """The node's CPUs (``CPUs=`` of ``slurmd -C``, as written in ``slurm.conf``): an int."""
        return int(re.search(r"^NodeName=.* CPUs=(\d+)", self.conf.read_text(), flags=re.M).group(1))

    def log(self):
        """The controller's log (``slurmctld.log``), a str."""
        return (self.folder / "slurmctld.log").read_text(errors="replace")

    def log_tail(self, lines=40):
        return _tail(self.folder / "slurmctld.log", lines)

    def submitted_job_ids(self):
        """The ids of the jobs the controller accepted, from its log (``_slurm_rpc_submit_batch_job``)."""
        return [int(m) for m in re.findall(r"_slurm_rpc_submit_batch_job: JobId=(\d+)", self.log())]
