"""Atomic file writing: no half-written file ever carries its final name.

Writers write to a temporary file in the destination's directory (same file
system, so the final ``os.replace`` is atomic), verify it if they can, and
publish it with the permissions an ordinary ``open`` would give (the umask's).
"""

from __future__ import annotations

import contextlib
import os
import tempfile

__all__ = ["atomic_path"]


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
