"""The SVG crease pattern for cutters, read back with an independent SVG library (svgelements): true size in
mm, Inkscape layers in the DXF's colours, every crease on its layer with its design length times the scale,
the outlines' areas, the labels upright; damage is caught; ``cko fabricate`` writes one file per sheet."""

import os
import re
import shutil
import subprocess

import numpy as np
import pytest
import shapely
from svgelements import DEFAULT_PPI, SVG, Close, Group, Length, Line, Move, Path, Text

import cko
from cko.bench.problems import FIG8A, FIG10A, surface_spec
from cko.errors import VerificationError
from cko.fabrication.exchange import svg as cutter
from cko.fabrication.exchange.dxf import DxfOptions, crease_segments, sheet_content
from cko.fabrication.exchange.svg import verify_cutter_svg, write_cutter_svg

PX_PER_MM = Length("1mm").value(ppi=DEFAULT_PPI)   # svgelements' user unit: the CSS pixel, 96 per inch
RGB = {1: "#ff0000", 3: "#00ff00", 5: "#0000ff", 7: "#000000", 8: "#808080"}    # the ACI colours of the profiles


@pytest.fixture(scope="module")
def sheet():
    t = cko.solve(surface_spec("f10a", FIG10A, 3, 8, developable=True)).tessellation
    return cko.crease_pattern(t, scale_mm=6.0, sheet_mm=(297.0, 210.0))


def _read(path):
    """Per layer (by the Inkscape label): subpath lengths (mm), closed-ring polygons (mm, y up), texts, strokes."""
    doc = SVG.parse(str(path))
    H = doc.height / PX_PER_MM
    out = {}
    for g in doc.elements():
        if not isinstance(g, Group) or isinstance(g, SVG):
            continue
        label = g.values.get("{http://www.inkscape.org/namespaces/inkscape}label")
        assert g.values.get("{http://www.inkscape.org/namespaces/inkscape}groupmode") == "layer"
        layer = out.setdefault(label, {"lengths": [], "rings": [], "texts": [], "strokes": set()})
        for e in g:
            if isinstance(e, Path):
                layer["strokes"].add(str(e.stroke).lower())
                ring = []
                for s in e.segments():
                    if isinstance(s, Move):
                        ring = [s.end]
                    elif isinstance(s, Line):
                        layer["lengths"].append(abs(s.end - s.start) / PX_PER_MM)
                        ring.append(s.end)
                    elif isinstance(s, Close):
                        layer["rings"].append(shapely.Polygon([(p.x / PX_PER_MM, H - p.y / PX_PER_MM) for p in ring]))
            elif isinstance(e, Text):
                layer["texts"].append(e)
    return doc, out


@pytest.mark.parametrize("crease, colours", [("line", "standard"), ("perforated", "red-cut")])
def test_the_file_is_true_size_with_every_crease_on_its_layer(strips, tmp_path, crease, colours):
    options = DxfOptions(crease=crease, colours=colours)
    for s in range(strips.sheets):
        path = tmp_path / f"s{s}.svg"
        write_cutter_svg(strips, path, sheet=s, options=options, title="t")
        doc, layers = _read(path)
        W, H = strips.sheet_mm
        assert doc.width / PX_PER_MM == pytest.approx(W, abs=1e-9)           # width='200mm', 1 unit = 1 mm
        assert doc.height / PX_PER_MM == pytest.approx(H, abs=1e-9)
        assert list(layers) == ["CUT", "MOUNTAIN", "VALLEY", "NOTES"]
        for name, aci in options.colour_map().items():
            assert layers[name]["strokes"] <= {RGB[aci]}
        outlines, creases, layer_of, lengths, labels = sheet_content(strips, s, options)
        # the creases: each segment drawn, with its length (perforated: the DXF's own cuts)
        segments, owner = crease_segments(creases, layer_of, options)
        for name in ("MOUNTAIN", "VALLEY"):
            want = np.sort(np.linalg.norm(np.diff(segments[np.asarray(layer_of)[owner] == name], axis=1)[:, 0],
                                          axis=1))
            got = np.sort(layers[name]["lengths"])
            assert len(want) > 0 and len(got) == len(want)
            np.testing.assert_allclose(got, want, atol=1e-6)
            if crease == "line":                                   # each crease its design length x scale
                np.testing.assert_allclose(got, np.sort(lengths[np.asarray(layer_of) == name]), atol=1e-6)
        # the outlines: closed, on CUT, with the pattern's areas, in the sheet's place (y up)
        got = sorted(layers["CUT"]["rings"], key=lambda p: p.area)
        want = sorted(outlines, key=lambda p: p.area)
        assert len(got) == len(want)
        for g, w in zip(got, want):
            assert g.area == pytest.approx(w.area, rel=1e-9)
            assert g.symmetric_difference(w).area <= 1e-6 * w.area
        texts = layers["NOTES"]["texts"]
        assert len(texts) == len(labels) + 1


def test_a_one_sheet_pattern_and_what_librsvg_draws(sheet, tmp_path):
    path = tmp_path / "cp.svg"
    w = write_cutter_svg(sheet, path)
    assert all(c.passed for c in w.checks) and len(w.checks) >= 9
    _, layers = _read(path)
    assert len(layers["CUT"]["rings"]) == 1 and layers["MOUNTAIN"]["lengths"] and layers["VALLEY"]["lengths"]
    if shutil.which("rsvg-convert") is None:
        if os.environ.get("CKO_REQUIRE_RSVG"):
            pytest.fail("rsvg-convert (librsvg2-bin) is required here")
        pytest.skip("rsvg-convert (librsvg2-bin) not installed")
    png = tmp_path / "cp.png"
    subprocess.run(["rsvg-convert", "--dpi-x", "96", "--dpi-y", "96", "-o", str(png), str(path)], check=True)
    from matplotlib.image import imread

    img = imread(png)
    assert img.shape[1] == round(297 * 96 / 25.4) and img.shape[0] == round(210 * 96 / 25.4)   # true size
    rgb, alpha = img[..., :3], img[..., 3]
    # hairlines (0.1 px) are drawn faint, antialiased over a transparent page: the pixels they touch, by colour
    red = (rgb[..., 0] > 0.5) & (rgb[..., 1] < 0.3) & (rgb[..., 2] < 0.3) & (alpha > 0)
    blue = (rgb[..., 2] > 0.5) & (rgb[..., 0] < 0.3) & (rgb[..., 1] < 0.3) & (alpha > 0)
    assert red.sum() > 100 and blue.sum() > 100


def test_a_dropped_crease_or_a_wrong_size_is_caught(strips, tmp_path):
    options = DxfOptions()
    outlines, creases, layers, lengths, labels = sheet_content(strips, 0, options)
    text = cutter.cutter_svg(strips, 0, options)
    expected = dict(outlines=outlines, creases=creases, layers=layers, lengths=lengths, texts=len(labels),
                    sheet_mm=strips.sheet_mm, options=options)
    good = tmp_path / "good.svg"
    good.write_text(text)
    assert all(c.passed for c in verify_cutter_svg(good, **expected))
    subpath = re.search(r"M[-0-9.]+ [-0-9.]+L[-0-9.]+ [-0-9.]+", text.split("inkscape:label='MOUNTAIN'")[1]).group(0)
    damaged = {"dropped crease": text.replace(subpath, "", 1),
               "scaled": text.replace("width='200mm'", "width='200px'"),
               "colour": text.replace("stroke='#ff0000'", "stroke='#00ff00'"),
               "moved crease": text.replace(subpath, subpath.replace("L", "L1", 1), 1)}
    for what, bad_text in damaged.items():
        bad = tmp_path / "bad.svg"
        bad.write_text(bad_text)
        assert not all(c.passed for c in verify_cutter_svg(bad, **expected)), what


def test_write_never_leaves_a_bad_file(strips, tmp_path, monkeypatch):
    real = cutter.cutter_svg
    monkeypatch.setattr(cutter, "cutter_svg", lambda *a, **k: real(*a, **k).replace("stroke='#0000ff'", "stroke='red'"))
    with pytest.raises(VerificationError, match="SVG verification failed"):
        write_cutter_svg(strips, tmp_path / "cp.svg")
    assert list(tmp_path.iterdir()) == []


def test_cko_fabricate_writes_one_svg_per_sheet(tmp_path):
    t = cko.solve(surface_spec("f8a", FIG8A, 3, 8)).tessellation
    r = cko.fabricate_design(t, tmp_path, name="strips",
                             options=cko.FabricationOptions(scale_mm=7.0, sheet_mm=(200.0, 150.0), solid="none"))
    names = sorted(os.path.basename(p) for p in r.files)
    assert {"crease_pattern_1.svg", "crease_pattern_2.svg", "crease_pattern_1.dxf", "crease_pattern_2.dxf"} <= set(names)
    assert any(c.name.startswith("crease_pattern_2.svg") for c in r.checks)
