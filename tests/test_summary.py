"""cko.pipeline.summary: rows, CSV and HTML of a small batch, read back with csv and html.parser."""

import csv
import json
from html.parser import HTMLParser

import pytest

from cko.pipeline.batch import analyze_entry, fabricate_entry, solve_entry
from cko.pipeline.summary import COLUMNS, summary_rows, write_summary_csv, write_summary_html

SURFACE = {"name": "vase", "kind": "surface", "n": 6, "layers": 2,
           "surface": {"radius": "2 + 0.5*sin(z)", "z": [0, 2]}}
NAMES = ["vase", "tall", "hostile", "fig5", "refused"]


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """One entry of each outcome: made and fabricated, infeasible, invalid, a unit, a refused fabrication."""
    root = tmp_path_factory.mktemp("batch")
    solve_entry(SURFACE, root / "vase")
    fabricate_entry(root / "vase", scale_mm=10.0, solid="none")
    solve_entry({**SURFACE, "name": "tall", "surface": {"radius": "1", "z": [0, 10]}}, root / "tall")
    fabricate_entry(root / "tall")
    solve_entry({**SURFACE, "name": "hostile", "surface": {"radius": "<b>__import__('os')</b>", "z": [0, 1]}},
                root / "hostile")
    fabricate_entry(root / "hostile")                                   # skipped: placeholders, as the workflow makes
    analyze_entry({"name": "fig5", "kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5}, root / "fig5")
    solve_entry({**SURFACE, "name": "refused"}, root / "refused")
    fabricate_entry(root / "refused", scale_mm=1e5)
    return root


def _json(root, name, file):
    return json.loads((root / name / file).read_text())


def test_rows_follow_the_records(batch):
    rows = summary_rows(batch, NAMES)
    assert [r["design"] for r in rows] == NAMES                         # the order asked for
    assert all(tuple(r) == COLUMNS for r in rows)
    by = {r["design"]: r for r in rows}
    assert {k: r["status"] for k, r in by.items()} == {
        "vase": "ok", "tall": "infeasible", "hostile": "invalid", "fig5": "ok", "refused": "fabrication refused"}
    design = _json(batch, "vase", "design.json")
    fab = _json(batch, "vase", "fabrication.json")
    vase = by["vase"]
    assert (vase["layers"], vase["cells_per_layer"], vase["cells"]) == (2, 6, 12)
    assert vase["barriers"] == ";".join(format(L["barrier"], ".4g") for L in design["layers"])
    assert vase["max_ring_error"] == format(design["fit"]["max_ring_error"], ".3g")
    assert vase["files"].split(";") == ["design.json"] + fab["files"]
    assert vase["fabricate_seconds"] == format(fab["seconds"], ".3f")
    # a design that was not made: its own status and reason, no layers
    assert by["tall"]["reason"] == _json(batch, "tall", "design.json")["reason"] and by["tall"]["layers"] == ""
    # made but not fabricated: the fabrication's status and reason win
    assert by["refused"]["reason"] == _json(batch, "refused", "fabrication.json")["reason"]
    assert by["refused"]["files"] == "design.json"
    # a unit: its classification, one layer of n cells, its barrier, the landscape as thumbnail
    unit = _json(batch, "fig5", "analysis.json")
    assert by["fig5"]["reason"] == unit["classification"] == "bistable: two zero-energy states"
    assert by["fig5"]["barriers"] == format(unit["barrier"], ".4g")
    assert (by["fig5"]["cells"], by["fig5"]["thumbnail"]) == (6, "landscape.png")


def test_csv_reads_back_as_the_rows(batch, tmp_path):
    rows = summary_rows(batch, NAMES)
    path = tmp_path / "summary.csv"
    write_summary_csv(rows, path)
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        back = list(reader)
    assert tuple(reader.fieldnames) == COLUMNS
    assert back == [{k: str(v) for k, v in r.items()} for r in rows]
    # a reason with commas, quotes and markup survives the round trip
    assert "," in back[2]["reason"] or "'" in back[2]["reason"]


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.rows, self.links, self.images, self.cells, self.text = [], [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "tr" and a.get("class", "").startswith("row-"):
            self.rows.append(a["class"])
        elif tag == "a":
            self.links.append(a["href"])
        elif tag == "img":
            self.images.append(a["src"])
        elif tag == "td":
            self.cells.append(a.get("class"))

    def handle_data(self, data):
        self.text.append(data)


def test_html_page_counts_links_and_escapes(batch, tmp_path):
    rows = summary_rows(batch, NAMES)
    page_path = batch / "summary.html"
    write_summary_html(rows, page_path, title="small <batch>", root=".")
    text = page_path.read_text()
    page = _Page()
    page.feed(text)
    assert page.rows == ["row-ok", "row-infeasible", "row-invalid", "row-ok", "row-fabrication-refused"]
    assert "2</b> ok, <b>1</b> infeasible, <b>1</b> invalid, <b>1</b> fabrication refused" in text
    assert "5 entries" in text and "<title>small &lt;batch&gt;</title>" in text
    # every link and thumbnail resolves to a file of the batch
    assert len(page.images) == 5
    for href in page.links + page.images:
        assert (batch / href).is_file(), href
    expected = {f"./{r['design']}/{f}" for r in rows for f in r["files"].split(";")}
    assert expected <= set(page.links)
    # the hostile reason is text, not markup
    assert "<b>__import__" not in text and any("<b>__import__" in t for t in page.text)


def test_an_empty_batch_has_a_header_and_an_empty_table(tmp_path):
    write_summary_csv([], tmp_path / "s.csv")
    assert (tmp_path / "s.csv").read_text().strip() == ",".join(COLUMNS)
    write_summary_html([], tmp_path / "s.html")
    page = _Page()
    page.feed((tmp_path / "s.html").read_text())
    assert page.rows == [] and "0 entries" in (tmp_path / "s.html").read_text()
