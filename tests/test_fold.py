"""cko.fabrication.exchange.fold on its own: the FOLD object against the pattern and the 3D geometry it
comes from, and the isometry check against damage."""

import copy
import io
import json

import numpy as np
import pytest

import cko
from cko.design.mesh import LazyGeometry
from cko.errors import VerificationError
from cko.fabrication.exchange.fold import SHEET_GAP_MM, fold_document, fold_isometry, write_fold

SPEC = {"name": "bilayer", "kind": "energy", "n": 8,
        "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}, {"h1": 0.6, "h2": 0.2, "barrier": 2e-3}]}
SCALE = 40.0


def _components(nv, edges):
    """Connected components of the graph of ``nv`` vertices and ``edges``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    return connected_components(coo_matrix((np.ones(len(edges)), edges.T), shape=(nv, nv)), directed=False)[0]


@pytest.fixture(scope="module")
def design():
    t = cko.solve(SPEC).tessellation
    return t, cko.crease_pattern(t, scale_mm=SCALE, sheet_mm=(200.0, 150.0))


@pytest.mark.parametrize("states", [1, 2])
def test_the_document_is_the_pattern_and_the_tessellation(design, states):
    t, cp = design
    doc = fold_document(cp, t, states=states)
    folded = doc["file_frames"][0]
    V2, V3 = np.asarray(doc["vertices_coords"]), np.asarray(folded["vertices_coords"])
    E = np.asarray(doc["edges_vertices"])
    assert doc["file_spec"] == 1.2 and doc["frame_unit"] == folded["frame_unit"] == "mm"
    assert "creasePattern" in doc["frame_classes"] and "foldedForm" in folded["frame_classes"]
    assert len(V2) == sum(len(p.vertices) for p in cp.pieces)
    assert len(E) == len(doc["edges_assignment"]) == len(doc["edges_foldAngle"]) == sum(len(p.edges) for p in cp.pieces)
    # the 3D frame is the tessellation of that state, in mm: its vertices, one connected tube
    ids = np.asarray(doc["vertices_cko:tessellationVertex"])
    np.testing.assert_allclose(V3, t.vertices(states).reshape(-1, 3) * SCALE, atol=1e-9)
    assert len(V3) == (t.m + 1) * t.n and len(folded["faces_vertices"]) == 2 * t.m * t.n
    assert _components(len(V3), np.asarray(folded["edges_vertices"])) == 1
    # the 2D frame is the pieces' layout, sheets side by side
    offsets = np.concatenate([np.full(len(p.vertices), p.sheet * (cp.sheet_mm[0] + SHEET_GAP_MM)) for p in cp.pieces])
    np.testing.assert_allclose(V2[:, 0] - offsets, np.concatenate([p.vertices[:, 0] for p in cp.pieces]), atol=0)
    # every 2D edge has its design length (b, c or d times the scale) and keeps it in 3D
    L2 = np.linalg.norm(V2[E[:, 0]] - V2[E[:, 1]], axis=1)
    L3 = np.linalg.norm(V3[ids[E[:, 0]]] - V3[ids[E[:, 1]]], axis=1)
    design_length = np.concatenate([p.design_length for p in cp.pieces])
    np.testing.assert_allclose(L2, design_length, rtol=1e-9)
    np.testing.assert_allclose(L3, design_length, rtol=1e-9)


def test_fold_angles_agree_with_the_assignment_and_the_3d_frame(design):
    t, cp = design
    doc = fold_document(cp, t)
    assign = np.asarray(doc["edges_assignment"])
    angle = np.asarray(doc["edges_foldAngle"])
    assert set(assign) <= {"M", "V", "F", "B"} and {"M", "V"} <= set(assign)
    assert np.all(angle[assign == "M"] < 0) and np.all(angle[assign == "V"] > 0)
    assert np.all(angle[assign == "B"] == 0)
    # the folded frame's own creases: an independent dihedral, the angle between the two faces' normals
    folded = doc["file_frames"][0]
    assign, angle = np.asarray(folded["edges_assignment"]), np.asarray(folded["edges_foldAngle"])
    assert {"M", "V"} <= set(assign) and np.all(angle[assign == "B"] == 0)
    V3 = np.asarray(folded["vertices_coords"])
    faces = np.asarray(folded["faces_vertices"])
    normals = np.cross(V3[faces[:, 1]] - V3[faces[:, 0]], V3[faces[:, 2]] - V3[faces[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    by_edge = {}
    for f, tri in enumerate(faces):
        for k in range(3):
            by_edge.setdefault(frozenset((tri[k], tri[(k + 1) % 3])), []).append(f)
    E = np.asarray(folded["edges_vertices"])
    for e in np.flatnonzero(assign != "B"):
        f, g = by_edge[frozenset(E[e])]
        dihedral = np.degrees(np.arccos(np.clip(normals[f] @ normals[g], -1, 1)))
        assert abs(abs(angle[e]) - dihedral) < 1e-6


def test_isometry_measures_the_damage(design):
    t, cp = design
    doc = fold_document(cp, t)
    assert fold_isometry(doc).passed and fold_isometry(doc).value < 1e-12
    bad = copy.deepcopy(doc)
    E = np.asarray(doc["file_frames"][0]["edges_vertices"])               # edge 0 of the folded tube
    V3 = np.asarray(bad["file_frames"][0]["vertices_coords"])
    v = E[0, 1]
    before = np.linalg.norm(V3[E[0, 0]] - V3[v])
    V3[v] += 1e-3 * (V3[v] - V3[E[0, 0]]) / before                     # edge 0 longer by 1 um
    bad["file_frames"][0]["vertices_coords"] = V3.tolist()
    check = fold_isometry(bad)
    assert not check.passed and check.value >= 1e-3 / (before + 1e-3) * 0.999
    bad = copy.deepcopy(doc)
    bad["file_frames"][0]["edges_vertices"] = bad["file_frames"][0]["edges_vertices"][1:]
    assert fold_isometry(bad).value == np.inf                             # not the same edges: never isometric
    bad = copy.deepcopy(doc)
    bad["vertices_cko:tessellationVertex"][0] = (bad["vertices_cko:tessellationVertex"][0] + 1) % (t.m * t.n)
    assert fold_isometry(bad).value == np.inf                             # a vertex glued to the wrong one


def test_write_fold_reads_back_what_it_wrote(design, tmp_path):
    t, cp = design
    geometry = LazyGeometry(t)
    doc = fold_document(cp, t, states=2, title="cko bilayer", geometry=geometry)
    w = write_fold(doc, tmp_path / "pattern.fold")
    assert w.paths == [str(tmp_path / "pattern.fold")] and [c.passed for c in w.checks] == [True]
    assert json.loads((tmp_path / "pattern.fold").read_text()) == json.loads(json.dumps(doc))
    stream = io.StringIO()
    json.dump(doc, stream)                                  # the streaming (pure Python) encoder: the same text
    assert (tmp_path / "pattern.fold").read_text() == stream.getvalue()


def test_write_fold_refuses_a_document_that_does_not_fold(design, tmp_path):
    t, cp = design
    doc = fold_document(cp, t)
    doc["file_frames"][0]["vertices_coords"][0][2] += 1.0
    with pytest.raises(VerificationError, match="FOLD frames isometric"):
        write_fold(doc, tmp_path / "pattern.fold")
    assert list(tmp_path.iterdir()) == []
