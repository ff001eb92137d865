"""``cko fabricate``: files, checks in design.json, exit codes, no half-written output."""

import json
import subprocess
import sys

import ezdxf
import pytest
import trimesh
import yaml
from common import PAPER_DESIGNS

from cko import FabricationError
from cko.pipeline.cli import main
from cko.fabrication.fabricate import FabricationOptions, fabricate, parse_sheet


def run(*args):
    return subprocess.run([sys.executable, "-m", "cko", *map(str, args)], capture_output=True, text=True)


def designed(tmp_path, name, **fab):
    spec = json.loads(json.dumps(PAPER_DESIGNS[name]))
    spec["fabrication"].update(fab)
    (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(spec))
    out = tmp_path / name
    assert main(["design", str(tmp_path / f"{name}.yaml"), "--out", str(out)], out=open("/dev/null", "w")) == 0
    return out


def listing(d):
    return sorted(p.name for p in d.iterdir())


@pytest.mark.slow
def test_developable_design_gets_pattern_files_and_no_solid(tmp_path):
    d = designed(tmp_path, "fig10a")
    r = run("fabricate", d)
    assert r.returncode == 0, r.stderr
    assert listing(d) == ["crease_pattern.dxf", "crease_pattern.svg", "design.json", "fabrication.json",
                          "fig10a.fold", "model.svg", "pattern.fold", "pattern.svg"]    # fabrication.json: the record
    assert "fabrication checks passed (scale 5 mm per unit)" in r.stdout
    assert "cko fabricate: DXF" in r.stderr                         # progress on stderr
    design = json.loads((d / "design.json").read_text())
    fab = [c for c in design["checks"] if c.get("stage") == "fabrication"]
    assert fab and all(c["passed"] for c in fab)
    assert any("FOLD frames isometric" in c["name"] for c in fab)
    assert design["fabrication"]["files"] == ["crease_pattern.dxf", "crease_pattern.svg", "pattern.fold", "fig10a.fold",
                                             "pattern.svg", "model.svg"]
    assert (d / "fig10a.fold").read_bytes() == (d / "pattern.fold").read_bytes()     # Origami Simulator's name
    assert json.loads((d / "fabrication.json").read_text())["files"] == design["fabrication"]["files"]
    assert design["fabrication"]["options"]["solid"] == "none"
    # a second run replaces, not duplicates, the fabrication checks
    assert run("fabricate", d).returncode == 0
    again = json.loads((d / "design.json").read_text())
    assert len(again["checks"]) == len(design["checks"])
    assert ezdxf.readfile(d / "crease_pattern.dxf").header["$INSUNITS"] == 4


@pytest.mark.slow
def test_non_developable_design_gets_a_solid_by_default(tmp_path):
    d = designed(tmp_path, "fig12a")
    r = run("fabricate", d)
    assert r.returncode == 0, r.stderr
    assert "model.stl" in listing(d)
    mesh = trimesh.load(d / "model.stl")
    assert mesh.is_volume and mesh.euler_number == 0                # a closed tube: genus 1
    design = json.loads((d / "design.json").read_text())
    assert design["fabrication"]["options"]["solid"] == "shell"
    assert "model.stl" in design["fabrication"]["files"]


@pytest.mark.slow
def test_options_from_the_spec_and_the_command_line(tmp_path):
    d = designed(tmp_path, "fig12a", crease="perforated", solid="none")
    assert run("fabricate", d).returncode == 0
    design = json.loads((d / "design.json").read_text())
    assert design["fabrication"]["options"]["crease"] == "perforated"
    assert "model.stl" not in listing(d)
    assert run("fabricate", d, "--crease", "line", "--scale-mm", 30, "--colours", "red-cut").returncode == 0
    opts = json.loads((d / "design.json").read_text())["fabrication"]["options"]
    assert opts["crease"] == "line" and opts["scale_mm"] == 30 and opts["colours"] == "red-cut"
    doc = ezdxf.readfile(d / "crease_pattern.dxf")
    assert {e.dxf.color for e in doc.modelspace().query('*[layer=="CUT"]')} == {1}


@pytest.mark.slow
def test_several_sheets_then_one_removes_the_stale_files(tmp_path):
    d = designed(tmp_path, "fig8a", solid="none")
    r = run("fabricate", d, "--sheet", "220x160")
    assert r.returncode == 0, r.stderr
    sheets = [f for f in listing(d) if f.startswith("crease_pattern_")]
    assert len(sheets) >= 2 and "crease_pattern.dxf" not in listing(d)
    assert run("fabricate", d, "--sheet", "A3").returncode == 0
    assert [f for f in listing(d) if f.startswith("crease_pattern")] == ["crease_pattern.dxf", "crease_pattern.svg"]


@pytest.mark.slow
@pytest.mark.parametrize("args, needle", [
    (["--scale-mm", "40"], "piece 'sheet' is .* does not fit a 420 x 297 mm sheet"),
    (["--sheet", "big"], "sheet size must be WxH"),
    (["--sheet", "0x100"], "'sheet width' must be positive"),
    (["--scale-mm", "-2"], "'scale_mm' must be positive"),
    (["--kerf-mm", "-1"], "'kerf_mm' must be a non-negative"),
    (["--solid", "cube"], "invalid choice: 'cube'"),
    (["--colours", "neon"], "'colours' must be one of"),
    (["--outputs", "dxf,gcode"], "'outputs': 'gcode' is not an output \\(choose from dxf, svg, pdf"),
    (["--outputs", ","], "'outputs' is empty"),
    (["--outputs", "stl", "--solid", "none"], "'outputs' asks for stl but option 'solid' is 'none'"),
    (["--paper", "A5"], "'paper' must be one of A4, letter"),
])
def test_impossible_requests_exit_2_and_write_nothing(tmp_path, args, needle):
    import re

    d = designed(tmp_path, "fig10a")
    before = listing(d)
    design = (d / "design.json").read_text()
    r = run("fabricate", d, *args)
    assert r.returncode == 2
    assert re.search(needle, r.stderr), r.stderr
    assert "Traceback" not in r.stderr
    assert listing(d) == before and (d / "design.json").read_text() == design


@pytest.mark.slow
def test_outputs_choose_the_files_and_a_solid_needs_no_sheet(tmp_path):
    d = designed(tmp_path, "fig10a")
    r = run("fabricate", d, "--scale-mm", "40")                   # the pattern does not fit A3
    assert r.returncode == 2 and "does not fit a 420 x 297 mm sheet" in r.stderr
    r = run("fabricate", d, "--scale-mm", "40", "--outputs", "stl,3mf")
    assert r.returncode == 0, r.stderr
    assert listing(d) == ["design.json", "fabrication.json", "model.3mf", "model.stl"]
    record = json.loads((d / "fabrication.json").read_text())
    assert record["files"] == ["model.stl", "model.3mf"]
    assert record["options"]["outputs"] == ["stl", "3mf"] and record["options"]["solid"] == "shell"
    assert "crease pattern" not in record["seconds_by_output"]
    mesh = trimesh.load(d / "model.stl")
    assert mesh.is_volume and mesh.euler_number == 0
    design = json.loads((d / "design.json").read_text())
    names = [c["name"] for c in design["checks"] if c.get("stage") == "fabrication"]
    assert sum("closed volume" in n and "re-read" not in n for n in names) == 1     # the solid checked once
    assert any(n.startswith("STL re-read") for n in names) and any(n.startswith("3MF re-read") for n in names)
    # at a scale that fits, only the DXF: the solid of the earlier run is removed, nothing else written
    r = run("fabricate", d, "--outputs", "dxf")
    assert r.returncode == 0, r.stderr
    assert listing(d) == ["crease_pattern.dxf", "design.json", "fabrication.json"]


def test_outputs_option_parses_names_and_groups():
    from cko.fabrication.exchange.formats import FORMATS, default_outputs

    assert FabricationOptions().outputs is None
    assert FabricationOptions(outputs="STL, dxf").outputs == ("dxf", "stl")
    assert FabricationOptions(outputs=["default", "pdf"]).outputs == tuple(FORMATS)
    assert FabricationOptions(outputs="all").outputs == tuple(FORMATS)
    assert "pdf" not in default_outputs() and set(default_outputs()) == set(FORMATS) - {"pdf"}
    spec = {"fabrication": {"outputs": ["svg", "fold"], "paper": "letter"}}
    opts = FabricationOptions.from_spec(spec)
    assert opts.outputs == ("svg", "fold") and opts.paper == "letter"
    assert opts.flat()["outputs"] == ["svg", "fold"]
    for bad in (3, ["dxf", 4], "", "dxf,,gcode"):
        with pytest.raises(FabricationError, match="'outputs'"):
            FabricationOptions(outputs=bad)


@pytest.mark.slow
def test_missing_or_broken_design_json_exits_2(tmp_path):
    r = run("fabricate", tmp_path / "nowhere")
    assert r.returncode == 2 and "design.json not found: run `cko design SPEC" in r.stderr
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "design.json").write_text('{"name": "x"}')
    r = run("fabricate", tmp_path / "bad")
    assert r.returncode == 2 and "design.json: field 'n': missing" in r.stderr and "Traceback" not in r.stderr


def test_a_failed_verification_exits_3_and_moves_nothing_into_place(tmp_path, monkeypatch, capsys):
    import cko.fabrication.exchange.dxf
    from cko.check import Check

    d = designed(tmp_path, "fig10a")
    before = listing(d)
    real = cko.fabrication.exchange.dxf.verify_dxf
    monkeypatch.setattr(cko.fabrication.exchange.dxf, "verify_dxf", lambda *a, **k: real(*a, **k) + [Check("forced failure", False, 1, 0)])
    assert main(["fabricate", str(d)]) == 3
    assert "verification failed" in capsys.readouterr().err
    assert listing(d) == before                               # no partial output, no temporary directory


def test_python_api_matches_options():
    assert parse_sheet("A4") == (297.0, 210.0) and parse_sheet("100x50") == (100.0, 50.0)
    opts = FabricationOptions.from_spec({"fabrication": {"scale_mm": 3, "sheet": "A4"}}, crease="perforated")
    assert opts.scale_mm == 3 and opts.sheet_mm == (297.0, 210.0) and opts.dxf.crease == "perforated"
    with pytest.raises(FabricationError, match="unknown fabrication option"):
        FabricationOptions.from_spec({"fabrication": {"colour": "red"}})


def test_fabricate_api_returns_the_files(tmp_path):
    d = designed(tmp_path, "fig11a", solid="none")
    res = fabricate(d, scale_mm=40.0)
    assert res.passed and {p.split("/")[-1] for p in res.files} >= {"crease_pattern.dxf", "pattern.fold"}
    assert set(res.seconds) == {"crease pattern", "dxf", "svg", "fold", "preview"}    # one entry per format written
