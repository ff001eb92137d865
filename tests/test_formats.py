"""The registry of formats: every format has the one signature, writes only its own names, and a new
format is one module plus one registry line."""

import os
import sys
import textwrap

import pytest

import cko
from cko.errors import VerificationError
from cko.fabrication.crease_pattern import crease_pattern
from cko.fabrication.exchange import formats
from cko.fabrication.exchange.formats import FORMATS, FabricationJob, Format, Written, is_output_name
from cko.fabrication.fabricate import FabricationOptions, fabricate_design
from cko.design.mesh import LazyGeometry

SPEC = {"name": "one", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}


@pytest.fixture(scope="module")
def tessellation():
    return cko.solve(SPEC).tessellation


@pytest.fixture(scope="module")
def job(tessellation):
    options = FabricationOptions(scale_mm=40.0, solid="truss")
    geometry = LazyGeometry(tessellation)
    cp = crease_pattern(tessellation, scale_mm=40.0, geometry=geometry)
    return FabricationJob(tessellation, cp, geometry, "one", 40.0, 1, options, "truss", options.solid_options("truss"),
                          outputs=tuple(FORMATS))


@pytest.mark.parametrize("name", list(FORMATS))
def test_every_format_writes_its_own_names_and_verifies_them(job, name, tmp_path):
    fmt = FORMATS[name]
    written = fmt.write(job, tmp_path)
    assert isinstance(written, Written) and written.paths and written.checks
    assert all(c.passed for c in written.checks)
    names = [os.path.basename(p) for p in written.paths]
    assert sorted(names) == sorted(os.listdir(tmp_path))               # no temporary left, nothing else
    assert all(fmt.owns(x, job.name) for x in names)                   # <design>.fold: the job's design's own
    assert all(not other.owns(x, job.name) for other in FORMATS.values() if other is not fmt for x in names)
    assert all(os.path.getsize(p) > 0 for p in written.paths)


def test_output_names_are_plain_names_of_some_format():
    assert is_output_name("crease_pattern.dxf") and is_output_name("crease_pattern_12.dxf")
    for name in ("crease_pattern_0.dxf", "design.json", "fabrication.json", "./model.stl", "model.stl/",
                 "sub/model.stl", "model.STL", "pattern.fold.bak", None, 3):
        assert not is_output_name(name), name


PLUGIN = '''
import os
from cko.check import Check
from cko.fabrication.exchange.formats import Written


def write(job, directory):
    path = os.path.join(directory, "pattern.txt")
    with open(path, "w") as f:
        f.write(f"{job.name}: {len(job.pattern.pieces)} pieces at {job.scale_mm:g} mm per unit\\n")
    ok = os.environ.get("CKO_TEST_TXT_FAIL") is None
    return Written([path], [Check("pattern.txt: written", ok, 0 if ok else 1, 0)], ["a note from txt"])
'''


@pytest.fixture
def txt_format(tmp_path, monkeypatch):
    """A new format: one module and one registry line."""
    (tmp_path / "plugin").mkdir()
    (tmp_path / "plugin" / "cko_txt_format.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path / "plugin"))
    monkeypatch.setitem(FORMATS, "txt", Format("txt", "cko_txt_format", r"pattern\.txt", "a text summary"))
    yield
    sys.modules.pop("cko_txt_format", None)


def test_a_new_format_is_one_module_and_one_registry_line(tessellation, tmp_path, txt_format):
    out = tmp_path / "out"
    result = fabricate_design(tessellation, out, options=FabricationOptions(scale_mm=40.0, solid="none"))
    assert (out / "pattern.txt").read_text() == "design: 1 pieces at 40 mm per unit\n"
    assert "txt" in result.seconds and "a note from txt" in result.notes
    assert "pattern.txt: written" in [c.name for c in result.checks]
    assert is_output_name("pattern.txt")


@pytest.mark.slow
def test_a_failed_check_of_any_format_moves_nothing(tessellation, tmp_path, txt_format, monkeypatch):
    monkeypatch.setenv("CKO_TEST_TXT_FAIL", "1")
    out = tmp_path / "out"
    with pytest.raises(VerificationError, match="pattern.txt: written.*nothing moved into place"):
        fabricate_design(tessellation, out, options=FabricationOptions(scale_mm=40.0, solid="none"))
    assert sorted(os.listdir(out)) == []


def test_formats_are_imported_only_when_written():
    import subprocess

    code = ("import sys, cko.fabrication.exchange.formats as f; "
            "print(sorted(m for m in ('ezdxf', 'trimesh', 'manifold3d', 'matplotlib') if m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.strip() == "[]"
    job = type("Job", (), {"solid_options": None, "outputs": tuple(FORMATS)})()
    assert formats.FORMATS["stl"].is_wanted(job) is False
