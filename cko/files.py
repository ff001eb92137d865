"""Files of a design directory: atomic writes, cko's own temporaries, one writer at a time.

Writers write to a temporary file in the destination's directory (same file
system, so the final ``os.replace`` is atomic), verify it if they can, and
publish it with the permissions an ordinary ``open`` would give (the umask's).

Every temporary cko makes is named ``.cko-tmp.<8 random characters>.<what>``
(:data:`TEMPORARY_PREFIX`): ``.cko-tmp.<random>.<final name>`` for a file of
:func:`atomic_path`, ``.cko-tmp.<random>.fabricate`` for the work directory of
``cko fabricate`` (:func:`work_directory`).  :func:`remove_stale_temporaries`
removes only names of that shape, and only while holding the directory's lock.

Every writer of a design directory (``cko design``, ``cko fabricate``, the
batch entries) holds its lock (:func:`directory_lock`: ``fcntl.flock`` on
``DIR/.cko.lock``); a second writer is refused at once with
:class:`~cko.errors.BusyError`.  The lock is re-entrant within one thread, so
a locked caller may call a function that locks the same directory.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import re
import shutil
import stat
import tempfile
import threading

from .errors import BusyError, CkoError, OutputError

__all__ = ["OutputError", "TEMPORARY_PREFIX", "LOCK_NAME", "atomic_path", "work_directory", "directory_lock",
           "remove_stale_temporaries", "write_json", "finite_json"]

#: First characters of every temporary file and directory cko makes.
TEMPORARY_PREFIX = ".cko-tmp."

#: Name of the lock file of a design directory.
LOCK_NAME = ".cko.lock"

#: ``.cko-tmp.`` + the 8 random characters of :mod:`tempfile` (``[a-z0-9_]``) + ``.`` + what it becomes.
_TEMPORARY = re.compile(r"^\.cko-tmp\.[a-z0-9_]{8}\..+$")


def output_error(path, exc, doing="cannot write"):
    """An :class:`OutputError` ``"<path>: <doing>: <reason>"`` for the :class:`OSError` ``exc``."""
    if isinstance(exc, OutputError):
        return exc
    reason = exc.strerror or str(exc)
    if exc.filename is not None and os.fspath(exc.filename) != os.fspath(path):
        reason += f" ({os.path.basename(os.fspath(exc.filename))})"
    return OutputError(f"{os.fspath(path)}: {doing}: {reason}")


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path):
    """Context manager yielding a temporary path (``.cko-tmp.<random>.<name>``) that becomes ``path`` on success.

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
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=TEMPORARY_PREFIX, suffix="." + os.path.basename(path))
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        if os.path.lexists(tmp):
            os.remove(tmp)


@contextlib.contextmanager
def work_directory(directory, what):
    """A fresh directory ``directory/.cko-tmp.<random>.<what>``, removed with its content on exit."""
    work = tempfile.mkdtemp(dir=directory, prefix=TEMPORARY_PREFIX, suffix="." + what)
    try:
        yield work
    finally:
        shutil.rmtree(work, ignore_errors=True)


def finite_json(value):
    """``value`` with every NaN or infinite float replaced by ``None`` (JSON has no such numbers)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value


def write_json(path, record, *, indent=1):
    """Write ``record`` as strict JSON (non-finite numbers as ``null``), atomically.

    Raises
    ------
    OutputError
        The file cannot be written (the message names it).
    """
    text = json.dumps(finite_json(record), indent=indent, allow_nan=False)
    try:
        with atomic_path(path) as tmp, open(tmp, "w") as f:
            f.write(text)
    except OSError as exc:
        raise output_error(path, exc) from None


# ---------------------------------------------------------------------- lock
_held = {}                          # (thread, st_dev, st_ino) of a lock file -> [fd, depth]
_held_guard = threading.Lock()

#: Attempts at taking a lock whose file its holder removes meanwhile (each a race lost by microseconds).
_LOCK_ATTEMPTS = 20


def _open_lock(directory, lock):
    """A descriptor of the lock file (created if missing, never through a symbolic link)."""
    flags = os.O_CLOEXEC | os.O_NOFOLLOW
    try:
        return os.open(lock, os.O_RDWR | os.O_CREAT | flags, 0o666 & ~_umask())
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(f"{lock}: cannot lock the directory: the lock file is a symbolic link") from None
        if isinstance(exc, PermissionError):
            try:                    # another user's lock file: flock needs no write permission
                return os.open(lock, os.O_RDONLY | flags)
            except OSError:
                pass
        raise output_error(directory, exc) from None


def _same_file(path, st):
    try:
        now = os.lstat(path)
    except FileNotFoundError:
        return False
    return (now.st_dev, now.st_ino) == (st.st_dev, st.st_ino)


@contextlib.contextmanager
def directory_lock(directory, *, create=False):
    """Hold the write lock of a design directory for the ``with`` block.

    An exclusive ``fcntl.flock`` on ``directory/.cko.lock``, a file that
    exists while the lock is held (created, never followed if a symbolic
    link, removed on release; after a killed holder it stays, unlocked, and
    the next writer takes it).  The kernel releases the lock when the process
    ends, however it ends.  Re-entrant within one thread.

    Parameters
    ----------
    directory : path
    create : bool
        Create ``directory`` (and its parents) if missing.

    Raises
    ------
    BusyError
        Another process (or thread) holds the lock; nothing was written.
    OutputError
        The directory is missing (and ``create`` is false), is a file, or
        cannot be written.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with directory_lock(d):
    ...     with directory_lock(d):          # re-entrant
    ...         os.listdir(d)
    ['.cko.lock']
    >>> os.listdir(d)
    []
    """
    directory = os.fspath(directory)
    _lockable_directory(directory, create)
    lock = os.path.join(directory, LOCK_NAME)
    key, st = _acquire(directory, lock)
    try:
        yield
    finally:
        _release(key, lock, st)


def _lockable_directory(directory, create):
    """Refuse (:class:`OutputError`) a ``directory`` that is missing (made first if ``create``) or not a directory."""
    if create:
        try:
            os.makedirs(directory, exist_ok=True)
        except FileExistsError:
            raise OutputError(f"{directory}: cannot write: it is a file, not a directory") from None
        except OSError as exc:
            raise output_error(directory, exc) from None
    if not os.path.isdir(directory):
        what = "it does not exist" if not os.path.lexists(directory) else "it is not a directory"
        raise OutputError(f"{directory}: cannot write: {what}")


def _acquire(directory, lock):
    """Take the lock file ``lock`` (or count one more level if this thread holds it); its ``_held`` key and stat."""
    for _ in range(_LOCK_ATTEMPTS):
        fd = _open_lock(directory, lock)
        keep = False
        try:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode):
                raise OutputError(f"{lock}: cannot lock the directory: the lock file is not a regular file")
            key = (threading.get_ident(), st.st_dev, st.st_ino)
            with _held_guard:
                entry = _held.get(key)
                if entry is not None:
                    entry[1] += 1
            if entry is not None:
                return key, st                          # nested: the outer holder's descriptor keeps the lock
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise BusyError(f"{directory}: busy: another cko process is writing this directory "
                                f"(it holds {LOCK_NAME}); try again when it has finished") from None
            except OSError as exc:
                raise output_error(lock, exc, "cannot lock the directory") from None
            if not _same_file(lock, st):
                continue                                # its holder removed it meanwhile: take the new one
            with _held_guard:
                _held[key] = [fd, 1]
            keep = True                                 # open until the outermost release
            return key, st
        finally:
            if not keep:
                os.close(fd)
    raise BusyError(f"{directory}: busy: the lock file {LOCK_NAME} keeps changing; try again")


def _release(key, lock, st):
    """One level less of the lock ``key``; at the outermost, remove the lock file and close it (releasing the flock)."""
    with _held_guard:
        entry = _held[key]
        entry[1] -= 1
        last = entry[1] == 0
        if last:
            del _held[key]
    if last:
        try:
            if _same_file(lock, st):
                os.remove(lock)                     # removed while still locked: no one takes a stale file
        except OSError:
            pass                                    # a read-only directory: the file stays, unlocked
        os.close(entry[0])                          # releases the flock


def remove_stale_temporaries(directory):
    """Remove the temporaries (``.cko-tmp.<random>.<name>``) a killed cko left in ``directory``; return their names.

    Holds the directory's lock while it works (re-entrant: callers holding
    it already may call this), so a running writer's temporaries are never
    touched; :class:`~cko.errors.BusyError` when another process holds it.
    Nothing else is touched, whatever its name looks like.
    """
    removed = []
    if not os.path.isdir(directory):
        return removed
    with directory_lock(directory):
        for name in sorted(os.listdir(directory)):
            if not _TEMPORARY.match(name):
                continue
            path = os.path.join(directory, name)
            try:
                if os.path.isdir(path) and not os.path.islink(path):
                    shutil.rmtree(path)
                else:
                    os.remove(path)
            except OSError:
                continue                # unremovable: left for the next run, never fatal
            removed.append(name)
    return removed
