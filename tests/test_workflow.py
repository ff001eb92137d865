"""The Snakefile parses and the main job runs (real Snakemake, temporary copy)."""

import json
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _copy_project(tmp_path):
    for name in ("Snakefile", "config", "workflow"):
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, tmp_path / name)
    return tmp_path


def test_snakefile_dry_run(tmp_path):
    d = _copy_project(tmp_path)
    p = subprocess.run(["snakemake", "--cores", "1", "--dry-run"], cwd=d, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr + p.stdout
    assert "analyze_unit" in p.stdout and "draw_figures" in p.stdout


def test_main_job_runs_end_to_end(tmp_path):
    d = _copy_project(tmp_path)
    p = subprocess.run(["snakemake", "--cores", "2"], cwd=d, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr + p.stdout
    fig5 = json.loads((d / "outputs/units/fig5.json").read_text())
    assert fig5["classification"] == "bistable: two zero-energy states"
    fig3b = json.loads((d / "outputs/units/fig3b.json").read_text())
    assert fig3b["case"] == "1" and fig3b["flags"]["flat_foldable"]
    assert len(list((d / "outputs/figures").glob("*.png"))) == 4
