"""The labels of a crease pattern: placed where they can be read, and the check that they can.

A label is one line of text centred on its point (the DXF's TEXT middle-centre,
the SVG's ``text-anchor`` middle and ``dominant-baseline`` middle), turned by its
angle.  Its *box* (:func:`label_box`) is ``LABEL_ADVANCE x height`` per
character wide and ``height`` tall: wider than the DXF's STANDARD font and a
sans-serif's average glyph, so the text lies inside it.

Placement (:func:`place_labels`): a piece's name and the code on an edge that a
tab glues onto go inside one facet each, the tab codes inside their tabs.  A
facet is bounded by creases and cuts, so a box inside one crosses no crease;
each box keeps :data:`LABEL_CLEARANCE_MM` from its facet's (or tab's) edges
and from every box placed before it.  Labels are :data:`LABEL_HEIGHT_MM` tall
where that fits, else the tallest height that does, down to
:data:`LABEL_MIN_HEIGHT_MM` (a note says how many and how small); a label with
no room even then is left out (a note names it).  :func:`label_problems`
counts, independently of the placement, the boxes that cross an edge of their
piece, leave its outline or overlap another box: the pattern's check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from .. import tolerances as tol

__all__ = ["Label", "label_box", "label_boxes", "place_labels", "label_problems", "LABEL_HEIGHT_MM", "LABEL_MIN_HEIGHT_MM",
           "LABEL_ADVANCE", "LABEL_CLEARANCE_MM"]

#: Text height of every label where it fits, mm: readable on a printed or cut sheet.
LABEL_HEIGHT_MM = 2.5
#: The smallest height a label is shrunk to before it is left out, mm.
LABEL_MIN_HEIGHT_MM = 0.8
#: Width of a character's box as a fraction of the text height (CAD fonts ~0.6-0.7, sans-serif ~0.55).
LABEL_ADVANCE = 0.8
#: Clear space kept between a label's box and its facet's or tab's edges and the other labels, mm.
LABEL_CLEARANCE_MM = 0.3
#: Heights tried, as fractions of :data:`LABEL_HEIGHT_MM`, tallest first (down to the minimum).
_SHRINK = 0.85
#: Offsets from the edge tried per height, as steps of half the label height.
_OFFSET_STEPS = 12
#: How far inside the clear space a box is first tried, mm: off its boundary, where containment is rounding's.
_INSET_MM = 0.5 * LABEL_CLEARANCE_MM


@dataclass(frozen=True)
class Label:
    """Text for the NOTES layer: ``text`` at ``xy`` (mm), ``height`` mm, ``angle`` degrees."""

    text: str
    xy: np.ndarray
    height: float
    angle: float = 0.0


def label_box(label):
    """The box of ``label`` (module docstring): a shapely Polygon, mm."""
    return label_boxes([label])[0]


def label_boxes(labels):
    """The boxes of ``labels`` (module docstring): an array of shapely Polygons, mm, made at once."""
    if not len(labels):
        return np.empty(0, object)
    h = np.array([lb.height for lb in labels], float)
    w = LABEL_ADVANCE * h * np.array([max(len(lb.text), 1) for lb in labels], float)
    a = np.radians([lb.angle for lb in labels])
    u = np.stack([np.cos(a), np.sin(a)], axis=1)
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    c = np.array([np.asarray(lb.xy, float) for lb in labels])
    su, sv = (w / 2)[:, None] * u, (h / 2)[:, None] * v
    return shapely.polygons(np.stack([c - su - sv, c + su - sv, c + su + sv, c - su + sv], axis=1))


def _heights():
    """The heights tried, mm: :data:`LABEL_HEIGHT_MM` first, then ``_SHRINK`` times less each, down to
    :data:`LABEL_MIN_HEIGHT_MM`."""
    count = int(math.floor(math.log(LABEL_MIN_HEIGHT_MM / LABEL_HEIGHT_MM) / math.log(_SHRINK))) + 1
    return [LABEL_HEIGHT_MM * _SHRINK ** k for k in range(count)]


def _candidates(texts, corners, bases, angles):
    """Every candidate box of labels ``texts`` (L,) in convex polygons ``corners`` (L, k, 2) (mm; a triangle
    may repeat its first corner), along ``angles`` (L,) degrees, from the lines through ``bases`` (L, 2).

    Candidate ``(h, k)`` has height ``_heights()[h]`` and its long edge nearer the base line at offset
    ``s0[h, k]``.  The clear space is the polygon's half-planes moved in by :data:`LABEL_CLEARANCE_MM`; on
    the line at offset ``s`` each half-plane bounds the coordinate ``t`` along the text from one side (or,
    parallel to it, holds or not), so the clear stretch of the box's bottom and top edges is a closed form,
    every candidate of every label at once.  The polygon being convex, the box lies in the clear space iff
    both long edges do; it is centred in what both allow.

    Returns
    -------
    ok : (L, H, K) bool
        The box fits.
    centre : (L, H, K, 2)
        Its centre, mm.
    u, heights
        The text directions (L, 2) and the heights (H,).
    """
    P = np.asarray(corners, float)
    base = np.asarray(bases, float)
    a = np.radians(np.asarray(angles, float))
    u = np.stack([np.cos(a), np.sin(a)], axis=1)
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    centre = P.mean(axis=1)
    n = np.where((np.sum((centre - base) * n, axis=1) < 0)[:, None], -n, n)
    E = np.roll(P, -1, axis=1) - P
    length = np.linalg.norm(E, axis=2)
    edge = length > 0                                            # a repeated corner closes no side
    m = np.stack([-E[..., 1], E[..., 0]], axis=2) / np.where(edge, length, 1.0)[..., None]
    m = np.where((np.sum((centre[:, None] - P) * m, axis=2) < 0)[..., None], -m, m)       # inward unit normals
    mu, mn = np.sum(m * u[:, None], axis=2), np.sum(m * n[:, None], axis=2)                 # (L, k)
    r0 = LABEL_CLEARANCE_MM + np.sum(m * (P - base[:, None]), axis=2)
    parallel = mu * mu <= tol.SEGMENT_PARALLEL_RTOL
    heights = np.array(_heights())
    s0 = LABEL_CLEARANCE_MM + _INSET_MM + np.arange(_OFFSET_STEPS)[None, :] * heights[:, None] / 2   # (H, K)
    lines = np.stack([s0, s0 + heights[:, None]])                                                      # (2, H, K)
    X = (slice(None), slice(None), None, None, None)
    r = r0[X] - lines[None, None] * mn[X]                     # (L, k, 2, H, K): half-plane i: mu_i t >= r_i
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = r / np.where(parallel, 1.0, mu)[X]
    lower, upper = (edge & ~parallel & (mu > 0))[X], (edge & ~parallel & (mu < 0))[X]
    lo = np.where(lower, bound, -np.inf).max(axis=1).max(axis=1) + _INSET_MM                          # (L, H, K)
    hi = np.where(upper, bound, np.inf).min(axis=1).min(axis=1) - _INSET_MM
    blocked = np.any((edge & parallel)[X] & (r > 0), axis=(1, 2))
    width = LABEL_ADVANCE * np.array([max(len(t), 1) for t in texts], float)[:, None, None] * heights[None, :, None]
    ok = (hi - lo >= width) & ~blocked
    mid = base[:, None, None] + (0.5 * (lo + hi))[..., None] * u[:, None, None] \
        + (s0 + heights[:, None] / 2)[None, :, :, None] * n[:, None, None]
    return ok, mid, u, heights


def _fit_all(texts, corners, bases, angles):
    """The tallest fitting :class:`Label` of each text (nearest its base line among those), or None
    (:func:`_candidates`)."""
    if not len(texts):
        return []
    ok, mid, _, heights = _candidates(texts, corners, bases, angles)
    flat = ok.reshape(len(texts), -1)
    first = np.argmax(flat, axis=1)
    out = []
    for i, j in enumerate(first):
        if not flat[i, j]:
            out.append(None)
            continue
        h, k = divmod(int(j), ok.shape[2])
        out.append(Label(texts[i], mid[i, h, k], float(heights[h]), float(angles[i])))
    return out


def _fit(text, corners, base, angle, taken):
    """The tallest :class:`Label` of ``text`` in the polygon ``corners`` also clear of the ``taken`` boxes
    (shapely polygons) by :data:`LABEL_CLEARANCE_MM`, or None."""
    ok, mid, _, heights = _candidates([text], [corners], [base], [angle])
    for h, k in zip(*np.nonzero(ok[0])):                       # tallest first, then nearest the base line
        lb = Label(text, mid[0, h, k], float(heights[h]), float(angle))
        if not any(label_box(lb).distance(b) < LABEL_CLEARANCE_MM for b in taken):
            return lb
    return None


def _direction(p, q):
    """Degrees of the lines ``p -> q`` (rows)."""
    d = np.asarray(q, float) - np.asarray(p, float)
    return np.degrees(np.arctan2(d[..., 1], d[..., 0]))


def _padded(polygons):
    """Polygons of 3 or 4 corners as one ``(L, 4, 2)`` array, a triangle repeating its first corner."""
    return np.array([np.concatenate([p, p[:1]]) if len(p) == 3 else p for p in map(np.asarray, polygons)],
                    float).reshape(-1, 4, 2)


def place_labels(pieces, edge_codes, face_of, upright):
    """Place the labels of ``pieces`` (module docstring), in place (``piece.labels``); return the notes.

    Parameters
    ----------
    pieces : list of Piece
        Their ``tabs`` made; ``labels`` empty.
    edge_codes : callable
        ``edge_codes(piece)``: ``[(edge, code), ...]``, the boundary edges of the piece that a tab glues onto
        and the tab's code.
    face_of : callable
        ``face_of(piece, edges)``: the facet of each boundary edge.
    upright : callable
        Degrees to the upright text angle (``(-90, 90]``).

    Returns
    -------
    list of str
    """
    shrunk, dropped = [], []
    for p in pieces:
        placed, what = [], []
        tri = p.vertices[p.faces]
        # the tab codes, in their tabs (tabs do not overlap each other or the facets)
        tabs = [t.polygon for t in p.tabs]
        if tabs:
            poly = _padded(tabs)
            placed += _fit_all([t.code for t in p.tabs], poly, poly[:, 0],
                               [upright(a) for a in _direction(poly[:, 0], poly[:, 1])])
            what += [f"tab code {t.code!r}" for t in p.tabs]
        # the codes on the edges tabs glue onto, each in the edge's facet; a second label in one facet is
        # placed clear of the first (labels in different facets are twice the clearance apart)
        codes = edge_codes(p)
        faces = face_of(p, np.array([e for e, _ in codes], int)) if codes else np.empty(0, int)
        if codes:
            ends = p.vertices[p.edges[[e for e, _ in codes]]]
            fits = _fit_all([c for _, c in codes], _padded(tri[faces]), ends[:, 0],
                            [upright(a) for a in _direction(ends[:, 0], ends[:, 1])])
            held = {}                                           # facet -> the labels placed in it
            for (e, code), f, lb, (a, b) in zip(codes, faces, fits, ends):
                if f in held and lb is not None:
                    boxes = list(label_boxes(held[f]))
                    if any(label_box(lb).distance(x) < LABEL_CLEARANCE_MM for x in boxes):
                        lb = _fit(code, _padded([tri[f]])[0], a, upright(float(_direction(a, b))), boxes)
                if lb is not None:
                    held.setdefault(f, []).append(lb)
                placed.append(lb)
                what.append(f"edge code {code!r}")
        placed.append(_name_label(p, tri, held if codes else {}, upright))
        what.append(f"the name {p.name!r}")
        for lb, w in zip(placed, what):
            if lb is None:
                dropped.append(f"{w} of {p.name}")
                continue
            p.labels.append(lb)
            if lb.height < LABEL_HEIGHT_MM:                    # the first height tried is exactly that
                shrunk.append(lb.height)
    notes = []
    if shrunk:
        notes.append(f"{len(shrunk)} label(s) smaller than {LABEL_HEIGHT_MM:g} mm (down to {min(shrunk):.2g} mm) to "
                     "fit their facets or tabs: a larger scale prints them full size")
    if dropped:
        notes.append(f"no room for {len(dropped)} label(s) even at {LABEL_MIN_HEIGHT_MM:g} mm, left out: "
                     + ", ".join(dropped[:5]) + (" ..." if len(dropped) > 5 else ""))
    return notes


def _name_label(p, tri, held, upright):
    """The piece's name along the longest edge of a facet: the facet without a label nearest the middle of
    the piece where it is full height, else where it is tallest (the nearer of equals); where no free facet
    has room, a facet with labels (``held``: facet -> its labels), clear of them."""
    order = np.argsort(np.linalg.norm(tri.mean(axis=1) - tri.mean(axis=(0, 1)), axis=1), kind="stable")
    k = np.argmax(np.linalg.norm(np.roll(tri, -1, axis=1) - tri, axis=2), axis=1)
    rows = np.arange(len(tri))
    a, b = tri[rows, k], tri[rows, (k + 1) % 3]
    free = np.array([f for f in order if f not in held], int)
    found = []
    if free.size:
        fits = _fit_all([p.name] * len(free), _padded(tri[free]), a[free],
                        [upright(x) for x in _direction(a[free], b[free])])
        found = [lb for lb in fits if lb is not None]
        if found and max(lb.height for lb in found) == LABEL_HEIGHT_MM:
            return max(found, key=lambda lb: lb.height)               # max keeps the first of the tallest
    for f in (f for f in order if f in held):
        lb = _fit(p.name, _padded([tri[f]])[0], a[f], upright(float(_direction(a[f], b[f]))),
                  list(label_boxes(held[f])))
        if lb is not None:
            found.append(lb)
            if lb.height == LABEL_HEIGHT_MM:
                break
    return max(found, key=lambda lb: lb.height) if found else None


def label_problems(pieces):
    """How many labels cannot be read cleanly: boxes (:func:`label_box`) that cross or touch an edge of their
    piece (a crease, a cut or a tab's outline), leave the piece's outline with its tabs, or come closer than
    half :data:`LABEL_CLEARANCE_MM` to another label's box.  0 for a readable pattern."""
    bad = 0
    for p in pieces:
        if not p.labels:
            continue
        boxes = label_boxes(p.labels)
        edges = shapely.linestrings(p.vertices[p.edges])
        if p.tabs:
            edges = np.concatenate([edges, shapely.linearrings(np.array([t.polygon for t in p.tabs], float))])
        tree = shapely.STRtree(edges)
        hits = np.zeros(len(boxes), bool)
        i, _ = tree.query(boxes, predicate="intersects")
        hits[i] = True
        outline = p.outline()
        hits |= ~shapely.covered_by(boxes, outline)
        grown = shapely.buffer(boxes, LABEL_CLEARANCE_MM / 4, join_style="mitre")
        a, b = shapely.STRtree(grown).query(grown, predicate="intersects")
        hits[a[a != b]] = True
        bad += int(hits.sum())
    return bad
