"""`cko bench --quick`: it runs, writes a complete report, and its accuracy figures hold.

No timing is asserted (the machine is shared); the errors are.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cko.bench import SUITES



#: The README's command (section "Speed and accuracy"); run here with outputs/ moved to a temporary directory.
BENCH_QUICK = "cko bench --quick --out outputs/bench"


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench")
    out = root / "bench"
    p = subprocess.run(BENCH_QUICK.replace("outputs/", f"{root}/").split(), capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    with open(out / "bench.json") as f:
        doc = json.load(f)
    return out, doc, p


@pytest.mark.slow
def test_quick_bench_writes_report_and_records(quick):
    out, doc, p = quick
    assert "REPORT.md" in p.stdout and "cko bench:" in p.stderr             # progress on stderr
    assert BENCH_QUICK in (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert set(doc["suites"]) == set(SUITES)
    keys = {"section", "problem", "method", "sizes", "seconds", "runs", "error", "error_definition", "extra"}
    assert doc["records"] and all(keys <= set(r) for r in doc["records"])
    assert all(r["error_definition"] for r in doc["records"] if r["error"] is not None)
    assert {"cpu", "cores", "python", "libraries"} <= set(doc["machine"])
    report = (out / "REPORT.md").read_text()
    assert report.startswith("<!-- regenerate: cko bench --out bench/report -->")
    for s in doc["suites"].values():
        assert f"## {s['title']}" in report
        assert s["headlines"], s["title"]


@pytest.mark.slow
def test_every_plot_is_a_real_non_blank_png(quick):
    import matplotlib.image as mpimg

    out, doc, _ = quick
    report = (out / "REPORT.md").read_text()
    linked = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", report)
    listed = [f for s in doc["suites"].values() for f in s["figures"]]
    assert linked and set(linked) == set(listed)
    for name in linked:
        img = mpimg.imread(out / name)
        assert img.shape[0] > 200 and img.shape[1] > 300
        assert float(np.std(img[..., :3])) > 0.02, name                 # not a blank canvas


@pytest.mark.slow
def test_solvers_are_exact_where_the_baseline_is_approximate(quick):
    _, doc, _ = quick
    rs = [r for r in doc["records"] if r["section"] == "solvers"]
    ours = [r for r in rs if r["method"] == "auto" and r["error"] is not None]
    base = [r for r in rs if r["method"] == "baseline"]
    assert len(ours) >= 15
    # exact designs: the paper's equations re-evaluated hold to rounding
    assert max(r["error"] for r in ours) < 1e-12
    assert all(r["extra"]["status"] == "ok" for r in ours)
    # every problem compared with the baseline on the same sizes in the same run; the baseline either
    # answers (with an error no better than cko's) or is refused with the reason
    assert {r["problem"] for r in base} == {r["problem"] for r in ours}
    pairs = {(r["problem"], r["sizes"]["m"], r["sizes"]["n"]) for r in base}
    assert pairs <= {(r["problem"], r["sizes"]["m"], r["sizes"]["n"]) for r in ours}
    for r in base:
        assert r["error"] is not None or r["extra"]["reason"], r
    answered = [r for r in base if r["error"] is not None]
    assert len(answered) >= 2 and min(r["error"] for r in answered) > max(x["error"] for x in ours)


@pytest.mark.slow
def test_unit_closed_forms_beat_every_grid_on_error(quick):
    _, doc, _ = quick
    rs = [r for r in doc["records"] if r["section"] == "units"]
    for quantity in ("states", "barrier", "tension path"):
        ours = [r["error"] for r in rs if r["extra"]["quantity"] == quantity and r["method"].startswith("cko")]
        grid = [r["error"] for r in rs if r["extra"]["quantity"] == quantity and not r["method"].startswith("cko")
                and r["error"] is not None]
        assert ours and grid
        assert max(ours) < 1e-12 and min(grid) > 1e3 * max(ours), quantity


@pytest.mark.slow
def test_surface_meridian_error_falls_with_layers(quick):
    _, doc, _ = quick
    rs = [r for r in doc["records"] if r["section"] == "surfaces" and r["error"] is not None]
    by = {}
    for r in rs:
        by.setdefault(r["problem"], []).append((r["sizes"]["m"], r["error"]))
    for problem, pts in by.items():
        pts.sort()
        errs = [e for _, e in pts]
        if max(errs) > 1e-12:                       # the cone is exact at every m
            assert errs[-1] < 0.25 * errs[0], problem
        assert all(r["extra"]["ring_error"] < 1e-9 for r in rs if r["problem"] == problem and r["sizes"]["m"] > 2)


@pytest.mark.slow
def test_fabrication_records_verified_outputs(quick):
    _, doc, _ = quick
    rs = [r for r in doc["records"] if r["section"] == "fabrication"]
    steps = {r["method"] for r in rs}
    assert {"crease pattern", "DXF (line creases)", "DXF (perforated creases)", "SVG for cutters (line creases)",
            "PDF print-and-fold (A4, every sheet)", "FOLD",
            "total: default cko fabricate", "total: cko fabricate --outputs dxf --crease perforated"} <= steps
    assert any(s.startswith("solid") for s in steps)
    assert all(r["extra"]["workers"] >= 1 for r in rs)
    for r in rs:
        if "checks" in r["extra"]:
            assert r["extra"]["checks_passed"] == r["extra"]["checks"] > 0, r["method"]


@pytest.mark.slow
def test_simulation_records_agree_with_the_reduced_model(quick):
    _, doc, _ = quick
    rs = [r for r in doc["records"] if r["section"] == "simulate"]
    agreement = [r for r in rs if r["method"] == "rigid rings, K = 0"]
    assert agreement and all(r["error"] < 1e-8 and r["extra"]["max_path_deviation_reduced"] < 1e-9
                             for r in agreement)
    paths = [r for r in rs if r["method"].startswith("path")]
    assert {r["method"] for r in paths} == {"path, rigid rings", "path, free rings"}
    for r in paths:                                 # every point an equilibrium, the path complete
        assert r["error"] <= 1.000001e-8 and r["extra"]["stop"] == "all layers folded" and r["sizes"]["dof"] > 0


@pytest.mark.slow
def test_workflow_records_a_complete_batch_and_a_rerun_of_one_entry(quick):
    _, doc, _ = quick
    (r,) = [r for r in doc["records"] if r["section"] == "workflow"]
    x = r["extra"]
    assert x["entries"] == r["sizes"]["entries"] == sum(x["statuses"].values()) == 20
    assert "error" not in x["statuses"] and x["statuses"].get("ok", 0) >= 15       # a bug is never a status here
    assert x["rerun"]["rebuilt"] == [x["rerun"]["changed"]]                       # only what changed is rebuilt
    assert {"summarize", "build_batch_<k>"} <= set(x["rules"]) and x["jobs"] == sum(v["jobs"] for v in x["rules"].values())
    assert x["entries_per_s"] == pytest.approx(20 / r["seconds"], rel=1e-12) and x["max_rss_mb"] > 50
    assert {"solve + checks", "dxf", "preview", "crease pattern"} <= set(x["outputs"])


def test_unknown_suite_is_refused_with_exit_2(tmp_path):
    p = subprocess.run([sys.executable, "-m", "cko", "bench", "--quick", "--out", str(tmp_path / "b"),
                        "--suites", "solvers,nonsense"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "nonsense" in p.stderr and "Traceback" not in p.stderr
    assert not os.path.exists(tmp_path / "b" / "REPORT.md")
