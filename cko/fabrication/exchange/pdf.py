"""Print-and-fold PDF of a crease pattern: 1:1 on A4 or Letter pages, tiled, verified by re-reading.

For folding paper by hand: every sheet of the pattern is printed at true size
(1 mm of the sheet is ``72 / 25.4`` pt of the page), each on as many pages of
the paper (:data:`PAPERS_MM`) as its drawing needs -- the bounding box of its
outlines and label boxes plus :data:`PAD_MM`, never the whole empty sheet --
portrait or landscape, whichever needs fewer.  A page has fixed margins
(:data:`MARGIN_MM`: printers cannot print to the edge), a bottom band
(:data:`BAND_MM`) with the page's label (``"<title>; sheet s of S, page r-c (k
of K)"``: row ``r`` from the top, column ``c`` from the left, page ``k`` of the
file's ``K``), the instruction to print at 100 %, a legend of the line styles
and two calibration squares, 10 mm and 1 in, and the drawing area above it.

Tiles of a sheet overlap by :data:`OVERLAP_MM`: each page draws the inner edge
of every overlap it shares as a thin grey line, and registration marks (a cross
in a circle, :data:`MARK_RADIUS_MM`) at the same sheet coordinates on both
pages of each seam, at a quarter and three quarters of its length, so the pages
are laid over each other, the marks made to coincide and taped.

Line styles (:data:`STYLES`) carry the meaning without colour, for a
black-and-white printer: cut solid black, mountain dash-dot dark red, valley
dashed dark blue, a crease on NOTES (flat) dotted grey.  The creases are lines
(no perforation, no kerf: paper folded by hand), the DXF's
(:func:`~cko.fabrication.exchange.dxf.sheet_content` and
:func:`~cko.fabrication.exchange.dxf.crease_segments` with the default
:class:`~cko.fabrication.exchange.dxf.DxfOptions`); labels are text in
standard Helvetica (not embedded) at their height and angle.

The file is written by hand (no dependency): PDF 1.6 (the version of
``/ViewerPreferences << /PrintScaling /None >>``, which asks a viewer not to
fit the page; everything else is PDF 1.2), a catalog, the page tree, one
Helvetica font, ``/Info`` with the title, one Flate-compressed content stream
per page and a cross-reference table.  A page's content is a block in page
millimetres (``k 0 0 k 0 0 cm``, ``k = 72 / 25.4``) for the band, then the
drawing: clipped to the drawing area (``re W n``) and moved by ``1 0 0 1 dx dy
cm`` so that its coordinates are the sheet's millimetres, written to
:func:`~cko.fabrication.exchange.dxf.coordinates_text` (10 decimals), the same text on every page that draws them.  Only
the outlines, creases and labels whose bounding box meets the page's tile are
drawn.

:func:`write_print_pdf` writes under a temporary name, re-reads the file with
the standard library (:func:`read_print_pdf`: the cross-reference table, the
objects, the inflated streams, the content operators) and checks it
(:func:`verify_print_pdf`): the page count and sizes, the calibration squares
to :data:`cko.tolerances.PRINT_PDF_ATOL_PT`, the 1:1 scale, the tiles covering
the drawing, the seams, every page drawing what meets its tile, and the union
of a sheet's pages through the DXF's drawing checks
(:func:`~cko.fabrication.exchange.dxf.drawing_checks`: every crease in its
style with its design length times the scale to 1e-6 mm, outlines closed with
the pattern's areas, nothing drawn twice, everything on the sheet).

Examples
--------
>>> import cko
>>> t = cko.solve({"name": "one", "kind": "energy", "n": 6,
...                "targets": [{"h1": 0.7, "h2": 0.2, "barrier": 5e-4}]}).tessellation
>>> pattern = cko.crease_pattern(t, scale_mm=30.0, sheet_mm=(420.0, 297.0))
>>> data = print_pdf(pattern, paper="letter", title="cko one")
>>> data[:8], len(print_layout(pattern, "letter")), b"/PrintScaling /None" in data
(b'%PDF-1.6', 1, True)
"""

from __future__ import annotations

import math
import os
import re
import zlib
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np
import shapely

from ... import tolerances as tol
from ...check import Check, tagged
from ...errors import FabricationError, VerificationError
from ...files import atomic_path
from ..fabricate import PAPER_CHOICES, SHEETS_MM, parse_paper
from ..labels import label_boxes
from .dxf import DxfOptions, coordinates_text, crease_segments, drawing_checks, require_verified, sheet_content
from .formats import Written

__all__ = ["PAPERS_MM", "STYLES", "PageTile", "PrintPage", "PrintPdf", "print_layout", "print_pdf",
           "read_print_pdf", "verify_print_pdf", "write_print_pdf", "write", "PT_PER_MM", "MARGIN_MM", "BAND_MM",
           "OVERLAP_MM", "PAD_MM", "CALIBRATION_MM", "MARK_RADIUS_MM", "FILE_NAME", "MAX_PAGES"]

#: Paper sizes, portrait (width, height), mm: the papers of the fabrication option ``paper``, sized as the
#: sheets of the same names (:data:`~cko.fabrication.fabricate.SHEETS_MM`, landscape there).
PAPERS_MM = {name: tuple(reversed(SHEETS_MM[name])) for name in PAPER_CHOICES}
#: Points per millimetre: the PDF's unit is 1/72 in.
PT_PER_MM = 72.0 / 25.4
#: Margin at the left, right, top and under the band, mm: what office printers leave unprinted (about 5 mm)
#: with room to spare.
MARGIN_MM = 10.0
#: Height of the bottom band (label, instruction, legend, calibration squares) above the bottom margin, mm.
BAND_MM = 30.0
#: Width of the stretch of the sheet that neighbouring tiles both show, mm (room for a registration mark).
OVERLAP_MM = 10.0
#: Room around a sheet's drawing (outlines and label boxes) on the tiles, mm.
PAD_MM = 3.0
#: Sides of the calibration squares, mm: 10 mm and 1 in.
CALIBRATION_MM = (10.0, 25.4)
#: Radius of the circle of a registration mark, mm (its cross reaches 1.4 radii from the centre).
MARK_RADIUS_MM = 3.0
#: The file :func:`write` writes: every sheet in one file.
FILE_NAME = "crease_pattern.pdf"
#: The most pages a print-and-fold PDF may have (a sheet of square metres would be hundreds of pages).
MAX_PAGES = 1000


@dataclass(frozen=True)
class Style:
    """How a kind of line is stroked: ``rgb`` (3 floats in [0, 1]), ``dash`` (mm on, off, ...; empty:
    solid) and ``width`` (mm)."""

    rgb: tuple
    dash: tuple
    width: float


_POINT_MM = 25.4 / 72.0
#: The line styles (sheet or page millimetres): the DXF's layers' meaning told by dashes, for a
#: black-and-white printer, and by dark colours (red mountain, blue valley as in the DXF) for a colour one.
#: ``guide`` draws the overlaps' edges and the registration marks.
STYLES = {
    "cut": Style((0.0, 0.0, 0.0), (), 0.5 * _POINT_MM),
    "mountain": Style((0.6, 0.0, 0.0), (2.5, 0.8, 0.4, 0.8), 0.4 * _POINT_MM),
    "valley": Style((0.0, 0.0, 0.6), (1.5, 0.8), 0.4 * _POINT_MM),
    "notes": Style((0.45, 0.45, 0.45), (0.3, 0.6), 0.3 * _POINT_MM),
    "guide": Style((0.55, 0.55, 0.55), (), 0.3 * _POINT_MM),
}
#: The DXF layer of each crease style, and back.
_LAYER_OF_STYLE = {"mountain": "MOUNTAIN", "valley": "VALLEY", "notes": "NOTES"}
_STYLE_OF_LAYER = {v: k for k, v in _LAYER_OF_STYLE.items()}
#: The legend's words.
_LEGEND = {"cut": "cut", "mountain": "mountain fold", "valley": "valley fold", "notes": "flat (no fold)"}
_TITLE = "cko crease pattern"
_PRINT_AT = "Print at 100 % (actual size), no fit to page: the squares must measure 10 mm and 1 in."
_TILED = ("Pages overlap by {:g} mm: lay each page over its neighbour with the circled crosses on each other "
          "(against a window) and the page's edge on the grey line, then tape.")
#: Helvetica's advance widths (1/1000 em) of the characters 32..126 in WinAnsiEncoding (Adobe's AFM, with
#: quotesingle and grave at 39 and 96); other characters are taken as 556.
_HELVETICA = [int(w) for w in (
    "278 278 355 556 556 889 667 191 333 333 389 584 278 333 278 278 556 556 556 556 556 556 556 556 556 556 278 "
    "278 584 584 584 556 1015 667 667 722 722 667 611 778 722 278 500 667 556 833 722 778 667 778 722 667 611 722 "
    "667 944 667 667 611 278 278 278 469 556 333 556 556 500 556 556 278 556 556 222 222 500 222 833 556 556 556 "
    "556 333 500 278 556 500 722 500 500 500 334 260 334 584").split()]
#: Helvetica's cap height, em: a label's middle is half of it above its baseline.
_CAP_HEIGHT = 0.718
#: Control-point distance of a quarter circle drawn as a cubic Bezier curve, radii.
_KAPPA = 4.0 / 3.0 * (math.sqrt(2.0) - 1.0)


def _paper(paper):
    """``(name, (width, height) mm portrait)`` of a paper name of :data:`PAPERS_MM` (any case,
    :func:`~cko.fabrication.fabricate.parse_paper`)."""
    name = parse_paper(paper, "print PDF option")
    return name, PAPERS_MM[name]


# ---------------------------------------------------------------------------------------------- layout
@dataclass(frozen=True)
class PageTile:
    """One page of the print: the part ``tile_mm`` of sheet ``sheet`` drawn at true size.

    Attributes
    ----------
    sheet : int
        0-based.
    row, column : int
        1-based, rows from the top of the drawing, columns from its left; ``rows`` x ``columns`` pages
        print the sheet.
    page_mm : (2,) float
        The page as printed (portrait or landscape), mm.
    area_mm : (4,) float
        The drawing area ``(x0, y0, x1, y1)`` on the page, page mm (origin at the bottom left).
    tile_mm : (4,) float
        The part of the sheet it shows ``(x0, y0, x1, y1)``, sheet mm: the same size as ``area_mm``.
    """

    sheet: int
    row: int
    column: int
    rows: int
    columns: int
    page_mm: tuple
    area_mm: tuple
    tile_mm: tuple


def _drawing_box(outlines, labels):
    """``(x0, y0, x1, y1)`` sheet mm: the bounding box of the outlines and label boxes, :data:`PAD_MM` more."""
    shapes = list(outlines) + list(label_boxes(labels))
    x0, y0, x1, y1 = shapely.total_bounds(shapes)
    return x0 - PAD_MM, y0 - PAD_MM, x1 + PAD_MM, y1 + PAD_MM


def _area(page_mm):
    """The drawing area of a page ``(x0, y0, x1, y1)``, page mm: inside the margins, above the band."""
    w, h = page_mm
    return MARGIN_MM, MARGIN_MM + BAND_MM, w - MARGIN_MM, h - MARGIN_MM


def _count(extent, span):
    """Tiles of ``span`` mm, overlapping by :data:`OVERLAP_MM`, that cover ``extent`` mm."""
    return 1 if extent <= span else math.ceil((extent - OVERLAP_MM) / (span - OVERLAP_MM))


def _grid(box, page_mm):
    """``(rows, columns)`` of pages ``page_mm`` that tile the drawing ``box``."""
    x0, y0, x1, y1 = _area(page_mm)
    return _count(box[3] - box[1], y1 - y0), _count(box[2] - box[0], x1 - x0)


def _sheet_tiles(sheet, box, paper_mm):
    """The pages of one sheet whose drawing is ``box``: portrait or landscape, whichever needs fewer (portrait
    on a tie); the tiles centred on the drawing, row by row from the top."""
    w, h = paper_mm
    page = min(((w, h), (h, w)), key=lambda p: math.prod(_grid(box, p)))
    rows, columns = _grid(box, page)
    area = _area(page)
    aw, ah = area[2] - area[0], area[3] - area[1]
    left = box[0] - 0.5 * (columns * aw - (columns - 1) * OVERLAP_MM - (box[2] - box[0]))
    top = box[3] + 0.5 * (rows * ah - (rows - 1) * OVERLAP_MM - (box[3] - box[1]))
    tiles = []
    for r in range(rows):
        y1 = top - r * (ah - OVERLAP_MM)
        for c in range(columns):
            x0 = left + c * (aw - OVERLAP_MM)
            tiles.append(PageTile(sheet, r + 1, c + 1, rows, columns, page, area, (x0, y1 - ah, x0 + aw, y1)))
    return tiles


def print_layout(pattern, paper="A4"):
    """The pages that print ``pattern``: every sheet in order, each tiled (module docstring).

    Parameters
    ----------
    pattern : CreasePattern
        mm.
    paper : {"A4", "letter"}

    Returns
    -------
    list of PageTile

    Raises
    ------
    FabricationError
        An unknown paper, or more than :data:`MAX_PAGES` pages.
    """
    name, size = _paper(paper)
    pages = []
    for s in range(pattern.sheets):
        outlines, _, _, _, labels = sheet_content(pattern, s, DxfOptions())
        pages += _sheet_tiles(s, _drawing_box(outlines, labels), size)
        if len(pages) > MAX_PAGES:
            raise FabricationError(f"print PDF option 'paper' = {name}: the pattern would need more than "
                                   f"{MAX_PAGES} pages at {pattern.scale_mm:g} mm per unit; use a smaller scale, or "
                                   "the DXF or SVG for a plotter or cutter")
    return pages


# ---------------------------------------------------------------------------------------------- writing
def _fmt(x):
    """A number as PDF writes it: positional, the shortest digits that read back as the same double."""
    return np.format_float_positional(float(x), unique=True, trim="-")


def _stroke_style(name):
    """The operators that set style ``name`` of :data:`STYLES` (user units mm)."""
    s = STYLES[name]
    return (f"{_fmt(s.width)} w [{' '.join(map(_fmt, s.dash))}] 0 d "
            f"{' '.join(map(_fmt, s.rgb))} RG\n")


def _lines(segments):
    """Path operators ``x0 y0 m x1 y1 l`` of segments ``(S, 2, 2)``, mm, one subpath each."""
    x = coordinates_text(np.reshape(segments, (-1, 4)))
    return "\n".join(x[:, 0] + " " + x[:, 1] + " m " + x[:, 2] + " " + x[:, 3] + " l") + "\n" if len(x) else ""


def _ring(ring):
    """Path operators of a closed ring ``(k, 2)`` (its last point the first's, as shapely's)."""
    x = coordinates_text(np.asarray(ring, float)[:-1])
    pts = x[:, 0] + " " + x[:, 1]
    return pts[0] + " m " + " l ".join(pts[1:]) + " l h\n"


def _meets(lo, hi, tile):
    """Which boxes ``lo``, ``hi`` (N, 2) meet the closed rectangle ``tile`` ``(x0, y0, x1, y1)``."""
    return (lo[:, 0] <= tile[2]) & (hi[:, 0] >= tile[0]) & (lo[:, 1] <= tile[3]) & (hi[:, 1] >= tile[1])


def _segment_meets(segments, tile):
    return _meets(segments.min(axis=1), segments.max(axis=1), tile) if len(segments) else np.zeros(0, bool)


def _pdf_string(text):
    """A PDF literal string of ``text`` in WinAnsiEncoding (cp1252; what it cannot encode is ``?``)."""
    out = []
    for byte in text.encode("cp1252", errors="replace"):
        ch = chr(byte)
        out.append("\\" + ch if ch in "()\\" else ch if 32 <= byte < 127 else f"\\{byte:03o}")
    return "(" + "".join(out) + ")"


def _advances(text, size):
    """The advance width of each character of ``text`` (1 byte each in cp1252) in Helvetica at ``size`` (the
    unit of ``size``): (len(text),) float."""
    codes = np.frombuffer(text.encode("cp1252", errors="replace"), np.uint8).astype(int)
    ascii_ = (codes >= 32) & (codes < 127)
    return size * np.where(ascii_, np.asarray(_HELVETICA)[np.clip(codes - 32, 0, 94)], 556) / 1000.0


def _text_width(text, size):
    """Width of ``text`` in Helvetica at ``size`` (the unit of ``size``)."""
    return float(np.sum(_advances(text, size)))


def _text(text, size, x, y, angle=0.0):
    """Operators drawing ``text`` with its baseline starting at ``(x, y)``, turned by ``angle`` degrees."""
    a = math.radians(angle)
    c, s = math.cos(a), math.sin(a)
    return f"BT /F1 {_fmt(size)} Tf {' '.join(map(_fmt, (c, s, -s, c, x, y)))} Tm {_pdf_string(text)} Tj ET\n"


def _label(label):
    """A label as text centred on its point (the DXF's middle-centre), at its height and angle."""
    h, a = float(label.height), math.radians(float(label.angle))
    dx, dy = -0.5 * _text_width(label.text, h), -0.5 * _CAP_HEIGHT * h
    x = float(label.xy[0]) + dx * math.cos(a) - dy * math.sin(a)
    y = float(label.xy[1]) + dx * math.sin(a) + dy * math.cos(a)
    return _text(label.text, h, x, y, float(label.angle))


def _fit(text, size, width, smallest):
    """``(text, size)``: ``size`` shrunk until ``text`` fits ``width``, down to ``smallest``, then the longest
    end of ``text`` that fits after ``...``."""
    now = _text_width(text, size)
    if now <= width:
        return text, size
    size = max(smallest, size * width / now)
    advances = _advances(text, size)
    if advances.sum() <= width:
        return text, size
    keep = int(np.searchsorted(np.cumsum(advances[::-1]), width - _text_width("...", size), side="right"))
    return "..." + text[len(text) - keep:], size


@dataclass(frozen=True)
class _Sheet:
    """What a sheet draws: crease ``segments`` (S, 2, 2) mm and their ``styles`` (S,), ``outlines`` (list of
    shapely Polygon) and ``labels``, with the bounding boxes ``(lo, hi)`` (N, 2) mm of the outlines
    (``outline_box``) and of the labels' boxes (``label_box``)."""

    segments: np.ndarray
    styles: np.ndarray
    outlines: list
    outline_box: tuple
    labels: list
    label_box: tuple


def _boxes(shapes):
    """``(lo, hi)``: the bounding boxes of ``shapes``, (N, 2) each, mm."""
    b = shapely.bounds(np.asarray(shapes, dtype=object)).reshape(-1, 4)
    return b[:, :2], b[:, 2:]


def _sheet(pattern, sheet):
    outlines, creases, layers, _, labels = sheet_content(pattern, sheet, DxfOptions())
    segments, crease = crease_segments(creases, layers, DxfOptions())
    styles = np.array([_STYLE_OF_LAYER[k] for k in np.asarray(layers)[crease]], dtype=object)
    return _Sheet(np.asarray(segments, float).reshape(-1, 2, 2), styles, outlines, _boxes(outlines), labels,
                  _boxes(label_boxes(labels)))


def _neighbours(tile, tiles):
    """The tiles of ``tile``'s sheet right of, left of, above and below it: ``{side: PageTile}``."""
    near = {(t.row, t.column): t for t in tiles if t.sheet == tile.sheet}
    r, c = tile.row, tile.column
    sides = {"right": (r, c + 1), "left": (r, c - 1), "above": (r - 1, c), "below": (r + 1, c)}
    return {side: near[rc] for side, rc in sides.items() if rc in near}


def _seam_marks(first, second):
    """The registration marks of the seam between neighbours ``first`` (left or above) and ``second``: (2, 2)
    sheet mm, on the middle line of their overlap at a quarter and three quarters of its length."""
    a, b = first.tile_mm, second.tile_mm
    if first.row == second.row:
        x = 0.5 * (b[0] + a[2])
        return np.array([[x, a[1] + 0.25 * (a[3] - a[1])], [x, a[1] + 0.75 * (a[3] - a[1])]])
    y = 0.5 * (a[1] + b[3])
    return np.array([[a[0] + 0.25 * (a[2] - a[0]), y], [a[0] + 0.75 * (a[2] - a[0]), y]])


def _guides(tile, near):
    """The inner edges of ``tile``'s overlaps with its neighbours ``near`` (:func:`_neighbours`): (G, 2, 2)
    sheet mm, each where the neighbour's tile ends."""
    x0, y0, x1, y1 = tile.tile_mm
    at = {"right": lambda t: [[t[0], y0], [t[0], y1]], "left": lambda t: [[t[2], y0], [t[2], y1]],
          "above": lambda t: [[x0, t[1]], [x1, t[1]]], "below": lambda t: [[x0, t[3]], [x1, t[3]]]}
    return np.array([at[side](t.tile_mm) for side, t in near.items()], float).reshape(-1, 2, 2)


def _marks(tile, near):
    """The registration marks on ``tile``: (M, 2) sheet mm, those of each seam with a neighbour."""
    pairs = [(tile, t) if side in ("right", "below") else (t, tile) for side, t in near.items()]
    return np.concatenate([_seam_marks(a, b) for a, b in pairs] + [np.empty((0, 2))])


def _mark(centre):
    """Path operators of a registration mark: a circle (four Bezier quarters) and a cross through ``centre``."""
    r, k, arm = MARK_RADIUS_MM, _KAPPA * MARK_RADIUS_MM, 1.4 * MARK_RADIUS_MM
    around = np.array([(r, 0), (r, k), (k, r), (0, r), (-k, r), (-r, k), (-r, 0), (-r, -k), (-k, -r), (0, -r),
                       (k, -r), (r, -k), (r, 0)], float)
    x = coordinates_text(np.asarray(centre, float) + around)
    p = x[:, 0] + " " + x[:, 1]
    curves = " ".join(f"{p[i]} {p[i + 1]} {p[i + 2]} c" for i in range(1, 13, 3))
    cx, cy = (float(v) for v in centre)
    cross = _lines([[[cx - arm, cy], [cx + arm, cy]], [[cx, cy - arm], [cx, cy + arm]]])
    return f"{p[0]} m {curves} h\n{cross}"


def _drawing(sheet, tile, near):
    """The drawing's operators on ``tile``'s page (sheet mm): outlines, creases by style, labels, guides."""
    t = tile.tile_mm
    out = []
    rings = [_ring(o.exterior.coords) for o, m in zip(sheet.outlines, _meets(*sheet.outline_box, t)) if m]
    if rings:
        out += [_stroke_style("cut"), *rings, "S\n"]
    seen = _segment_meets(sheet.segments, t)
    for name in ("valley", "mountain", "notes"):
        mine = seen & (sheet.styles == name)
        if np.any(mine):
            out += [_stroke_style(name), _lines(sheet.segments[mine]), "S\n"]
    labels = [lb for lb, m in zip(sheet.labels, _meets(*sheet.label_box, t)) if m]
    if labels:
        out += ["0.25 0.25 0.25 rg\n"] + [_label(lb) for lb in labels]
    if near:
        out += [_stroke_style("guide"), _lines(_guides(tile, near))] + [_mark(c) for c in _marks(tile, near)]
        out.append("S\n")
    return "".join(out)


def _legend_styles(pattern):
    """The styles the legend shows: cut, mountain, valley, and notes when some sheet has a flat crease."""
    flat = any(np.any(np.asarray(p.crease_assignment) == "F") for p in pattern.pieces)
    return ("cut", "mountain", "valley") + (("notes",) if flat else ())


def _band(tile, label, legend, tiled):
    """The bottom band's operators (page mm): the page label, the instruction, the legend, the squares."""
    w = tile.page_mm[0]
    small, inch = CALIBRATION_MM
    right = w - MARGIN_MM
    text_width = right - inch - small - 8.0 - MARGIN_MM
    y0 = MARGIN_MM + 2.0
    out = [_stroke_style("cut"), f"{_fmt(right - inch)} {_fmt(y0)} {_fmt(inch)} {_fmt(inch)} re ",
           f"{_fmt(right - inch - 4.0 - small)} {_fmt(y0)} {_fmt(small)} {_fmt(small)} re S\n", "0 0 0 rg\n",
           _text("1 in", 3.0, right - 0.5 * inch - 0.5 * _text_width("1 in", 3.0), y0 + 0.5 * inch - 1.0),
           _text("10 mm", 2.4, right - inch - 4.0 - 0.5 * small - 0.5 * _text_width("10 mm", 2.4), y0 + small + 1.5)]
    for text, size, y in ((label, 3.2, MARGIN_MM + 23.0), (_PRINT_AT, 2.4, MARGIN_MM + 17.5)) + (
            ((_TILED.format(OVERLAP_MM), 2.2, MARGIN_MM + 4.0),) if tiled else ()):
        text, size = _fit(text, size, text_width, 1.6)
        out.append(_text(text, size, MARGIN_MM, y))
    x, y = MARGIN_MM, MARGIN_MM + 10.5
    for name in legend:
        out += [_stroke_style(name), _lines([[[x, y + 0.8], [x + 10.0, y + 0.8]]]), "S\n", "0 0 0 rg\n",
                _text(_LEGEND[name], 2.4, x + 11.5, y)]
        x += 16.5 + _text_width(_LEGEND[name], 2.4)
    return "".join(out)


def _page_label(tile, k, count, sheets):
    """Where page ``k`` (1-based) of ``count`` lies: ``"sheet s of S, page r-c (k of K)"``."""
    return f"sheet {tile.sheet + 1} of {sheets}, page {tile.row}-{tile.column} ({k} of {count})"


def _page_content(sheet, tile, tiles, label, legend):
    """The content stream of ``tile``'s page: the band in page mm, then the drawing clipped to its area and
    moved to sheet mm."""
    k = _fmt(PT_PER_MM)
    x0, y0, x1, y1 = tile.area_mm
    dx, dy = x0 - tile.tile_mm[0], y0 - tile.tile_mm[1]
    near = _neighbours(tile, tiles)
    return (f"q {k} 0 0 {k} 0 0 cm\n{_band(tile, label, legend, tile.rows * tile.columns > 1)}Q\n"
            f"q {k} 0 0 {k} 0 0 cm\n{_fmt(x0)} {_fmt(y0)} {_fmt(x1 - x0)} {_fmt(y1 - y0)} re W n\n"
            f"1 0 0 1 {_fmt(dx)} {_fmt(dy)} cm\n{_drawing(sheet, tile, near)}Q\n")


def _utf16(text):
    """A PDF text string (hex, UTF-16BE with its byte order mark) of any ``text``."""
    return "<FEFF" + text.encode("utf-16-be", errors="replace").hex().upper() + ">"


def _pdf_file(contents, pages_pt, title):
    """The bytes of a PDF with one page of size ``pages_pt[i]`` (pt) per content stream ``contents[i]``."""
    out = bytearray(b"%PDF-1.6\n%\xe2\xe3\xcf\xd3\n")
    offsets = []

    def add(body):
        offsets.append(len(out))
        out.extend(f"{len(offsets)} 0 obj\n".encode() + body + b"\nendobj\n")

    count = len(contents)
    kids = " ".join(f"{5 + 2 * i} 0 R" for i in range(count))
    add(b"<< /Type /Catalog /Pages 2 0 R /ViewerPreferences << /PrintScaling /None >> >>")
    add(f"<< /Type /Pages /Kids [{kids}] /Count {count} >>".encode())
    add(b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica /Encoding /WinAnsiEncoding >>")
    add(f"<< /Title {_utf16(title)} /Producer (cko) /Creator (cko) >>".encode())
    for i, (content, (w, h)) in enumerate(zip(contents, pages_pt)):
        add(f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {_fmt(w)} {_fmt(h)}] /Resources << /Font << /F1 3 0 R >> "
            f">> /Contents {6 + 2 * i} 0 R >>".encode())
        z = zlib.compress(content.encode("ascii"), 6)
        add(f"<< /Length {len(z)} /Filter /FlateDecode >>\nstream\n".encode() + z + b"\nendstream")
    xref = len(out)
    out.extend(f"xref\n0 {len(offsets) + 1}\n0000000000 65535 f\r\n".encode())
    out.extend("".join(f"{o:010d} 00000 n\r\n" for o in offsets).encode())
    out.extend(f"trailer\n<< /Size {len(offsets) + 1} /Root 1 0 R /Info 4 0 R >>\nstartxref\n{xref}\n%%EOF\n"
               .encode())
    return bytes(out)


def print_pdf(pattern, *, paper="A4", title=None):
    """The print-and-fold PDF of every sheet of ``pattern``, tiled onto ``paper`` (module docstring).

    Parameters
    ----------
    pattern : CreasePattern
        mm.
    paper : {"A4", "letter"}
        Pages of 210 x 297 mm or 8.5 x 11 in, each portrait or landscape.
    title : str or None
        The document's title and the start of every page's label (default ``"cko crease pattern"``).

    Returns
    -------
    bytes

    Raises
    ------
    FabricationError
        An unknown paper, or more than :data:`MAX_PAGES` pages.
    """
    return _print(pattern, paper, title)[0]


def _print(pattern, paper, title):
    """``(bytes, tiles)``: :func:`print_pdf`'s file and its pages (:func:`print_layout`)."""
    tiles = print_layout(pattern, paper)
    title = title or _TITLE
    legend = _legend_styles(pattern)
    sheets = [_sheet(pattern, s) for s in range(pattern.sheets)]
    labels = [f"{title}; {_page_label(t, k + 1, len(tiles), pattern.sheets)}" for k, t in enumerate(tiles)]
    contents = [_page_content(sheets[t.sheet], t, tiles, label, legend) for t, label in zip(tiles, labels)]
    sizes = [(w * PT_PER_MM, h * PT_PER_MM) for w, h in (t.page_mm for t in tiles)]
    return _pdf_file(contents, sizes, title), tiles


# ---------------------------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class PrintPage:
    """One page of a print-and-fold PDF as re-read (:func:`read_print_pdf`).

    Attributes
    ----------
    size_pt : (2,) float
        The MediaBox's width and height, pt.
    fonts : tuple of str
        The BaseFont of every font of the page's resources.
    clip_pt : (4,) float or None
        The drawing's clip rectangle ``(x0, y0, x1, y1)``, page pt.
    matrix : (6,) float or None
        The transformation (``a b c d e f``, pt) of the drawing's coordinates to the page's.
    tile_mm : (4,) float or None
        The clip rectangle in the drawing's coordinates (sheet mm).
    segments : dict
        Style name (``mountain``, ``valley``, ``notes``) -> (S, 2, 2) float, every two-point subpath stroked in
        that style inside the clip, drawing coordinates (sheet mm).
    outlines : list of (k, 2) float
        The closed subpaths stroked in the cut style inside the clip, each ring closed (its first point
        repeated), sheet mm; ``open_cuts`` counts the cut-style subpaths that are not closed.
    marks : (M, 2) float
        Centres of the registration marks (guide-style circles) inside the clip, sheet mm.
    guides : (G, 2, 2) float
        The other guide-style two-point subpaths inside the clip (overlap edges, the marks' crosses), sheet mm.
    labels : list of (str, float, float)
        Texts inside the clip: the text and its origin (sheet mm).
    squares_pt : list of (float, float)
        Width and height, pt, of every rectangle (``re``) stroked outside the clip.
    legend : tuple of str
        The styles of the two-point subpaths stroked outside the clip.
    texts : list of str
        The texts outside the clip.
    unexpected : int
        Operators, subpaths and styles that are none of these.
    """

    size_pt: tuple
    fonts: tuple
    clip_pt: tuple
    matrix: tuple
    tile_mm: tuple
    segments: dict
    outlines: list
    open_cuts: int
    marks: np.ndarray
    guides: np.ndarray
    labels: list
    squares_pt: list
    legend: tuple
    texts: list
    unexpected: int


@dataclass(frozen=True)
class PrintPdf:
    """A print-and-fold PDF as re-read: its ``version`` (``"1.6"``), ``title`` (/Info), ``print_scaling`` (the
    catalog's /ViewerPreferences /PrintScaling, or None) and ``pages`` (list of :class:`PrintPage`)."""

    version: str
    title: str
    print_scaling: str
    pages: list


class _Name(str):
    """A PDF name (without its slash)."""


@dataclass(frozen=True)
class _Ref:
    number: int
    generation: int


_DELIMITERS = rb"()<>\[\]{}/%"
_WHITE = rb"\x00\t\n\x0c\r "                # as a regular expression's character class
_WHITE_BYTES = b"\x00\t\n\x0c\r "
_TOKEN = re.compile(rb"[%s]*(?:%%[^\r\n]*[%s]*)*(?:(<<|>>|\[|\])|\(((?:[^\\()]|\\.)*)\)|<([0-9A-Fa-f%s]*)>"
                    rb"|/([^%s%s]*)|([+-]?(?:\d+\.?\d*|\.\d+))(?![^%s%s])|([^%s%s]+))"
                    % (_WHITE, _WHITE, _WHITE, _WHITE, _DELIMITERS, _WHITE, _DELIMITERS, _WHITE, _DELIMITERS),
                    re.S)
_ESCAPES = {b"n": b"\n", b"r": b"\r", b"t": b"\t", b"b": b"\b", b"f": b"\f", b"(": b"(", b")": b")", b"\\": b"\\"}
_ESCAPE = re.compile(rb"\\([0-7]{1,3}|\r\n|[\r\n]|.)", re.S)


def _unescape(raw):
    """The bytes of a literal string's body ``raw`` (its escapes resolved)."""
    def one(m):
        e = m.group(1)
        if e[:1].isdigit():
            return bytes([int(e, 8) & 255])
        return b"" if e in (b"\r\n", b"\r", b"\n") else _ESCAPES.get(e, e)
    return _ESCAPE.sub(one, raw)


def _tokens(data, pos=0, end=None):
    """``(kind, value)`` tokens of PDF syntax from ``pos``: kind one of ``delim``, ``string`` (bytes), ``hex``
    (bytes), ``name``, ``number`` (float), ``word``; stops at the end or at a word ``stream``."""
    end = len(data) if end is None else end
    while pos < end:
        m = _TOKEN.match(data, pos, end)
        if m is None:
            if data[pos:end].strip(_WHITE_BYTES):
                raise VerificationError(f"unreadable PDF syntax at byte {pos}")
            return
        pos = m.end()
        delim, string, hexa, name, number, word = m.groups()
        if delim is not None:
            yield "delim", delim.decode(), pos
        elif string is not None:
            yield "string", _unescape(string), pos
        elif hexa is not None:
            digits = re.sub(rb"[%s]" % _WHITE, b"", hexa)
            yield "hex", bytes.fromhex((digits + b"0" * (len(digits) % 2)).decode()), pos
        elif name is not None:
            yield "name", _Name(name.decode("latin-1")), pos
        elif number is not None:
            yield "number", float(number), pos
        else:
            yield "word", word.decode("latin-1"), pos
            if word == b"stream":
                return


def _parse(tokens, pending):
    """One object from ``pending`` (a lookahead list) then ``tokens``."""
    kind, value, _ = pending.pop(0) if pending else next(tokens)
    if kind == "delim" and value in ("<<", "["):
        close = ">>" if value == "<<" else "]"
        items = []
        while True:
            if not pending:
                pending.append(next(tokens))
            if pending[0][:2] == ("delim", close):
                pending.pop(0)
                break
            items.append(_reference(tokens, pending, _parse(tokens, pending)))
        if close == "]":
            return items
        if len(items) % 2 or not all(isinstance(k, _Name) for k in items[::2]):
            raise VerificationError("a PDF dictionary's keys are not names")
        return dict(zip(items[::2], items[1::2]))
    if kind in ("string", "hex", "name", "number"):
        return value
    if kind == "word" and value in ("true", "false", "null"):
        return {"true": True, "false": False, "null": None}[value]
    raise VerificationError(f"unexpected PDF token {value!r}")


def _reference(tokens, pending, value):
    """``value``, or the reference ``value g R`` when the next two tokens are ``g`` and ``R``."""
    if not isinstance(value, float) or not value.is_integer():
        return value
    while len(pending) < 2:
        token = next(tokens, None)
        if token is None:
            return value
        pending.append(token)
    if pending[0][0] == "number" and pending[1][:2] == ("word", "R"):
        generation = pending[0][1]
        del pending[:2]
        return _Ref(int(value), int(generation))
    return value


def _xref(data):
    """Object number -> byte offset, from the cross-reference table that ``startxref`` points to, and the
    trailer dictionary."""
    at = data.rfind(b"startxref")
    if at < 0:
        raise VerificationError("no startxref")
    pos = int(data[at + 9:].split()[0])
    if data[pos:pos + 4] != b"xref":
        raise VerificationError(f"no cross-reference table at byte {pos}")
    pos += 4
    offsets = {}
    head = re.compile(rb"[\r\n ]*(\d+) (\d+)[ ]*\r?\n")
    entry = re.compile(rb"(\d{10}) (\d{5}) ([nf])(?: \r| \n|\r\n)")
    while (m := head.match(data, pos)) is not None:
        first, count = int(m.group(1)), int(m.group(2))
        pos = m.end()
        for number in range(first, first + count):
            e = entry.match(data, pos)
            if e is None:
                raise VerificationError(f"a bad cross-reference entry at byte {pos}")
            if e.group(3) == b"n":
                offsets[number] = int(e.group(1))
            pos = e.end()
    trailer = re.compile(rb"[\r\n ]*trailer").match(data, pos)
    if trailer is None:
        raise VerificationError("no trailer after the cross-reference table")
    return offsets, _parse(_tokens(data, trailer.end()), [])


def _object(data, offsets, ref):
    """The object ``ref`` (a :class:`_Ref` or an object number): its value, and for a stream
    ``(dict, inflated bytes)``."""
    number = ref.number if isinstance(ref, _Ref) else ref
    if number not in offsets:
        raise VerificationError(f"object {number} is not in the cross-reference table")
    m = re.compile(rb"(\d+) (\d+) obj").match(data, offsets[number])
    if m is None or int(m.group(1)) != number:
        raise VerificationError(f"object {number} is not at its offset {offsets[number]}")
    tokens = _tokens(data, m.end())
    pending = []
    value = _parse(tokens, pending)
    kind, word, pos = pending.pop(0) if pending else next(tokens)
    if (kind, word) == ("word", "endobj"):
        return value
    if (kind, word) != ("word", "stream") or not isinstance(value, dict):
        raise VerificationError(f"object {number} does not end with endobj")
    start = pos + (2 if data[pos:pos + 2] == b"\r\n" else 1)
    length = value.get("Length")
    if not isinstance(length, float) or data[start + int(length):start + int(length) + 11].strip() != b"endstream":
        raise VerificationError(f"the stream of object {number} is not /Length bytes long")
    raw = data[start:start + int(length)]
    return value, zlib.decompress(raw) if value.get("Filter") == "FlateDecode" else raw


def _text_string(value):
    """A PDF text string as str: UTF-16BE with a byte order mark, else Latin-1 (PDFDocEncoding's letters)."""
    if value is None:
        return None
    if value[:2] == b"\xfe\xff":
        return value[2:].decode("utf-16-be", errors="replace")
    return value.decode("latin-1")


_IDENTITY = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)


def _times(m, n):
    """The matrix ``m`` then ``n`` (PDF's row-vector convention: ``p m n``)."""
    a, b, c, d, e, f = m
    A, B, C, D, E, F = n
    return (a * A + b * C, a * B + b * D, c * A + d * C, c * B + d * D, e * A + f * C + E, e * B + f * D + F)


def _apply(m, points):
    """Points ``(N, 2)`` through matrix ``m``."""
    p = np.asarray(points, float).reshape(-1, 2)
    a, b, c, d, e, f = m
    return np.stack([a * p[:, 0] + c * p[:, 1] + e, b * p[:, 0] + d * p[:, 1] + f], axis=1)


def _inverse(m):
    a, b, c, d, e, f = m
    det = a * d - b * c
    ia, ib, ic, id_ = d / det, -b / det, -c / det, a / det
    return ia, ib, ic, id_, -(e * ia + f * ic), -(e * ib + f * id_)


@dataclass
class _Subpath:
    points: list
    curved: bool = False
    closed: bool = False
    rect: bool = False


@dataclass(frozen=True)
class _State:
    """The graphics state that matters here: the transformation, the stroke's width, dash and colour, the
    clip rectangle (pt), the font (name, size) and the text matrix."""

    ctm: tuple = _IDENTITY
    width: float = 1.0
    dash: tuple = ()
    rgb: tuple = (0.0, 0.0, 0.0)
    clip: tuple = None
    tf: tuple = None
    tm: tuple = None


@dataclass
class _Painted:
    """What a page's content painted: strokes ``(subpaths, state)``, texts ``(bytes, state)``, the clip
    rectangles set (pt) and the operators not understood."""

    strokes: list
    texts: list
    clips: list
    unexpected: int = 0


_OPERANDS = {"q": 0, "Q": 0, "cm": 6, "w": 1, "d": 2, "RG": 3, "rg": 3, "m": 2, "l": 2, "c": 6, "h": 0, "re": 4,
             "W": 0, "n": 0, "S": 0, "BT": 0, "ET": 0, "Tf": 2, "Tm": 6, "Tj": 1}


#: A content stream's tokens: a number, a name, a literal string, an array's bracket, an operator, or anything
#: else (one character: not what :func:`print_pdf` writes).
_CONTENT_TOKEN = re.compile(rb"([+-]?(?:\d+\.?\d*|\.\d+))(?![^%s%s])|(/[^%s%s]*)|(\((?:[^\\()]|\\.)*\))|([\[\]])"
                            rb"|([^%s%s]+)|(\S)" % ((_WHITE, _DELIMITERS) * 3), re.S)


def _interpret(content):
    """Run the operators of a content stream (only those :func:`print_pdf` writes): :class:`_Painted`."""
    painted = _Painted([], [], [])
    state, stack, path, clip_next = _State(), [], [], False
    operands, array = [], None
    for number, name, string, bracket, word, other in _CONTENT_TOKEN.findall(content):
        if number:
            (operands if array is None else array).append(float(number))
        elif word in (b"l", b"m") and len(operands) == 2 and (word == b"m" or (path and not path[-1].closed)):
            if word == b"m":
                path.append(_Subpath([tuple(operands)]))
            else:
                path[-1].points.append(tuple(operands))
            operands = []
        elif word and _OPERANDS.get(word.decode("latin-1")) == len(operands) and array is None:
            state, path, clip_next = _operate(word.decode("latin-1"), operands, state, stack, path, clip_next,
                                              painted)
            operands = []
        elif name or string:
            operands.append(_Name(name[1:].decode("latin-1")) if name else _unescape(string[1:-1]))
        elif bracket == b"[" and array is None:
            array = []
        elif bracket == b"]" and array is not None:
            operands.append(tuple(array))
            array = None
        else:
            painted.unexpected += 1
            operands, array = [], None
    return painted


def _operate(op, args, state, stack, path, clip_next, painted):
    """One operator ``op`` with its operands ``args``: the new ``(state, path, clip_next)``."""
    if op == "q":
        stack.append(state)
    elif op == "Q":
        if stack:
            return stack.pop(), path, clip_next
        painted.unexpected += 1
    elif op in _SETTERS:
        return _SETTERS[op](state, args, painted), path, clip_next
    elif op in ("m", "l", "c", "h", "re"):
        return state, _build(op, args, path, painted), clip_next
    elif op == "W":
        return state, path, True
    elif op == "n":
        return (_clip(path, state, painted) if clip_next else state), [], False
    elif op == "S":
        painted.strokes.append((path, state))
        return state, [], False
    elif op == "Tj":
        painted.texts.append((args[0], state))
    return state, path, clip_next


def _dash(state, args, painted):
    if not isinstance(args[0], tuple):
        painted.unexpected += 1
        return state
    return replace(state, dash=args[0])


#: The operators that set the graphics state: ``(state, operands, painted) -> state``.
_SETTERS = {
    "cm": lambda state, args, _: replace(state, ctm=_times(tuple(args), state.ctm)),
    "w": lambda state, args, _: replace(state, width=args[0]),
    "d": _dash,
    "RG": lambda state, args, _: replace(state, rgb=tuple(args)),
    "BT": lambda state, args, _: replace(state, tm=None),
    "Tf": lambda state, args, _: replace(state, tf=tuple(args)),
    "Tm": lambda state, args, _: replace(state, tm=tuple(args)),
}


def _build(op, args, path, painted):
    """The path after ``m``, ``l``, ``c``, ``h`` or ``re``."""
    if op == "m":
        path.append(_Subpath([tuple(args)]))
    elif op == "re":
        x, y, w, h = args
        path.append(_Subpath([(x, y), (x + w, y), (x + w, y + h), (x, y + h), (x, y)], closed=True, rect=True))
    elif not path or path[-1].closed:
        painted.unexpected += 1
    elif op == "l":
        path[-1].points.append(tuple(args))
    elif op == "c":
        path[-1].points += [tuple(args[0:2]), tuple(args[2:4]), tuple(args[4:6])]
        path[-1].curved = True
    else:
        path[-1].points.append(path[-1].points[0])
        path[-1].closed = True
    return path


def _clip(path, state, painted):
    """The state with the clip set by ``re W n`` (pt); any other clip path, or a second, is unexpected."""
    if len(path) != 1 or not path[0].rect or state.clip is not None:
        painted.unexpected += 1
        return state
    p = _apply(state.ctm, path[0].points)
    clip = (float(p[:, 0].min()), float(p[:, 1].min()), float(p[:, 0].max()), float(p[:, 1].max()))
    painted.clips.append(clip)
    return replace(state, clip=clip)


def _style_name(state):
    """The name of the style of :data:`STYLES` a stroke's state is, or None."""
    for name, s in STYLES.items():
        if (state.width, state.dash, state.rgb) == (s.width, tuple(float(x) for x in s.dash), s.rgb):
            return name
    return None


def _classify(painted, size_pt, fonts):
    """A :class:`PrintPage` of what a page painted."""
    segments = {name: [] for name in _LAYER_OF_STYLE}
    outlines, marks, guides, squares, legend = [], [], [], [], []
    open_cuts, unexpected = 0, painted.unexpected + max(0, len(painted.clips) - 1)
    matrices = {state.ctm for _, state in painted.strokes if state.clip is not None}
    matrices |= {state.ctm for _, state in painted.texts if state.clip is not None}
    unexpected += max(0, len(matrices) - 1)
    for path, state in painted.strokes:
        name = _style_name(state)
        for sub in path:
            pts = np.asarray(sub.points, float)
            line = len(pts) == 2 and not sub.curved and not sub.closed
            if state.clip is None and sub.rect:
                corners = _apply(state.ctm, pts)
                squares.append((float(np.linalg.norm(corners[1] - corners[0])),
                                float(np.linalg.norm(corners[3] - corners[0]))))
            elif state.clip is None and line and name is not None:
                legend.append(name)
            elif state.clip is None or name is None or sub.rect:
                unexpected += 1
            elif name == "cut" and not sub.curved:
                if sub.closed:
                    outlines.append(pts)
                else:
                    open_cuts += 1
            elif name in segments and line:
                segments[name].append(pts)
            elif name == "guide" and sub.curved and sub.closed and len(pts) == 14:
                marks.append(pts[[0, 3, 6, 9]].mean(axis=0))
            elif name == "guide" and line:
                guides.append(pts)
            else:
                unexpected += 1
    labels, texts = [], []
    for raw, state in painted.texts:
        text = raw.decode("cp1252", errors="replace") if isinstance(raw, bytes) else ""
        if state.tm is None or state.tf is None or not isinstance(raw, bytes):
            unexpected += 1
        elif state.clip is None:
            texts.append(text)
        else:
            labels.append((text, state.tm[4], state.tm[5]))
    matrix = next(iter(matrices)) if matrices else None
    clip = painted.clips[0] if painted.clips else None
    tile = None
    if matrix is not None and clip is not None:
        corners = _apply(_inverse(matrix), [clip[:2], clip[2:]])
        tile = (*corners.min(axis=0).tolist(), *corners.max(axis=0).tolist())
    as_array = lambda items, shape: np.array(items, float).reshape(shape)
    return PrintPage(size_pt, fonts, clip, matrix, tile,
                     {k: as_array(v, (-1, 2, 2)) for k, v in segments.items()}, outlines, open_cuts,
                     as_array(marks, (-1, 2)), as_array(guides, (-1, 2, 2)), labels, squares, tuple(legend), texts,
                     unexpected)


def _page(data, offsets, page):
    """Re-read one page dictionary: :class:`PrintPage`."""
    box = page.get("MediaBox")
    if not (isinstance(box, list) and len(box) == 4 and all(isinstance(x, float) for x in box)):
        raise VerificationError("a page without a MediaBox of four numbers")
    resources = page.get("Resources", {})
    resources = _object(data, offsets, resources) if isinstance(resources, _Ref) else resources
    fonts = resources.get("Font", {}) if isinstance(resources, dict) else {}
    fonts = tuple(str(_resolve(data, offsets, f).get("BaseFont")) for f in fonts.values())
    contents = page.get("Contents")
    streams = contents if isinstance(contents, list) else [contents]
    content = b"\n".join(_object(data, offsets, s)[1] for s in streams)
    return _classify(_interpret(content), (box[2] - box[0], box[3] - box[1]), fonts)


def _resolve(data, offsets, value):
    return _object(data, offsets, value) if isinstance(value, _Ref) else value


def read_print_pdf(path):
    """Re-read a print-and-fold PDF (only what :func:`print_pdf` writes) with the standard library.

    The cross-reference table that ``startxref`` points to gives the objects; the catalog, the page tree
    (one level), each page's MediaBox, font and content stream (inflated) are read, and the content's
    operators run (:func:`_interpret`): the clip, the transformation, the style of each stroke, its subpaths
    and the texts.

    Returns
    -------
    PrintPdf

    Raises
    ------
    OSError
        The file cannot be read.
    VerificationError
        The file is not a PDF that :func:`print_pdf` could have written (the message says where).
    """
    with open(path, "rb") as f:
        data = f.read()
    try:
        return _read(data)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, StopIteration, RecursionError,
            zlib.error) as exc:
        raise VerificationError(f"{os.fspath(path)}: not a readable print PDF ({type(exc).__name__}: "
                                f"{exc})") from None


def _read(data):
    version = re.match(rb"%PDF-(\d\.\d)", data)
    if version is None:
        raise VerificationError("no %PDF- header")
    offsets, trailer = _xref(data)
    catalog = _resolve(data, offsets, trailer["Root"])
    info = _resolve(data, offsets, trailer.get("Info", {}))
    preferences = _resolve(data, offsets, catalog.get("ViewerPreferences", {}))
    tree = _resolve(data, offsets, catalog["Pages"])
    pages = [_page(data, offsets, _resolve(data, offsets, kid)) for kid in tree["Kids"]]
    if tree.get("Count") != len(pages):
        raise VerificationError(f"the page tree's /Count is {tree.get('Count')} for {len(pages)} pages")
    scaling = preferences.get("PrintScaling")
    return PrintPdf(version.group(1).decode(), _text_string(info.get("Title")),
                    None if scaling is None else str(scaling), pages)


# ---------------------------------------------------------------------------------------------- verifying
def _document_checks(pdf, tiles, size_mm, title):
    """Page count, page sizes, the catalog (no print scaling), the font, the title, nothing unexpected."""
    count = len(pdf.pages)
    w, h = (x * PT_PER_MM for x in size_mm)
    size_err = max((min(max(abs(p.size_pt[0] - a), abs(p.size_pt[1] - b)) for a, b in ((w, h), (h, w)))
                    for p in pdf.pages), default=0.0)
    bad = int(pdf.version != "1.6") + int(pdf.print_scaling != "None") + int(title is not None and pdf.title != title)
    bad += sum(p.fonts != ("Helvetica",) for p in pdf.pages)
    unexpected = sum(p.unexpected for p in pdf.pages)
    atol = tol.PRINT_PDF_ATOL_PT
    return [Check(f"PDF page count ({len(tiles)} expected)", count == len(tiles), count, len(tiles)),
            Check(f"PDF pages {size_mm[0]:g} x {size_mm[1]:g} mm, either way up (max deviation, pt)",
                  count > 0 and size_err <= atol, size_err, atol),
            Check("PDF version 1.6 with /PrintScaling /None, Helvetica, the title (wrong)", bad == 0, bad, 0),
            Check("PDF content only the band, the drawing and the marks (unexpected operators, paths, styles)",
                  unexpected == 0, unexpected, 0)]


def _square_check(pdf):
    """Every page has a 10 mm and a 1 in square (sides in pt)."""
    atol = tol.PRINT_PDF_ATOL_PT
    worst = 0.0
    for p in pdf.pages:
        for side in CALIBRATION_MM:
            want = side * PT_PER_MM
            worst = max(worst, min((max(abs(a - want), abs(b - want)) for a, b in p.squares_pt), default=np.inf))
    return Check("PDF calibration squares of 10 mm and 1 in on every page (max side error, pt)",
                 worst <= atol, worst, atol)


def _placement_checks(pdf, tiles):
    """The drawing 1:1 (its transformation a scale of 72 / 25.4 pt per mm, over the page's diagonal) and
    clipped to the page's drawing area (margins and band clear)."""
    atol = tol.PRINT_PDF_ATOL_PT
    scale_err = area_err = 0.0
    for p, t in zip(pdf.pages, tiles):
        if p.matrix is None or p.clip_pt is None:
            scale_err = area_err = np.inf
            continue
        a, b, c, d, _, _ = p.matrix
        diagonal = math.hypot(*t.page_mm)
        scale_err = max(scale_err, diagonal * max(abs(a - PT_PER_MM), abs(d - PT_PER_MM), abs(b), abs(c)))
        area_err = max(area_err, float(np.max(np.abs(np.subtract(p.clip_pt, np.multiply(t.area_mm, PT_PER_MM))))))
    return [Check("PDF drawing at 1:1, 72/25.4 pt per mm (max error over a page's diagonal, pt)", scale_err <= atol,
                  scale_err, atol),
            Check(f"PDF drawing clipped to the page inside {MARGIN_MM:g} mm margins above the {BAND_MM:g} mm band "
                  "(max deviation, pt)", area_err <= atol, area_err, atol)]


def _band_check(pdf, tiles, legend, sheets):
    """Every page labelled where it lies, with the instruction and the legend of every style it uses."""
    bad = 0
    words = {_LEGEND[name] for name in legend}
    for k, (p, t) in enumerate(zip(pdf.pages, tiles)):
        label = _page_label(t, k + 1, len(tiles), sheets)
        bad += not (any(x.endswith(label) for x in p.texts) and _PRINT_AT in p.texts and words <= set(p.texts)
                    and sorted(p.legend) == sorted(legend))
    return Check("PDF page labels (sheet, page row-column, k of K), print-at-100 % line and legend (pages "
                 "without)", bad == 0, bad, 0)


def _union(items):
    """The union of the pages' items ``[[key, ...] per page]``: each key as many times as on the page that
    has it most often (a line in an overlap is drawn on both pages, but once on the sheet)."""
    most = Counter()
    for keys in items:
        for key, n in Counter(keys).items():
            most[key] = max(most[key], n)
    return list(most.elements())


def _segment_keys(page):
    return [(name, tuple(s)) for name, seg in page.segments.items() for s in seg.reshape(-1, 4).tolist()]


def _ring_key(ring):
    return tuple(np.asarray(ring, float).ravel().tolist())


def _grown(tile, by):
    return (tile[0] - by, tile[1] - by, tile[2] + by, tile[3] + by)


def _page_content_check(pages, segments, rings):
    """Each page draws every crease and outline of the sheet (``segments``, ``rings``: the union's keys) that
    meets its tile, and nothing that does not (missing or extra, with :data:`~cko.tolerances.DXF_LENGTH_ATOL_MM`
    either way at the tile's edges)."""
    atol = tol.DXF_LENGTH_ATOL_MM
    seg = np.array([k[1] for k in segments], float).reshape(-1, 2, 2)
    lo = np.array([np.reshape(k, (-1, 2)).min(axis=0) for k in rings]).reshape(-1, 2)
    hi = np.array([np.reshape(k, (-1, 2)).max(axis=0) for k in rings]).reshape(-1, 2)
    wrong = 0
    for p in pages:
        if p.tile_mm is None:
            wrong += 1
            continue
        for keys, got, meets in ((segments, set(_segment_keys(p)), lambda t: _segment_meets(seg, t)),
                                 (rings, {_ring_key(r) for r in p.outlines}, lambda t: _meets(lo, hi, t))):
            must = {k for k, m in zip(keys, meets(_grown(p.tile_mm, -atol))) if m}
            may = {k for k, m in zip(keys, meets(_grown(p.tile_mm, atol))) if m}
            wrong += len(must - got) + len(got - may)
    return Check("PDF pages draw what meets their tile (missing or extra creases and outlines)", wrong == 0, wrong,
                 0)


def _cover_check(pages, outlines, labels):
    """The pages' tiles cover every outline and label box of the sheet (uncovered area, mm^2)."""
    atol = tol.DXF_LENGTH_ATOL_MM
    tiles = [shapely.box(*p.tile_mm) for p in pages if p.tile_mm is not None]
    drawing = shapely.union_all(list(outlines) + list(label_boxes(labels)))
    uncovered = shapely.difference(drawing, shapely.union_all(tiles).buffer(atol)).area if tiles else drawing.area
    return Check("PDF tiles cover the sheet's outlines and labels (uncovered area, mm^2)", uncovered == 0.0,
                 uncovered, 0)


def _seam_check(pages, tiles):
    """Each seam of neighbouring pages: an overlap :data:`OVERLAP_MM` wide, on each page a guide where the
    other's tile ends, and at least two registration marks, the same on both pages (seams wrong)."""
    atol = tol.DXF_LENGTH_ATOL_MM
    at = {(t.row, t.column): (p, t) for p, t in zip(pages, tiles)}
    wrong = seams = 0
    for (r, c), (a, _) in at.items():
        for rc, axis in (((r, c + 1), 0), ((r + 1, c), 1)):
            if rc not in at:
                continue
            seams += 1
            b = at[rc][0]
            wrong += not _seam_ok(a, b, axis, atol)
    return Check(f"PDF seams: {OVERLAP_MM:g} mm overlaps with edge lines and matching registration marks on both "
                 f"pages (wrong, of {seams})", wrong == 0, wrong, 0)


def _seam_ok(a, b, axis, atol):
    """Whether pages ``a`` and ``b`` (``b`` right of ``a``: axis 0; below: axis 1) make a good seam."""
    if a.tile_mm is None or b.tile_mm is None:
        return False
    ta, tb = a.tile_mm, b.tile_mm
    # the overlap: a's far edge (x1, or y0 below) and b's near edge (x0, or y1)
    a_edge, b_edge = (ta[2], tb[0]) if axis == 0 else (ta[1], tb[3])
    width = a_edge - b_edge if axis == 0 else b_edge - a_edge
    along = 1 - axis
    same_span = abs(ta[along] - tb[along]) <= atol and abs(ta[along + 2] - tb[along + 2]) <= atol

    def has_guide(page, value):
        g = page.guides[..., axis]
        return bool(np.any(np.all(np.abs(g - value) <= atol, axis=1)))

    box = (min(a_edge, b_edge), max(a_edge, b_edge))

    def marks(page):
        m = page.marks[(page.marks[:, axis] >= box[0]) & (page.marks[:, axis] <= box[1])]
        return m[np.lexsort(m.T[::-1])]

    ma, mb = marks(a), marks(b)
    return (abs(width - OVERLAP_MM) <= atol and same_span and has_guide(a, b_edge) and has_guide(b, a_edge)
            and len(ma) >= 2 and ma.shape == mb.shape and bool(np.all(np.abs(ma - mb) <= atol)))


def _label_check(pages, labels):
    """Every label of the sheet drawn, with its text, its origin inside its box (missing, extra or misplaced)."""
    atol = tol.DXF_LENGTH_ATOL_MM
    drawn = _union([p.labels for p in pages])
    boxes = shapely.buffer(label_boxes(labels), atol)
    free = list(range(len(drawn)))
    missing = 0
    for lb, grown in zip(labels, boxes):
        match = next((i for i in free if drawn[i][0] == lb.text
                      and shapely.contains_xy(grown, drawn[i][1], drawn[i][2])), None)
        if match is None:
            missing += 1
        else:
            free.remove(match)
    wrong = missing + len(free)
    return Check("PDF labels drawn, each inside its box (missing, extra or misplaced)", wrong == 0, wrong, 0)


def _sheet_checks(pattern, sheet, pages, tiles):
    """The checks of one sheet's pages: coverage, seams, what each page draws, labels, and the union of its
    pages through the DXF's drawing checks."""
    outlines, creases, layers, lengths, labels = sheet_content(pattern, sheet, DxfOptions())
    segments = _union([_segment_keys(p) for p in pages])
    rings = _union([[_ring_key(r) for r in p.outlines] for p in pages])
    seg = np.array([k[1] for k in segments], float).reshape(-1, 2, 2)
    seg_layers = np.array([_LAYER_OF_STYLE[k[0]] for k in segments], dtype=object)
    shapes = [shapely.Polygon(np.reshape(r, (-1, 2))) for r in rings]
    not_cut = sum(p.open_cuts for p in pages)
    checks = [_cover_check(pages, outlines, labels), _seam_check(pages, tiles),
              _page_content_check(pages, segments, rings), _label_check(pages, labels)]
    checks += drawing_checks("PDF", seg, seg_layers, shapes, not_cut, outlines=outlines, creases=creases,
                             layers=layers, lengths=lengths, sheet_mm=pattern.sheet_mm, options=DxfOptions())
    return [tagged(c, f"sheet {sheet + 1}") for c in checks]


def verify_print_pdf(path, pattern, paper="A4", *, title=None):
    """Re-read a print-and-fold PDF (:func:`read_print_pdf`) and compare it with the pattern's print.

    Parameters
    ----------
    path : str or path
    pattern : CreasePattern
        mm.
    paper : {"A4", "letter"}
    title : str or None
        The title the file should have (None: not checked).

    Returns
    -------
    list of Check
        The page count (:func:`print_layout`'s), every page the paper's size either way up, version, no print
        scaling, Helvetica and the title, nothing unexpected, the calibration squares (10 mm and 1 in, to
        :data:`~cko.tolerances.PRINT_PDF_ATOL_PT`), the 1:1 scale and the drawing area, the page labels and
        legend; then per sheet (named ``sheet s: ...``): the tiles cover the drawing, the seams, what each page
        draws, the labels, and the union of its pages (an overlap's line once) through
        :func:`~cko.fabrication.exchange.dxf.drawing_checks` (every crease in its style with its design
        length times the scale, the outlines, nothing drawn twice, on the sheet).

    Raises
    ------
    FabricationError
        An unknown paper.
    """
    tiles = print_layout(pattern, paper)
    try:
        pdf = read_print_pdf(path)
    except (OSError, VerificationError) as exc:
        return [Check(f"PDF re-read ({type(exc).__name__}: {exc})", False, 1, 0)]
    checks = _document_checks(pdf, tiles, _paper(paper)[1], title)
    if len(pdf.pages) != len(tiles):
        return checks
    checks += [_square_check(pdf), *_placement_checks(pdf, tiles),
               _band_check(pdf, tiles, _legend_styles(pattern), pattern.sheets)]
    for s in range(pattern.sheets):
        mine = [i for i, t in enumerate(tiles) if t.sheet == s]
        checks += _sheet_checks(pattern, s, [pdf.pages[i] for i in mine], [tiles[i] for i in mine])
    return checks


def write_print_pdf(pattern, path, *, paper="A4", title=None):
    """Write the print-and-fold PDF of ``pattern`` (:func:`print_pdf`) to ``path`` and verify it
    (:func:`verify_print_pdf`); nothing unverified ever has the final name.

    Parameters
    ----------
    pattern : CreasePattern
        mm.
    path : str or path
    paper : {"A4", "letter"}
    title : str or None

    Returns
    -------
    Written
        The one file written (``paths``), its checks, every one passed (:func:`verify_print_pdf`), and a note
        for the maker (how many pages; print at 100 %).

    Raises
    ------
    FabricationError
        An unknown paper, or more than :data:`MAX_PAGES` pages: no file is written.
    VerificationError
        A check failed: the temporary file is removed and ``path`` is untouched.

    Examples
    --------
    A pattern larger than a page, on Letter paper, and the first page's size re-read (pt):

    >>> import os, tempfile, cko
    >>> spec = {"name": "two", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}
    >>> pattern = cko.crease_pattern(cko.solve(spec).tessellation, scale_mm=80.0, sheet_mm=(841.0, 594.0))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     w = write_print_pdf(pattern, os.path.join(d, "print.pdf"), paper="letter")
    ...     pages = read_print_pdf(w.paths[0]).pages
    >>> len(pages) > 1, [round(x, 6) for x in pages[0].size_pt], all(c.passed for c in w.checks)
    (True, [612.0, 792.0], True)
    """
    title = title or _TITLE
    data, tiles = _print(pattern, paper, title)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
        checks = verify_print_pdf(tmp, pattern, paper, title=title)
        require_verified(path, checks, "PDF")
    name = os.path.basename(os.fspath(path))
    note = (f"{name}: {len(tiles)} {_paper(paper)[0]} page{'s' if len(tiles) > 1 else ''}; print at 100 % (actual "
            "size, no fit to page) and check that the squares measure 10 mm and 1 in")
    return Written([os.fspath(path)], checks, [note])


def write(job, directory):
    """The PDF format's writer (:mod:`~cko.fabrication.exchange.formats`): :data:`FILE_NAME`, every sheet of
    the job's pattern tiled onto ``job.options.paper`` (A4 by default), titled with the design's name and the
    scale; every check named after the file.

    Returns
    -------
    Written
    """
    paper = getattr(job.options, "paper", "A4")
    title = f"cko {job.name}: {job.scale_mm:g} mm per unit"
    w = write_print_pdf(job.pattern, os.path.join(directory, FILE_NAME), paper=paper, title=title)
    return Written(w.paths, [tagged(c, FILE_NAME) for c in w.checks], w.notes)
