"""cko.fabrication.exchange.dxf on its own: perforation arithmetic, the file as ezdxf reads it, and
verify_dxf catching each kind of damage a file can have."""

import math

import ezdxf
import numpy as np
import pytest

import cko
from cko.errors import FabricationError, VerificationError
from cko.fabrication.exchange.dxf import COLOUR_PROFILES, DxfOptions, perforation, verify_dxf, write_dxf

SPEC = {"name": "one", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}
SCALE = 40.0


@pytest.fixture(scope="module")
def pattern():
    t = cko.solve(SPEC).tessellation
    return cko.crease_pattern(t, scale_mm=SCALE)


def _expected(pattern):
    """What sheet 0 must hold, from the pattern's pieces: crease segments (mm), their layers, lengths."""
    segs, layers, lengths = [], [], []
    layer_of = {"M": "MOUNTAIN", "V": "VALLEY", "F": "NOTES"}
    for p in (p for p in pattern.pieces if p.sheet == 0):
        segs.append(p.vertices[p.edges[p.crease]])
        layers += [layer_of[a] for a in p.crease_assignment]
        lengths.append(p.design_length[p.crease])
    return np.concatenate(segs), np.array(layers), np.concatenate(lengths)


# ------------------------------------------------------------------------------------------ perforation
@pytest.mark.parametrize("length, cut, bridge, margin", [(50.0, 2.0, 1.0, 1.5), (10.0, 1.0, 1.0, 1.0),
                                                         (3.3, 0.5, 0.25, 1.0), (7.0, 20.0, 1.0, 0.5)])
def test_perforation_keeps_exact_bridges_and_margins(length, cut, bridge, margin):
    angle = 0.7
    p = np.array([3.0, -2.0])
    q = p + length * np.array([math.cos(angle), math.sin(angle)])
    segs = perforation(p, q, cut_mm=cut, bridge_mm=bridge, margin_mm=margin)
    u = (q - p) / length
    s = (segs - p) @ u                                             # positions along the crease, mm
    off = np.abs((segs - p) @ np.array([-u[1], u[0]]))             # distance from the crease's line
    assert np.max(off) < 1e-12
    assert s[0, 0] == pytest.approx(margin, abs=1e-12) and s[-1, 1] == pytest.approx(length - margin, abs=1e-12)
    k = len(segs)
    assert k == max(1, round((length - 2 * margin + bridge) / (cut + bridge)))
    np.testing.assert_allclose(s[1:, 0] - s[:-1, 1], bridge, atol=1e-12)          # bridges exactly bridge_mm
    cuts = s[:, 1] - s[:, 0]
    np.testing.assert_allclose(cuts, cuts[0], atol=1e-12)                      # equal cuts
    assert cuts.sum() + (k - 1) * bridge == pytest.approx(length - 2 * margin, abs=1e-12)


def test_perforation_refuses_a_crease_shorter_than_its_margins():
    with pytest.raises(FabricationError, match="too short to perforate"):
        perforation([0, 0], [1.9, 0], cut_mm=1.0, bridge_mm=1.0, margin_mm=1.0)


# --------------------------------------------------------------------------------- the file as read back
@pytest.mark.parametrize("profile", sorted(COLOUR_PROFILES))
def test_the_file_holds_every_crease_on_its_layer_in_mm(pattern, tmp_path, profile):
    path = tmp_path / "cp.dxf"
    written = write_dxf(pattern, path, options=DxfOptions(colours=profile))
    assert written.paths == [str(path)] and all(c.passed for c in written.checks)
    doc = ezdxf.readfile(path)                                  # an independent re-read, not verify_dxf
    assert doc.header["$INSUNITS"] == 4 and doc.header["$MEASUREMENT"] == 1
    colours = COLOUR_PROFILES[profile]
    assert {name: doc.layers.get(name).color for name in colours} == colours
    segs, layers, lengths = _expected(pattern)
    msp = doc.modelspace()
    for layer in ("MOUNTAIN", "VALLEY"):
        lines = list(msp.query(f'LINE[layer=="{layer}"]'))
        assert len(lines) == int(np.sum(layers == layer)) > 0
        got = np.sort([math.dist(tuple(e.dxf.start)[:2], tuple(e.dxf.end)[:2]) for e in lines])
        np.testing.assert_allclose(got, np.sort(lengths[layers == layer]), atol=1e-6)
        assert {e.dxf.color for e in lines} == {colours[layer]}
    outlines = list(msp.query("LWPOLYLINE"))
    assert len(outlines) == sum(p.sheet == 0 for p in pattern.pieces)
    assert all(e.closed and e.dxf.layer == "CUT" for e in outlines)
    areas = sorted(abs(_shoelace(np.asarray(e.get_points("xy")))) for e in outlines)
    np.testing.assert_allclose(areas, sorted(p.outline().area for p in pattern.pieces if p.sheet == 0), rtol=1e-9)


def _shoelace(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1))


def test_a_kerf_offsets_every_outline_outward_by_half_of_it(pattern, tmp_path):
    kerf = 0.2
    write_dxf(pattern, tmp_path / "k.dxf", options=DxfOptions(kerf_mm=kerf))
    msp = ezdxf.readfile(tmp_path / "k.dxf").modelspace()
    got = sorted(abs(_shoelace(np.asarray(e.get_points("xy")))) for e in msp.query("LWPOLYLINE"))
    outlines = sorted((p.outline() for p in pattern.pieces if p.sheet == 0), key=lambda o: o.area)
    # a mitred outward offset by r adds perimeter * r plus the corners' small mitre triangles
    for area, o in zip(got, outlines):
        r = kerf / 2
        assert o.area + o.length * r <= area <= o.area + o.length * r + 50 * r * r


# ------------------------------------------------------------------------------- verify_dxf catches damage
def _verify(pattern, path, options=DxfOptions()):
    from cko.fabrication.exchange.dxf import _sheet_content

    outlines, creases, layers, lengths, _ = _sheet_content(pattern, 0, options)
    return {c.name: c for c in verify_dxf(path, outlines=outlines, creases=creases, layers=layers,
                                          lengths=lengths, sheet_mm=pattern.sheet_mm, options=options)}


def _damaged(pattern, tmp_path, damage):
    path = tmp_path / "cp.dxf"
    write_dxf(pattern, path)
    doc = ezdxf.readfile(path)
    damage(doc.modelspace())
    doc.saveas(path)
    return {name: c for name, c in _verify(pattern, path).items() if not c.passed}


def _first_crease(msp):
    return next(iter(msp.query('LINE[layer=="MOUNTAIN"]')))


def test_verify_passes_an_undamaged_file(pattern, tmp_path):
    write_dxf(pattern, tmp_path / "cp.dxf")
    assert all(c.passed for c in _verify(pattern, tmp_path / "cp.dxf").values())


def test_verify_finds_a_crease_of_the_wrong_length(pattern, tmp_path):
    def stretch(msp):
        e = _first_crease(msp)
        s, t = np.array(tuple(e.dxf.start)), np.array(tuple(e.dxf.end))
        e.dxf.end = tuple(t - 0.01 * (t - s) / np.linalg.norm(t - s))       # 10 um shorter
    bad = _damaged(pattern, tmp_path, stretch)
    assert list(bad) == ["DXF creases on their layer with the design length (max error, mm)"]
    assert bad["DXF creases on their layer with the design length (max error, mm)"].value == pytest.approx(0.01, rel=1e-6)


def test_verify_finds_a_crease_on_the_wrong_layer(pattern, tmp_path):
    def relayer(msp):
        e = _first_crease(msp)
        e.dxf.layer, e.dxf.color = "VALLEY", COLOUR_PROFILES["standard"]["VALLEY"]
    assert "DXF creases on their layer with the design length (max error, mm)" in _damaged(pattern, tmp_path, relayer)


def test_verify_finds_a_segment_drawn_twice(pattern, tmp_path):
    def double(msp):
        e = _first_crease(msp)
        msp.add_line(e.dxf.start, e.dxf.end, dxfattribs={"layer": "MOUNTAIN", "color": e.dxf.color})
    assert "DXF segments drawn once (overlapping pairs)" in _damaged(pattern, tmp_path, double)


def test_verify_finds_geometry_off_the_sheet_and_a_wrong_unit(pattern, tmp_path):
    W, H = pattern.sheet_mm

    def off_sheet(msp):
        msp.add_line((W - 1.0, 5.0), (W + 3.0, 5.0), dxfattribs={"layer": "NOTES", "color": 8})
    bad = _damaged(pattern, tmp_path, off_sheet)
    assert bad["DXF geometry on the sheet (max overhang, mm)"].value == pytest.approx(3.0, abs=1e-9)

    path = tmp_path / "inch.dxf"
    write_dxf(pattern, path)
    doc = ezdxf.readfile(path)
    doc.header["$INSUNITS"] = 1
    doc.saveas(path)
    assert not _verify(pattern, path)["DXF units are mm ($INSUNITS = 4; value is $INSUNITS)"].passed


def test_an_unreadable_file_is_one_failed_check(pattern, tmp_path):
    path = tmp_path / "junk.dxf"
    path.write_text("not a dxf")
    (check,) = _verify(pattern, path).values()
    assert not check.passed and check.name.startswith("DXF re-read")


def test_a_file_failing_verification_never_appears(pattern, tmp_path, monkeypatch):
    import cko.fabrication.exchange.dxf as dxf
    from cko.check import Check

    real = dxf.verify_dxf
    monkeypatch.setattr(dxf, "verify_dxf", lambda *a, **k: real(*a, **k) + [Check("forced", False, 1, 0)])
    with pytest.raises(VerificationError, match="DXF verification failed: forced"):
        write_dxf(pattern, tmp_path / "cp.dxf")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs, needle", [({"crease": "dotted"}, "'crease' must be 'line' or 'perforated'"),
                                            ({"colours": "pink"}, "'colours' must be one of"),
                                            ({"colours": {"CUT": 300}}, "ACI colour 1..255"),
                                            ({"crease": "perforated", "kerf_mm": 2.0}, "not wider than the kerf")])
def test_bad_options_are_refused_in_one_line(kwargs, needle):
    with pytest.raises(FabricationError, match=needle) as e:
        DxfOptions(**kwargs)
    assert "\n" not in str(e.value)
