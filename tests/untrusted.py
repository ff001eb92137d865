"""Helpers of the untrusted-input tests: run ``cko`` as a user would, bounded, and check what it left.

Every hostile or careless input must end in a documented exit code, one line
on stderr with no traceback, in bounded time and memory, with nothing changed
outside the output directory and nothing partial under a final name.

* :func:`run_cko` runs ``python -m cko ...`` in a subprocess under an
  address-space limit (``RLIMIT_AS``) and a wall-clock timeout;
* :func:`assert_refused` checks the exit code and the one-line message;
* :func:`snapshot` / :func:`assert_unchanged` compare a directory tree before
  and after (sizes, modes, modification times and contents);
* :func:`assert_no_partial` checks a directory for cko temporaries and for
  final files that do not parse.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import resource
import subprocess
import sys
import time
from dataclasses import dataclass

#: Address-space limit of a bounded run, MiB.  Importing numpy, scipy,
#: matplotlib, shapely, ezdxf, trimesh and manifold3d maps ~1.5 GiB of
#: address space (most of it never touched); an input that exhausts memory
#: needs far more.
MEMORY_LIMIT_MB = 3072

#: Wall-clock limit of a bounded run, s: a refusal takes an interpreter start
#: and a few imports (~2 s here); a bomb that is not refused takes minutes.
TIME_LIMIT_S = 60

#: Exit codes of the CLI (cko.pipeline.cli).
EXIT_INVALID, EXIT_CHECK_FAILED, EXIT_INFEASIBLE = 2, 3, 4


@dataclass
class Run:
    code: int
    stdout: str
    stderr: str
    seconds: float


def _limits(mem_mb):
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (mem_mb << 20, mem_mb << 20))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    return apply


def run_cko(*args, cwd=None, timeout=TIME_LIMIT_S, mem_mb=MEMORY_LIMIT_MB, env=None, stdin=None):
    """Run ``python -m cko *args`` bounded in memory and time; a timeout fails the test."""
    environ = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg",
               "PYTHONWARNINGS": "", **(env or {})}
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-m", "cko", *map(str, args)], cwd=cwd, capture_output=True, text=True,
                           timeout=timeout, env=environ, preexec_fn=_limits(mem_mb), stdin=stdin,
                           errors="replace")
    except subprocess.TimeoutExpired:
        raise AssertionError(f"cko {' '.join(map(str, args))[:200]} ran longer than {timeout} s") from None
    return Run(p.returncode, p.stdout, p.stderr, time.perf_counter() - t0)


def assert_refused(run, code=EXIT_INVALID, *contains, max_length=400):
    """Exit ``code``, exactly one line on stderr, no traceback or warning, naming each of ``contains``."""
    lines = run.stderr.splitlines()
    detail = f"exit {run.code}, stderr {run.stderr[-2000:]!r}"
    assert run.code == code, detail
    assert "Traceback" not in run.stderr and "Warning" not in run.stderr, detail
    assert len(lines) == 1, detail
    assert len(lines[0]) <= max_length, f"a {len(lines[0])}-character message: {lines[0][:300]!r}"
    for text in contains:
        assert text in lines[0], f"{text!r} not in {lines[0]!r}"
    return lines[0]


def snapshot(root):
    """``{relative path: (kind, size, mode, mtime_ns, sha256)}`` of every entry under ``root``."""
    out = {}
    for base, dirs, files in os.walk(root):
        for name in dirs + files:
            path = os.path.join(base, name)
            st = os.lstat(path)
            digest = None
            if os.path.isfile(path) and not os.path.islink(path):
                with open(path, "rb") as f:
                    digest = hashlib.sha256(f.read()).hexdigest()
            out[os.path.relpath(path, root)] = (st.st_mode >> 12, st.st_size, st.st_mode & 0o7777, st.st_mtime_ns,
                                                digest)
    return out


def assert_unchanged(before, root, *, inside=None):
    """Nothing under ``root`` differs from ``before`` except below ``inside`` (a path relative to ``root``)."""
    after = snapshot(root)

    def outside(path):
        return inside is None or not (path == inside or path.startswith(inside.rstrip("/") + "/"))

    changed = sorted(p for p in set(before) | set(after) if outside(p) and before.get(p) != after.get(p))
    assert not changed, f"changed outside {inside!r}: {changed[:10]}"


#: cko's own temporaries (cko.files): nothing of this shape may stay behind.
TEMPORARY = re.compile(r"\.cko-tmp")

#: Final names and how to check that each is whole.
_PARSERS = {".json": lambda p: json.load(open(p)), ".fold": lambda p: json.load(open(p))}


def assert_no_partial(directory):
    """No cko temporary left in ``directory``, and every JSON/FOLD file there parses."""
    if not os.path.isdir(directory):
        return
    for name in os.listdir(directory):
        assert not TEMPORARY.search(name), f"temporary {name!r} left in {directory}"
        parse = _PARSERS.get(os.path.splitext(name)[1])
        if parse and os.path.isfile(os.path.join(directory, name)):
            parse(os.path.join(directory, name))
