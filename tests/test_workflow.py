"""The Snakemake workflow: real runs in a temporary copy of the project.

The small catalog ``config/catalogs/example.yaml`` has one entry of each kind
(a unit, a non-developable and a developable surface, an energy design with a
truss solid, and an infeasible target); its outputs are checked for validity,
not just existence.
"""

import csv
import json
import re
import shutil
import signal
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import ezdxf
import numpy as np
import pytest
import trimesh
import yaml
from common import valley_barrier

from cko.fabrication.exchange.previews import read_svg
from cko.pipeline.jobs import BUILD_KEY_FILE

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = "config/catalogs/example.yaml"
#: The README's workflow commands, run here exactly as written there (tests/test_readme.py checks).
EXAMPLE_RUN = f"snakemake --cores 2 --config catalog={EXAMPLE}"
REPORT = "snakemake --report outputs/report.html"
SLURM_DRY_RUN = "snakemake --workflow-profile workflow/profiles/slurm --dry-run"
MAIN_JOB = "snakemake --cores 2"


def copy_project(tmp_path):
    for name in ("config", "workflow"):
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, tmp_path / name)
    return tmp_path


def visible(directory):
    """The names in ``directory``, hidden ones (the build key) left out, sorted."""
    return sorted(p.name for p in directory.iterdir() if not p.name.startswith("."))


def snakemake(d, *args, timeout=600):
    return subprocess.run(["snakemake", *args], cwd=d, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def example_run(tmp_path_factory):
    d = copy_project(tmp_path_factory.mktemp("wf"))
    p = snakemake(d, *EXAMPLE_RUN.split()[1:])
    assert p.returncode == 0, p.stderr[-3000:]
    return d


@pytest.mark.slow
def test_example_catalog_summary(example_run):
    d = example_run
    rows = {r["design"]: r for r in csv.DictReader(open(d / "outputs/summary.csv"))}
    assert set(rows) == {"unit-fig5", "vase", "cone-sheet", "bistable-layer", "unreachable"}
    assert {k: r["status"] for k, r in rows.items()} == {
        "unit-fig5": "ok", "vase": "ok", "cone-sheet": "ok", "bistable-layer": "ok", "unreachable": "infeasible"}
    assert "barrier 1e-05 is not reachable" in rows["unreachable"]["reason"]
    assert rows["vase"]["layers"] == "3" and rows["vase"]["cells"] == "24"
    assert float(rows["cone-sheet"]["max_ring_error"]) < 1e-12
    assert rows["unit-fig5"]["reason"] == "bistable: two zero-energy states"
    for r in rows.values():                                  # every listed file exists
        for f in r["files"].split(";"):
            assert (d / "outputs" / r["design"] / f).is_file(), (r["design"], f)


@pytest.mark.slow
def test_example_catalog_files_are_valid(example_run):
    out = example_run / "outputs"
    # design.json: the solved geometry with its checks
    vase = json.loads((out / "vase/design.json").read_text())
    assert vase["status"] == "ok" and all(c["passed"] for c in vase["checks"])
    assert any(c.get("stage") == "fabrication" for c in vase["checks"])
    # DXF: mm, perforated creases (the catalog default), outlines closed
    doc = ezdxf.readfile(out / "vase/crease_pattern.dxf")
    assert doc.header["$INSUNITS"] == 4
    assert len(doc.modelspace().query('LINE[layer=="MOUNTAIN"]')) > 3 * 8 * 3
    assert all(e.closed for e in doc.modelspace().query("LWPOLYLINE"))
    # solids: the non-developable design gets a shell, the energy design asked for a truss
    shell = trimesh.load(out / "vase/model.stl")
    assert shell.is_volume and shell.euler_number == 0
    truss = trimesh.load(out / "bistable-layer/model.stl")
    assert truss.is_volume and 1 - truss.euler_number // 2 == 4 * 8 - 2 * 8 + 1     # genus E - V + 1: 32 bars, 16 joints
    assert not (out / "cone-sheet/model.stl").exists()      # developable: no solid unless asked
    # FOLD: isometric frames, each pattern edge mapped to its edge of the folded tube
    fold = json.loads((out / "cone-sheet/pattern.fold").read_text())
    e = np.array(fold["edges_vertices"])
    ids = np.array(fold["vertices_cko:tessellationVertex"])
    flat, solid = np.array(fold["vertices_coords"]), np.array(fold["file_frames"][0]["vertices_coords"])
    assert np.allclose(np.linalg.norm(flat[e[:, 0]] - flat[e[:, 1]], axis=1),
                       np.linalg.norm(solid[ids[e[:, 0]]] - solid[ids[e[:, 1]]], axis=1), rtol=1e-9)
    # units: analysis only, no fabrication files
    unit = json.loads((out / "unit-fig5/analysis.json").read_text())
    assert unit["barrier"] == pytest.approx(valley_barrier(6, 1, 2, 5, 1.5)[0], rel=1e-9)   # brute force, (2.2)
    assert visible(out / "unit-fig5") == ["analysis.json", "landscape.png"]
    # the infeasible design: a record and placeholders, nothing else
    assert visible(out / "unreachable") == ["design.json", "fabrication.json", "model.svg", "pattern.svg"]
    # a log for every batch job, a line per entry; every entry's build key beside its files
    logs = "".join(p.read_text() for p in (out / "logs/batches").glob("*.log"))
    assert sorted(line.split(":")[0] for line in logs.splitlines() if ": " in line and " in " in line) == \
        sorted(["unit-fig5", "vase", "cone-sheet", "bistable-layer", "unreachable"])
    assert "vase: ok, built in" in logs and "unreachable: infeasible, built in" in logs
    assert all((out / name / BUILD_KEY_FILE).is_file() for name in ("vase", "unit-fig5", "unreachable"))


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.images, self.rows = [], [], 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "a":
            self.links.append(a["href"])
        elif tag == "img":
            self.images.append(a["src"])
        elif tag == "tr":
            self.rows += 1


@pytest.mark.slow
def test_summary_page_links_and_thumbnails_resolve(example_run):
    out = example_run / "outputs"
    page = (out / "summary.html").read_text()
    p = _Links()
    p.feed(page)
    assert p.rows == 1 + 5
    assert len(p.images) == 5 and p.links
    for href in p.links + p.images:
        assert (out / href).is_file(), href
    for src in p.images:                                       # real pictures, not empty files
        if src.endswith(".svg"):
            assert read_svg(out / src) is not None and (out / src).stat().st_size > 900, src
        else:
            assert (out / src).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / src).stat().st_size > 2000
    assert "1</b> infeasible" in page and "4</b> ok" in page


@pytest.mark.slow
def test_report(example_run):
    p = snakemake(example_run, *REPORT.split()[1:], "--config", f"catalog={EXAMPLE}")
    assert p.returncode == 0, p.stderr[-3000:]
    html = (example_run / "outputs/report.html").read_text(errors="replace")
    assert len(html) > 100_000 and "Crease patterns" in html


@pytest.mark.slow
def test_rerun_has_nothing_to_do(example_run):
    p = snakemake(example_run, *EXAMPLE_RUN.split()[1:], "--dry-run")
    assert p.returncode == 0 and "Nothing to be done" in p.stdout + p.stderr


@pytest.mark.slow
def test_lint_reports_nothing():
    p = snakemake(ROOT, "--lint")
    assert p.returncode == 0 and "Congratulations, your workflow is in a good condition!" in p.stdout + p.stderr


@pytest.mark.slow
def test_main_job_runs_the_paper_catalog(tmp_path):
    d = copy_project(tmp_path)
    p = snakemake(d, *MAIN_JOB.split()[1:])
    assert p.returncode == 0, p.stderr[-3000:]
    paper = yaml.safe_load((ROOT / "config/catalogs/paper.yaml").read_text())["designs"]
    rows = {r["design"]: r for r in csv.DictReader(open(d / "outputs/summary.csv"))}
    assert list(rows) == list(paper)                                   # catalog order
    assert {k for k, r in rows.items() if r["status"] != "ok"} == {"fig12b-trilayer-n10"}
    assert rows["fig12b-trilayer-n10"]["status"] == "infeasible"
    for name, entry in paper.items():
        assert (d / "outputs" / name / ("analysis.json" if entry["kind"] == "unit" else "fabrication.json")).exists()
    fig5 = json.loads((d / "outputs/fig5-unit/analysis.json").read_text())
    assert fig5["classification"] == "bistable: two zero-energy states"
    fig3b = json.loads((d / "outputs/fig3b-flat-foldable/analysis.json").read_text())
    assert fig3b["case"] == "1" and fig3b["flags"]["flat_foldable"]
    assert len(list((d / "outputs/figures").glob("*.png"))) == 4


@pytest.mark.slow
def test_slurm_profile_dry_run(tmp_path):
    d = copy_project(tmp_path)
    p = snakemake(d, *SLURM_DRY_RUN.split()[1:])
    assert p.returncode == 0, p.stderr[-3000:]
    assert "build_batch_0" in p.stdout


@pytest.mark.slow
@pytest.mark.parametrize("entry, needle", [
    ({"kind": "surface", "n": 8, "layers": "six", "surface": {"radius": "2", "z": [0, 1]}},
     r"design 'bad': field 'layers': 'six' is not of type 'integer'"),
    ({"kind": "surface", "n": 8, "layers": 2, "surface": {"radius": "2", "z": [0, 1]}, "colour": "red"},
     r"design 'bad': field 'colour': unknown key"),
    ({"kind": "energy", "n": 8}, r"design 'bad': field 'targets': missing"),
    ({"kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5}, r"design 'bad': field 'beta': missing"),
])
def test_invalid_entries_are_refused_before_any_job_runs(tmp_path, entry, needle):
    d = copy_project(tmp_path)
    catalog = {"designs": {"good": {"kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5}, "bad": entry}}
    (d / "c.yaml").write_text(yaml.safe_dump(catalog))
    p = snakemake(d, "--cores", "2", "--config", "catalog=c.yaml")
    assert p.returncode != 0
    assert re.search(needle, p.stderr + p.stdout), p.stderr[-2000:]
    assert not (d / "outputs").exists() or not any((d / "outputs").rglob("*.json"))


@pytest.mark.slow
def test_malformed_catalog_and_config_are_refused(tmp_path):
    d = copy_project(tmp_path)
    (d / "c.yaml").write_text("designs: [1, 2]\n")
    p = snakemake(d, "--cores", "1", "--config", "catalog=c.yaml")
    assert p.returncode != 0 and "catalog 'c.yaml' is malformed" in p.stderr + p.stdout
    p = snakemake(d, "--cores", "1", "--config", "catalog=missing.yaml")
    assert p.returncode != 0 and "catalog 'missing.yaml' cannot be read" in p.stderr + p.stdout
    p = snakemake(d, "--cores", "1", "--config", "figures=maybe")
    assert p.returncode != 0 and "figures" in p.stderr + p.stdout


@pytest.mark.slow
def test_an_interrupted_run_leaves_no_complete_looking_file(tmp_path):
    """Kill the whole run (snakemake and its job) in the middle of a fabrication job, then rerun."""
    import os

    d = copy_project(tmp_path)
    big = {"designs": {"big": {"kind": "surface", "n": 40, "layers": 20,
                               "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]},
                               "fabrication": {"scale_mm": 40, "sheet": [4000, 3000], "solid": "truss"}}}}
    (d / "c.yaml").write_text(yaml.safe_dump(big))
    args = ["snakemake", "--cores", "1", "--config", "catalog=c.yaml", "figures=False"]
    proc = subprocess.Popen(args, cwd=d, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    out = d / "outputs/big"
    # inside the job: its work directory holds a first output, not yet moved into place (the other formats
    # and a truss of 800 cells are still to come: the job is far from done)
    written = lambda: list(out.glob(".cko-tmp.*.fabricate/*"))  # noqa: E731
    deadline = time.monotonic() + 300                 # a bound on a hung run, not a timing assumption
    while not written() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert written(), "the fabrication job never wrote into its work directory"
    os.killpg(proc.pid, signal.SIGKILL)               # like a power cut: nobody cleans up
    proc.wait(timeout=30)
    assert written()                                  # killed inside the job: its work directory is left over
    json.loads((out / "design.json").read_text())     # the finished job's output is complete
    finals = ("fabrication.json", "pattern.svg", "model.svg", "model.stl", "crease_pattern.dxf", "crease_pattern.svg",
              "pattern.fold")
    assert not [f for f in finals if (out / f).exists()]          # nothing of the killed job under a final name
    # Snakemake's own handling: unlock, rerun; the killed job runs again and its debris is cleared
    assert snakemake(d, "--unlock", "--config", "catalog=c.yaml", "figures=False").returncode == 0
    p = snakemake(d, *args[1:])
    assert p.returncode == 0, p.stderr[-2000:]
    assert all((out / f).exists() for f in finals)
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == [BUILD_KEY_FILE]     # no debris
    assert json.loads((out / "fabrication.json").read_text())["status"] == "ok"


@pytest.mark.slow
def test_simulation_is_an_opt_in_rule_that_never_stops_the_batch(tmp_path):
    """config simulate: true adds simulation.json to every design and three summary columns."""
    d = copy_project(tmp_path)
    catalog = {"designs": {
        "bilayer": {"kind": "energy", "n": 6, "targets": [{"h1": 0.6, "h2": 0, "barrier": 1e-4},
                                                           {"h1": 0.4, "h2": 0, "barrier": 5e-4}],
                    "fabrication": {"scale_mm": 40, "solid": "none"}},
        "unreachable": {"kind": "energy", "n": 10, "targets": [{"h1": 0.8, "h2": 0, "barrier": 1e-5}]}}}
    (d / "c.yaml").write_text(yaml.safe_dump(catalog))
    p = snakemake(d, "--cores", "2", "--config", "catalog=c.yaml", "figures=False", "simulate=True")
    assert p.returncode == 0, p.stderr[-3000:]
    sim = json.loads((d / "outputs/bilayer/simulation.json").read_text())
    assert sim["status"] == "ok" and sim["collapse_order"] == sim["designed_order"] == [0, 1]
    assert (d / "outputs/bilayer/compression.png").read_bytes()[:4] == b"\x89PNG"
    skipped = json.loads((d / "outputs/unreachable/simulation.json").read_text())
    assert skipped["status"] == "skipped" and "infeasible" in skipped["reason"]
    assert (d / "outputs/unreachable/compression.png").exists()            # the placeholder the report shows
    rows = {r["design"]: r for r in csv.DictReader(open(d / "outputs/summary.csv"))}
    assert rows["bilayer"]["stable_full_model"] == "yes" and rows["bilayer"]["collapse_as_designed"] == "yes"
    assert float(rows["bilayer"]["robust_up_to_k"]) > 0
    assert rows["unreachable"]["stable_full_model"] == ""
    assert "simulation.json;compression.png;compression.gif" in rows["bilayer"]["files"]
    page = (d / "outputs/summary.html").read_text()
    assert "<th>stable in the full model</th>" in page and "<th>bistable up to K</th>" in page
    # the report shows both pictures of every design: the plot and the animation (a placeholder frame
    # for the design that was not made)
    p = snakemake(d, *REPORT.split()[1:], "--config", "catalog=c.yaml", "figures=False", "simulate=True")
    assert p.returncode == 0, p.stderr[-3000:]
    html = (d / "outputs/report.html").read_text(errors="replace")
    assert "Simulations" in html and html.count("compression.gif") >= 2 and "image/gif" in html
    # without the option no simulation runs
    (tmp_path / "off").mkdir()
    d2 = copy_project(tmp_path / "off")
    (d2 / "c.yaml").write_text(yaml.safe_dump(catalog))
    p = snakemake(d2, "--cores", "2", "--config", "catalog=c.yaml", "figures=False", "--dry-run")
    assert p.returncode == 0 and "simulate_design" not in p.stdout
