"""Forked workers (cko.fabrication.workers) and ``cko fabricate`` on two processes.

The worker's contract: the value or the exception of the callable comes back as itself, the items of
``ordered_map`` in their order with a serial run's error, a child that dies is an error naming its
signal, and a child left behind is killed.  Fabrication with two workers writes the files one worker
writes (tests/comparable.py: bytes, timings and time stamps masked), with the same checks in the same
order, and the pattern's error first, as a serial run would raise it.
"""

import os
import signal
import time

import pytest
from comparable import comparable

from cko.check import Check
from cko.errors import FabricationError, VerificationError
from cko.fabrication.workers import Forked, WorkerError, ordered_map

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")


def _pid_and_square(x):
    return os.getpid(), x * x


def test_ordered_map_runs_in_two_processes_in_order():
    out = ordered_map(_pid_and_square, range(7), workers=2)
    assert [v for _, v in out] == [x * x for x in range(7)]
    pids = [p for p, _ in out]
    assert set(pids[0::2]) == {os.getpid()} and len(set(pids[1::2])) == 1 and pids[1] != os.getpid()
    assert ordered_map(_pid_and_square, range(3), workers=1) == [(os.getpid(), x * x) for x in range(3)]


def _fail_at(bad):
    def fn(x):
        if x in bad:
            raise ValueError(f"item {x}")
        return x
    return fn


@pytest.mark.parametrize("bad, first", [({1, 2}, 1), ({2, 5}, 2), ({3}, 3), ({0, 1}, 0)])
def test_ordered_map_raises_the_error_of_the_first_failing_item(bad, first):
    with pytest.raises(ValueError, match=f"^item {first}$"):
        ordered_map(_fail_at(bad), range(6), workers=2)


def test_the_child_exception_comes_back_with_its_attributes_and_traceback():
    def fails():
        exc = VerificationError("the DXF failed")
        exc.checks = [Check("dxf: lines", False, 1.0, 0.0)]
        raise exc

    with pytest.raises(VerificationError, match="the DXF failed") as info:
        with Forked(fails) as child:
            child.result()
    assert [c.name for c in info.value.checks] == ["dxf: lines"]
    assert isinstance(info.value.__cause__, WorkerError) and "in fails" in str(info.value.__cause__)


def test_a_child_that_dies_is_an_error_naming_the_signal():
    with pytest.raises(WorkerError, match="SIGKILL"):
        with Forked(lambda: os.kill(os.getpid(), signal.SIGKILL)) as child:
            child.result()


def test_an_unpicklable_result_is_an_error():
    with pytest.raises(WorkerError, match="cannot be sent back"):
        with Forked(lambda: (lambda: 1)) as child:
            child.result()


def test_leaving_early_kills_the_child():
    t0 = time.perf_counter()
    with pytest.raises(RuntimeError):
        with Forked(time.sleep, 60) as child:
            pid = child._pid
            raise RuntimeError("the parent failed")
    assert time.perf_counter() - t0 < 10
    with pytest.raises(ChildProcessError):                    # reaped: no zombie left
        os.waitpid(pid, os.WNOHANG)


# -- cko fabricate on two processes ----------------------------------------------------------------

@pytest.fixture(scope="module")
def design():
    import cko
    from cko.bench.problems import FIG8A, surface_spec

    return cko.solve(surface_spec("f8a", FIG8A, 4, 8)).tessellation     # figure 8(a), non-developable


def _made(directory):
    return {p: comparable(directory / p) for p in sorted(os.listdir(directory))}


@pytest.mark.slow
@pytest.mark.parametrize("extra", [{}, {"crease": "perforated", "sheet_mm": (420.0, 190.0), "solid": "none"}])
def test_two_workers_write_the_files_of_one(design, tmp_path, extra):
    """With a solid the pattern's files are made beside it (and the 3MF beside the STL); without one
    (several sheets) the sheets are shared out: either way the files, checks and notes of a serial run."""
    from cko.fabrication.fabricate import FabricationOptions, fabricate_design

    opts = FabricationOptions.from_spec({}, scale_mm=10.0, **extra)
    one = fabricate_design(design, tmp_path / "one", options=opts, workers=1)
    said = tmp_path / "progress"

    def progress(msg):                                        # each process appends its own lines
        with open(said, "a") as f:
            f.write(f"{os.getpid()} {msg.split()[0]}\n")

    two = fabricate_design(design, tmp_path / "two", options=opts, workers=2, progress=progress)
    pids = {word: int(pid) for pid, word in (line.split() for line in said.read_text().splitlines())}
    if "STL" in pids:                       # the pattern and its files beside the solid, the 3MF beside the STL
        assert pids["STL"] == os.getpid() and pids["crease"] != os.getpid() and pids["DXF"] == pids["crease"]
        assert pids["3MF"] not in (os.getpid(), pids["crease"])
    assert one.passed and two.passed
    assert _made(tmp_path / "one") == _made(tmp_path / "two")
    assert [os.path.basename(p) for p in one.files] == [os.path.basename(p) for p in two.files]
    assert [(c.name, c.value) for c in one.checks] == [(c.name, c.value) for c in two.checks]
    assert one.notes == two.notes and list(one.seconds) == list(two.seconds)
    if "sheet_mm" in extra:
        assert sum(p.endswith(".dxf") for p in one.files) >= 2       # the sheets were shared out


@pytest.mark.slow
def test_two_workers_raise_the_pattern_error_first_and_move_nothing(design, tmp_path, monkeypatch):
    """A failing crease-pattern check in the worker stops the run as in a serial one: the same error, nothing
    moved into place, no work directory left."""
    import cko.fabrication.fabricate as F

    real = F.crease_pattern

    def bad_pattern(*args, **kwargs):
        cp = real(*args, **kwargs)
        cp.checks.append(Check("pattern: planted failure", False, 1.0, 0.0))
        return cp

    monkeypatch.setattr(F, "crease_pattern", bad_pattern)
    for workers in (1, 2):
        d = tmp_path / f"w{workers}"
        with pytest.raises(VerificationError, match="pattern: planted failure") as info:
            F.fabricate_design(design, d, options=F.FabricationOptions(scale_mm=10.0), workers=workers)
        assert "pattern: planted failure" in [c.name for c in info.value.checks]
        assert sorted(os.listdir(d)) == [], os.listdir(d)


def test_workers_must_be_a_whole_number(design, tmp_path):
    from cko.fabrication.fabricate import fabricate_design

    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(FabricationError, match="workers"):
            fabricate_design(design, tmp_path, workers=bad)
