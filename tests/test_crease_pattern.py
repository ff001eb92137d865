"""Flat crease patterns, DXF and FOLD files: every paper design and random designs.

The expected values are computed independently of the writers: crease lengths
from the tessellation's ``b``, ``c``, ``d``; mountain/valley from which side of
a face its neighbour lies; isometry from the two frames of the FOLD file.
"""

import json
import re

import ezdxf
import numpy as np
import pytest
import shapely
from common import PAPER_DESIGNS, random_tessellation
from scipy.spatial import cKDTree

from cko import FabricationError, Tessellation, Units, VerificationError, solve, zero_energy_states
from cko.fabrication.crease_pattern import crease_pattern, is_one_sheet
from cko.fabrication.exchange.dxf import DxfOptions, perforation, verify_dxf, write_dxf
from cko.fabrication.exchange.fold import fold_document, fold_isometry, write_fold
from cko.design.mesh import facet_mesh

ATOL_MM = 1e-6


def cross2(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


@pytest.fixture(scope="module")
def paper():
    """Each paper design solved once: name -> (tessellation, scale_mm)."""
    return {k: (solve(s).tessellation, s["fabrication"]["scale_mm"]) for k, s in PAPER_DESIGNS.items()}


def random_designs():
    out = []
    for seed in range(5):
        rng = np.random.default_rng(40 + seed)
        n, m = int(rng.integers(4, 13)), int(rng.integers(1, 5))
        out.append(random_tessellation(rng, n, m))
    return out


# ----------------------------------------------------------------- mountain / valley
def _side_of_neighbour(mesh):
    """Independent M/V: on which side of face f1's plane the far vertex of face f2 lies."""
    V, F = mesh.vertices, mesh.faces
    key = {}
    for f, tri in enumerate(F):
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            key.setdefault(frozenset((a, b)), []).append(f)
    out = []
    for e in mesh.edges:
        faces = key[frozenset(e)]
        if len(faces) == 1:
            out.append("B")
            continue
        f1, f2 = faces
        n1 = np.cross(V[F[f1, 1]] - V[F[f1, 0]], V[F[f1, 2]] - V[F[f1, 0]])
        far = [v for v in F[f2] if v not in e][0]
        side = np.dot(n1, V[far] - V[e[0]])
        out.append("V" if side > 0 else "M")          # neighbour towards the viewer (outside): valley
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PAPER_DESIGNS))
def test_mountain_valley_from_dihedral_signs_agree_with_the_paper(paper, name):
    t, _ = paper[name]
    mesh = facet_mesh(t)
    a = mesh.assignment
    assert np.array_equal(a, _side_of_neighbour(mesh))
    assert np.all(a[mesh.kind == 1] == "M") and np.all(a[mesh.kind == 2] == "V")     # c mountain, d valley
    # normals point out of the tube: the top of the paper is the outside
    tri = mesh.vertices[mesh.faces]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(np.sum(nrm[:, :2] * tri.mean(axis=1)[:, :2], axis=1) > 0)


def test_mountain_valley_of_random_designs():
    for t in random_designs():
        mesh = facet_mesh(t)
        assert np.array_equal(mesh.assignment, _side_of_neighbour(mesh))
        assert np.all(mesh.assignment[mesh.kind == 1] == "M") and np.all(mesh.assignment[mesh.kind == 2] == "V")


# ----------------------------------------------------------------------- the layout
def _check_layout(t, cp, scale):
    assert all(c.passed for c in cp.checks), [c for c in cp.checks if not c.passed]
    for p in cp.pieces:
        L = np.linalg.norm(np.diff(p.vertices[p.edges], axis=1)[:, 0], axis=1)
        want = np.select([p.kind == 0, p.kind == 1, p.kind == 2],
                         [t.b[p.layer] * scale, t.c[np.minimum(p.layer, t.m - 1)] * scale,
                          t.d[np.minimum(p.layer, t.m - 1)] * scale])
        assert np.allclose(L, want, rtol=1e-12, atol=0)
        tri = p.vertices[p.faces]
        area2 = cross2(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert np.all(area2 > 0)                                    # counter-clockwise, no flipped cell
        W, H = cp.sheet_mm
        outline = p.outline()
        assert outline.geom_type == "Polygon" and outline.is_valid and not outline.interiors
        lo, hi = np.array(outline.bounds[:2]), np.array(outline.bounds[2:])
        assert np.all(lo >= -1e-9) and hi[0] <= W + 1e-9 and hi[1] <= H + 1e-9
        # every interior vertex of the sheet: angles sum to 2 pi (developability, (3.8))
        ang = np.zeros(len(p.vertices))
        for k in range(3):
            P, Q, R = tri[:, k], tri[:, (k + 1) % 3], tri[:, (k + 2) % 3]
            u, v = Q - P, R - P
            np.add.at(ang, p.faces[:, k], np.arctan2(np.abs(cross2(u, v)), np.sum(u * v, axis=1)))
        inner = np.ones(len(p.vertices), bool)
        inner[p.edges[p.boundary].ravel()] = False
        assert np.allclose(ang[inner], 2 * np.pi, atol=1e-12)


@pytest.mark.parametrize("name", sorted(PAPER_DESIGNS))
def test_paper_design_layouts(paper, name):
    t, scale = paper[name]
    cp = crease_pattern(t, scale_mm=scale)
    _check_layout(t, cp, scale)
    assert cp.one_sheet == PAPER_DESIGNS[name]["developable"] if "developable" in PAPER_DESIGNS[name] else True
    assert len(cp.pieces) == (1 if cp.one_sheet else t.m)
    # glue tabs: one on each seam mountain crease, plus n per ring between strips
    tabs = sum(len(p.tabs) for p in cp.pieces)
    assert tabs == t.m + (0 if cp.one_sheet else (t.m - 1) * t.n)


def test_random_design_layouts():
    for t in random_designs():
        cp = crease_pattern(t, scale_mm=20.0, sheet_mm=(2000, 2000))
        _check_layout(t, cp, 20.0)
        assert cp.one_sheet == is_one_sheet(t)


# ---------------------------------------------------------------------------- DXF
def _expected_creases(t, cp, scale):
    """Sorted lengths per DXF layer, from the tessellation and its 3D fold angles."""
    from cko.design.mesh import fold_angles

    ring = fold_angles(t.vertices(1))["ring"]
    M = [np.repeat(t.c * scale, t.n)]
    V = [np.repeat(t.d * scale, t.n)]
    for i in range(1, t.m):                    # interior rings: creases of the sheet or tab bases of strips
        M.append(np.full(np.sum(ring[i] < 0), t.b[i] * scale))
        V.append(np.full(np.sum(ring[i] > 0), t.b[i] * scale))
    return np.sort(np.concatenate(M)), np.sort(np.concatenate(V))


def _lines(doc, layer):
    seg = [(e.dxf.start, e.dxf.end) for e in doc.modelspace().query(f'LINE[layer=="{layer}"]')]
    return np.array([[(p.x, p.y), (q.x, q.y)] for p, q in seg]).reshape(-1, 2, 2)


@pytest.mark.parametrize("name", sorted(PAPER_DESIGNS))
def test_paper_design_dxf_reread(paper, name, tmp_path):
    t, scale = paper[name]
    cp = crease_pattern(t, scale_mm=scale)
    path = tmp_path / "cp.dxf"
    checks = write_dxf(cp, path, options=DxfOptions(crease="line")).checks
    assert all(c.passed for c in checks)
    doc = ezdxf.readfile(path)
    assert doc.dxfversion == "AC1024"                               # R2010
    assert doc.header["$INSUNITS"] == 4
    for layer, aci in {"CUT": 7, "MOUNTAIN": 1, "VALLEY": 5, "NOTES": 8}.items():
        assert doc.layers.get(layer).color == aci
        assert all(e.dxf.color == aci for e in doc.modelspace().query(f'*[layer=="{layer}"]'))
    M, V = _expected_creases(t, cp, scale)
    for layer, want in (("MOUNTAIN", M), ("VALLEY", V)):
        got = np.sort(np.linalg.norm(np.diff(_lines(doc, layer), axis=1)[:, 0], axis=1))
        assert got.shape == want.shape and np.allclose(got, want, rtol=0, atol=ATOL_MM)
    outlines = list(doc.modelspace().query("LWPOLYLINE"))
    assert len(outlines) == len(cp.pieces) and all(e.closed and e.dxf.layer == "CUT" for e in outlines)
    assert all(shapely.Polygon(e.get_points("xy")).is_valid for e in outlines)
    assert {e.dxftype() for e in doc.modelspace()} <= {"LINE", "LWPOLYLINE", "TEXT"}
    # no crease drawn twice: all crease segments distinct
    seg = np.concatenate([_lines(doc, "MOUNTAIN"), _lines(doc, "VALLEY")])
    keys = {tuple(sorted(map(tuple, np.round(s, 6)))) for s in seg}
    assert len(keys) == len(seg)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig8a", "fig10a", "fig12a"])
def test_perforated_creases_keep_clear_of_vertices(paper, name, tmp_path):
    t, scale = paper[name]
    cp = crease_pattern(t, scale_mm=scale)
    opts = DxfOptions(crease="perforated", cut_mm=1.5, bridge_mm=0.7, vertex_margin_mm=1.2)
    assert all(c.passed for c in write_dxf(cp, tmp_path / "p.dxf", options=opts).checks)
    doc = ezdxf.readfile(tmp_path / "p.dxf")
    seg = np.concatenate([_lines(doc, "MOUNTAIN"), _lines(doc, "VALLEY")])
    verts = np.concatenate([p.vertices for p in cp.pieces])
    d, _ = cKDTree(verts).query(seg.reshape(-1, 2))
    assert d.min() >= 1.2 - 1e-9                        # no cut within the margin of any vertex
    L = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    assert L.max() <= 2 * 1.5 and L.min() > 0
    n_creases = sum(int(p.crease.sum()) for p in cp.pieces)
    assert len(seg) > 2 * n_creases                    # really perforated, not one line per crease


def test_perforation_layout():
    segs = perforation([0, 0], [10, 0], cut_mm=1.0, bridge_mm=1.0, margin_mm=1.0)
    assert segs[0, 0, 0] == pytest.approx(1.0) and segs[-1, 1, 0] == pytest.approx(9.0)
    gaps = segs[1:, 0, 0] - segs[:-1, 1, 0]
    assert np.allclose(gaps, 1.0)
    one = perforation([0, 0], [2.5, 0], cut_mm=1.0, bridge_mm=1.0, margin_mm=1.0)
    assert one.shape == (1, 2, 2) and one[0, 1, 0] - one[0, 0, 0] == pytest.approx(0.5)
    with pytest.raises(FabricationError, match="too short to perforate"):
        perforation([0, 0], [1.9, 0], cut_mm=1.0, bridge_mm=1.0, margin_mm=1.0)


def test_dxf_verification_catches_wrong_lengths_and_duplicates(paper, tmp_path):
    t, scale = paper["fig10a"]
    cp = crease_pattern(t, scale_mm=scale)
    path = tmp_path / "cp.dxf"
    write_dxf(cp, path)
    from cko.fabrication.exchange.dxf import sheet_content

    outlines, creases, layers, lengths, _ = sheet_content(cp, 0, DxfOptions())
    ok = verify_dxf(path, outlines=outlines, creases=creases, layers=layers, lengths=lengths, sheet_mm=cp.sheet_mm)
    assert all(c.passed for c in ok)
    bad = verify_dxf(path, outlines=outlines, creases=creases, layers=layers, lengths=lengths + 1e-5,
                     sheet_mm=cp.sheet_mm)
    assert [c.name for c in bad if not c.passed] == ["DXF creases on their layer with the design length (max error, mm)"]
    doc = ezdxf.readfile(path)
    p, q = creases[0]
    doc.modelspace().add_line(p, 0.5 * (p + q), dxfattribs={"layer": layers[0], "color": 1 if layers[0] == "MOUNTAIN" else 5})
    doc.saveas(tmp_path / "dup.dxf")
    dup = verify_dxf(tmp_path / "dup.dxf", outlines=outlines, creases=creases, layers=layers, lengths=lengths,
                     sheet_mm=cp.sheet_mm)
    assert "DXF segments drawn once (overlapping pairs)" in [c.name for c in dup if not c.passed]


def test_failed_verification_leaves_no_file(paper, tmp_path):
    t, scale = paper["fig8a"]
    cp = crease_pattern(t, scale_mm=scale)
    cp.pieces[0].design_length[:] *= 1.001          # the file will not match "the design"
    with pytest.raises(VerificationError, match="DXF verification failed"):
        write_dxf(cp, tmp_path / "cp.dxf")
    assert list(tmp_path.iterdir()) == []


def test_kerf_offsets_outlines_and_colour_profile_remaps(paper, tmp_path):
    t, scale = paper["fig12a"]
    cp = crease_pattern(t, scale_mm=scale)
    write_dxf(cp, tmp_path / "a.dxf")
    write_dxf(cp, tmp_path / "b.dxf", options=DxfOptions(kerf_mm=0.2, colours="red-cut"))
    area = lambda f: sorted(shapely.Polygon(e.get_points("xy")).area for e in ezdxf.readfile(f).modelspace().query("LWPOLYLINE"))
    perim = sorted((p.outline().area, p.outline().length) for p in cp.pieces)
    for a0, a1, (_, L) in zip(area(tmp_path / "a.dxf"), area(tmp_path / "b.dxf"), perim):
        assert a1 - a0 == pytest.approx(0.1 * L, rel=0.05)          # offset by kerf / 2 = 0.1 mm
    doc = ezdxf.readfile(tmp_path / "b.dxf")
    assert {e.dxf.color for e in doc.modelspace().query('*[layer=="CUT"]')} == {1}
    assert {e.dxf.color for e in doc.modelspace().query('*[layer=="MOUNTAIN"]')} == {5}
    with pytest.raises(FabricationError, match="'colours'"):
        DxfOptions(colours="neon")
    with pytest.raises(FabricationError, match="'crease'"):
        DxfOptions(crease="dashed")


# ---------------------------------------------------------------------------- FOLD
@pytest.mark.parametrize("name", sorted(PAPER_DESIGNS))
def test_fold_file_frames_are_isometric(paper, name, tmp_path):
    t, scale = paper[name]
    cp = crease_pattern(t, scale_mm=scale)
    assert write_fold(fold_document(cp, t), tmp_path / "p.fold").checks[0].passed
    doc = json.loads((tmp_path / "p.fold").read_text())
    assert doc["file_spec"] == 1.2 and doc["frame_unit"] == "mm"
    assert doc["frame_classes"] == ["creasePattern"] and doc["file_frames"][0]["frame_classes"] == ["foldedForm"]
    e = np.array(doc["edges_vertices"])
    flat, solid = np.array(doc["vertices_coords"]), np.array(doc["file_frames"][0]["vertices_coords"])
    assert flat.shape[1] == 2 and solid.shape[1] == 3
    ids = np.array(doc["vertices_cko:tessellationVertex"])
    L2 = np.linalg.norm(flat[e[:, 0]] - flat[e[:, 1]], axis=1)
    L3 = np.linalg.norm(solid[ids[e[:, 0]]] - solid[ids[e[:, 1]]], axis=1)
    assert np.allclose(L2, L3, rtol=1e-9, atol=0)
    f = np.array(doc["faces_vertices"])
    assert len(f) == 2 * t.m * t.n
    tri = flat[f]
    assert np.all(cross2(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]) > 0)          # counter-clockwise
    a, ang, kind = (np.array(doc[k]) for k in ("edges_assignment", "edges_foldAngle", "edges_cko:kind"))
    assert set(a[kind == "valley"]) == {"V"} and set(a[(kind == "mountain") & (a != "B")]) == {"M"}
    assert np.all(ang[a == "V"] > 0) and np.all(ang[a == "M"] < 0) and np.all(ang[a == "B"] == 0)
    # the folded frame is the deployed design as one tube: the tessellation's vertices, scaled, its edges and faces
    assert np.allclose(solid, t.vertices(1).reshape(-1, 3) * scale, atol=1e-12)
    folded = doc["file_frames"][0]
    e3, f3 = np.array(folded["edges_vertices"]), np.array(folded["faces_vertices"])
    assert len(solid) == (t.m + 1) * t.n and len(e3) == 3 * t.m * t.n + t.n and len(f3) == 2 * t.m * t.n
    assert sorted(map(tuple, np.sort(e3, axis=1))) == sorted(set(map(tuple, np.sort(ids[e], axis=1))))
    assert list(folded["edges_assignment"]).count("B") == 2 * t.n                   # the end rings only


def test_fold_isometry_check_fails_on_a_distorted_frame(paper):
    t, scale = paper["fig10a"]
    doc = fold_document(crease_pattern(t, scale_mm=scale), t)
    doc["file_frames"][0]["vertices_coords"][0][2] += 1e-3
    assert not fold_isometry(doc).passed


# ------------------------------------------------------------------- split and nest
def _nearly_closed_unit():
    """One layer whose fan turns through 0.987 x 2 pi: flat, its seam tab would overlap its first cell."""
    n, a, b, c, beta = 8, 0.550205918733716, 1.0, 0.6214619884214486, 1.3977716603246113
    h, phi = zero_energy_states(Units(n, [a], [b], [c], [beta]))
    assert np.isfinite(h[0, 0])
    return Tessellation(n, np.array([b, a]), np.array([c]), np.array([beta]), h[0, :1], phi[0, :1], h[0, :1],
                        phi[0, :1])


def _flat_fan_turn(n, a, b, c, beta):
    """Turn of a layer's flat fan from the flat cell alone: ``n (pi - alpha - beta)``.

    The cell ``B_k B_{k+1} A_{k+1} A_k`` laid flat: ``B_k = 0``, ``B_{k+1} = (b, 0)``, ``A_k`` at ``c`` from
    ``B_k`` at angle ``beta``; ``A_{k+1}`` at ``c`` from ``B_{k+1}`` and ``a`` from ``A_k``, across the
    diagonal ``B_{k+1} A_k`` from ``B_k`` (convex).  The next cell starts at ``B_{k+1}`` with angle ``beta``
    to the shared crease, so each cell turns the bottom edge by ``pi - alpha - beta``, ``alpha`` the
    interior angle at ``B_{k+1}``.
    """
    Bk, Bk1, Ak = np.zeros(2), np.array([b, 0.0]), c * np.array([np.cos(beta), np.sin(beta)])
    L = np.linalg.norm(Ak - Bk1)
    u = (Ak - Bk1) / L
    along = (c * c - a * a + L * L) / (2 * L)
    across = np.sqrt(c * c - along * along) * np.array([-u[1], u[0]])
    cross = lambda v, w: v[0] * w[1] - v[1] * w[0]  # noqa: E731
    Ak1 = next(X for X in (Bk1 + along * u + across, Bk1 + along * u - across)
               if np.sign(cross(u, X - Bk1)) != np.sign(cross(u, Bk - Bk1)))
    v, w = Bk - Bk1, Ak1 - Bk1
    alpha = np.arccos(v @ w / (np.linalg.norm(v) * np.linalg.norm(w)))
    return n * (np.pi - alpha - beta)


def test_a_fan_that_would_overlap_is_split_with_tabs_and_said_so():
    t = _nearly_closed_unit()
    cp = crease_pattern(t, scale_mm=40.0)
    assert abs(cp.turn[0]) == pytest.approx(_flat_fan_turn(t.n, t.a[0], t.b[0], t.c[0], t.beta[0]), rel=1e-12)
    assert 0.98 < abs(cp.turn[0]) / (2 * np.pi) < 1                # nearly closed: the seam tab would overlap
    assert len(cp.pieces) == 2 and "split into 2 pieces" in cp.notes[0]
    _check_layout(t, cp, 40.0)
    # whole, with its seam tab, the sheet would overlap itself
    from cko.fabrication.crease_pattern import _block_layout

    P, _, _ = _block_layout(t, 0, 1, 40.0)
    cells = [shapely.Polygon([P[0, k], P[0, k + 1], P[1, k + 1], P[1, k]]) for k in range(t.n)]
    p, q = P[0, -1], P[1, -1]
    u = (q - p) / np.linalg.norm(q - p)
    nrm = np.array([u[1], -u[0]])
    tab = shapely.Polygon([p, q, q + 5 * nrm - 5 * u, p + 5 * nrm + 5 * u])
    assert max(tab.intersection(c).area for c in cells) > 1.0
    # each piece glues to the other: S1 / S2 codes on tabs and on the edges they meet
    codes = sorted(tb.code for pc in cp.pieces for tb in pc.tabs)
    assert codes == ["S1", "S2"]
    texts = [lb.text for pc in cp.pieces for lb in pc.labels]
    assert texts.count("S1") == 2 and texts.count("S2") == 2


def test_a_fan_turning_more_than_2pi_is_split():
    # not foldable (no 3D state has this flat turn), but the layout must still refuse to overlap
    n, a, b, c, beta = 12, 0.6657296288514942, 1.0, 0.4600186918086786, 1.1961919625438897
    assert (n * (np.pi - (Units(n, a, b, c, beta).alpha + beta)) / (2 * np.pi)).item() > 1.0
    t = Tessellation(n, np.array([b, a]), np.array([c]), np.array([beta]), np.array([0.5]), np.array([0.3]),
                     np.array([0.2]), np.array([0.8]))
    cp = crease_pattern(t, scale_mm=30.0, sheet_mm=(2000, 2000))
    assert len(cp.pieces) >= 2 and "split" in cp.notes[0]
    assert [c for c in cp.checks if "overlap" in c.name][0].passed


def test_pieces_are_nested_on_several_small_sheets(paper):
    t, scale = paper["fig8a"]
    cp = crease_pattern(t, scale_mm=scale, sheet_mm=(220, 160))
    assert cp.sheets >= 2
    _check_layout(t, cp, scale)


def test_a_piece_larger_than_the_sheet_is_refused_with_a_scale_that_fits(paper):
    t, _ = paper["fig10a"]
    with pytest.raises(FabricationError, match=r"piece 'sheet' is .* mm and does not fit a 420 x 297 mm sheet") as e:
        crease_pattern(t, scale_mm=20.0)
    suggested = float(re.search(r"at most ([0-9.]+) mm per unit", str(e.value)).group(1))
    assert 3.0 < suggested < 20.0
    crease_pattern(t, scale_mm=suggested)            # the suggestion fits


@pytest.mark.parametrize("kw, needle", [({"scale_mm": -1}, "'scale_mm'"), ({"tab_mm": float("nan")}, "'tab_mm'"),
                                        ({"sheet_mm": (100,)}, "'sheet_mm'"), ({"scale_mm": "big"}, "'scale_mm'")])
def test_bad_layout_options_are_refused(paper, kw, needle):
    t, _ = paper["fig12a"]
    kw = {"scale_mm": 30.0, **kw}
    with pytest.raises(FabricationError, match=needle):
        crease_pattern(t, **kw)


# ------------------------------------------------------------------ tabs and overlaps, against references
def _reference_tab(piece, e, w):
    """One glue tab the long way: the face holding edge ``e`` found by search, its centre deciding the side."""
    p, q = piece.vertices[piece.edges[e]]
    L = np.linalg.norm(q - p)
    u = (q - p) / L
    face = next(f for f, tri in enumerate(piece.faces) if set(piece.edges[e]) <= set(tri))
    centre = piece.vertices[piece.faces[face]].mean(axis=0)
    nrm = np.array([-u[1], u[0]])
    if np.dot(centre - p, nrm) > 0:
        nrm = -nrm
    w = min(w, 0.45 * L)
    return np.array([p, q, q + w * nrm - w * u, p + w * nrm + w * u])


@pytest.mark.parametrize("name", ["fig8a", "fig10a", "fig12a"])
def test_tab_polygons_are_the_tabs_built_one_at_a_time(paper, name):
    from cko.fabrication.crease_pattern import _tab_polygons

    t, scale = paper[name]
    cp = crease_pattern(t, scale_mm=scale)
    for piece in cp.pieces:
        edges = np.flatnonzero(piece.boundary)
        for w in (5.0, 1e3):                                    # the width as given, and capped at 0.45 of the edge
            np.testing.assert_allclose(_tab_polygons(piece, edges, w),
                                       [_reference_tab(piece, e, w) for e in edges], rtol=0, atol=1e-12)
        for tab in piece.tabs:                                  # the tabs laid out are such trapezoids, outside
            outside = shapely.Polygon(tab.polygon).intersection(shapely.union_all(piece.polygons()[0])).area
            assert outside <= 1e-9 * shapely.Polygon(tab.polygon).area


def test_overlaps_count_shared_area_not_shared_edges_or_corners():
    from cko.fabrication.crease_pattern import _overlaps

    square = shapely.Polygon([(0, 0), (1, 0), (1, 1), (0, 1)])
    right = shapely.Polygon([(1, 0), (2, 0), (2, 1), (1, 1)])           # shares an edge
    corner = shapely.Polygon([(1, 1), (2, 1), (2, 2)])                  # shares a corner
    assert not _overlaps([square, right, corner])
    assert _overlaps([square, shapely.affinity.translate(right, -1e-3)])      # 1e-3 of the area in common
    assert _overlaps([square, shapely.Polygon([(0.2, 0.2), (0.4, 0.2), (0.3, 0.4)])])     # one inside the other
    assert not _overlaps([square, shapely.affinity.translate(right, -1e-15)])     # rounding, not an overlap


@pytest.mark.parametrize("name", sorted(PAPER_DESIGNS))
def test_every_label_reads_upright_in_the_pattern_the_dxf_and_the_preview(paper, name, tmp_path):
    from xml.etree import ElementTree

    from cko.fabrication.exchange.previews import write_previews

    t, scale = paper[name]
    cp = crease_pattern(t, scale_mm=scale)
    labels = [lb for p in cp.pieces for lb in p.labels]
    assert labels
    angle = np.array([lb.angle for lb in labels])
    assert np.all((angle > -90.0) & (angle <= 90.0)), angle[(angle <= -90.0) | (angle > 90.0)]
    # each tab's code still runs along its tab's base (turned by 180 at most): the line is kept
    for p in cp.pieces:
        for tab in p.tabs:
            inside = [lb for lb in p.labels if lb.text == tab.code and shapely.Polygon(tab.polygon).contains(
                shapely.Point(lb.xy))]
            if not inside:                                       # left out, with a note (no room)
                assert any("left out" in note and tab.code in note for note in cp.notes)
                continue
            lb, = inside
            a, b = tab.polygon[:2]
            base = np.degrees(np.arctan2(b[1] - a[1], b[0] - a[0]))
            assert abs(((lb.angle - base) + 90.0) % 180.0 - 90.0) < 1e-9
    # the DXF as ezdxf reads it, and the SVG preview's transforms
    rotations = []
    for s in range(cp.sheets):
        path = tmp_path / f"s{s}.dxf"
        write_dxf(cp, path, sheet=s)
        rotations += [e.dxf.rotation for e in ezdxf.readfile(path).modelspace().query("TEXT")]
    assert len(rotations) == len(labels)
    assert all(-90.0 < r <= 90.0 for r in rotations)
    write_previews(cp, t, tmp_path, scale_mm=scale)
    svg = ElementTree.parse(tmp_path / "pattern.svg").getroot()
    turns = [float(m.group(1)) for e in svg.iter() if e.tag.endswith("}text")
             for m in [re.match(r"rotate\(([-0-9.e]+) ", e.get("transform") or "rotate(0 ")] if m]
    assert turns and all(-90.0 <= r < 90.0 for r in turns)          # SVG turns clockwise: -angle


@pytest.mark.parametrize("name", sorted(PAPER_DESIGNS))
def test_the_advised_scale_fits_on_the_final_layout(paper, name):
    """A refusal's "use a scale of at most S" must work as given, and so must any smaller 4-digit scale
    near it, with the tabs of every size and every sheet (the advice is found on the real layout)."""
    t, _ = paper[name]
    for sheet, tab in (((210.0, 297.0), 5.0), ((420.0, 297.0), 8.0), ((200.0, 150.0), 3.0)):
        with pytest.raises(FabricationError, match=r"at most ([0-9.]+) mm per unit") as exc:
            crease_pattern(t, scale_mm=400.0, sheet_mm=sheet, tab_mm=tab)
        advice = float(re.search(r"at most ([0-9.]+) mm per unit", str(exc.value)).group(1))
        for s in (advice, float(f"{0.99 * advice:.4g}"), float(f"{0.9 * advice:.3g}")):
            cp = crease_pattern(t, scale_mm=s, sheet_mm=sheet, tab_mm=tab)
            assert all(c.passed for c in cp.checks), (s, [c.name for c in cp.checks if not c.passed])
        with pytest.raises(FabricationError):                 # and it is the largest (4 digits) that fits
            crease_pattern(t, scale_mm=float(f"{advice * 1.01:.4g}"), sheet_mm=sheet, tab_mm=tab)


def test_a_note_names_glue_tabs_too_narrow_to_glue(paper):
    from cko.fabrication.crease_pattern import MIN_GLUE_TAB_MM

    t, scale = paper["fig12b"]                                       # inner rings: short edges, narrow tabs
    widths = {}
    for s in (scale, 0.6 * scale):
        cp = crease_pattern(t, scale_mm=s, sheet_mm=(1000.0, 1000.0))
        # each tab's reach from its base, measured here from its corners: the far edge's distance to the base
        w = []
        for p in cp.pieces:
            for tb in p.tabs:
                a, b = tb.polygon[:2]
                u = (b - a) / np.linalg.norm(b - a)
                w.append(max(abs(float(u[0] * (c - a)[1] - u[1] * (c - a)[0])) for c in tb.polygon[2:]))
        widths[s] = w
        notes = [n for n in cp.notes if "glue tab" in n]
        narrow = [x for x in w if x < MIN_GLUE_TAB_MM]
        assert bool(notes) == bool(narrow)
        if narrow:
            assert notes[0].startswith(f"{len(narrow)} glue tab(s) narrower than {MIN_GLUE_TAB_MM:g} mm")
            assert f"down to {min(narrow):.2g} mm" in notes[0]
    assert min(widths[0.6 * scale]) < MIN_GLUE_TAB_MM <= min(widths[scale])       # both cases are exercised
