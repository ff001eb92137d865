"""cko.pipeline.batch: each entry function writes its record and returns it; design problems become statuses."""

import json
import threading

import numpy as np
import pytest
from common import svg_texts, valley_barrier

import cko.design
from cko.errors import BusyError
from cko.files import directory_lock
from cko.pipeline.batch import STATUSES, analyze_entry, fabricate_entry, read_json, solve_entry

SURFACE = {"name": "vase", "kind": "surface", "n": 6, "layers": 2,
           "surface": {"radius": "2 + 0.5*sin(z)", "z": [0, 2]}}
PNG = b"\x89PNG\r\n\x1a\n"


def _on_disk(directory, name):
    return json.loads((directory / name).read_text())


def _as_json(record):
    """The record as it reads back from JSON (tuples become lists)."""
    return json.loads(json.dumps(record))


def test_statuses_in_summary_order():
    assert STATUSES == ("ok", "check failed", "infeasible", "invalid", "fabrication refused", "error", "skipped")


# -------------------------------------------------------------------------------------------------- solve
def test_a_solved_design_is_recorded_ok(tmp_path):
    record = solve_entry(SURFACE, tmp_path / "vase")                  # the directory is created
    assert record["status"] == "ok" and record["reason"] == ""
    assert _as_json(record) == _on_disk(tmp_path / "vase", "design.json")
    assert len(record["layers"]) == 2 and len(record["rings"]) == 3 and record["seconds"] >= 0
    assert all(c["passed"] for c in record["checks"])
    # the rings lie on the surface: the record's radii are R(z) at the recorded heights
    z = np.array([r["z"] for r in record["rings"]])
    np.testing.assert_allclose([r["radius"] for r in record["rings"]], 2 + 0.5 * np.sin(z), rtol=1e-12)


@pytest.mark.parametrize("spec, status, needle", [
    ({**SURFACE, "surface": {"radius": "1", "z": [0, 10]}}, "infeasible", "layer 1: h1^2 - h2^2 = 25 exceeds"),
    ({**SURFACE, "surface": {"radius": "__import__('os')", "z": [0, 1]}}, "invalid", "surface.radius"),
    ({**SURFACE, "layers": "two"}, "invalid", "field 'layers'"),
    ({**SURFACE, "surface": {**SURFACE["surface"], "tolerance": 1e-9}}, "check failed", "surface fit"),
])
def test_design_problems_become_statuses_with_the_reason(tmp_path, spec, status, needle):
    record = solve_entry(spec, tmp_path / "d")
    assert record["status"] == status and needle in record["reason"], record["reason"]
    on_disk = _on_disk(tmp_path / "d", "design.json")
    assert on_disk["status"] == status and on_disk["reason"] == record["reason"]
    assert on_disk["spec"]["name"] == "vase"


def test_an_unexpected_exception_is_an_error_record_and_the_traceback_goes_to_stderr(tmp_path, monkeypatch, capsys):
    def broken(spec):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(cko.design, "solve", broken)
    record = solve_entry(SURFACE, tmp_path / "d")
    assert record["status"] == "error"
    assert record["reason"].startswith("unexpected ZeroDivisionError: boom (a bug in cko")
    assert "Traceback" in capsys.readouterr().err
    assert _on_disk(tmp_path / "d", "design.json")["status"] == "error"


# ---------------------------------------------------------------------------------------------- fabricate
def test_fabricate_then_a_refused_request_removes_what_the_first_run_made(tmp_path):
    d = tmp_path / "vase"
    solve_entry(SURFACE, d)
    made = fabricate_entry(d, scale_mm=10.0, solid="none")
    assert made["status"] == "ok" and made["reason"] == ""
    assert _as_json(made) == _on_disk(d, "fabrication.json")
    assert "crease_pattern.dxf" in made["files"] and "pattern.svg" in made["files"]
    assert all((d / f).is_file() for f in made["files"])
    refused = fabricate_entry(d, scale_mm=1e5)                          # far too large for any sheet
    assert refused["status"] == "fabrication refused" and refused["files"] == []
    assert _as_json(refused) == _on_disk(d, "fabrication.json")
    assert not (d / "crease_pattern.dxf").exists() and not (d / "pattern.fold").exists()
    for picture in ("pattern.svg", "model.svg"):                         # placeholders saying why
        assert "is too large" in svg_texts(d / picture) and f"no {picture[:-4]} preview" in svg_texts(d / picture)


def test_outputs_not_asked_for_get_placeholders_saying_so(tmp_path):
    d = tmp_path / "vase"
    solve_entry(SURFACE, d)
    made = fabricate_entry(d, scale_mm=10.0, solid="none", outputs="dxf,fold")
    assert made["status"] == "ok" and made["files"] == ["crease_pattern.dxf", "pattern.fold", "vase.fold"]
    assert sorted(p.name for p in d.iterdir()) == ["crease_pattern.dxf", "design.json", "fabrication.json",
                                                   "model.svg", "pattern.fold", "pattern.svg", "vase.fold"]
    for picture in ("pattern.svg", "model.svg"):
        assert "not among the outputs asked for" in svg_texts(d / picture)


def test_a_design_not_made_is_skipped_with_placeholders(tmp_path):
    d = tmp_path / "tall"
    solve_entry({**SURFACE, "name": "tall", "surface": {"radius": "1", "z": [0, 10]}}, d)
    record = fabricate_entry(d)
    assert record["status"] == "skipped" and record["reason"].startswith("design infeasible: ")
    assert record["name"] == "tall" and record["files"] == []
    assert sorted(p.name for p in d.iterdir()) == ["design.json", "fabrication.json", "model.svg", "pattern.svg"]
    assert "design infeasible" in svg_texts(d / "model.svg")


def test_a_directory_without_a_design_is_a_refused_fabrication(tmp_path):
    record = fabricate_entry(tmp_path)
    assert record["status"] == "fabrication refused" and "design.json" in record["reason"]
    assert read_json(tmp_path / "fabrication.json")["status"] == "fabrication refused"


def test_a_busy_directory_is_not_a_record_but_an_error(tmp_path):
    # a second writer at once is refused, never recorded: the run that holds the lock owns the record
    held, release = threading.Event(), threading.Event()

    def hold():
        with directory_lock(tmp_path):
            held.set()
            release.wait(60)

    thread = threading.Thread(target=hold)
    thread.start()
    try:
        assert held.wait(60)
        with pytest.raises(BusyError):
            fabricate_entry(tmp_path)
    finally:
        release.set()
        thread.join()
    assert not (tmp_path / "fabrication.json").exists()


# ------------------------------------------------------------------------------------------------ analyze
def test_a_unit_is_analysed_with_its_landscape(tmp_path):
    spec = {"name": "fig5", "kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5}
    record = analyze_entry(spec, tmp_path / "u")
    assert record["status"] == "ok" and record["classification"] == "bistable: two zero-energy states"
    assert record["barrier"] == pytest.approx(valley_barrier(6, 1, 2, 5, 1.5)[0], rel=1e-9)   # brute force, (2.2)
    assert _as_json(record) == _on_disk(tmp_path / "u", "analysis.json")
    assert (tmp_path / "u" / "landscape.png").read_bytes()[:8] == PNG


def test_an_invalid_unit_is_recorded_invalid_with_a_placeholder(tmp_path):
    spec = {"name": "flat", "kind": "unit", "n": 6, "a": 1, "b": 2, "c": 0.1, "beta": 1.5}   # c < R - r: no cell
    record = analyze_entry(spec, tmp_path / "u")
    assert record["status"] == "invalid" and record["reason"]
    assert _on_disk(tmp_path / "u", "analysis.json")["status"] == "invalid"
    assert (tmp_path / "u" / "landscape.png").read_bytes()[:8] == PNG
