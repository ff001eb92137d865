"""One bad entry never stops a batch: every failure becomes that entry's status and reason.

Expressions that used to raise inside the solver (an integer literal of 401
digits: OverflowError; ``3+0+0...``: RecursionError) stopped the whole
Snakemake run ("Exiting because a job execution failed").  They are now
invalid specs; and an exception no stage raises on purpose (a bug) becomes
status ``error`` with the traceback in that entry's log.  The bug is injected
here with a ``sitecustomize`` module on ``PYTHONPATH`` that makes the solver
raise for one design name, in every process Snakemake starts.
"""

import csv
import json
import os
import subprocess
import textwrap

import pytest

import cko.model.analysis
import cko.pipeline.batch
import cko.design
from common import svg_texts
from test_workflow import copy_project

GOOD = {"kind": "energy", "n": 6, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1.0e-3}],
        "fabrication": {"solid": "none", "scale_mm": 40}}
HYPERBOLOID = {"kind": "surface", "n": 6, "layers": 2, "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]},
               "fabrication": {"solid": "none", "scale_mm": 10}}
CATALOG = {
    "designs": {
        "good": GOOD,
        "overflow": {**HYPERBOLOID, "surface": {"radius": "1" + "0" * 400 + " + z", "z": [0, 1]}},
        "recursion": {**HYPERBOLOID, "surface": {"radius": "3" + "+0" * 999, "z": [0, 1]}},
        "boom": HYPERBOLOID,
        "unit-good": {"kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5},
        "unit-boom": {"kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.25},
    }
}

INJECT = textwrap.dedent('''
    # Test fault injection: the solver raises for the entries named *boom, the unit analysis for beta = 1.25.
    import os
    if os.environ.get("CKO_TEST_FAULT") == "1":
        import cko.model.analysis
        import cko.design

        def _fault(real):
            def wrapped(spec, *args, **kw):
                if isinstance(spec, dict) and str(spec.get("name", "")).endswith("boom"):
                    raise RuntimeError("injected fault for " + spec["name"])
                return real(spec, *args, **kw)
            return wrapped

        cko.design.solve = _fault(cko.design.solve)
        _analyze = cko.model.analysis.analyze_unit

        def _analyze_fault(n, a, b, c, beta):
            if beta == 1.25:                                  # the unit named unit-boom
                raise RuntimeError("injected fault in the unit analysis")
            return _analyze(n, a, b, c, beta)
        cko.model.analysis.analyze_unit = _analyze_fault
''')


def _rows(path):
    return {r["design"]: r for r in csv.DictReader(open(path))}


@pytest.mark.slow
def test_a_catalog_with_failing_entries_runs_to_the_end(tmp_path):
    (tmp_path / "wf").mkdir()
    d = copy_project(tmp_path / "wf")
    (d / "catalog.yaml").write_text(json.dumps(CATALOG))         # JSON is YAML
    inject = tmp_path / "inject"
    inject.mkdir()
    (inject / "sitecustomize.py").write_text(INJECT)
    env = {**os.environ, "PYTHONPATH": f"{inject}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "CKO_TEST_FAULT": "1"}
    p = subprocess.run(["snakemake", "--cores", "2", "--config", "catalog=catalog.yaml", "figures=False"], cwd=d,
                       capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    rows = _rows(d / "outputs/summary.csv")
    status = {k: r["status"] for k, r in rows.items()}
    assert status == {"good": "ok", "overflow": "invalid", "recursion": "invalid", "boom": "error",
                      "unit-good": "ok", "unit-boom": "error"}, status
    assert "surface.radius" in rows["overflow"]["reason"] and "surface.radius" in rows["recursion"]["reason"]
    assert "RuntimeError" in rows["boom"]["reason"] and "injected fault for boom" in rows["boom"]["reason"]
    log = "\n".join(p.read_text() for p in sorted((d / "outputs/logs/batches").glob("*.log")))   # the batches' logs
    assert "Traceback" in log and "RuntimeError: injected fault for boom" in log
    assert "boom: error, built" in log and "good: ok, built" in log            # a line per entry
    boom = json.loads((d / "outputs/boom/design.json").read_text())
    assert boom["status"] == "error" and boom["spec"]["name"] == "boom"
    fab = json.loads((d / "outputs/boom/fabrication.json").read_text())
    assert fab["status"] == "skipped"                       # nothing to fabricate; the previews say why
    assert "RuntimeError" in svg_texts(d / "outputs/boom/pattern.svg")
    assert (d / "outputs/good/crease_pattern.dxf").is_file()
    unit = json.loads((d / "outputs/unit-boom/analysis.json").read_text())
    assert unit["status"] == "error" and "injected fault in the unit analysis" in unit["reason"]
    assert "injected fault in the unit analysis" in log


@pytest.mark.parametrize("stage", ["solve", "analyze"])
def test_an_unexpected_exception_becomes_the_entry_status(tmp_path, monkeypatch, capsys, stage):
    def fault(*args, **kw):
        raise ZeroDivisionError("a bug")

    if stage == "solve":
        monkeypatch.setattr(cko.design, "solve", fault)
        record = cko.pipeline.batch.solve_entry({"name": "x", **HYPERBOLOID}, tmp_path)
        on_disk = json.loads((tmp_path / "design.json").read_text())
    else:
        monkeypatch.setattr(cko.model.analysis, "analyze_unit", fault)
        record = cko.pipeline.batch.analyze_entry({"name": "u", **CATALOG["designs"]["unit-good"]}, tmp_path)
        on_disk = json.loads((tmp_path / "analysis.json").read_text())
        assert (tmp_path / "landscape.png").stat().st_size > 0      # a placeholder saying why
    assert record["status"] == on_disk["status"] == "error"
    assert "ZeroDivisionError" in record["reason"] and "a bug" in record["reason"]
    assert "Traceback" in capsys.readouterr().err
    assert "error" in cko.pipeline.batch.STATUSES
