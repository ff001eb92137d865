"""Atomic file writing: no half-written file ever carries its final name.

Writers write to a temporary file in the destination's directory (same file
system, so the final ``os.replace`` is atomic), verify it if they can, and
publish it with the permissions an ordinary ``open`` would give (the umask's).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile

__all__ = ["atomic_path", "remove_stale_temporaries"]

#: Names of what :func:`atomic_path` and ``cko fabricate`` leave behind when a
#: process is killed mid-write: ``.<stem>.<8 random chars><ext>`` and ``.fabricate-<random>``.
_TEMPORARY = re.compile(r"^\.(fabricate-[A-Za-z0-9_]{8}|[^.]+\.[A-Za-z0-9_]{8}\.[A-Za-z0-9]+)$")


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path):
    """Context manager yielding a temporary path that becomes ``path`` on success.

    On an exception the temporary file is removed and ``path`` is untouched.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with atomic_path(os.path.join(d, "a.txt")) as tmp:
    ...     _ = open(tmp, "w").write("done")
    >>> sorted(os.listdir(d))
    ['a.txt']
    """
    directory = os.path.dirname(os.path.abspath(path))
    stem, ext = os.path.splitext(os.path.basename(path))
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{stem}.", suffix=ext)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def remove_stale_temporaries(directory):
    """Remove temporary files and directories a killed writer left in ``directory``; return their names.

    Only names of the exact shapes this module and ``cko fabricate`` create
    are touched.
    """
    removed = []
    if not os.path.isdir(directory):
        return removed
    for name in os.listdir(directory):
        if _TEMPORARY.match(name):
            path = os.path.join(directory, name)
            shutil.rmtree(path, ignore_errors=True) if os.path.isdir(path) else os.remove(path)
            removed.append(name)
    return removed
