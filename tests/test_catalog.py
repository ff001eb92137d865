"""Catalogs, batch entries and the summary, through the Python API (the workflow calls these)."""

import csv
import json

import numpy as np
import pytest
import yaml
from common import svg_texts, valley_barrier

from cko import FabricationError, SpecError, solve
from cko.pipeline.batch import analyze_entry, fabricate_entry, solve_entry
from cko.pipeline.catalog import catalog_specs, load_catalogs, merge_defaults
from cko.fabrication.fabricate import fabricate
from cko.pipeline.summary import COLUMNS, summary_rows, write_summary_csv, write_summary_html

SURFACE = {"kind": "surface", "n": 6, "layers": 2, "surface": {"radius": "2 + 0.2*z", "z": [0, 2]}}


def test_defaults_merge_key_by_key_and_the_entry_wins():
    d = {"n": 8, "fabrication": {"scale_mm": 5, "crease": "line"}}
    assert merge_defaults(d, {"fabrication": {"crease": "perforated"}, "n": 10}) == {
        "n": 10, "fabrication": {"scale_mm": 5, "crease": "perforated"}}
    assert d == {"n": 8, "fabrication": {"scale_mm": 5, "crease": "line"}}          # not modified


@pytest.mark.parametrize("data, needle", [
    ({"designs": {}}, "non-empty 'designs:'"),
    ([1, 2], "non-empty 'designs:'"),
    ({"designs": {"a": SURFACE}, "extras": 1}, "unknown top-level key"),
    ({"designs": {"a": [1]}}, "design 'a': a spec must be a mapping"),
    ({"designs": {"a": {**SURFACE, "name": "b"}}}, "field 'name': 'b' differs from its key"),
    ({"designs": {"a": {**SURFACE, "layers": 0}}}, "design 'a': field 'layers'"),
    ({"designs": {"a b": SURFACE}}, "design 'a b': field 'name'"),
])
def test_bad_catalogs_are_refused_naming_catalog_design_and_field(data, needle):
    with pytest.raises(SpecError, match=needle):
        catalog_specs(data, source="catalog 'x.yaml'")


def test_names_are_unique_across_catalogs(tmp_path):
    for f in ("a.yaml", "b.yaml"):
        (tmp_path / f).write_text(yaml.safe_dump({"designs": {"same": SURFACE}}))
    with pytest.raises(SpecError, match="design 'same' is also in an earlier catalog"):
        load_catalogs([tmp_path / "a.yaml", tmp_path / "b.yaml"])
    (tmp_path / "c.yaml").write_text("designs: {a: [\n")
    with pytest.raises(SpecError, match="not valid YAML at line"):
        load_catalogs(tmp_path / "c.yaml")


def test_a_unit_is_analysed_not_designed():
    spec = {"name": "u", "kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5}
    with pytest.raises(SpecError, match="field 'kind': a unit is analysed, not designed"):
        solve(spec)


def test_batch_entries_record_every_outcome_without_raising(tmp_path):
    ok = solve_entry({"name": "ok", **SURFACE, "fabrication": {"scale_mm": 10}}, tmp_path / "ok")
    assert ok["status"] == "ok" and ok["layers"]
    far = solve_entry({"name": "far", "kind": "energy", "n": 10, "targets": [{"h1": 0.8, "barrier": 1e-5}]},
                      tmp_path / "far")
    assert far["status"] == "infeasible" and "not reachable" in far["reason"]
    hostile = solve_entry({"name": "hostile", **SURFACE, "surface": {"radius": "__import__('os')", "z": [0, 1]}},
                          tmp_path / "hostile")
    assert hostile["status"] == "invalid" and "surface.radius" in hostile["reason"]
    for name in ("ok", "far", "hostile"):                          # a record each, complete JSON
        assert json.loads((tmp_path / name / "design.json").read_text())["status"] == locals()[name]["status"]
    # fabrication: the made design is fabricated, the others are skipped with the reason
    assert fabricate_entry(tmp_path / "ok")["status"] == "ok"
    skipped = fabricate_entry(tmp_path / "far")
    assert skipped["status"] == "skipped" and "design infeasible" in skipped["reason"]
    assert "design infeasible" in svg_texts(tmp_path / "far" / "pattern.svg")           # a placeholder
    with pytest.raises(FabricationError, match="was not made .infeasible"):
        fabricate(tmp_path / "far")
    # a request that cannot be met is recorded, not raised
    refused = fabricate_entry(tmp_path / "ok", scale_mm=500.0)
    assert refused["status"] == "fabrication refused" and "does not fit" in refused["reason"]
    # a unit
    unit = analyze_entry({"name": "u", "kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5}, tmp_path / "u")
    barrier, phi = valley_barrier(6, 1, 2, 5, 1.5)          # brute force on the paper's energy (2.2)-(2.5)
    assert phi == pytest.approx(np.pi / 2 - np.pi / 6, abs=1e-6)          # at the paper's saddle twist phi0
    assert unit["status"] == "ok" and unit["barrier"] == pytest.approx(barrier, rel=1e-9)
    # the summary of all four
    rows = summary_rows(tmp_path, ["ok", "far", "hostile", "u"])
    assert [r["status"] for r in rows] == ["fabrication refused", "infeasible", "invalid", "ok"]
    write_summary_csv(rows, tmp_path / "summary.csv")
    write_summary_html(rows, tmp_path / "summary.html")
    back = list(csv.DictReader(open(tmp_path / "summary.csv")))
    assert list(back[0]) == list(COLUMNS) and [r["design"] for r in back] == ["ok", "far", "hostile", "u"]
    page = (tmp_path / "summary.html").read_text()
    assert "call of &#x27;__import__&#x27; is not allowed" in page                        # reasons escaped
