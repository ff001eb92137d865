"""The README's examples run and print what it says."""

import re
import subprocess
from pathlib import Path

import pytest

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


@pytest.mark.slow
def test_python_example_runs():
    (block,) = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    scope = {}
    exec(compile(block, "README.md", "exec"), scope)          # the project's own text, not user input
    assert scope["r"].classification == "bistable: two zero-energy states"
    assert scope["s"].h.shape[0] == 100_000


def test_cli_example_output_is_what_the_readme_shows():
    (block,) = re.findall(r"```text\n\$ (cko analyze[^\n]*)\n(.*?)```", README, flags=re.S)
    cmd, shown = block
    out = subprocess.run(cmd.split(), capture_output=True, text=True, timeout=120).stdout
    assert out == shown


def test_quick_start_commands_are_the_ci_commands():
    commands = re.findall(r"```bash\n(.*?)\n```", README, flags=re.S)
    assert commands[:2] == ['pip install -c constraints.txt -e . && snakemake --cores 2',
                            'pip install -c constraints.txt -e ".[test]" && pytest']
    ci = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
    assert commands[1] in ci


@pytest.mark.slow
def test_fabrication_example_runs(tmp_path):
    commands = re.findall(r"```bash\n(.*?)\n```", README, flags=re.S)
    (fab,) = [c for c in commands if "cko fabricate" in c]
    root = Path(__file__).resolve().parents[1]
    cmd = fab.replace("outputs/", f"{tmp_path}/")
    r = subprocess.run(cmd, shell=True, cwd=root, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    files = sorted(p.name for p in (tmp_path / "fig8a").iterdir())
    assert files == ["crease_pattern.dxf", "crease_pattern.svg", "design.json", "fabrication.json",
                     "fig8a-hyperboloid.fold", "model.3mf", "model.stl", "model.svg", "pattern.fold", "pattern.svg"]


def test_every_readme_command_is_run_by_a_test_or_ci():
    from test_bench import BENCH_QUICK
    from test_workflow import EXAMPLE_RUN, MAIN_JOB, REPORT, SLURM_DRY_RUN

    commands = re.findall(r"```bash\n(.*?)\n```", README, flags=re.S)
    ci = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
    fabricate = [c for c in commands if "cko fabricate" in c]          # test_fabrication_example_runs
    install_main = f"pip install -c constraints.txt -e . && {MAIN_JOB}"                   # test_main_job_runs_the_paper_catalog
    known = {install_main, EXAMPLE_RUN, REPORT, SLURM_DRY_RUN, BENCH_QUICK, *fabricate}
    for c in commands:
        assert c in known or c in ci, c


def test_the_layout_section_names_every_module_and_folder():
    root = Path(__file__).resolve().parents[1]
    layout = README.split("## Layout", 1)[1]
    missing = []
    for path in sorted((root / "cko").rglob("*.py")):
        if f"`{path.name}`" not in layout:
            missing.append(str(path.relative_to(root)))
    for folder in sorted(p for p in (root / "cko").iterdir() if (p / "__init__.py").exists()):
        if f"`{folder.name}/`" not in layout:
            missing.append(str(folder.relative_to(root)) + "/")
    for path in sorted((root / "docs").glob("*.md")):
        if f"`{path.name}`" not in layout:
            missing.append(str(path.relative_to(root)))
    assert missing == []


def test_the_derivations_cited_in_the_code_are_in_the_repository():
    root = Path(__file__).resolve().parents[1]
    model = (root / "docs" / "model.md").read_text()
    for path in sorted((root / "cko").rglob("*.py")):
        text = path.read_text()
        assert "shared/" not in text and "math notes" not in text.lower(), path
        for reduction in re.findall(r"Reduction (\d)", text):
            assert f"## Reduction {reduction}" in model, (path, reduction)
