"""Files of the folded state of designs folded flat (h2 = 0, the paper's default): every crease keeps its
deployed assignment (mountains -180 degrees, valleys +180), in the pattern, the DXF re-read with ezdxf and the
FOLD file, whose one-sheet crease pattern satisfies Maekawa's theorem at every interior vertex."""

import os
from collections import Counter

import ezdxf
import numpy as np
import pytest

import cko
from cko.bench.problems import FIG8A, FIG10A, FIG10C, surface_spec
from cko.design.mesh import EDGE_KINDS, facet_mesh
from cko.fabrication.exchange.dxf import write_dxf
from cko.fabrication.exchange.fold import fold_document

SCALE = 20.0
SHEET = (2000.0, 2000.0)
DESIGNS = {"fig10a sheet": surface_spec("f10a", FIG10A, 3, 8, developable=True),
           "fig10c sheet": surface_spec("f10c", FIG10C, 2, 6, developable=True),
           "fig8a strips": surface_spec("f8a", FIG8A, 3, 8)}


@pytest.fixture(scope="module", params=sorted(DESIGNS))
def design(request):
    t = cko.solve(DESIGNS[request.param]).tessellation
    assert np.all(t.h2 == 0)                                # folded flat: the case the sign is lost in
    patterns = {s: cko.crease_pattern(t, scale_mm=SCALE, states=s, sheet_mm=SHEET) for s in (1, 2)}
    return request.param, t, patterns


def test_every_crease_keeps_its_deployed_assignment_folded_flat(design):
    _, t, cp = design
    for deployed, folded in zip(cp[1].pieces, cp[2].pieces):
        a1, a2 = deployed.assignment, folded.assignment
        assert np.array_equal(a1, a2)
        assert {"M", "V"} <= set(a2)
        inside = ~folded.boundary
        np.testing.assert_allclose(np.abs(folded.fold_angle[inside]), 180.0, atol=1e-6)
        assert np.array_equal(np.sign(folded.fold_angle[inside]), np.sign(deployed.fold_angle[inside]))
        assert np.array_equal(deployed.crease_assignment, folded.crease_assignment)     # tab bases too
    # the facet mesh the solids use: the same signs, Kresling's (mountains negative, valleys positive)
    m1, m2 = facet_mesh(t, 1), facet_mesh(t, 2)
    inner = np.isfinite(m1.fold_angle)
    assert np.array_equal(np.sign(m1.fold_angle[inner]), np.sign(m2.fold_angle[inner]))
    assert np.all(m2.fold_angle[m2.kind == EDGE_KINDS.index("valley")] > 0)
    assert np.all(m2.fold_angle[m2.kind == EDGE_KINDS.index("mountain")] < 0)


def test_the_folded_dxf_has_its_valley_layer(design, tmp_path):
    _, _, cp = design
    counts = {}
    for s in (1, 2):
        path = os.path.join(tmp_path, f"state{s}.dxf")
        write_dxf(cp[s], path, sheet=0)
        msp = ezdxf.readfile(path).modelspace()
        counts[s] = Counter(e.dxf.layer for e in msp if e.dxftype() in ("LINE", "LWPOLYLINE")
                            and e.dxf.layer in ("MOUNTAIN", "VALLEY"))
    assert counts[2]["VALLEY"] > 0 and counts[2] == counts[1]


def test_the_folded_fold_file_has_its_valleys_and_maekawa_holds(design):
    name, t, cp = design
    docs = {s: fold_document(cp[s], t, states=s) for s in (1, 2)}
    assign = {s: np.asarray(d["edges_assignment"]) for s, d in docs.items()}
    angle = np.asarray(docs[2]["edges_foldAngle"])
    assert np.array_equal(assign[1], assign[2]) and np.sum(assign[2] == "V") > 0
    np.testing.assert_allclose(angle[assign[2] == "V"], 180.0, atol=1e-6)
    np.testing.assert_allclose(angle[assign[2] == "M"], -180.0, atol=1e-6)
    # Maekawa: at an interior vertex of a flat-folded crease pattern, |#M - #V| = 2
    E = np.asarray(docs[2]["edges_vertices"])
    on_boundary = np.zeros(len(docs[2]["vertices_coords"]), bool)
    on_boundary[E[assign[2] == "B"].ravel()] = True
    interior = np.flatnonzero(~on_boundary)
    # one sheet: the inner rings' vertices but the seam's, (m - 1)(n - 1); strips: every vertex on an outline
    assert len(interior) == ((t.m - 1) * (t.n - 1) if name.endswith("sheet") else 0)
    for v in interior:
        at = assign[2][np.any(E == v, axis=1)]
        assert abs(int(np.sum(at == "M")) - int(np.sum(at == "V"))) == 2, (v, at)
