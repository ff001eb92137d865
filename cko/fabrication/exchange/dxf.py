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

Speed (a perforated 20 x 40 design has some 200 000 cuts): the document,
its outlines and title are ezdxf's, but the crease LINEs and the TEXT labels
are written as text in one piece, as ezdxf writes them (:data:`_LINE_ENTITY`,
:data:`_TEXT_ENTITY`: the same bytes, but the LINEs' coordinates written
with :data:`_LINE_DECIMALS` decimals instead of every digit, which formats
and parses in half the time), in the place and with the handles ezdxf would
give them; the re-read cuts those entities out with a
regular expression each and leaves the rest of the file, one entity of each
kind included as a cross-check, to ezdxf's strict reader
(:func:`_read_dxf`).  The checks are array operations over the segments.
"""

from __future__ import annotations

import math
import io
import itertools
import os
import re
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

__all__ = ["COLOUR_PROFILES", "DxfOptions", "write", "write_dxf", "verify_dxf", "perforation", "perforations",
           "sheet_content", "crease_segments", "drawing_checks", "write_sheets",
           "require_verified",
           "check_cuttable", "kerf_problem"]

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
    One crease of :func:`perforations`.

    Raises
    ------
    FabricationError
        The crease is too short to keep ``margin_mm`` clear at both ends.
    """
    segments, _ = perforations(np.reshape(p, (1, 2)), np.reshape(q, (1, 2)), cut_mm=cut_mm, bridge_mm=bridge_mm,
                               margin_mm=margin_mm)
    return segments


def perforations(p, q, *, cut_mm, bridge_mm, margin_mm):
    """Cut segments of the perforated creases ``p[i] -> q[i]`` (mm), all at once.

    Crease ``i`` of length ``L_i`` gets ``k_i`` cuts as in :func:`perforation`
    (its cuts ``(span_i - (k_i - 1) bridge) / k_i`` long, ``span_i = L_i - 2
    margin``); the arithmetic is that of one crease at a time, element by
    element, so the endpoints are the same to the last bit.

    Parameters
    ----------
    p, q : (C, 2) float
        Ends of the creases, mm.
    cut_mm, bridge_mm, margin_mm : float

    Returns
    -------
    segments : (K, 2, 2) float
        The cuts, mm, crease after crease, each crease's from ``p`` to ``q``.
    crease : (K,) int
        The crease of each cut.

    Raises
    ------
    FabricationError
        A crease is too short to keep ``margin_mm`` clear at both ends (the first one named).
    """
    p, q = np.asarray(p, float).reshape(-1, 2), np.asarray(q, float).reshape(-1, 2)
    L = np.linalg.norm(q - p, axis=1)
    k, span = _cut_counts(L, cut_mm, bridge_mm, margin_mm)
    cut = (span - (k - 1) * bridge_mm) / k
    crease = np.repeat(np.arange(len(p)), k)
    index = np.arange(len(crease)) - np.repeat(np.cumsum(k) - k, k)        # 0 .. k_i - 1 along each crease
    start = margin_mm + index * (cut + bridge_mm)[crease]
    u = ((q - p) / L[:, None])[crease]
    a = p[crease] + start[:, None] * u
    b = p[crease] + (start + cut[crease])[:, None] * u
    return np.stack([a, b], axis=1), crease


def _cut_counts(L, cut_mm, bridge_mm, margin_mm):
    """How many cuts perforate creases of lengths ``L`` (C,) mm, and the span ``L - 2 margin`` they share.

    Raises
    ------
    FabricationError
        A crease is too short to keep ``margin_mm`` clear at both ends (the first one named).
    """
    span = L - 2.0 * margin_mm
    short = np.flatnonzero(~(span > 0.0))
    if short.size:
        raise FabricationError(f"a crease of {L[short[0]]:.3f} mm is too short to perforate with {margin_mm:g} mm "
                               "clear of each vertex: use a smaller vertex margin, a larger scale or crease style "
                               "'line'")
    k = np.maximum(1, np.rint((span + bridge_mm) / (cut_mm + bridge_mm))).astype(np.int64)
    k[(k > 1) & (span - (k - 1) * bridge_mm <= 0.0)] = 1
    return k, span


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


def sheet_content(pattern, sheet, opts):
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
    ('cp.dxf', 10, True)
    """
    check_cuttable(pattern, options)
    outlines, creases, layers, lengths, labels = sheet_content(pattern, sheet, options)
    segments, crease = crease_segments(creases, layers, options)
    doc, placeholder = _document(pattern, outlines, len(segments) + len(labels), options, title)
    _set_extents(doc, pattern.sheet_mm, _drawing_points(segments, [np.asarray(o.exterior.coords) for o in outlines]))
    auditor = doc.audit()
    if auditor.has_errors:
        raise VerificationError(f"{path}: ezdxf audit found {len(auditor.errors)} errors before writing")
    text = _dxf_text(doc, placeholder, _bulk_entities(segments, layers[crease], labels, options.colour_map(),
                                                      placeholder, doc.modelspace().block_record_handle))
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding=doc.output_encoding, errors="dxfreplace") as f:    # as ezdxf's saveas
            f.write(text)
        checks = verify_dxf(tmp, outlines=outlines, creases=creases, layers=layers, lengths=lengths,
                            sheet_mm=pattern.sheet_mm, options=options)
        require_verified(path, checks, "DXF")
    return Written([os.fspath(path)], checks)


def require_verified(path, checks, fmt):
    """Raise :class:`~cko.errors.VerificationError` naming every failed check of the file ``path`` (inside
    :func:`~cko.files.atomic_path`: the file is then removed)."""
    bad = failed(checks)
    if bad:
        raise VerificationError(f"{path}: {fmt} verification failed: " + "; ".join(
            f"{c.name}: {c.value:g} (tolerance {c.tolerance:g})" for c in bad))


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
    return write_sheets(job, directory, "dxf", write_dxf)


def write_sheets(job, directory, ext, write_one):
    """One verified cutting file per sheet of ``job``'s pattern: ``crease_pattern.<ext>``, or
    ``crease_pattern_<k>.<ext>`` for ``k = 1..sheets``, each by ``write_one(pattern, path, sheet=, options=,
    title=)`` with the DXF options, titled with the design's name, the sheet, the scale and the crease style;
    every check named after its file (the DXF's and the SVG's writers).  The sheets are shared out over the
    job's ``workers`` (:func:`~cko.fabrication.workers.ordered_map`: the same files, in order)."""
    from ..workers import ordered_map

    cp, opts = job.pattern, job.options.dxf

    def one(s):
        fname = f"crease_pattern.{ext}" if cp.sheets == 1 else f"crease_pattern_{s + 1}.{ext}"
        title = f"cko {job.name}: sheet {s + 1} of {cp.sheets}, {job.scale_mm:g} mm per unit, {opts.crease} creases"
        w = write_one(cp, os.path.join(directory, fname), sheet=s, options=opts, title=title)
        return Written(w.paths, [tagged(c, fname) for c in w.checks])

    return sum(ordered_map(one, range(cp.sheets), job.workers), Written([], []))


def _perforated(layers, options):
    """Which creases, on ``layers`` (C,), are drawn as cuts: all but NOTES when the style is perforated."""
    return (np.asarray(layers) != "NOTES") & (options.crease == "perforated")


def crease_segments(creases, layers, options):
    """The LINE segments that draw the creases, crease after crease.

    A crease is one segment, or its cuts (:func:`perforations`) when
    perforated and not on NOTES.

    Returns
    -------
    segments : (S, 2, 2) float
        mm.
    crease : (S,) int
        The crease each segment draws (ascending).
    """
    creases = np.asarray(creases, float).reshape(-1, 2, 2)
    perforate = _perforated(layers, options)
    if not perforate.any():
        return creases, np.arange(len(creases))
    cuts, crease = perforations(creases[perforate, 0], creases[perforate, 1], cut_mm=options.cut_mm,
                                bridge_mm=options.bridge_mm, margin_mm=options.vertex_margin_mm)
    whole = np.flatnonzero(~perforate)
    owner = np.concatenate([np.flatnonzero(perforate)[crease], whole])
    order = np.argsort(owner, kind="stable")                  # crease order; cuts keep theirs from p to q
    return np.concatenate([cuts, creases[whole]])[order], owner[order]


def _document(pattern, outlines, bulk_count, options, title):
    """The ezdxf document of one sheet: layers, outlines, a place for ``bulk_count`` entities, title.

    The LINEs of the creases and the TEXT labels are not ezdxf entities
    (hundreds of thousands of LINEs for a large perforated pattern): a POINT
    stands where they go, and the handles they take (the POINT's and the
    ``bulk_count - 1`` after it) are reserved, so :func:`_dxf_text` can put
    them in its place exactly as ezdxf would have written them
    (:func:`_bulk_entities`).  Returns ``(doc, placeholder)``, the POINT's
    handle (None without bulk entities).
    """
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
    placeholder = None
    if bulk_count:
        placeholder = msp.add_point((0.0, 0.0), dxfattribs=attribs("NOTES")).dxf.handle
        doc.entitydb.handles.reset("%X" % (int(placeholder, 16) + bulk_count))
    if title:
        _, H = pattern.sheet_mm
        msp.add_text(title, height=3.0, dxfattribs=attribs("NOTES")).set_placement(
            (2.0, H - 2.0), align=ezdxf.enums.TextEntityAlignment.TOP_LEFT)
    return doc, placeholder


def _drawing_points(segments, rings):
    """Every end point of the segments ``(S, 2, 2)`` and vertex of the outline rings (each ``(k, 2)``), mm."""
    return np.concatenate([np.asarray(segments, float).reshape(-1, 2)] + [np.asarray(r, float)[:, :2] for r in rings]
                          + [np.empty((0, 2))])


def _set_extents(doc, sheet_mm, points):
    """``$EXTMIN``/``$EXTMAX``: the drawing's bounding box (its lines and outlines; the labels lie inside the
    outlines), ``$LIMMIN``/``$LIMMAX``: the sheet, mm.  ezdxf leaves the extents at its invalid defaults
    (+-1e20) and the limits at 420 x 297 whatever the sheet."""
    msp = doc.modelspace()                          # ezdxf copies the model space's into the header on saving
    if len(points):
        lo, hi = points.min(axis=0), points.max(axis=0)
        msp.reset_extents((float(lo[0]), float(lo[1]), 0.0), (float(hi[0]), float(hi[1]), 0.0))
    msp.reset_limits((0.0, 0.0), (float(sheet_mm[0]), float(sheet_mm[1])))


def _extent_check(doc, sheet_mm, points, atol):
    """The header's extents against the bounding box of ``points`` re-read, and its limits against the sheet."""
    want = [(0.0, 0.0), tuple(map(float, sheet_mm[:2]))]
    if len(points):
        want += [tuple(points.min(axis=0)), tuple(points.max(axis=0))]
    got = [doc.header.get(k, (math.inf, math.inf)) for k in ("$LIMMIN", "$LIMMAX", "$EXTMIN", "$EXTMAX")[:len(want)]]
    off = max(float(np.max(np.abs(np.asarray(g, float)[:2] - np.asarray(w)))) for g, w in zip(got, want))
    return Check("DXF header extents the drawing's and limits the sheet's ($EXTMIN/$EXTMAX, $LIMMIN/$LIMMAX; "
                 "max deviation, mm)", off <= atol, off, atol)


#: One LINE entity of DXF R2010 as ezdxf writes it with explicit layer, colour, linetype CONTINUOUS and
#: lineweight 0: handle (hex), owner handle, layer, ACI colour, start x, y and end x, y (``%r``: ezdxf's
#: shortest repr; the bulk writer formats them with :data:`_LINE_DECIMALS` decimals instead).
_LINE_ENTITY = ("  0\nLINE\n  5\n%X\n330\n%s\n100\nAcDbEntity\n  8\n%s\n  6\nCONTINUOUS\n 62\n%d\n370\n0\n"
                "100\nAcDbLine\n 10\n%r\n 20\n%r\n 30\n0.0\n 11\n%r\n 21\n%r\n 31\n0.0\n")


#: One TEXT label (NOTES, middle centre) as ezdxf writes it: handle, owner, layer, colour, insert x, y, height,
#: text, the rotation tag (:data:`_ROTATION`, none at 0), align point x, y.
#: Decimals of the crease LINEs' coordinates, mm (and of the cutter SVG's and the PDF's): rounded to 5e-11 mm, a crease
#: re-read keeps its length to 1e-10 mm (DXF_LENGTH_ATOL_MM: 1e-6 mm) and its line to far less than any
#: laser resolves; ``%.10f`` formats 2.5 times and parses 1.8 times as fast as the shortest repr (400 000
#: coordinates up to 1700 mm: 0.21 s against 0.54 s, 0.14 s against 0.26 s).
_LINE_DECIMALS = 10
_COORDINATE = f"%.{_LINE_DECIMALS}f".__mod__


def coordinates_text(values):
    """``values`` (any shape, mm) as text with :data:`_LINE_DECIMALS` decimals, elementwise: the coordinates
    of the crease lines here, and of every drawing of the cutter SVG and the print-and-fold PDF."""
    return np.char.mod(f"%.{_LINE_DECIMALS}f", np.asarray(values, float))

_TEXT_ENTITY = ("  0\nTEXT\n  5\n%X\n330\n%s\n100\nAcDbEntity\n  8\n%s\n  6\nCONTINUOUS\n 62\n%d\n370\n0\n"
                "100\nAcDbText\n 10\n%r\n 20\n%r\n 30\n0.0\n 40\n%r\n  1\n%s\n%s 72\n1\n 11\n%r\n 21\n%r\n 31\n0.0\n"
                "100\nAcDbText\n 73\n2\n")
_ROTATION = " 50\n%r\n"


def _bulk_entities(segments, layers, labels, colours, first_handle, owner):
    """The DXF text of the crease LINEs and then the TEXT labels, handles from ``first_handle`` (hex) on."""
    first = int(first_handle, 16)
    return (_line_entities(segments, layers, colours, first, owner)
            + _text_entities(labels, colours["NOTES"], first + len(segments), owner))


def _text_entities(labels, colour, first, owner):
    """The DXF text of the labels on NOTES, middle centre, handles from ``first`` on (as ezdxf's add_text)."""
    out = []
    for k, lb in enumerate(labels):
        x, y = (float(v) for v in lb.xy)
        angle = float(lb.angle)
        out.append(_TEXT_ENTITY % (first + k, owner, "NOTES", colour, x, y, float(lb.height), lb.text,
                                   _ROTATION % angle if angle != 0.0 else "", x, y))
    return "".join(out)


def _line_entities(segments, layers, colours, first, owner):
    """The DXF text of LINE ``segments`` (S, 2, 2) mm on ``layers``, handles from ``first`` on.

    Entity ``i`` is ``_LINE_ENTITY % (first + i, owner, layer, colour, x0,
    y0, x1, y1)`` with the coordinates formatted by :data:`_COORDINATE`,
    built as one join of the template's text and the fields formatted column
    by column.
    """
    count = len(segments)
    if not count:
        return ""
    t = re.split("%[Xsdr]", _LINE_ENTITY)                  # the text around the 8 fields
    by_layer = {name: f"{t[1]}{owner}{t[2]}{name}{t[3]}{aci}{t[4]}" for name, aci in colours.items()}
    pieces = [t[0]] * (11 * count)
    pieces[1::11] = map("%X".__mod__, range(first, first + count))
    pieces[2::11] = [by_layer[name] for name in np.asarray(layers).tolist()]
    for k, column in enumerate(np.reshape(segments, (-1, 4)).T.tolist()):     # x0, y0, x1, y1
        pieces[3 + 2 * k::11] = map(_COORDINATE, column)
        pieces[4 + 2 * k::11] = [t[5 + k]] * count
    return "".join(pieces)


def _dxf_text(doc, placeholder, entities):
    """The DXF file of ``doc`` as ezdxf writes it, with the text of ``entities`` in place of the placeholder."""
    stream = io.StringIO()
    doc.write(stream)
    text = stream.getvalue()
    if placeholder is None:
        return text
    start = text.index(f"\n  0\nPOINT\n  5\n{placeholder}\n") + 1
    end = text.index("\n  0\n", start) + 1                    # the next entity
    return text[:start] + entities + text[end:]


def verify_dxf(path, *, outlines, creases, layers, lengths, sheet_mm, options=DxfOptions()):
    """Re-read a DXF and compare it with what it should hold.

    The file is read by ezdxf's strict reader, except the LINEs and TEXTs
    written exactly as the writer writes them (:data:`_LINE_ENTITY`,
    :data:`_TEXT_ENTITY`), which are parsed in bulk (:func:`_read_dxf`); the
    checks are array operations on the segments read.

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
        outlines, everything on the sheet, the header's extents (the drawing's) and limits (the sheet).
    """
    try:
        doc, bulk = _read_dxf(path)          # the strict reader: a structural fault is a failed check
    except (OSError, ezdxf.DXFError) as exc:
        return [Check(f"DXF re-read ({type(exc).__name__}: {exc})", False, 1, 0)]
    atol = tol.DXF_LENGTH_ATOL_MM
    msp = doc.modelspace()
    checks = _header_checks(doc, msp, options.colour_map(), bulk)
    polylines = list(msp.query("LWPOLYLINE"))
    shapes = [shapely.Polygon(np.asarray(e.get_points("xy"))) for e in polylines]
    not_cut = sum(1 for e in polylines if not e.closed or e.dxf.layer != "CUT")
    lines = list(msp.query("LINE"))
    seg = np.concatenate([np.array([[(e.dxf.start.x, e.dxf.start.y), (e.dxf.end.x, e.dxf.end.y)] for e in lines],
                                   float).reshape(-1, 2, 2), bulk.segments])
    seg_layer = np.array([e.dxf.layer for e in lines] + bulk.layers[:len(bulk.segments)], dtype=object)
    creases = np.asarray(creases, float).reshape(-1, 2, 2)
    hint = _hint(len(lines), len(bulk.segments), creases, layers, options)
    checks += drawing_checks("DXF", seg, seg_layer, shapes, not_cut, outlines=outlines, creases=creases,
                             layers=layers, lengths=lengths, sheet_mm=sheet_mm, options=options, hint=hint)
    checks.append(_extent_check(doc, sheet_mm, _drawing_points(seg, [np.asarray(p.exterior.coords) for p in shapes]),
                                atol))
    return checks


def drawing_checks(fmt, seg, seg_layer, shapes, not_cut, *, outlines, creases, layers, lengths, sheet_mm, options,
                   hint=None):
    """The checks of a cutting file's drawing as re-read, whatever its format (DXF, SVG).

    Parameters
    ----------
    fmt : str
        The format's name, for the checks' names.
    seg : (S, 2, 2) float
        Every crease segment read, mm; ``seg_layer`` (S,) its layer's name.
    shapes : list of shapely Polygon
        The outlines read (mm); ``not_cut`` of them were not closed or not on CUT.
    outlines, creases, layers, lengths, sheet_mm, options
        What the file should hold (:func:`verify_dxf`).
    hint : (S,) int or None
        The likely crease of each segment (-1: none): a shortcut, never a shortcut to a wrong answer.

    Returns
    -------
    list of Check
        Outlines (closed on CUT, simple, one per piece, areas), creases (layer and
        length), nothing drawn twice, creases inside their outlines, everything on the sheet.
    """
    atol = tol.DXF_LENGTH_ATOL_MM
    creases = np.asarray(creases, float).reshape(-1, 2, 2)
    checks = _outline_checks(fmt, shapes, not_cut, outlines)
    owner = _owners(seg, creases, atol, np.full(len(seg), -1) if hint is None else hint)
    runs = _runs(seg, owner, creases)
    checks.append(_crease_check(fmt, seg_layer, owner, runs, creases, np.asarray(layers, dtype=object), lengths,
                                options, atol))
    edges = [np.stack([c[:-1], c[1:]], axis=1) for c in (np.asarray(s.exterior.coords) for s in shapes)]
    edges = np.concatenate(edges) if edges else np.empty((0, 2, 2))
    spans, count = _spans(seg, owner, runs, creases)
    dup = _drawn_twice(seg, runs, np.concatenate([spans, edges]), atol)
    checks.append(Check(f"{fmt} segments drawn once (overlapping pairs)", dup == 0, dup, 0))
    union = shapely.union_all(shapes).buffer(atol) if shapes else shapely.Polygon()
    outside = int(np.sum(count[~shapely.covered_by(shapely.linestrings(spans), union)])) if len(spans) else 0
    checks.append(Check(f"{fmt} creases inside their outline (outside)", outside == 0, outside, 0))
    off = _overhang(np.concatenate([seg, edges]).reshape(-1, 2), sheet_mm)
    checks.append(Check(f"{fmt} geometry on the sheet (max overhang, mm)", off <= atol, off, atol))
    return checks


@dataclass(frozen=True)
class _Bulk:
    """Entities of a DXF file parsed in bulk: the LINEs' ``segments`` (S, 2, 2) mm; ``layers``, ``colours``,
    ``handles`` and ``owners`` of every entity parsed (the LINEs first, then the TEXTs)."""

    segments: np.ndarray
    layers: list
    colours: np.ndarray
    handles: list
    owners: list


_NOTHING = _Bulk(np.empty((0, 2, 2)), [], np.empty(0, int), [], [])
_FLOAT = "([-+.0-9eE]+)"                  # then parsed by float(), as ezdxf does
#: The common head of :data:`_LINE_ENTITY` and :data:`_TEXT_ENTITY` (``{}`` the type) as a pattern: handle,
#: owner, layer, colour.
_ENTITY = ("  0\n{}\n  5\n([0-9A-F]+)\n330\n([0-9A-F]+)\n100\nAcDbEntity\n  8\n([^\n]*)\n  6\nCONTINUOUS\n"
           " 62\n([0-9]+)\n370\n0\n")
#: :data:`_LINE_ENTITY` as a pattern, followed by the next entity (``0`` tag): 8 groups.
_LINE_PATTERN = re.compile(_ENTITY.format("LINE") + f"100\nAcDbLine\n 10\n{_FLOAT}\n 20\n{_FLOAT}\n 30\n0\\.0\n"
                           f" 11\n{_FLOAT}\n 21\n{_FLOAT}\n 31\n0\\.0\n(?=  0\n)")
#: :data:`_TEXT_ENTITY` as a pattern: 11 groups (the rotation's None when absent).
_TEXT_PATTERN = re.compile(_ENTITY.format("TEXT") + f"100\nAcDbText\n 10\n{_FLOAT}\n 20\n{_FLOAT}\n 30\n0\\.0\n"
                           f" 40\n{_FLOAT}\n  1\n([^\n]*)\n(?: 50\n{_FLOAT}\n)? 72\n1\n 11\n{_FLOAT}\n 21\n{_FLOAT}\n"
                           " 31\n0\\.0\n100\nAcDbText\n 73\n2\n(?=  0\n)")
_ENTITIES = "  0\nSECTION\n  2\nENTITIES\n"
_ENDSEC = "\n  0\nENDSEC\n"


def _read_dxf(path):
    """Read DXF ``path``: ``(doc, bulk)``, the ezdxf document and the entities parsed in bulk (:class:`_Bulk`).

    The text is decoded as :func:`ezdxf.readfile` decodes it.  The LINEs and
    TEXTs of the ENTITIES section written exactly as :data:`_LINE_ENTITY` and
    :data:`_TEXT_ENTITY` (but the first of each) are cut out and parsed with
    one regular expression each (:func:`_cut`); ezdxf's strict reader reads
    the rest, the first of each kind included, and must read them as the
    bulk parse does, or the whole file goes to ezdxf.  Binary or irregular
    files go to ezdxf whole.

    Raises
    ------
    OSError, ezdxf.DXFError
        As :func:`ezdxf.readfile`.
    """
    from ezdxf.filemanagement import dxf_file_info
    from ezdxf.lldxf.validator import is_binary_dxf_file, is_dxf_file

    path = os.fspath(path)
    if is_binary_dxf_file(path) or not is_dxf_file(path):
        return ezdxf.readfile(path), _NOTHING
    with open(path, encoding=dxf_file_info(path).encoding, errors="surrogateescape") as f:
        text = f.read()
    rest, lines, first_line = _cut(text, _LINE_PATTERN)
    rest, texts, first_text = _cut(rest, _TEXT_PATTERN)
    try:
        xy = np.array(lines[4:], dtype=object).astype(float).T.reshape(-1, 2, 2)
        for column in (texts[4:7] + texts[9:]):          # the TEXTs' numbers, as ezdxf would read them
            np.array(column, dtype=object).astype(float)
        np.array([r for r in texts[8] if r is not None], dtype=object).astype(float)
        colours = np.array([int(c) for c in lines[3] + texts[3]], dtype=np.int64)
    except (ValueError, OverflowError):                 # not a number: let ezdxf say so
        return ezdxf.read(io.StringIO(text)), _NOTHING
    doc = ezdxf.read(io.StringIO(rest))
    if not (_same_line(doc.entitydb, first_line) and _same_text(doc.entitydb, first_text)):
        return ezdxf.read(io.StringIO(text)), _NOTHING
    return doc, _Bulk(xy, lines[2] + texts[2], colours, lines[0] + texts[0], lines[1] + texts[1])


def _cut(text, pattern):
    """``(rest, columns, first)``: ``text`` without the entities ``pattern`` matches but the first, their
    fields column by column (lists of str), and the first one's fields (None without).

    Only within the ENTITIES section and only at tag boundaries (every
    piece of text between the entities cut out is whole lines, an even
    number of them); otherwise nothing is cut.
    """
    nothing = text, [[] for _ in range(pattern.groups)], None
    head = text.find(_ENTITIES)
    end = text.find(_ENDSEC, head) + 1                  # the ENDSEC tag: the entities end before it
    if head < 0 or end <= 0 or (head and text[head - 1] != "\n") or text.count("\n", 0, head) % 2:
        return nothing
    body, close = head + len(_ENTITIES), end + len("  0\n")           # close: after ENDSEC's code line
    first = pattern.search(text, body, close)
    if first is None or not _whole_lines(text, body, first):
        return nothing
    parts = pattern.split(text[first.end():close])
    stride = pattern.groups + 1
    gaps = parts[::stride]
    gaps[-1] = gaps[-1][:end - close]                   # without ENDSEC's code line
    if any(g.count("\n") % 2 or g[-1] != "\n" for g in filter(None, gaps)):
        return nothing
    columns = [parts[k::stride] for k in range(1, stride)]
    return text[:first.end()] + "".join(gaps) + text[end:], columns, first.groups()


def _whole_lines(text, start, match):
    """Whether ``match`` starts a tag: an even number of whole lines lie between ``start`` (a tag) and it."""
    return (match.start() == start or text[match.start() - 1] == "\n") and text.count("\n", start,
                                                                                     match.start()) % 2 == 0


def _same_entity(entity, kind, fields):
    """Whether ezdxf read ``entity`` as a ``kind`` with the bulk parse's handle, owner, layer and colour."""
    return (entity is not None and entity.dxftype() == kind
            and (entity.dxf.handle, entity.dxf.owner, entity.dxf.layer, entity.dxf.color)
            == (fields[0], fields[1], fields[2], int(fields[3])))


def _same_line(db, fields):
    """Whether ezdxf read the first bulk LINE (``fields``, or None: no LINE) as the bulk parse does."""
    if fields is None:
        return True
    e = db.get(fields[0])
    x0, y0, x1, y1 = (float(v) for v in fields[4:])
    return _same_entity(e, "LINE", fields) and (tuple(e.dxf.start), tuple(e.dxf.end)) == ((x0, y0, 0.0),
                                                                                          (x1, y1, 0.0))


def _same_text(db, fields):
    """Whether ezdxf read the first bulk TEXT (``fields``, or None: no TEXT) as the bulk parse does."""
    if fields is None:
        return True
    e = db.get(fields[0])
    x, y, height, text, angle, ax, ay = fields[4:]
    return _same_entity(e, "TEXT", fields) and (
        (tuple(e.dxf.insert), e.dxf.height, e.dxf.text, e.dxf.rotation, tuple(e.dxf.align_point), e.dxf.halign,
         e.dxf.valign) == ((float(x), float(y), 0.0), float(height), text, float(angle or 0.0),
                           (float(ax), float(ay), 0.0), 1, 2))


def _header_checks(doc, msp, colours, bulk):
    """Units mm, no audit errors, only LINE/LWPOLYLINE/TEXT on known layers with their layer's colour.

    The entities parsed in bulk count as audit errors when they do not
    belong to the model space or share a handle; as bad entities like the
    others.
    """
    auditor = doc.audit()
    bad_entities = sum(1 for e in msp if e.dxftype() not in ("LINE", "LWPOLYLINE", "TEXT")
                       or e.dxf.layer not in colours or e.dxf.color != colours[e.dxf.layer])
    layer_colours = np.fromiter(map(colours.get, bulk.layers, itertools.repeat(-1)), int, len(bulk.layers))
    bad_entities += int(np.sum(layer_colours != bulk.colours))
    handles = set(bulk.handles)
    errors = len(auditor.errors) + len(bulk.owners) - bulk.owners.count(msp.block_record_handle)
    errors += len(bulk.handles) - len(handles) + len(handles.intersection(doc.entitydb.keys()))
    return [Check("DXF units are mm ($INSUNITS = 4; value is $INSUNITS)", doc.header.get("$INSUNITS") == 4,
                  doc.header.get("$INSUNITS", 0), 4),
            Check("DXF re-read without audit errors (errors)", errors == 0, errors, 0),
            Check("DXF entities LINE/LWPOLYLINE/TEXT on known layers with their layer's colour (others)",
                  bad_entities == 0, bad_entities, 0)]


def _outline_checks(fmt, shapes, not_cut, outlines):
    """Outlines closed, on CUT (``not_cut`` are not), simple, one per piece, with the pattern's areas."""
    invalid = sum(1 for s in shapes if not s.is_valid or s.is_empty)
    area_err = np.inf
    if len(shapes) == len(outlines):
        got = sorted(s.area for s in shapes)
        want = sorted(o.area for o in outlines)
        area_err = max(abs(g - w) / w for g, w in zip(got, want)) if want else 0.0
    return [Check(f"{fmt} outlines closed, simple, one per piece (bad outlines)",
                  not_cut == 0 and invalid == 0 and len(shapes) == len(outlines),
                  not_cut + invalid + abs(len(shapes) - len(outlines)), 0),
            Check(f"{fmt} outline areas equal the pattern's (max relative error)", area_err <= tol.DXF_AREA_RTOL,
                  area_err, tol.DXF_AREA_RTOL)]


def _overhang(points, sheet_mm):
    """How far (mm) the furthest point of ``points`` (P, 2) lies outside the sheet ``[0, W] x [0, H]``."""
    if len(points) == 0:
        return 0.0
    W, H = sheet_mm
    return float(max(0.0, -points.min(), (points[:, 0] - W).max(), (points[:, 1] - H).max()))


def _distance_to_segments(x, a, b):
    """Distance (mm) of points ``x`` (K, 2) from segments ``a -> b`` (K, 2) each."""
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", x - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), np.finfo(float).tiny),
                0.0, 1.0)
    return np.linalg.norm(x - (a + t[:, None] * d), axis=1)


def _hint(read, bulk, creases, layers, options):
    """Likely crease of each segment read (ezdxf's ``read`` LINEs, then ``bulk`` LINEs), -1 for no guess.

    In a file as written, the bulk LINEs are the segments of
    :func:`crease_segments` in order (each crease's as many as
    :func:`_cut_counts` says) but the first, which ezdxf read.
    """
    hint = np.full(read + bulk, -1)
    count = np.ones(len(creases), np.int64)
    perforate = _perforated(layers, options)
    try:
        count[perforate] = _cut_counts(np.linalg.norm(creases[perforate, 1] - creases[perforate, 0], axis=1),
                                       options.cut_mm, options.bridge_mm, options.vertex_margin_mm)[0]
    except FabricationError:                # creases too short to perforate: no guess
        return hint
    guess = np.repeat(np.arange(len(creases)), count)[1:1 + bulk]
    hint[read:read + len(guess)] = guess
    return hint


def _owners(seg, creases, atol, hint):
    """The crease each segment lies on, both its ends within ``atol``: ``(S,)`` index, -1 for none or several.

    A segment on its ``hint`` crease is that crease's (two creases can share
    a segment only by overlapping, which the drawn-once check finds: their
    spans overlap); the others are searched among all creases.
    """
    owner = np.full(len(seg), -1)
    if not len(seg) or not len(creases):
        return owner
    guessed = np.flatnonzero(hint >= 0)
    on = _on_crease(seg[guessed], creases[hint[guessed]], atol)
    owner[guessed[on]] = hint[guessed[on]]
    rest = np.flatnonzero(owner < 0)
    if not rest.size:
        return owner
    tree = shapely.STRtree(shapely.linestrings(creases))
    i, c = tree.query(shapely.points(seg[rest].mean(axis=1)), predicate="dwithin", distance=atol)
    on = _on_crease(seg[rest[i]], creases[c], atol)
    count = np.bincount(i[on], minlength=len(rest))
    found = np.full(len(rest), -1)
    found[i[on]] = c[on]
    owner[rest] = np.where(count == 1, found, -1)
    return owner


def _on_crease(seg, creases, atol):
    """Whether both ends of each segment (K, 2, 2) lie within ``atol`` of its crease (K, 2, 2)."""
    a, b = creases[:, 0], creases[:, 1]
    return (_distance_to_segments(seg[:, 0], a, b) <= atol) & (_distance_to_segments(seg[:, 1], a, b) <= atol)


def _runs(seg, owner, creases):
    """The segments on each crease in order along it: ``(index, crease, t)``.

    ``index`` (K,) the owned segments, sorted by crease and then by start;
    ``crease`` (K,) their creases; ``t`` (K, 2) where each begins and ends
    along its crease from its first vertex, mm (``t[:, 0] <= t[:, 1]``).
    """
    index = np.flatnonzero(owner >= 0)
    crease = owner[index]
    p = creases[crease, 0]
    d = creases[crease, 1] - p
    u = d / np.linalg.norm(d, axis=1)[:, None]
    t = np.sort(np.einsum("kjd,kd->kj", seg[index] - p[:, None], u), axis=1)
    order = np.lexsort((t[:, 0], crease))
    return index[order], crease[order], t[order]


def _crease_check(fmt, seg_layer, owner, runs, creases, layers, lengths, options, atol):
    """Every expected crease present once on its layer with its design length; no stray segment.

    A line crease must be one segment of its length; a perforated one cuts
    that span its length less the two vertex margins, bridges of
    ``bridge_mm`` and at least the margin clear of each vertex.
    """
    name = f"{fmt} creases on their layer with the design length (max error, mm)"
    if len(creases) == 0:
        return Check(name, True, 0.0, atol)
    stray = int(np.sum(owner < 0))
    mine = owner >= 0
    wrong_layer = int(np.sum(seg_layer[mine] != layers[owner[mine]]))
    _, crease, t = runs
    count = np.bincount(crease, minlength=len(creases))
    worst = np.inf
    if np.all(count > 0):
        first = np.cumsum(count) - count
        lo, hi = t[first, 0], t[first + count - 1, 1]
        L = np.linalg.norm(creases[:, 1] - creases[:, 0], axis=1)
        gap_error = np.zeros(len(t))
        same = crease[1:] == crease[:-1]
        gap_error[1:][same] = np.abs((t[1:, 0] - t[:-1, 1])[same] - options.bridge_mm)
        margin = options.vertex_margin_mm
        perforated = np.maximum.reduce([np.abs((hi - lo) + 2.0 * margin - lengths),
                                        np.maximum.reduceat(gap_error, first),
                                        np.maximum(0.0, margin - np.minimum(lo, L - hi))])
        line = np.where(count == 1, np.abs(hi - lo - lengths), np.inf)
        err = np.where(_perforated(layers, options), perforated, line)
        worst = float(np.max(err))
    passed = stray == 0 and wrong_layer == 0 and worst <= atol
    return Check(name, passed, worst if stray == 0 and wrong_layer == 0 else np.inf, atol)


def _spans(seg, owner, runs, creases):
    """What the segments cover: the stretch of each crease from its first cut's start to its furthest end, then
    every segment on no single crease; ``(spans (N, 2, 2) mm, count (N,))``, ``count`` the segments of each."""
    _, crease, t = runs
    first = np.flatnonzero(np.r_[True, crease[1:] != crease[:-1]]) if len(crease) else np.empty(0, int)
    c = crease[first]
    p = creases[c, 0]
    d = creases[c, 1] - p
    u = d / np.linalg.norm(d, axis=1)[:, None]
    lo = t[first, 0]
    hi = np.maximum.reduceat(t[:, 1], first) if len(first) else np.empty(0)
    spans = np.stack([p + lo[:, None] * u, p + hi[:, None] * u], axis=1)
    count = np.diff(np.r_[first, len(crease)])
    stray = seg[owner < 0]
    return np.concatenate([spans, stray]), np.concatenate([count, np.ones(len(stray), int)])


def _drawn_twice(seg, runs, others, atol):
    """Pairs of segments sharing a stretch longer than ``atol``: on one crease, or among ``others`` (N, 2, 2).

    ``others`` holds the spans of the creases (:func:`_spans`), the stray
    segments and the outline edges: a segment sharing a stretch with one of
    another crease or with an outline edge makes its span share it.  On one
    crease, the segments longer than ``atol`` in order along it overlap
    somewhere only if two consecutive ones do; the creases where they do are
    counted pair by pair.
    """
    index, crease, t = runs
    long = t[:, 1] - t[:, 0] > atol
    index, crease, t = index[long], crease[long], t[long]
    shared = np.minimum(t[:-1, 1], t[1:, 1]) - t[1:, 0]
    overlapping = np.zeros(crease.max(initial=-1) + 1, bool)
    overlapping[crease[1:][(crease[1:] == crease[:-1]) & (shared > atol)]] = True
    within = _overlapping_pairs(seg[index[overlapping[crease]]], atol)
    return within + _overlapping_pairs(others, atol)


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
