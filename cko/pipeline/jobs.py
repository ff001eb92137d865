"""Many catalog entries per job: batches of entries, and rebuilding only the entries that changed.

A batch job pays Python's start-up and the imports once for many entries
instead of once per entry.  The workflow splits the catalog into
:func:`batches` (an entry's batch depends only on its name and the number
of batches, so one changed entry changes one batch) and runs
:func:`build_batch` once per batch.  Inside a batch an entry is rebuilt only
when its :func:`entry_key` differs from the key stored with its outputs
(``<entry>/.cko-build``): the key covers the entry's spec, the cko sources and
the versions of the libraries the results depend on, so an unchanged entry
of a re-run batch costs one small file read.

Progress: every entry built or kept appends one line to a shared progress
file (one ``write`` in append mode each); :func:`progress_line` turns it into
``designs done / total``, the running rate and an estimate of the time left
for the whole batch run, whichever job is asking.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
import zlib
from pathlib import Path

from ..files import atomic_path
from ..status import Status

__all__ = ["batches", "entry_key", "code_fingerprint", "build_entry", "build_batch", "start_progress",
           "progress_line", "BUILD_KEY_FILE", "LIBRARIES"]

#: The file in an entry's directory that holds the key its outputs were built with.
BUILD_KEY_FILE = ".cko-build"
#: Libraries whose version is part of every entry's key (their results are in the files).
LIBRARIES = ("numpy", "scipy", "shapely", "ezdxf", "trimesh", "manifold3d", "matplotlib")


def batches(names, batch_size, min_batches=1):
    """Split entry ``names`` into batches of about ``batch_size``: ``[[name, ...], ...]``, none empty.

    The number of batches is ``max(ceil(len(names) / batch_size), min(len(names), min_batches))``;
    an entry goes to batch ``crc32(name) mod`` that number, so adding, removing or changing one
    entry leaves every other batch's membership as it was (while the number stays).  Within a
    batch the entries keep the order of ``names``.

    Examples
    --------
    >>> b = batches([f"d{i}" for i in range(10)], 4)
    >>> len(b), sorted(n for part in b for n in part) == sorted(f"d{i}" for i in range(10))
    (3, True)
    >>> batches([], 4)
    []
    """
    names = list(names)
    if not names:
        return []
    count = max(math.ceil(len(names) / max(1, int(batch_size))), min(len(names), int(min_batches)))
    parts = [[] for _ in range(count)]
    for name in names:
        parts[zlib.crc32(name.encode("utf-8")) % count].append(name)
    return [p for p in parts if p]


_FINGERPRINT = None


def code_fingerprint():
    """SHA-256 (hex) of every source file of the installed cko package and the versions of
    :data:`LIBRARIES`: what, besides its spec, an entry's outputs depend on.  Computed once a process."""
    global _FINGERPRINT
    if _FINGERPRINT is None:
        from importlib.metadata import PackageNotFoundError, version

        h = hashlib.sha256()
        root = Path(__file__).resolve().parents[1]
        for path in sorted(root.rglob("*")):
            if path.suffix in (".py", ".json") and "__pycache__" not in path.parts:
                h.update(str(path.relative_to(root)).encode())
                h.update(path.read_bytes())
        for lib in LIBRARIES:
            try:
                h.update(f"{lib}=={version(lib)}".encode())
            except PackageNotFoundError:
                h.update(f"{lib} absent".encode())
        _FINGERPRINT = h.hexdigest()
    return _FINGERPRINT


def entry_key(spec):
    """The key of catalog entry ``spec`` (a JSON-serialisable dict): SHA-256 of its canonical JSON
    and :func:`code_fingerprint`.  Equal keys, equal outputs."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256((code_fingerprint() + text).encode()).hexdigest()


def _kept_status(spec, directory, key):
    """The entry's recorded status if its outputs are current: the stored build key is ``key`` and every
    file its record lists (with the records and previews) exists; else ``None`` (build it)."""
    try:
        with open(os.path.join(directory, BUILD_KEY_FILE)) as f:
            if f.read().strip() != key:
                return None
    except OSError:
        return None
    if spec.get("kind") == "unit":
        files = ["analysis.json", "landscape.png"]
    else:
        from .batch import PREVIEWS

        try:
            with open(os.path.join(directory, "fabrication.json")) as f:
                listed = json.load(f).get("files", [])
        except (OSError, ValueError, AttributeError):
            return None
        if not isinstance(listed, list) or not all(isinstance(x, str) for x in listed):
            return None
        files = ["design.json", "fabrication.json", *PREVIEWS, *listed]
    if not all(os.path.isfile(os.path.join(directory, x)) for x in files):
        return None
    return _recorded_status(spec, directory)


def build_entry(spec, root, *, rebuild=False):
    """Make catalog entry ``spec``'s outputs in ``root/<name>/``, unless they are current.

    A unit is analysed (:func:`cko.pipeline.batch.analyze_entry`); a design is
    solved and fabricated (:func:`~cko.pipeline.batch.solve_entry`,
    :func:`~cko.pipeline.batch.fabricate_entry`).  Never raises for a design
    problem (the records say what happened).

    Parameters
    ----------
    spec : dict
        A catalog entry (with ``name`` and ``kind``).
    root : path
        The output directory (``outputs/``).
    rebuild : bool
        Build even when the stored key matches.

    Returns
    -------
    tuple
        ``(status, built)``: the entry's status (str) and whether it was built (``False``: kept).
    """
    from .batch import analyze_entry, fabricate_entry, solve_entry

    directory = os.path.join(os.fspath(root), spec["name"])
    key = entry_key(spec)
    status = None if rebuild else _kept_status(spec, directory, key)
    if status is not None:
        return status, False
    os.makedirs(directory, exist_ok=True)
    try:
        os.remove(os.path.join(directory, BUILD_KEY_FILE))
    except FileNotFoundError:
        pass
    if spec.get("kind") == "unit":
        analyze_entry(spec, directory)
    else:
        solve_entry(spec, directory)
        fabricate_entry(directory)
    with atomic_path(os.path.join(directory, BUILD_KEY_FILE)) as tmp, open(tmp, "w") as f:
        f.write(key + "\n")
    return _recorded_status(spec, directory), True


def _recorded_status(spec, directory):
    """The entry's status from its records: the analysis's, the fabrication's, or for a design not
    made (fabrication ``skipped``) the design's own (``infeasible``, ``invalid``, ...); ``None`` if unreadable."""
    def status_of(name):
        with open(os.path.join(directory, name)) as f:
            return str(Status(json.load(f)["status"]).value)

    try:
        if spec.get("kind") == "unit":
            return status_of("analysis.json")
        status = status_of("fabrication.json")
        return status_of("design.json") if status == Status.SKIPPED else status
    except (OSError, ValueError, KeyError, TypeError):
        return None


def start_progress(path, total):
    """Begin the progress file ``path`` of a run of ``total`` entries (replacing an earlier run's)."""
    os.makedirs(os.path.dirname(os.fspath(path)) or ".", exist_ok=True)
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(json.dumps({"start": time.time(), "total": int(total)}) + "\n")


def _note_progress(path, name, status, built):
    line = json.dumps({"t": time.time(), "name": name, "status": status, "built": built}) + "\n"
    fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def progress_line(path):
    """One line on the whole run from the progress file ``path``: entries done of total, the rate
    (entries/s since the run began) and the time left at that rate; ``None`` if there is no such file.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "progress")
    >>> start_progress(p, 4)
    >>> _note_progress(p, "a", "ok", True)
    >>> progress_line(p).startswith("1/4 entries")
    True
    """
    try:
        with open(path) as f:
            lines = f.read().splitlines()
        head = json.loads(lines[0])
        start, total = float(head["start"]), int(head["total"])
    except (OSError, ValueError, KeyError, IndexError, TypeError):
        return None
    done = 0
    for line in lines[1:]:                                # a torn line (a shared file system) is skipped
        try:
            json.loads(line)
            done += 1
        except ValueError:
            continue
    elapsed = max(time.time() - start, 1e-9)
    rate = done / elapsed
    if done >= total:
        left = "done"
    else:
        left = f"about {(total - done) / rate:.0f} s left" if rate > 0 else "time left unknown"
    return f"{done}/{total} entries, {rate:.2f} entries/s, {left}"


def build_batch(specs, root, *, progress=None, rebuild=False, say=None):
    """Build every entry of ``specs`` (a list of catalog entries) into ``root``, one after the other.

    Parameters
    ----------
    specs : list of dict
    root : path
    progress : path or None
        The run's progress file (:func:`start_progress`); each entry appends a line.
    rebuild : bool
        Build every entry, current or not.
    say : callable or None
        Called with one line per entry (default: print to stderr): its name, status, whether built
        or kept and its seconds, then the whole run's progress (:func:`progress_line`).

    Returns
    -------
    dict
        ``{name: {"status", "built", "seconds"}}`` in the order of ``specs``.
    """
    say = say or (lambda line: print(line, file=sys.stderr, flush=True))
    done = {}
    for spec in specs:
        t0 = time.perf_counter()
        status, built = build_entry(spec, root, rebuild=rebuild)
        seconds = time.perf_counter() - t0
        done[spec["name"]] = {"status": status, "built": built, "seconds": seconds}
        line = f"{spec['name']}: {status}, {'built' if built else 'kept (current)'} in {seconds:.2f} s"
        if progress is not None and os.path.exists(progress):
            _note_progress(progress, spec["name"], status, built)
            line += f"; run: {progress_line(progress)}"
        say(line)
    return done
