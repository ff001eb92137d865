"""Labels a person can read: inside one facet or tab each, clear of every crease, cut and other label, upright,
2.5 mm tall where there is room (smaller with a note where there is not), and the pattern's check catching a
label moved onto a crease.  The boxes are rebuilt here from the labels' text, height, angle and the box model
(LABEL_ADVANCE x height per character), and tested with shapely against the pieces' own edges."""

import math

import numpy as np
import pytest
import shapely
from common import PAPER_DESIGNS

import cko
from cko.fabrication.labels import LABEL_ADVANCE, LABEL_HEIGHT_MM, LABEL_MIN_HEIGHT_MM, Label, label_problems


def _box(lb):
    w, h = LABEL_ADVANCE * lb.height * len(lb.text), lb.height
    a = math.radians(lb.angle)
    u, v = np.array([math.cos(a), math.sin(a)]) * w / 2, np.array([-math.sin(a), math.cos(a)]) * h / 2
    c = np.asarray(lb.xy)
    return shapely.Polygon([c - u - v, c + u - v, c + u + v, c - u + v])


@pytest.fixture(scope="module")
def patterns():
    return {name: cko.crease_pattern(cko.solve(s).tessellation, scale_mm=s["fabrication"]["scale_mm"])
            for name, s in PAPER_DESIGNS.items()}


@pytest.mark.parametrize("name", sorted(PAPER_DESIGNS))
def test_every_label_sits_in_one_facet_or_tab_clear_of_creases_cuts_and_labels(patterns, name):
    cp = patterns[name]
    assert cp.checks[-1].name.startswith("labels clear of creases") and cp.checks[-1].passed
    for p in cp.pieces:
        boxes = [_box(lb) for lb in p.labels]
        regions = list(shapely.polygons(p.vertices[p.faces])) + [shapely.Polygon(t.polygon) for t in p.tabs]
        edges = shapely.linestrings(p.vertices[p.edges])
        for lb, box in zip(p.labels, boxes):
            assert -90.0 < lb.angle <= 90.0
            assert LABEL_MIN_HEIGHT_MM <= lb.height <= LABEL_HEIGHT_MM
            assert sum(r.contains(box) for r in regions) == 1, lb             # inside exactly one region
            assert not np.any(shapely.intersects(edges, box)), lb           # no crease or cut through it
        for i in range(len(boxes)):
            for j in range(i):
                assert boxes[i].distance(boxes[j]) > 0, (p.labels[i], p.labels[j])
    # every piece is named, every tab carries its code (unless a note says it was left out)
    texts = [lb.text for p in cp.pieces for lb in p.labels]
    for p in cp.pieces:
        assert p.name in texts or any(p.name in note for note in cp.notes)
        for t in p.tabs:
            assert t.code in [lb.text for lb in p.labels] or any(t.code in note for note in cp.notes)


@pytest.mark.parametrize("name", sorted(PAPER_DESIGNS))
def test_labels_are_full_size_where_there_is_room_and_a_note_says_where_not(patterns, name):
    cp = patterns[name]
    small = [lb for p in cp.pieces for lb in p.labels if lb.height < LABEL_HEIGHT_MM]
    noted = [n for n in cp.notes if "smaller than" in n]
    assert bool(small) == bool(noted)
    if small:
        assert noted[0].startswith(f"{len(small)} label(s)")


def test_a_larger_scale_prints_every_label_full_size():
    s = PAPER_DESIGNS["fig8a"]
    cp = cko.crease_pattern(cko.solve(s).tessellation, scale_mm=3 * s["fabrication"]["scale_mm"],
                            sheet_mm=(2000.0, 2000.0))
    assert all(lb.height == LABEL_HEIGHT_MM for p in cp.pieces for lb in p.labels)
    assert not [n for n in cp.notes if "label" in n] and cp.checks[-1].passed


def test_the_check_catches_a_label_on_a_crease_or_on_another(patterns):
    cp = patterns["fig8a"]
    p = cp.pieces[0]
    assert label_problems(cp.pieces) == 0
    saved = list(p.labels)
    try:
        a, b = p.vertices[p.edges[np.flatnonzero(~p.boundary)[0]]]
        p.labels.append(Label("XX", (a + b) / 2, 1.0, 0.0))                       # on an inner crease
        assert label_problems(cp.pieces) >= 1
        p.labels[:] = saved + [Label(saved[0].text, saved[0].xy, saved[0].height, saved[0].angle)]   # twice
        assert label_problems(cp.pieces) >= 2
        p.labels[:] = saved + [Label("far", np.array([-500.0, -500.0]), 1.0, 0.0)]  # off the piece
        assert label_problems(cp.pieces) == 1
    finally:
        p.labels[:] = saved
