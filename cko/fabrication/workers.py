"""Run a callable in a forked worker process while this one goes on: ``cko fabricate`` on two cores.

A fabrication's outputs fall into groups that share nothing but their
input (the crease pattern and its 2D files; the solid and its STL/3MF), so
they can be made side by side.  :class:`Forked` runs one group in a child
made by :func:`os.fork` (it inherits the design and every import, so it
starts in about a millisecond and nothing is pickled on the way in) and
hands back its return value, or re-raises its exception, in this process.

Why fork and not :mod:`multiprocessing`: a spawned worker pays the imports
again (numpy, ezdxf, shapely: a few tenths of a second, the size of the gain)
and needs its arguments pickled.  What a forked child must not touch: the
thread pools the parent may have started (manifold3d's TBB pool; after a
fork only the forking thread exists in the child).  The callers fork the
work that uses no such pool (the 2D formats: numpy, shapely, ezdxf) and keep
the solid, which uses manifold3d, in the parent.

The child writes only what its callable writes (files in the caller's work
directory), never runs the parent's clean-ups (it leaves by :func:`os._exit`
whatever happens), and its result comes back pickled through a pipe.  A
child that dies without a result (killed, out of memory) is a
:class:`~cko.errors.CkoError` naming its signal or exit status; leaving the
``with`` block before the result was taken (an exception in the parent)
kills and reaps the child.

Examples
--------
>>> with Forked(sum, [1, 2, 3]) as child:
...     mine = 10 * 10
...     theirs = child.result()
>>> mine + theirs
106
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import traceback

from ..errors import CkoError

__all__ = ["Forked", "WorkerError", "available_cpus", "can_fork", "ordered_map"]


class WorkerError(CkoError, RuntimeError):
    """A forked worker died without a result, or raised something that cannot be sent back."""


def available_cpus():
    """The number of CPUs this process may run on (its affinity mask where the system has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):             # pragma: no cover (no affinity on this system)
        return os.cpu_count() or 1


def can_fork():
    """Whether :class:`Forked` can run here (a POSIX :func:`os.fork`)."""
    return hasattr(os, "fork") and sys.platform != "win32"


class Forked:
    """``fn(*args)`` in a forked child: a context manager whose :meth:`result` waits for its value.

    Parameters
    ----------
    fn : callable
        Run in the child; its return value must pickle.
    *args
        Its arguments (inherited by the fork, not pickled).

    Notes
    -----
    The exception ``fn`` raises comes back as itself (pickled with its
    attributes: a :class:`~cko.errors.VerificationError` keeps its ``checks``),
    its traceback in the child as the ``__cause__`` (a :class:`WorkerError`
    holding the text).  ``result`` may be called once.
    """

    def __init__(self, fn, *args):
        self._fn, self._args = fn, args
        self._pid = self._read = None

    def __enter__(self):
        for stream in (sys.stdout, sys.stderr):   # what is buffered now is written once, not by both
            stream.flush()
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:                              # the child: run, send, leave without the parent's clean-ups
            os.close(read)
            try:
                _send(write, self._fn, self._args)
            finally:
                os._exit(0)
        os.close(write)
        self._pid, self._read = pid, read
        return self

    def result(self):
        """The child's return value (waiting for it), or its exception raised here."""
        with os.fdopen(self._read, "rb") as pipe:
            self._read = None
            data = pipe.read()
        _, status = os.waitpid(self._pid, 0)
        self._pid = None
        if not data:
            how = (f"signal {signal.Signals(-code).name}" if (code := os.waitstatus_to_exitcode(status)) < 0
                   else f"exit status {code}")
            raise WorkerError(f"a fabrication worker process died without a result ({how}; out of memory?)")
        ok, value, text = pickle.loads(data)
        if ok:
            return value
        raise value from (WorkerError(text) if text else None)

    def __exit__(self, *exc):
        if self._read is not None:
            os.close(self._read)
            self._read = None
        if self._pid is not None:                 # left before the result: stop the child
            try:
                os.kill(self._pid, signal.SIGKILL)
            except ProcessLookupError:            # pragma: no cover (it had just ended)
                pass
            os.waitpid(self._pid, 0)
            self._pid = None
        return False


def ordered_map(fn, items, workers=1):
    """``[fn(x) for x in items]``, the items shared out over ``workers`` processes (at most 2: this one takes
    the even places, a :class:`Forked` child the odd ones), with a serial run's error: the one of the first
    item that fails, in the order of ``items``.

    Examples
    --------
    >>> ordered_map(abs, [-1, 2, -3], workers=2)
    [1, 2, 3]
    """
    items = list(items)
    if workers < 2 or len(items) < 2 or not can_fork():
        return [fn(x) for x in items]
    with Forked(_each_until_error, fn, items[1::2]) as child:
        mine = _each_until_error(fn, items[0::2])
        theirs = child.result()
    out = [None] * len(items)                     # None: not run, after its side's first failure
    out[0:2 * len(mine):2], out[1:2 * len(theirs):2] = mine, theirs
    for x in out:
        if isinstance(x, _Failed):
            raise x.error
    return out


class _Failed:
    """The error of one item of :func:`ordered_map` (the items after it are not run)."""

    def __init__(self, error):
        self.error = error


def _each_until_error(fn, items):
    """``fn`` of each item in turn, up to and including the first that raises (a :class:`_Failed`)."""
    out = []
    for x in items:
        try:
            out.append(fn(x))
        except Exception as exc:
            out.append(_Failed(exc))
            break
    return out


def _send(fd, fn, args):
    """In the child: run ``fn(*args)`` and write ``(ok, value or exception, traceback text)`` pickled to ``fd``."""
    try:
        message = (True, fn(*args), "")
    except BaseException as exc:                  # everything goes back to the parent, which decides
        message = (False, exc, "".join(traceback.format_exception(exc)))
    try:
        data = pickle.dumps(message)
    except Exception as exc:                      # an unpicklable value or exception: say what it was
        data = pickle.dumps((False, WorkerError(f"a fabrication worker's result cannot be sent back: {exc!r}"),
                             message[2]))
    with os.fdopen(fd, "wb") as pipe:
        pipe.write(data)
