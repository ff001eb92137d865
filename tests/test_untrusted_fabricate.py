"""``cko fabricate`` on untrusted design directories: it removes only what it made, moves nothing on a failed
check, one writer at a time, design.json checked before use, one-line refusals, nothing partial.

Each case runs the CLI in a subprocess (:mod:`untrusted`: bounded, exit code, one stderr line, no traceback)
in a tree holding a victim file outside the design directory, and checks the tree afterwards.
"""

import json
import math
import os
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cko.pipeline.cli import main
from cko.errors import BusyError, CkoError, FabricationError, VerificationError
from cko.fabrication.fabricate import fabricate, is_output_name
from cko.files import LOCK_NAME, directory_lock, remove_stale_temporaries
from untrusted import (EXIT_CHECK_FAILED, EXIT_INVALID, MEMORY_LIMIT_MB, TEMPORARY, TIME_LIMIT_S, _limits,
                       assert_no_partial, assert_refused, run_cko, snapshot, assert_unchanged)

#: Design A: non-developable, so fabricate makes model.stl/model.3mf by default.
SPEC_A = {"name": "small", "kind": "energy", "n": 6, "fabrication": {"scale_mm": 40.0},
          "targets": [{"h1": 0.6, "h2": 0.2, "barrier": 1e-4}, {"h1": 0.4, "h2": 0.1, "barrier": 1e-4}]}
#: Design B: folds flat (h2 = 0), no solid.
SPEC_B = {"name": "flat", "kind": "energy", "n": 6, "fabrication": {"scale_mm": 40.0, "solid": "none"},
          "targets": [{"h1": 0.6, "h2": 0.0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0.0, "barrier": 5e-4}]}

NOBODY = 65534


def _design(spec, out):
    path = os.path.join(os.path.dirname(out), f"{spec['name']}.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(spec, f)
    with open(os.devnull, "w") as null:
        assert main(["design", path, "--out", str(out)], out=null) == 0
    return path


@pytest.fixture(scope="module")
def templates(tmp_path_factory):
    root = tmp_path_factory.mktemp("templates")
    specs = {k: _design(s, str(root / k)) for k, s in (("a", SPEC_A), ("b", SPEC_B))}
    return root, specs


@pytest.fixture
def tree(tmp_path):
    """A tree with a victim file, a victim of an output's name outside DIR, and DIR (copied in by ``make``)."""
    (tmp_path / "victim.txt").write_text("keep me")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "model.stl").write_text("someone else's model")
    return tmp_path


def _copy(templates, which, dest):
    shutil.copytree(templates[0] / which, dest)
    return dest


def _read(path):
    with open(path) as f:
        return json.load(f)


def _write(path, doc):
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)


def assert_files_unchanged(before, root):
    """Every file under ``root`` as in ``before``, no entry added or removed (a directory's own mtime aside: a
    run makes and removes its work directory in DIR)."""
    def strip(snap):
        return {p: (v if v[0] != stat.S_IFDIR >> 12 else v[:3]) for p, v in snap.items()}
    after, was = strip(snapshot(root)), strip(before)
    changed = sorted(p for p in set(was) | set(after) if was.get(p) != after.get(p))
    assert not changed, f"changed: {changed[:10]}"


def _outputs(d):
    """The outputs of cko fabricate in ``d``: the formats' names and the design's own ``<design>.fold``."""
    design = _read(os.path.join(d, "design.json")).get("name", "design")        # fabricate's default name
    return sorted(x for x in os.listdir(d) if is_output_name(x, design))


def assert_records_true(d):
    """fabrication.json and design.json list exactly the outputs in ``d``, each there."""
    listed = _read(os.path.join(d, "fabrication.json"))["files"]
    assert sorted(listed) == _outputs(d), (listed, _outputs(d))
    assert _read(os.path.join(d, "design.json"))["fabrication"]["files"] == listed


# ---------------------------------------------------------------------- 1. never removes what it did not make
@pytest.mark.slow
def test_fabricate_removes_only_its_own_earlier_outputs(templates, tree):
    d = _copy(templates, "a", tree / "d")
    (d / "notes.txt").write_text("the user's")
    (d / "crease_pattern_9.dxf").write_text("the user's, not listed")
    (d / "crease_pattern_3.dxf").write_text("an earlier run's")
    (d / "thesis.fold").write_text('{"file_title": "the user\'s: a .fold not named after this design"}')
    os.symlink(tree / "victim.txt", d / "crease_pattern_7.dxf")            # listed, but a link cko never makes
    hostile = [str(tree / "victim.txt"), "../victim.txt", "../other/model.stl", "sub/../../victim.txt",
               "design.json", "notes.txt", LOCK_NAME, ".", "..", "", "crease_pattern_7.dxf", "crease_pattern_3.dxf",
               "thesis.fold"]
    design = _read(d / "design.json")
    design["fabrication"] = {"files": hostile}
    _write(d / "design.json", design)
    _write(d / "fabrication.json", {"status": "ok", "files": hostile})
    before = snapshot(tree)
    r = run_cko("fabricate", d, "--solid", "none")
    assert r.code == 0, r.stderr
    assert_unchanged(before, tree, inside="d")
    assert (tree / "victim.txt").read_text() == "keep me"
    assert (d / "notes.txt").exists() and (d / "crease_pattern_9.dxf").exists() and (d / "design.json").exists()
    assert "the user's" in (d / "thesis.fold").read_text()
    assert os.path.islink(d / "crease_pattern_7.dxf")
    assert not (d / "crease_pattern_3.dxf").exists()                        # listed, cko's name, a regular file
    listed = _read(d / "fabrication.json")["files"]
    assert listed == ["crease_pattern.dxf", "crease_pattern.svg", "pattern.fold", "small.fold", "pattern.svg",
                      "model.svg"]
    assert all((d / f).is_file() for f in listed)
    assert_no_partial(d)


# ---------------------------------------------------------------------- 2. stale outputs of another design
@pytest.mark.slow
def test_a_second_design_in_the_directory_leaves_no_outputs_of_the_first(templates, tree):
    _, specs = templates
    d = tree / "r"
    before = snapshot(tree)
    assert run_cko("design", specs["a"], "--out", d).code == 0
    r = run_cko("fabricate", d)
    assert r.code == 0, r.stderr
    assert {"model.stl", "model.3mf"} <= set(os.listdir(d))                 # A has a solid
    assert run_cko("design", specs["b"], "--out", d).code == 0             # rewrites design.json only
    assert "model.stl" in _read(d / "fabrication.json")["files"]           # the record of what is on disk stays
    r = run_cko("fabricate", d)
    assert r.code == 0, r.stderr
    assert "model.stl" not in os.listdir(d) and "model.3mf" not in os.listdir(d)
    assert _read(d / "fabrication.json")["name"] == "flat"
    assert_records_true(d)
    assert_unchanged(before, tree, inside="r")
    assert_no_partial(d)


# ---------------------------------------------------------------------- 3. exit 3: nothing moved into place
#: A crease-pattern check that fails, injected into the ``cko`` process (``sitecustomize`` on its path): no
#: input makes a correct pattern fail its own checks, so the failure is made (before the fix of flat-folded
#: signs, ``--state folded`` of a design folded flat did: every valley came out a mountain).
_FAILING_PATTERN_CHECK = """
import cko.fabrication.crease_pattern as _cp
from cko.check import Check as _Check

_real = _cp._pattern_checks


def _failing(*args, **kwargs):
    return _real(*args, **kwargs) + [_Check("mountain/valley injected to fail", False, 1.0, 0.0)]


_cp._pattern_checks = _failing
"""


@pytest.fixture(scope="module")
def failing_pattern(tmp_path_factory):
    """The environment of a ``cko`` run whose crease-pattern checks fail (:data:`_FAILING_PATTERN_CHECK`)."""
    d = tmp_path_factory.mktemp("inject")
    (d / "sitecustomize.py").write_text(_FAILING_PATTERN_CHECK)
    return {"PYTHONPATH": os.pathsep.join([str(d)] + [p for p in [os.environ.get("PYTHONPATH")] if p])}


def _assert_check_failed(r):
    lines = r.stderr.splitlines()
    assert r.code == EXIT_CHECK_FAILED, r.stderr
    assert "Traceback" not in r.stderr
    assert lines[-1].startswith("cko fabricate: verification failed:") and "mountain/valley" in lines[-1]
    assert "nothing moved into place" in lines[-1]


@pytest.mark.slow
def test_a_failed_crease_pattern_check_exits_3_with_nothing_moved(templates, tree, failing_pattern):
    d = _copy(templates, "b", tree / "d")
    before = snapshot(tree)
    _assert_check_failed(run_cko("fabricate", d, "--state", "folded", env=failing_pattern))
    assert_files_unchanged(before, tree)                                    # no file, no record, no temporary
    assert not (d / "fabrication.json").exists() and _outputs(d) == []
    r = run_cko("fabricate", d, "--state", "folded")                        # a good run (folded flat), then a failing one
    assert r.code == 0, r.stderr
    before = snapshot(tree)
    _assert_check_failed(run_cko("fabricate", d, "--state", "folded", env=failing_pattern))
    assert_files_unchanged(before, tree)                                    # the good run's files and records
    assert_records_true(d)
    assert_no_partial(d)


def test_every_failed_check_blocks_the_move(templates, tree, monkeypatch):
    import cko.fabrication.exchange.fold
    from cko.check import Check
    from cko.fabrication.exchange.formats import Written

    d = _copy(templates, "a", tree / "d")
    before = snapshot(tree)
    real = cko.fabrication.exchange.fold.write_fold
    monkeypatch.setattr(cko.fabrication.exchange.fold, "write_fold",                   # the last check of a run fails
                        lambda *a, **k: Written(real(*a, **k).paths, [Check("forced FOLD failure", False, 1, 0)]))
    with pytest.raises(VerificationError, match="forced FOLD failure.*nothing moved into place") as exc:
        fabricate(d, solid="none")
    assert any(not c.passed for c in exc.value.checks)
    assert_files_unchanged(before, tree)
    assert_no_partial(d)


# ---------------------------------------------------------------------- 4. own temporaries, one writer at a time
@pytest.mark.slow
def test_look_alike_user_files_survive_and_cko_temporaries_go(templates, tree):
    d = _copy(templates, "a", tree / "d")
    user = [".design.20240101.json", ".model.abcdefgh.stl", ".fabricate-abcdefgh", ".cko-tmp"]
    for name in user:
        (d / name).write_text("the user's")
    (d / ".fabricate-mybackup").mkdir()
    (d / ".fabricate-mybackup" / "design.json").write_text("the user's backup")
    (d / ".cko-tmp.abcdefgh.design.json").write_text("{half")               # a killed cko's
    (d / ".cko-tmp.abcdefg1.fabricate").mkdir()
    (d / ".cko-tmp.abcdefg1.fabricate" / "model.stl").write_text("half")
    before = snapshot(tree)
    r = run_cko("fabricate", d, "--solid", "none")
    assert r.code == 0, r.stderr
    after = snapshot(tree)
    for name in user + [".fabricate-mybackup", ".fabricate-mybackup/design.json"]:
        assert after[f"d/{name}"] == before[f"d/{name}"], name
    assert not [x for x in os.listdir(d) if x.startswith(".cko-tmp.")] and not (d / LOCK_NAME).exists()
    assert_unchanged(before, tree, inside="d")


@pytest.mark.slow
def test_a_locked_directory_is_refused_busy(templates, tree):
    d = _copy(templates, "a", tree / "d")
    (d / ".cko-tmp.abcdefgh.design.json").write_text("a running writer's")
    with directory_lock(d):                                                 # another writer holds it
        before = snapshot(tree)
        assert_refused(run_cko("fabricate", d), EXIT_INVALID, "busy", str(d))
        assert_refused(run_cko("design", templates[1]["b"], "--out", d), EXIT_INVALID, "busy")
        assert_unchanged(before, tree)                                      # its temporary untouched too
    assert not (d / LOCK_NAME).exists()                                     # the lock file lives while held


def _wait_for_work_directory(d, proc, timeout=TIME_LIMIT_S):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if [x for x in os.listdir(d) if x.startswith(".cko-tmp.") and x.endswith(".fabricate")]:
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.002)
    return False


def _start_fabricate(d):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    return subprocess.Popen([sys.executable, "-m", "cko", "fabricate", str(d)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_limits(MEMORY_LIMIT_MB))


@pytest.mark.slow
def test_two_fabricate_runs_at_once_the_second_is_refused(templates, tree):
    d = _copy(templates, "a", tree / "d")                                   # with a solid: a second or two
    first = _start_fabricate(d)
    try:
        assert _wait_for_work_directory(d, first), first.communicate()
        with pytest.raises(BusyError, match="busy"):
            fabricate(d)
        with pytest.raises(BusyError, match="busy"):                        # its work directory is not stale
            remove_stale_temporaries(d)
        out, err = first.communicate(timeout=TIME_LIMIT_S)
    finally:
        first.kill()
    assert first.returncode == 0, err
    assert "model.stl" in _outputs(d)
    assert_records_true(d)
    assert_no_partial(d)


# ---------------------------------------------------------------------- 7. a killed run leaves nothing under a final name
@pytest.mark.slow
def test_a_killed_run_leaves_only_temporaries_the_next_run_removes(templates, tree):
    d = _copy(templates, "a", tree / "d")
    design = (d / "design.json").read_text()
    run = _start_fabricate(d)
    try:
        assert _wait_for_work_directory(d, run), run.communicate()
        os.kill(run.pid, signal.SIGKILL)
        run.wait(timeout=TIME_LIMIT_S)
    finally:
        run.kill()
    # killed before the moves, or (rarely) after: never a half-written final file, design.json whole
    assert (d / "design.json").read_text() == design or "fabrication" in _read(d / "design.json")
    for name in _outputs(d):
        assert name in _read(d / "fabrication.json")["files"]
    assert (d / LOCK_NAME).exists() and [x for x in os.listdir(d) if x.startswith(".cko-tmp.")]
    r = run_cko("fabricate", d)                                             # takes the dead holder's lock
    assert r.code == 0, r.stderr
    assert_no_partial(d)
    assert_records_true(d)
    assert not (d / LOCK_NAME).exists()


# ---------------------------------------------------------------------- 5. design.json checked before use
def _schema_n_max():
    from cko.design.spec import schema

    return int(schema()["properties"]["n"]["maximum"])


def _many_cells(doc):
    from cko.design.record import max_fabrication_cells

    n = _schema_n_max()
    m = max_fabrication_cells() // n + 1
    doc["n"] = n
    doc["layers"] = [dict(doc["layers"][0]) for _ in range(m)]


MUTATIONS = {
    "n float": (lambda doc: doc.__setitem__("n", 8.7), "field 'n'", "not an integer"),
    "n huge": (lambda doc: doc.__setitem__("n", 1000000), "field 'n'", "design schema's range"),
    "n string": (lambda doc: doc.__setitem__("n", "6"), "field 'n'"),
    "n bool": (lambda doc: doc.__setitem__("n", True), "field 'n'"),
    "a_i != b_i+1": (lambda doc: doc["layers"][0].__setitem__("a", doc["layers"][0]["a"] * 1.01),
                     "field 'layers[0].a'", "layers[1].b"),
    "ring radius": (lambda doc: doc["rings"][1].__setitem__("radius", doc["rings"][1]["radius"] * 1.001),
                    "field 'rings[1].radius'"),
    "ring z": (lambda doc: doc["rings"][2].__setitem__("z", doc["rings"][2]["z"] + 0.01), "field 'rings[2].z'"),
    "ring twist": (lambda doc: doc["rings"][2].__setitem__("twist", 0.0), "field 'rings[2].twist'"),
    "h1 NaN": (lambda doc: doc["layers"][1].__setitem__("h1", math.nan), "field 'layers[1].h1'", "NaN"),
    "phi1 NaN": (lambda doc: doc["layers"][0].__setitem__("phi1", math.nan), "field 'layers[0].phi1'"),
    "h2 NaN": (lambda doc: doc["layers"][0].__setitem__("h2", math.nan), "field 'layers[0].h2'"),
    "ring z NaN": (lambda doc: doc["rings"][0].__setitem__("z", math.nan), "field 'rings[0].z'"),
    "h1 1e999": (lambda doc: doc["layers"][0].__setitem__("h1", math.inf), "field 'layers[0].h1'"),
    "c edited": (lambda doc: doc["layers"][1].__setitem__("c", doc["layers"][1]["c"] * 1.05), "field 'layers[1]'",
                 "zero-energy state"),
    "h2 edited": (lambda doc: doc["layers"][1].__setitem__("h2", 5.0), "field 'layers[1]'", "(h2, phi2)"),
    "negative b": (lambda doc: doc["layers"][0].__setitem__("b", -1.0), "field 'layers[0].b'"),
    "too many cells": (_many_cells, "field 'layers'", "cells"),
    "rings missing": (lambda doc: doc.pop("rings"), "field 'rings'", "missing"),
    "layer a list": (lambda doc: doc["layers"].__setitem__(0, [1, 2]), "field 'layers[0]'"),
    "layers empty": (lambda doc: doc.__setitem__("layers", []), "field 'layers'"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(MUTATIONS))
def test_an_inconsistent_design_json_is_refused_naming_the_field(templates, tree, case):
    mutate, *needles = MUTATIONS[case]
    d = _copy(templates, "a", tree / "d")
    doc = _read(d / "design.json")
    mutate(doc)
    text = json.dumps(doc, indent=1).replace("Infinity", "1e999")          # 1e999: JSON's own spelling of inf
    (d / "design.json").write_text(text)
    before = snapshot(tree)
    assert_refused(run_cko("fabricate", d), EXIT_INVALID, f"{d}/design.json: ", *needles)
    assert_unchanged(before, tree)
    assert_no_partial(d)


def test_the_range_of_n_is_the_schema_s(templates, tree, monkeypatch):
    import cko.design.record

    d = _copy(templates, "a", tree / "d")
    real = cko.design.record._schema()
    lowered = json.loads(json.dumps(real))
    lowered["properties"]["n"]["maximum"] = 5
    monkeypatch.setattr(cko.design.record, "_schema", lambda: lowered)
    with pytest.raises(FabricationError, match=r"field 'n': 6 is outside 3 <= n <= 5"):
        fabricate(d)


@pytest.mark.slow
def test_a_check_measured_as_infinity_by_an_earlier_cko_is_read_as_null(templates, tree):
    d = _copy(templates, "a", tree / "d")
    doc = _read(d / "design.json")
    doc["checks"][0]["value"] = math.inf                                    # json.dump writes Infinity
    (d / "design.json").write_text(json.dumps(doc))
    assert fabricate(d, solid="none").passed
    again = _read(d / "design.json")                                        # strict JSON from now on
    assert again["checks"][0]["value"] is None


@pytest.mark.slow
def test_the_batch_entry_keeps_one_true_record(templates, tree):
    import threading

    from cko.pipeline.batch import fabricate_entry

    d = _copy(templates, "a", tree / "d")
    ok = fabricate_entry(d, solid="none")
    on_disk = _read(d / "fabrication.json")
    assert ok["status"] == "ok" and on_disk["status"] == "ok" and on_disk["reason"] == ""
    assert isinstance(on_disk["seconds"], float) and set(on_disk["seconds_by_output"]) >= {"dxf", "fold"}
    assert on_disk["files"] == _outputs_in_order(d, on_disk["files"]) and on_disk["options"]["solid"] == "none"
    refused = fabricate_entry(d, scale_mm=500.0)                             # nothing made: nothing claimed
    assert refused["status"] == "fabrication refused" and "does not fit" in refused["reason"]
    assert _read(d / "fabrication.json")["files"] == [] and _outputs(d) == ["model.svg", "pattern.svg"]
    errors = []
    with directory_lock(d):                                                 # another thread's lock: busy
        t = threading.Thread(target=lambda: errors.append(_raises(fabricate_entry, d)))
        t.start()
        t.join()
    assert errors and isinstance(errors[0], BusyError)


def _outputs_in_order(d, names):
    return [x for x in names if (d / x).is_file()]


def _raises(f, *args):
    try:
        f(*args)
    except Exception as exc:                                                # noqa: BLE001 (returned, checked)
        return exc
    return None


# ---------------------------------------------------------------------- 6. one-line errors, no traceback
def _top(value):
    return lambda d: (d / "design.json").write_text(json.dumps(value))


def _field(key, value):
    def apply(d):
        doc = _read(d / "design.json")
        doc[key] = value
        _write(d / "design.json", doc)
    return apply


def _spec_fabrication(key, value):
    def apply(d):
        doc = _read(d / "design.json")
        doc["spec"]["fabrication"][key] = value
        _write(d / "design.json", doc)
    return apply


def _design_json_directory(d):
    (d / "design.json").unlink()
    (d / "design.json").mkdir()


BROKEN = {
    "design.json a directory": (_design_json_directory, "design.json", "is a directory"),
    "top level a list": (_top([1, 2]), "top level is a list"),
    "top level null": (_top(None), "top level is null"),
    "top level a number": (_top(3.5), "top level is a number"),
    "not JSON": (lambda d: (d / "design.json").write_text("{'n': 6"), "not valid JSON"),
    "spec a list": (_field("spec", [1]), "field 'spec'", "not an object"),
    "fabrication a string": (_field("fabrication", "all"), "field 'fabrication'", "not an object"),
    "checks an object": (_field("checks", {"a": 1}), "field 'checks'", "not a list"),
    "checks of strings": (_field("checks", ["ok"]), "field 'checks[0]'"),
    "developable a string": (_field("developable", "yes"), "field 'developable'"),
    "name a path": (_field("name", "../../etc"), "field 'name'"),
    "scale a string": (_spec_fabrication("scale_mm", "big"), "field 'spec.fabrication.scale_mm'"),
    "unknown option": (_spec_fabrication("colour", "red"), "field 'spec.fabrication.colour'"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(BROKEN))
def test_a_malformed_design_json_is_one_line_exit_2(templates, tree, case):
    breakit, *needles = BROKEN[case]
    d = _copy(templates, "a", tree / "d")
    breakit(d)
    before = snapshot(tree)
    assert_refused(run_cko("fabricate", d), EXIT_INVALID, *needles)
    assert_unchanged(before, tree)
    assert not [x for x in os.listdir(d) if TEMPORARY.search(x)]           # (design.json is broken on purpose)


@pytest.mark.slow
def test_dir_missing_or_a_file_is_one_line_exit_2(tree):
    before = snapshot(tree)
    assert_refused(run_cko("fabricate", tree / "nowhere"), EXIT_INVALID, "design.json not found")
    assert_refused(run_cko("fabricate", tree / "victim.txt"), EXIT_INVALID, "victim.txt is not a directory")
    assert_unchanged(before, tree)


@pytest.mark.slow
def test_design_out_an_existing_file_is_one_line_exit_2(templates, tree):
    before = snapshot(tree)
    line = assert_refused(run_cko("design", templates[1]["a"], "--out", tree / "victim.txt"), EXIT_INVALID)
    assert f"{tree / 'victim.txt'}: cannot write" in line
    line = assert_refused(run_cko("design", templates[1]["a"], "--out", tree / "victim.txt" / "sub"), EXIT_INVALID)
    assert "cannot write" in line
    assert_unchanged(before, tree)


#: Capabilities that let root write whatever the permission bits say (``linux/capability.h``).
CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, PR_CAPBSET_DROP = 1, 2, 24


def run_cko_unprivileged(*args):
    """:func:`untrusted.run_cko` bound by file permissions: as root, without the capabilities that override them."""
    if os.geteuid() != 0:
        return run_cko(*args)
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)

    def drop():
        _limits(MEMORY_LIMIT_MB)()
        for cap in (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH):     # dropped from the bounding set: gone after exec
            if libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
                raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg",
           "PYTHONWARNINGS": "", "PYTHONDONTWRITEBYTECODE": "1"}
    p = subprocess.run([sys.executable, "-m", "cko", *map(str, args)], capture_output=True, text=True,
                       timeout=TIME_LIMIT_S, env=env, preexec_fn=drop, errors="replace")
    from untrusted import Run

    return Run(p.returncode, p.stdout, p.stderr, 0.0)


def _read_only(path):
    for base, dirs, _ in os.walk(path):
        for x in dirs:
            os.chmod(os.path.join(base, x), 0o555)
    os.chmod(path, 0o555)


@pytest.mark.slow
def test_read_only_directories_are_one_line_exit_2(templates, tree):
    d = _copy(templates, "a", tree / "d")
    ro = tree / "ro"
    ro.mkdir()
    _read_only(d)
    _read_only(ro)
    try:
        before = snapshot(tree)
        line = assert_refused(run_cko_unprivileged("fabricate", d), EXIT_INVALID, "cannot write")
        assert str(d) in line
        line = assert_refused(run_cko_unprivileged("design", templates[1]["a"], "--out", ro), EXIT_INVALID,
                              f"{ro}: cannot write")
        assert_refused(run_cko_unprivileged("design", templates[1]["a"], "--out", ro / "new"), EXIT_INVALID,
                       f"{ro / 'new'}: cannot write")
        assert_unchanged(before, tree)
    finally:
        for x in (d, ro):
            os.chmod(x, 0o755)


# ---------------------------------------------------------------------- hypothesis: design.json mutations
def _paths(doc, prefix=()):
    """Every path (tuple of keys/indices) into ``doc``'s containers."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        out.append(prefix + (k,))
        out += _paths(v, prefix + (k,))
    return out


def _mutate(doc, path, op):
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    key = path[-1]
    old = parent[key]
    if op == "delete":
        del parent[key]
        return
    number = isinstance(old, (int, float)) and not isinstance(old, bool)
    parent[key] = {
        "null": None, "string": "x", "numeric string": str(old), "list": [old], "object": {"v": old}, "bool": True,
        "nan": math.nan, "inf": -math.inf, "huge": 1e300, "huge int": 10 ** 400,
        "negative": -old if number else -1, "zero": 0, "tiny": 1e-300,
        "nudged": old * (1 + 1e-7) if number else old, "truncated": int(old) if number else old,
        "fraction": 8.7,
    }[op]


OPS = ("delete", "null", "string", "numeric string", "list", "object", "bool", "nan", "inf", "huge", "huge int",
       "negative", "zero", "tiny", "nudged", "truncated", "fraction")


@pytest.fixture(scope="module")
def mutation_template(templates):
    doc = _read(templates[0] / "a" / "design.json")
    geometry = [p for p in _paths(doc) if p[0] in ("n", "layers", "rings")]
    others = [p for p in _paths(doc) if p[0] not in ("n", "layers", "rings")]
    return templates[0] / "a", doc, geometry, others


@pytest.mark.slow
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_design_json_fabricates_consistently_or_raises_a_cko_error(mutation_template, data):
    source, doc, geometry, others = mutation_template
    pool = data.draw(st.sampled_from(["geometry"] * 3 + ["others"]), label="where")
    path = data.draw(st.sampled_from(geometry if pool == "geometry" else others), label="path")
    op = data.draw(st.sampled_from(OPS), label="op")
    mutated = json.loads(json.dumps(doc))
    _mutate(mutated, path, op)
    root = tempfile.mkdtemp(prefix="cko-mutation-")
    try:
        d = os.path.join(root, "d")
        shutil.copytree(source, d)
        text = json.dumps(mutated, indent=1)
        with open(os.path.join(d, "design.json"), "w") as f:
            f.write(text)
        try:
            result = fabricate(d, solid="none")
        except CkoError as exc:
            message = str(exc)
            assert isinstance(exc, (FabricationError, VerificationError)), (type(exc), message)
            assert "\n" not in message and 0 < len(message) <= 1000, message
            with open(os.path.join(d, "design.json")) as f:
                assert f.read() == text                                     # nothing recorded
            assert _outputs(d) == []                                        # nothing moved into place
        else:
            assert result.passed
            assert sorted(os.path.basename(p) for p in result.files) == _outputs(d)
            assert_records_true(d)
        assert not [x for x in os.listdir(d) if TEMPORARY.search(x)]
        assert_no_partial(d)
    finally:
        shutil.rmtree(root, ignore_errors=True)
