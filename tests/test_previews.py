"""SVG previews (cko.fabrication.preview, cko.fabrication.exchange.previews) read back with an XML parser and
compared with the crease pattern and the facet meshes they draw; rendered by a real SVG renderer."""

import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import cko
import cko.fabrication.preview as preview
from cko.design.mesh import LazyGeometry
from cko.errors import VerificationError
from cko.fabrication.crease_pattern import crease_pattern
from cko.fabrication.exchange.previews import drawn_counts, read_svg, write_previews

NS = "{http://www.w3.org/2000/svg}"
VASE = {"name": "vase", "kind": "surface", "n": 8, "layers": 3, "surface": {"radius": "2 + 0.5*sin(z)", "z": [0, 3]}}


@pytest.fixture(scope="module")
def vase():
    t = cko.solve(VASE).tessellation
    return t, crease_pattern(t, scale_mm=10.0)


def _segments(d):
    """``(k, 2, 2)`` segments of path data made of ``M x y L x y`` subpaths."""
    nums = [float(x) for x in re.findall(r"-?\d+\.?\d*(?:e-?\d+)?", d)]
    return np.array(nums).reshape(-1, 2, 2)


def _transform(g):
    m = re.fullmatch(r"translate\(([-\d.]+) ([-\d.]+)\) scale\(1 -1\)", g.get("transform"))
    return float(m.group(1)), float(m.group(2))


def assert_same_segments(drawn, want, atol=2e-4):
    """``drawn`` and ``want`` ``(k, 2, 2)`` are the same segments (either orientation) one to one, to ``atol`` mm."""
    assert drawn.shape == want.shape
    d, w = drawn.reshape(-1, 1, 4), want.reshape(1, -1, 4)
    flipped = want[:, ::-1].reshape(1, -1, 4)
    dist = np.minimum(np.abs(d - w).max(axis=2), np.abs(d - flipped).max(axis=2))
    nearest = dist.argmin(axis=1)
    assert dist.min(axis=1).max() <= atol
    assert len(set(nearest.tolist())) == len(want)                # one to one: every crease drawn once


def test_pattern_draws_every_crease_once_in_its_colour_at_its_place(vase):
    t, cp = vase
    root = ET.fromstring(preview.pattern_svg(cp))
    groups = [g for g in root.iter(NS + "g") if g.get("transform")]
    assert len(groups) == cp.sheets == 1
    x0, y0 = _transform(groups[0])
    for a, colour in (("M", "#d62728"), ("V", "#1f77b4")):
        paths = [p for p in groups[0].iter(NS + "path") if p.get("class") == f"crease {a}"]
        drawn = np.concatenate([_segments(p.get("d")) for p in paths])
        assert all(p.get("stroke") == colour for p in paths)
        sheet = np.stack([drawn[..., 0] - 0.0, drawn[..., 1]], axis=-1)          # group coordinates = sheet mm
        want = np.concatenate([p.vertices[p.edges[p.crease]][np.asarray(p.crease_assignment) == a]
                               for p in cp.pieces])
        assert_same_segments(sheet, want)
    cuts = [p for p in groups[0].iter(NS + "path") if p.get("class") == "cut"]
    assert len(cuts) == len(cp.pieces)
    for path, piece in zip(cuts, cp.pieces):                  # each outline: the piece's polygon, closed
        pts = np.array([float(x) for x in re.findall(r"-?\d+\.\d+", path.get("d"))]).reshape(-1, 2)
        ring = np.asarray(piece.outline().exterior.coords)
        assert path.get("d").endswith("Z") and np.allclose(pts, ring, atol=1e-4)
    # the drawing's own frame: the group maps sheet mm into the view box, every crease inside it
    box = [float(v) for v in root.get("viewBox").split()]
    allpts = np.concatenate([_segments(p.get("d")) for p in groups[0].iter(NS + "path")
                             if p.get("class", "").startswith("crease")]).reshape(-1, 2)
    X, Y = x0 + allpts[:, 0], y0 - allpts[:, 1]
    assert X.min() >= 0 and Y.min() >= 0 and X.max() <= box[2] and Y.max() <= box[3]


def test_model_draws_every_facet_of_both_states_projected_far_to_near(vase):
    t, _ = vase
    geometry = LazyGeometry(t)
    root = ET.fromstring(preview.model_svg(t, scale_mm=10.0, geometry=geometry))
    groups = {g.get("class"): g for g in root.iter(NS + "g") if g.get("class")}
    assert set(groups) == {"deployed", "folded"}
    elev, azim = np.radians(preview.VIEW)
    toward = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    right = np.array([-np.sin(azim), np.cos(azim), 0.0])          # independent of the module's projection
    up = np.cross(toward, right)
    for name, state in (("deployed", 1), ("folded", 2)):
        mesh = geometry.facet_mesh(state)
        polys = list(groups[name].iter(NS + "polygon"))
        assert len(polys) == len(mesh.faces)
        pts = np.array([[float(v) for v in re.split(r"[ ,]", p.get("points"))] for p in polys]).reshape(-1, 3, 2)
        tris = mesh.vertices[mesh.faces] * 10.0
        screen = np.stack([tris @ right, -(tris @ up)], axis=-1)
        # the same triangles up to one translation of the panel, in painter's order (far first)
        order = np.argsort((tris @ toward).mean(axis=1), kind="stable")
        shift = pts[0, 0] - screen[order[0], 0]
        assert np.allclose(pts, screen[order] + shift, atol=2e-3)
        assert all(re.fullmatch("#[0-9a-f]{6}", p.get("fill")) for p in polys)


def test_written_previews_read_back_and_a_missing_crease_is_caught(vase, tmp_path, monkeypatch):
    t, cp = vase
    written = write_previews(cp, t, tmp_path, scale_mm=10.0)
    assert [p.split("/")[-1] for p in written.paths] == ["pattern.svg", "model.svg"]
    assert all(c.passed for c in written.checks)
    creases, _ = drawn_counts(read_svg(tmp_path / "pattern.svg"))
    assert creases == sum(int(p.crease.sum()) for p in cp.pieces)
    draw = preview.pattern_svg
    drop_one = lambda pattern: re.sub(r"(class='crease M' d=')M[^M']*", r"\1", draw(pattern), 1)  # noqa: E731
    monkeypatch.setattr(preview, "pattern_svg", drop_one)
    (tmp_path / "again").mkdir()
    with pytest.raises(VerificationError, match="pattern.svg: the preview does not read back"):
        write_previews(cp, t, tmp_path / "again", scale_mm=10.0)
    assert list((tmp_path / "again").iterdir()) == []            # nothing left under any name
    monkeypatch.setattr(preview, "pattern_svg", lambda pattern: "<svg")
    with pytest.raises(VerificationError):
        write_previews(cp, t, tmp_path / "again", scale_mm=10.0)


def test_placeholder_says_why_and_escapes_its_text():
    svg = preview.placeholder_svg("x: no preview", "reason <script>alert(1)</script> & more " * 3)
    root = ET.fromstring(svg)
    assert not list(root.iter(NS + "script"))
    words = " ".join(t.text for t in root.iter(NS + "text"))
    assert words.startswith("x: no preview") and "<script>alert(1)</script> & more" in words


def test_a_real_renderer_draws_red_mountains_and_blue_valleys(vase, tmp_path):
    """librsvg (as GNOME, Inkscape's import and many viewers use) renders both previews.  Skipped without
    rsvg-convert, unless CKO_REQUIRE_RSVG=1 (set by .ci/run, which installs librsvg2-bin)."""
    from PIL import Image

    if shutil.which("rsvg-convert") is None:
        if os.environ.get("CKO_REQUIRE_RSVG") == "1":
            pytest.fail("CKO_REQUIRE_RSVG=1 but rsvg-convert (librsvg2-bin) is not installed")
        pytest.skip("rsvg-convert (librsvg2-bin) not installed")
    t, cp = vase
    write_previews(cp, t, tmp_path, scale_mm=10.0)
    for name in ("pattern", "model"):
        subprocess.run(["rsvg-convert", "-w", "2400", str(tmp_path / f"{name}.svg"), "-o", str(tmp_path / f"{name}.png")],
                       check=True, timeout=60)
    px = np.asarray(Image.open(tmp_path / "pattern.png").convert("RGB")).reshape(-1, 3).astype(int)
    red = np.sum(px[:, 0] - np.maximum(px[:, 1], px[:, 2]) > 40)       # reddish and bluish pixels of the lines
    blue = np.sum(px[:, 2] - np.maximum(px[:, 0], px[:, 1]) > 30)
    assert red > 200 and blue > 200
    px = np.asarray(Image.open(tmp_path / "model.png").convert("RGB")).reshape(-1, 3).astype(int)
    orange = np.sum((px[:, 0] > 180) & (px[:, 1] > 50) & (px[:, 1] < 200) & (px[:, 2] < 120))
    assert orange > 0.02 * len(px)                              # the shaded outside of the tube
