"""Batches of catalog entries and rebuilding only what changed (cko.pipeline.jobs), and the seeded catalog."""

import json

import pytest

import cko.design
import cko.pipeline.batch
from cko.bench.catalog import KIND_SHARES, mixed_catalog
from cko.pipeline.catalog import load_catalogs
from cko.pipeline.jobs import (BUILD_KEY_FILE, _note_progress, batches, build_batch, build_entry, entry_key,
                               progress_line, start_progress)

UNIT = {"name": "u", "kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5}
LAYER = {"name": "layer", "kind": "energy", "n": 6, "targets": [{"h1": 0.6, "h2": 0.2, "barrier": 1e-4}],
         "fabrication": {"scale_mm": 40, "solid": "none"}}


# ------------------------------------------------------------------------------------------------- batches
def test_batches_cover_every_name_once_in_catalog_order():
    names = [f"design-{i}" for i in range(137)]
    parts = batches(names, 25)
    assert len(parts) == 6 and all(parts)
    flat = [n for p in parts for n in p]
    assert sorted(flat) == sorted(names)
    for p in parts:                                            # catalog order within a batch
        assert p == sorted(p, key=names.index)


def test_changing_one_entry_changes_one_batch():
    names = [f"d{i}" for i in range(100)]
    before = batches(names, 25)
    after = batches([n for n in names if n != "d42"] + ["d100"], 25)     # one removed, one added: still 4 batches
    changed = [i for i, (a, b) in enumerate(zip(before, after)) if a != b]
    assert len(before) == len(after) == 4 and 1 <= len(changed) <= 2
    moved = {n for i in changed for n in set(before[i]) ^ set(after[i])}
    assert moved == {"d42", "d100"}


def test_small_catalogs_still_get_several_batches():
    assert len(batches(["a", "b", "c"], 50, min_batches=4)) <= 3
    assert sum(len(p) for p in batches(["a", "b", "c"], 50, min_batches=4)) == 3
    assert batches([], 50, min_batches=4) == []


def test_entry_key_depends_on_the_spec_not_on_key_order():
    a = {"name": "x", "kind": "energy", "n": 6, "targets": [{"h1": 0.6, "barrier": 1e-4}]}
    b = dict(reversed(list(a.items())))
    assert entry_key(a) == entry_key(b)
    assert entry_key(a) != entry_key({**a, "n": 8})
    assert len(entry_key(a)) == 64


# ------------------------------------------------------------------------------------------- rebuilding
def _refuse(*args, **kwargs):
    raise AssertionError("an entry whose key matches must not be built again")


def test_a_current_entry_is_kept_without_solving(tmp_path, monkeypatch):
    status, built = build_entry(LAYER, tmp_path)
    assert (status, built) == ("ok", True)
    d = tmp_path / "layer"
    assert (d / BUILD_KEY_FILE).read_text().strip() == entry_key(LAYER)
    first = {p.name: p.stat().st_mtime_ns for p in d.iterdir()}
    monkeypatch.setattr(cko.pipeline.batch, "solve_entry", _refuse)
    monkeypatch.setattr(cko.pipeline.batch, "fabricate_entry", _refuse)
    assert build_entry(LAYER, tmp_path) == ("ok", False)
    assert {p.name: p.stat().st_mtime_ns for p in d.iterdir()} == first    # nothing written


def test_a_changed_spec_a_missing_file_or_a_bad_key_rebuilds(tmp_path):
    build_entry(LAYER, tmp_path)
    d = tmp_path / "layer"
    changed = {**LAYER, "targets": [{"h1": 0.6, "h2": 0.2, "barrier": 2e-4}]}
    assert build_entry(changed, tmp_path) == ("ok", True)
    assert json.loads((d / "design.json").read_text())["spec"]["targets"][0]["barrier"] == 2e-4
    (d / "pattern.fold").unlink()                                  # a listed file gone: rebuilt
    assert build_entry(changed, tmp_path) == ("ok", True) and (d / "pattern.fold").is_file()
    (d / BUILD_KEY_FILE).write_text("not a key\n")
    assert build_entry(changed, tmp_path) == ("ok", True)
    assert build_entry(changed, tmp_path) == ("ok", False)
    assert build_entry(changed, tmp_path, rebuild=True) == ("ok", True)


def test_an_interrupted_build_leaves_no_key_and_is_built_again(tmp_path, monkeypatch):
    build_entry(LAYER, tmp_path)
    changed = {**LAYER, "n": 8}

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cko.pipeline.batch, "fabricate_entry", killed)
    with pytest.raises(KeyboardInterrupt):
        build_entry(changed, tmp_path)
    assert not (tmp_path / "layer" / BUILD_KEY_FILE).exists()     # the old key is gone with the old outputs' claim
    monkeypatch.undo()
    assert build_entry(changed, tmp_path) == ("ok", True)


def test_units_and_not_made_designs_are_kept_too(tmp_path, monkeypatch):
    far = {"name": "far", "kind": "energy", "n": 10, "targets": [{"h1": 0.8, "h2": 0, "barrier": 1e-5}]}
    assert build_entry(UNIT, tmp_path) == ("ok", True)
    assert build_entry(far, tmp_path) == ("infeasible", True)      # the design's status, not "skipped"
    monkeypatch.setattr(cko.pipeline.batch, "analyze_entry", _refuse)
    monkeypatch.setattr(cko.pipeline.batch, "solve_entry", _refuse)
    assert build_entry(UNIT, tmp_path) == ("ok", False)
    assert build_entry(far, tmp_path) == ("infeasible", False)


def test_build_batch_says_a_line_per_entry_with_the_runs_progress(tmp_path):
    progress = tmp_path / "progress.jsonl"
    start_progress(progress, 3)
    lines = []
    done = build_batch([UNIT, LAYER], tmp_path / "out", progress=progress, say=lines.append)
    assert list(done) == ["u", "layer"] and all(v["built"] for v in done.values())
    assert lines[0].startswith("u: ok, built in ") and "run: 1/3 entries" in lines[0]
    assert "run: 2/3 entries" in lines[1] and "s left" in lines[1]
    lines.clear()
    build_batch([LAYER], tmp_path / "out", progress=progress, say=lines.append)
    assert lines[0].startswith("layer: ok, kept (current) in ")
    assert "run: 3/3 entries, " in lines[0] and lines[0].endswith(", done")


def test_progress_line_skips_torn_lines_and_reports_a_missing_file(tmp_path):
    p = tmp_path / "progress.jsonl"
    assert progress_line(p) is None
    start_progress(p, 10)
    _note_progress(p, "a", "ok", True)
    with open(p, "a") as f:
        f.write('{"t": 1, "na\n')                               # a torn line of another job
    _note_progress(p, "b", "ok", False)
    line = progress_line(p)
    assert line.startswith("2/10 entries, ") and "entries/s" in line


# ------------------------------------------------------------------------------------------ the catalog
def test_the_seeded_catalog_is_reproducible_valid_and_mixed():
    cat = mixed_catalog(300, seed=3)
    assert cat == mixed_catalog(300, seed=3) and cat != mixed_catalog(300, seed=4)
    kinds = [("developable" if e.get("developable") else e["kind"]) for e in cat["designs"].values()]
    for kind, share in KIND_SHARES.items():                         # binomial, 300 draws: within 5 sigma
        sigma = (300 * share * (1 - share)) ** 0.5
        assert abs(kinds.count(kind) - 300 * share) < 5 * sigma, kind


def test_the_seeded_catalog_passes_the_catalog_schema(tmp_path):
    import yaml

    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(mixed_catalog(60, seed=0)))
    entries = load_catalogs([str(path)])
    assert len(entries) == 60
    assert all(e["fabrication"]["scale_mm"] in (5, 40) for e in entries.values() if e["kind"] != "unit")
    with pytest.raises(ValueError):
        mixed_catalog(0)


@pytest.mark.slow
def test_most_seeded_designs_are_made(tmp_path):
    """A realistic catalog: most entries solve; the rest are refused with a reason, none is a bug."""
    import yaml

    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(mixed_catalog(40, seed=0)))
    entries = load_catalogs([str(path)])
    statuses = {}
    for name, spec in entries.items():
        if spec["kind"] == "unit":
            continue
        try:
            cko.design.solve(spec)
            statuses[name] = "ok"
        except cko.errors.CkoError as exc:
            statuses[name] = type(exc).__name__
    assert sum(s == "ok" for s in statuses.values()) >= 0.75 * len(statuses), statuses
