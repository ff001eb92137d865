"""Laser-cutter DXF of a crease pattern (ezdxf), written and then verified by re-reading.

One file per sheet: DXF R2010, ``$INSUNITS = 4`` (mm), ``$MEASUREMENT = 1``.
Layers and explicit entity colours (ACI) by profile; geometry is LINE and
closed LWPOLYLINE only, linetype CONTINUOUS, lineweight 0 (hairline); labels
are TEXT on NOTES, which is not for the laser.  A perforated crease is real
short LINE segments (laser software ignores linetypes): bridges of exactly
``bridge_mm``, cuts of about ``cut_mm`` adjusted so the first and last cut end
exactly ``vertex_margin_mm`` from the crease's vertices.

After writing, the file is re-read and verified (:func:`verify_dxf`): units,
layers and colours, every crease on its layer with its design length times
the scale to :data:`cko.tolerances.DXF_LENGTH_ATOL_MM`, outlines closed and
simple, creases inside their outline, no segment drawn twice, everything on
the sheet.  A file that fails is deleted and :class:`~cko.errors.VerificationError`
raised.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

import ezdxf
import numpy as np
import shapely

from ... import tolerances as tol
from ...check import Check, failed, tagged
from ..crease_pattern import MIN_FEATURE, MIN_FEATURE_MM, _ceil, _floor
from ...errors import FabricationError, VerificationError
from ...files import atomic_path
from ...inputs import positive_number, shorten
from .formats import Written

__all__ = ["COLOUR_PROFILES", "DxfOptions", "write", "write_dxf", "verify_dxf", "perforation", "check_cuttable",
           "kerf_problem"]

#: ACI colours per layer.  ``standard``: red mountain, blue valley (ORIPA,
#: Origami Simulator), white/black cut.  ``red-cut``: for shops whose laser
#: driver cuts red: cut red, mountain blue, valley green.
COLOUR_PROFILES = {
    "standard": {"CUT": 7, "MOUNTAIN": 1, "VALLEY": 5, "NOTES": 8},
    "red-cut": {"CUT": 1, "MOUNTAIN": 5, "VALLEY": 3, "NOTES": 8},
}
_LAYER_OF = {"M": "MOUNTAIN", "V": "VALLEY", "F": "NOTES"}


@dataclass(frozen=True)
class DxfOptions:
    """Options of the DXF writer (all lengths mm).

    Parameters
    ----------
    crease : {"line", "perforated"}
        ``line``: each crease one LINE (for scoring); ``perforated``: cut/bridge segments.
    cut_mm, bridge_mm : float
        Perforation cut and bridge lengths (defaults 1.0 / 1.0 mm: a starting
        point, calibrate on the stock); at least
        :data:`cko.fabrication.crease_pattern.MIN_FEATURE_MM`, and with a kerf the bridge
        must be wider than it (the beam burns ``kerf / 2`` off each end).
    vertex_margin_mm : float
        Perforation cuts stay this far from the crease's vertices.
    kerf_mm : float
        Laser kerf; closed outlines are offset outward by ``kerf / 2`` (0 for
        paper).  :func:`write_dxf` refuses a kerf the pattern cannot take
        (:func:`kerf_problem`) and says the largest that it can.
    colours : str or dict
        A name in :data:`COLOUR_PROFILES` or a mapping layer -> ACI colour.

    Every length is a number of mm checked by
    :func:`cko.inputs.positive_number` (at most 100 m).
    """

    crease: str = "line"
    cut_mm: float = 1.0
    bridge_mm: float = 1.0
    vertex_margin_mm: float = 1.0
    kerf_mm: float = 0.0
    colours: object = "standard"

    def __post_init__(self):
        if not isinstance(self.crease, str) or self.crease not in ("line", "perforated"):
            raise FabricationError(f"DXF option 'crease' must be 'line' or 'perforated', got {shorten(self.crease)}")
        for name in ("cut_mm", "bridge_mm"):
            object.__setattr__(self, name, positive_number(getattr(self, name), name, at_least=MIN_FEATURE,
                                                           prefix="DXF option"))
        for name in ("vertex_margin_mm", "kerf_mm"):
            object.__setattr__(self, name, positive_number(getattr(self, name), name, allow_zero=True,
                                                           prefix="DXF option"))
        if self.crease == "perforated" and self.kerf_mm >= self.bridge_mm:
            raise FabricationError(f"DXF option 'bridge_mm' = {self.bridge_mm:g} is not wider than the kerf "
                                   f"(kerf_mm = {self.kerf_mm:g}): the beam would burn the bridges away and cut the "
                                   f"creases through; use bridges wider than {self.kerf_mm:g} mm or a smaller kerf")
        self.colour_map()

    def colour_map(self):
        """Layer -> ACI colour."""
        c = self.colours
        if isinstance(c, str):
            if c not in COLOUR_PROFILES:
                raise FabricationError(f"DXF option 'colours' must be one of {sorted(COLOUR_PROFILES)} or a "
                                       f"mapping of layers to ACI colours, got {shorten(c)}")
            return dict(COLOUR_PROFILES[c])
        out = dict(COLOUR_PROFILES["standard"])
        if not isinstance(c, Mapping):
            raise FabricationError(f"DXF option 'colours' must be one of {sorted(COLOUR_PROFILES)} or a mapping of "
                                   f"layers to ACI colours, got {shorten(c)}")
        for layer, aci in c.items():
            if layer not in out or isinstance(aci, bool) or not isinstance(aci, int) or not 1 <= aci <= 255:
                raise FabricationError(f"DXF option 'colours': {shorten(layer)}: {shorten(aci)} is not a layer "
                                       f"({', '.join(out)}) with an ACI colour 1..255")
            out[layer] = aci
        return out


def perforation(p, q, *, cut_mm, bridge_mm, margin_mm):
    """Cut segments of a perforated crease from ``p`` to ``q`` (mm): ``(k, 2, 2)``.

    Bridges are exactly ``bridge_mm``; ``k = max(1, round((span + bridge) /
    (cut + bridge)))`` cuts share ``span = |pq| - 2 margin`` so the first
    starts and the last ends exactly ``margin_mm`` from the vertices.

    Raises
    ------
    FabricationError
        The crease is too short to keep ``margin_mm`` clear at both ends.
    """
    p, q = np.asarray(p, float), np.asarray(q, float)
    L = float(np.linalg.norm(q - p))
    span = L - 2.0 * margin_mm
    if span <= 0.0:
        raise FabricationError(f"a crease of {L:.3f} mm is too short to perforate with {margin_mm:g} mm clear of "
                               "each vertex: use a smaller vertex margin, a larger scale or crease style 'line'")
    k = max(1, int(round((span + bridge_mm) / (cut_mm + bridge_mm))))
    if k > 1 and span - (k - 1) * bridge_mm <= 0.0:
        k = 1
    cut = (span - (k - 1) * bridge_mm) / k
    start = margin_mm + np.arange(k) * (cut + bridge_mm)
    u = (q - p) / L
    return np.stack([p + start[:, None] * u, p + (start + cut)[:, None] * u], axis=1)


def _offset(outline, kerf_mm):
    """The laser's path of a cut outline: offset outward by ``kerf / 2`` (mitred corners)."""
    return outline.buffer(kerf_mm / 2.0, join_style="mitre", mitre_limit=10.0)


def kerf_problem(pattern, kerf_mm):
    """Why ``pattern`` cannot be cut with kerf ``kerf_mm`` (a phrase), or None.

    The offset outlines (:func:`_offset`) must be what the DXF verification
    accepts and what a laser can cut: the kerf no wider than the shortest cut
    edge of any outline (the beam cannot follow a shorter one; edges under
    the DXF tolerance are rounding, not features), each offset outline one
    simple polygon without holes (a notch or gap narrower than the kerf
    closing would lose its hole in the DXF), on the sheet, and clear of the
    offset outlines of the other pieces on its sheet.
    """
    atol = tol.DXF_LENGTH_ATOL_MM
    W, H = pattern.sheet_mm
    by_sheet = {}
    for p in pattern.pieces:
        outline = p.outline()
        xy = np.asarray(outline.exterior.coords)
        edges = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        shortest = float(np.min(edges[edges > atol], initial=np.inf))
        if kerf_mm > shortest:
            return f"it is wider than the shortest cut edge of piece {p.name!r} ({shortest:.4g} mm)"
        off = _offset(outline, kerf_mm)
        if off.geom_type != "Polygon" or not off.is_valid or off.interiors:
            return f"the offset outline of piece {p.name!r} would close on itself"
        x0, y0, x1, y1 = off.bounds
        if min(x0, y0) < -atol or x1 > W + atol or y1 > H + atol:
            return f"the offset outline of piece {p.name!r} would leave the {W:g} x {H:g} mm sheet"
        by_sheet.setdefault(p.sheet, []).append((p, off))
    for items in by_sheet.values():
        for i, (a, oa) in enumerate(items):
            for b, ob in items[i + 1:]:
                if oa.intersects(ob):
                    return f"the offset outlines of pieces {a.name!r} and {b.name!r} would meet"
    return None


def _largest_kerf(pattern, kerf_mm):
    """The largest kerf below ``kerf_mm`` that :func:`kerf_problem` accepts (bisection, 3 digits, rounded down)."""
    lo, hi = 0.0, kerf_mm
    for _ in range(60):
        if hi - lo <= tol.KERF_ADVICE_RTOL * hi:
            break
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if kerf_problem(pattern, mid) is None else (lo, mid)
    if lo > 0 and kerf_problem(pattern, _floor(lo, 3)) is None:
        return _floor(lo, 3)
    return lo


def check_cuttable(pattern, options):
    """Refuse DXF options ``pattern`` cannot be cut with (FabricationError saying which value would work).

    * perforated creases: the shortest crease must hold ``vertex_margin_mm``
      at each end and a cut of at least :data:`cko.fabrication.crease_pattern.MIN_FEATURE_MM`;
    * the kerf: :func:`kerf_problem` (the largest kerf that works is found by
      bisection on the same test).
    """
    scale = pattern.scale_mm
    if options.crease == "perforated":
        shortest = min(float(np.min(p.design_length[p.crease])) for p in pattern.pieces)
        m = options.vertex_margin_mm
        need = 2.0 * m + MIN_FEATURE_MM
        if shortest < need:
            room = 0.5 * (shortest - MIN_FEATURE_MM)
            margin = f"a vertex margin of at most {_floor(room, 3):g} mm, " if room > 0 else ""
            raise FabricationError(
                f"DXF option 'vertex_margin_mm' = {m:g}: the shortest crease, {shortest:.4g} mm at {scale:g} mm "
                f"per unit, is too short to perforate with {m:g} mm clear of each vertex and a cut of at least "
                f"{MIN_FEATURE_MM:g} mm; use {margin}a scale of at least {_ceil(scale * need / shortest):g} mm per "
                "unit or crease style 'line'")
    if options.kerf_mm > 0:
        problem = kerf_problem(pattern, options.kerf_mm)
        if problem is not None:
            best = _largest_kerf(pattern, options.kerf_mm)
            advice = f"use a kerf of at most {best:.4g} mm" if best > 0 else "no kerf fits: use kerf_mm = 0"
            raise FabricationError(f"DXF option 'kerf_mm' = {options.kerf_mm:g} is too wide for this pattern at "
                                   f"{scale:g} mm per unit: {problem}; {advice}")


def _sheet_content(pattern, sheet, opts):
    """What a sheet holds: outlines, creases (with expected layer and length) and labels."""
    outlines, creases, layers, lengths, labels = [], [], [], [], []
    for piece in (p for p in pattern.pieces if p.sheet == sheet):
        outline = piece.outline()
        if opts.kerf_mm > 0:
            outline = _offset(outline, opts.kerf_mm)
        outlines.append(outline)
        sel = piece.crease
        creases.append(piece.vertices[piece.edges[sel]])
        layers.extend(_LAYER_OF[a] for a in piece.crease_assignment)
        lengths.append(piece.design_length[sel])
        labels.extend(piece.labels)
    return outlines, np.concatenate(creases), np.array(layers), np.concatenate(lengths), labels


def write_dxf(pattern, path, *, sheet=0, options=DxfOptions(), title=None):
    """Write sheet ``sheet`` of ``pattern`` to ``path`` and verify it.

    The file is written under a temporary name in the same directory, verified
    by :func:`verify_dxf`, then renamed: no half-written or unverified file
    ever carries the final name.

    Parameters
    ----------
    pattern : CreasePattern
        The crease pattern (mm).
    path : str or path
        The DXF file to write.
    sheet : int
        Which sheet of the pattern (0-based).
    options : DxfOptions
    title : str or None
        A line of text on the NOTES layer at the sheet's top left.

    Returns
    -------
    Written
        ``paths`` ``[path]``, ``checks`` the verifications (all passed).

    Raises
    ------
    FabricationError
        Options the pattern cannot be cut with (:func:`check_cuttable`); nothing is written.
    VerificationError
        The re-read file does not match the pattern (the file is removed).

    Examples
    --------
    >>> import os, tempfile, cko
    >>> t = cko.solve({"name": "one", "kind": "energy", "n": 8,
    ...                "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}).tessellation
    >>> with tempfile.TemporaryDirectory() as d:
    ...     w = write_dxf(cko.crease_pattern(t, scale_mm=40.0), os.path.join(d, "cp.dxf"))
    ...     os.path.basename(w.paths[0]), len(w.checks), all(c.passed for c in w.checks)
    ('cp.dxf', 9, True)
    """
    check_cuttable(pattern, options)
    outlines, creases, layers, lengths, labels = _sheet_content(pattern, sheet, options)
    doc = _document(pattern, outlines, creases, layers, labels, options, title)
    auditor = doc.audit()
    if auditor.has_errors:
        raise VerificationError(f"{path}: ezdxf audit found {len(auditor.errors)} errors before writing")
    with atomic_path(path) as tmp:
        doc.saveas(tmp)
        checks = verify_dxf(tmp, outlines=outlines, creases=creases, layers=layers, lengths=lengths,
                            sheet_mm=pattern.sheet_mm, options=options)
        bad = failed(checks)
        if bad:
            raise VerificationError(f"{path}: DXF verification failed: " + "; ".join(
                f"{c.name}: {c.value:g} (tolerance {c.tolerance:g})" for c in bad))
    return Written([os.fspath(path)], checks)


def write(job, directory):
    """The DXF format's writer (:mod:`~cko.fabrication.exchange.formats`): one verified file per sheet.

    Writes ``crease_pattern.dxf``, or ``crease_pattern_<k>.dxf`` for
    ``k = 1..sheets`` when the pattern needs several sheets, each titled with
    the design's name, the sheet, the scale and the crease style; every check
    is named after its file.

    Returns
    -------
    Written
    """
    cp, opts = job.pattern, job.options.dxf
    out = Written([], [])
    for s in range(cp.sheets):
        fname = "crease_pattern.dxf" if cp.sheets == 1 else f"crease_pattern_{s + 1}.dxf"
        title = f"cko {job.name}: sheet {s + 1} of {cp.sheets}, {job.scale_mm:g} mm per unit, {opts.crease} creases"
        w = write_dxf(cp, os.path.join(directory, fname), sheet=s, options=opts, title=title)
        out = out + Written(w.paths, [tagged(c, fname) for c in w.checks])
    return out


def _document(pattern, outlines, creases, layers, labels, options, title):
    """The ezdxf document of one sheet: layers, outlines, creases (lines or perforations), labels, title."""
    colours = options.colour_map()
    doc = ezdxf.new("R2010", setup=True, units=ezdxf.units.MM)      # sets $INSUNITS = 4 (mm)
    doc.header["$MEASUREMENT"] = 1
    for name, aci in colours.items():
        doc.layers.add(name, color=aci, linetype="CONTINUOUS", lineweight=0)
    msp = doc.modelspace()

    def attribs(layer):
        return {"layer": layer, "color": colours[layer], "linetype": "CONTINUOUS", "lineweight": 0}

    for outline in outlines:
        msp.add_lwpolyline(np.asarray(outline.exterior.coords)[:-1], format="xy", close=True, dxfattribs=attribs("CUT"))
    for (p, q), layer in zip(creases, layers):
        if options.crease == "line" or layer == "NOTES":
            msp.add_line(p, q, dxfattribs=attribs(layer))
        else:
            for a, b in perforation(p, q, cut_mm=options.cut_mm, bridge_mm=options.bridge_mm,
                                    margin_mm=options.vertex_margin_mm):
                msp.add_line(a, b, dxfattribs=attribs(layer))
    for lb in labels:
        msp.add_text(lb.text, height=lb.height, rotation=lb.angle, dxfattribs=attribs("NOTES")).set_placement(
            tuple(lb.xy), align=ezdxf.enums.TextEntityAlignment.MIDDLE_CENTER)
    if title:
        _, H = pattern.sheet_mm
        msp.add_text(title, height=3.0, dxfattribs=attribs("NOTES")).set_placement(
            (2.0, H - 2.0), align=ezdxf.enums.TextEntityAlignment.TOP_LEFT)
    return doc


def verify_dxf(path, *, outlines, creases, layers, lengths, sheet_mm, options=DxfOptions()):
    """Re-read a DXF and compare it with what it should hold.

    Parameters
    ----------
    path : str
    outlines : list of shapely Polygon
        Expected cut outlines (mm).
    creases : (C, 2, 2) float
        Expected creases (mm); ``layers`` (C,) their layer names and
        ``lengths`` (C,) their design lengths times the scale (mm).
    sheet_mm : (W, H)

    Returns
    -------
    list of Check
        Units, audit, entities and colours, outlines (closed, simple, areas),
        creases (layer and length), nothing drawn twice, creases inside their
        outlines, everything on the sheet.
    """
    try:
        doc = ezdxf.readfile(path)           # the strict reader: a structural fault is a failed check
    except (OSError, ezdxf.DXFError) as exc:
        return [Check(f"DXF re-read ({type(exc).__name__}: {exc})", False, 1, 0)]
    atol = tol.DXF_LENGTH_ATOL_MM
    msp = doc.modelspace()
    checks = _header_checks(doc, msp, options.colour_map())
    shapes = [shapely.Polygon(np.asarray(e.get_points("xy"))) for e in msp.query("LWPOLYLINE")]
    checks += _outline_checks(msp, shapes, outlines)
    lines = list(msp.query("LINE"))
    seg = np.array([[(e.dxf.start.x, e.dxf.start.y), (e.dxf.end.x, e.dxf.end.y)] for e in lines]).reshape(-1, 2, 2)
    checks.append(_crease_check(seg, np.array([e.dxf.layer for e in lines]), creases, layers, lengths, options, atol))
    # nothing drawn twice: creases and outline edges pairwise share no length
    allseg = np.concatenate([seg] + [np.stack([c[:-1], c[1:]], axis=1)
                                     for c in (np.asarray(s.exterior.coords) for s in shapes)])
    dup = _overlapping_pairs(allseg, atol)
    checks.append(Check("DXF segments drawn once (overlapping pairs)", dup == 0, dup, 0))
    union = shapely.union_all(shapes).buffer(atol) if shapes else shapely.Polygon()
    outside = int(np.sum(~shapely.covered_by(shapely.linestrings(seg), union))) if len(seg) else 0
    checks.append(Check("DXF creases inside their outline (outside)", outside == 0, outside, 0))
    off = _overhang(allseg.reshape(-1, 2), sheet_mm)
    checks.append(Check("DXF geometry on the sheet (max overhang, mm)", off <= atol, off, atol))
    return checks


def _header_checks(doc, msp, colours):
    """Units mm, no audit errors, only LINE/LWPOLYLINE/TEXT on known layers with their layer's colour."""
    auditor = doc.audit()
    bad_entities = [e for e in msp if e.dxftype() not in ("LINE", "LWPOLYLINE", "TEXT")
                    or e.dxf.layer not in colours or e.dxf.color != colours[e.dxf.layer]]
    return [Check("DXF units are mm ($INSUNITS = 4; value is $INSUNITS)", doc.header.get("$INSUNITS") == 4,
                  doc.header.get("$INSUNITS", 0), 4),
            Check("DXF re-read without audit errors (errors)", not auditor.has_errors, len(auditor.errors), 0),
            Check("DXF entities LINE/LWPOLYLINE/TEXT on known layers with their layer's colour (others)",
                  not bad_entities, len(bad_entities), 0)]


def _outline_checks(msp, shapes, outlines):
    """Outlines closed, on CUT, simple, one per piece, with the pattern's areas."""
    polys = list(msp.query("LWPOLYLINE"))
    open_ = sum(1 for e in polys if not e.closed or e.dxf.layer != "CUT")
    invalid = sum(1 for s in shapes if not s.is_valid or s.is_empty)
    area_err = np.inf
    if len(shapes) == len(outlines):
        got = sorted(s.area for s in shapes)
        want = sorted(o.area for o in outlines)
        area_err = max(abs(g - w) / w for g, w in zip(got, want)) if want else 0.0
    return [Check("DXF outlines closed, simple, one per piece (bad outlines)",
                  open_ == 0 and invalid == 0 and len(shapes) == len(outlines),
                  open_ + invalid + abs(len(shapes) - len(outlines)), 0),
            Check("DXF outline areas equal the pattern's (max relative error)", area_err <= tol.DXF_AREA_RTOL,
                  area_err, tol.DXF_AREA_RTOL)]


def _overhang(points, sheet_mm):
    """How far (mm) the furthest point of ``points`` (P, 2) lies outside the sheet ``[0, W] x [0, H]``."""
    if len(points) == 0:
        return 0.0
    W, H = sheet_mm
    return float(max(0.0, -points.min(), (points[:, 0] - W).max(), (points[:, 1] - H).max()))


def _crease_check(seg, seg_layer, creases, layers, lengths, options, atol):
    """Every expected crease present once on its layer with its design length; no stray segment."""
    name = "DXF creases on their layer with the design length (max error, mm)"
    creases = np.asarray(creases, float)
    if len(creases) == 0:
        return Check(name, True, 0.0, atol)
    cl = shapely.linestrings(creases)
    tree = shapely.STRtree(cl)
    mid = shapely.points(seg.mean(axis=1))
    idx_seg, idx_cr = tree.query(mid, predicate="dwithin", distance=atol)
    # each segment must lie on exactly one crease, with both ends on it
    owner = np.full(len(seg), -1)
    d0 = shapely.distance(shapely.points(seg[idx_seg, 0]), cl[idx_cr])
    d1 = shapely.distance(shapely.points(seg[idx_seg, 1]), cl[idx_cr])
    on = (d0 <= atol) & (d1 <= atol)
    owner_count = np.bincount(idx_seg[on], minlength=len(seg))
    owner[idx_seg[on]] = idx_cr[on]
    stray = int(np.sum(owner_count != 1))
    wrong_layer = int(np.sum((owner >= 0) & (seg_layer != layers[np.maximum(owner, 0)])))
    worst = 0.0
    margin = options.vertex_margin_mm
    perforated = options.crease == "perforated"
    for c in range(len(creases)):
        mine = np.flatnonzero(owner == c)
        if len(mine) == 0:
            worst = np.inf
            break
        p, q = creases[c]
        L = np.linalg.norm(q - p)
        u = (q - p) / L
        t = np.sort((seg[mine] - p) @ u, axis=1)
        t = t[np.argsort(t[:, 0])]
        if perforated and layers[c] != "NOTES":
            length = (t[-1, 1] - t[0, 0]) + 2.0 * margin      # the crease the perforation stands for
            gaps = t[1:, 0] - t[:-1, 1]
            clear = min(t[0, 0], L - t[-1, 1])
            err = max(abs(length - lengths[c]),
                      float(np.max(np.abs(gaps - options.bridge_mm))) if len(gaps) else 0.0,
                      max(0.0, margin - clear))
        else:
            err = abs(t[-1, 1] - t[0, 0] - lengths[c]) if len(mine) == 1 else np.inf
        worst = max(worst, float(err))
    passed = stray == 0 and wrong_layer == 0 and worst <= atol
    return Check(name, passed, worst if stray == 0 and wrong_layer == 0 else np.inf, atol)


def _overlapping_pairs(seg, atol):
    """Number of segment pairs sharing a stretch longer than ``atol`` (drawn twice)."""
    if len(seg) < 2:
        return 0
    lines = shapely.linestrings(seg)
    tree = shapely.STRtree(lines)
    i, j = tree.query(lines, predicate="intersects")
    keep = i < j
    i, j = i[keep], j[keep]
    if i.size == 0:
        return 0
    # only segments on a common line can share a stretch; measure the overlap by
    # projection (shapely's intersection of nearly collinear segments is a point)
    u = seg[i, 1] - seg[i, 0]
    Lu = np.linalg.norm(u, axis=1)
    u = u / Lu[:, None]
    cross = lambda a: np.abs(u[:, 0] * a[:, 1] - u[:, 1] * a[:, 0])
    on_line = (cross(seg[j, 0] - seg[i, 0]) <= atol) & (cross(seg[j, 1] - seg[i, 0]) <= atol)
    s0 = np.sum((seg[j, 0] - seg[i, 0]) * u, axis=1)
    s1 = np.sum((seg[j, 1] - seg[i, 0]) * u, axis=1)
    shared = np.minimum(Lu, np.maximum(s0, s1)) - np.maximum(0.0, np.minimum(s0, s1))
    return int(np.sum(on_line & (shared > atol)))
