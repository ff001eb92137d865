"""SVG crease patterns for cutters driven by SVG (Cricut, Silhouette, Glowforge, LightBurn), verified like the DXF.

One file per sheet, true size: ``width`` and ``height`` in mm and a ``viewBox``
in mm, so 1 user unit is 1 mm.  One group per layer of the DXF -- CUT,
MOUNTAIN, VALLEY, NOTES -- each an Inkscape layer (``inkscape:groupmode="layer"``,
``inkscape:label``), stroked in its layer's colour of the DXF's colour profile
(the ACI colours as RGB), hairline strokes (:data:`HAIRLINE_MM`), no fills.
The cuts are one closed path per piece; the creases of a layer one path with
a subpath per segment, perforated exactly as in the DXF when asked
(:func:`~cko.fabrication.exchange.dxf.crease_segments`); labels and the title
are text on NOTES.  Coordinates are written with the sheet's y axis pointing
up turned to SVG's (down): ``y_svg = H - y``.

Each file is written under a temporary name, re-read with an XML parser
(:func:`read_cutter_svg`), checked with the DXF's drawing checks
(:func:`~cko.fabrication.exchange.dxf.drawing_checks`: every crease on its
layer with its design length times the scale to 1e-6 mm, outlines closed and
simple with the pattern's areas, nothing drawn twice, everything on the sheet)
and the SVG's own (true size, the layers, their colours), and only then
renamed.

Examples
--------
>>> import cko
>>> t = cko.solve({"name": "one", "kind": "energy", "n": 6,
...                "targets": [{"h1": 0.7, "h2": 0.2, "barrier": 5e-4}]}).tessellation
>>> text = cutter_svg(cko.crease_pattern(t, scale_mm=30.0, sheet_mm=(210.0, 297.0)))
>>> "width='210mm' height='297mm' viewBox='0 0 210 297'" in text
True
>>> [text.count(f"inkscape:label='{layer}'") for layer in LAYERS]
[1, 1, 1, 1]
"""

from __future__ import annotations

import html
import os
import re
from dataclasses import dataclass
from xml.etree import ElementTree

import numpy as np
import shapely
from ezdxf.colors import aci2rgb

from ... import tolerances as tol
from ...check import Check
from ...files import atomic_path
from .dxf import (DxfOptions, check_cuttable, coordinates_text, crease_segments, drawing_checks, require_verified,
                  sheet_content, write_sheets)
from .formats import Written

__all__ = ["cutter_svg", "write_cutter_svg", "read_cutter_svg", "write", "LAYERS", "HAIRLINE_MM"]

#: The layers, in drawing order, as in the DXF.
LAYERS = ("CUT", "MOUNTAIN", "VALLEY", "NOTES")
#: Stroke width of every line, mm: 0.001 in, the "hairline" that Glowforge and LightBurn take for a vector
#: cut or score and Cricut Design Space imports as a line.
HAIRLINE_MM = 0.0254
_SVG = "http://www.w3.org/2000/svg"
_INKSCAPE = "http://www.inkscape.org/namespaces/inkscape"


def _colour(aci):
    """``#rrggbb`` of an AutoCAD Color Index (ezdxf's table: 1 red, 5 blue, 7 black/white as black, ...)."""
    r, g, b = (0, 0, 0) if aci == 7 else aci2rgb(aci)
    return f"#{r:02x}{g:02x}{b:02x}"


def _subpaths(segments, H):
    """Path data ``M x0 y0 L x1 y1`` per segment ``(S, 2, 2)`` (sheet mm, y up), y turned down."""
    s = np.asarray(segments, float).reshape(-1, 4).copy()
    if not len(s):
        return ""
    s[:, 1], s[:, 3] = H - s[:, 1], H - s[:, 3]
    x = coordinates_text(s)
    return "".join("M" + x[:, 0] + " " + x[:, 1] + "L" + x[:, 2] + " " + x[:, 3])


def _closed_path(ring, H):
    """Path data of a closed ring ``(k, 2)`` (its last point the first's, as shapely's), y turned down."""
    p = np.asarray(ring, float)[:-1].copy()
    p[:, 1] = H - p[:, 1]
    x = coordinates_text(p)
    return "M" + " L".join(x[:, 0] + " " + x[:, 1]) + " Z"


def cutter_svg(pattern, sheet=0, options=DxfOptions(), title=None):
    """The SVG text of sheet ``sheet`` of a crease pattern, for a cutter (module docstring).

    Parameters
    ----------
    pattern : CreasePattern
        mm.
    sheet : int
        0-based.
    options : DxfOptions
        Crease style (line or perforated), kerf, colour profile: as the DXF's.
    title : str or None
        A line of text on NOTES at the sheet's top left.

    Returns
    -------
    str
    """
    W, H = (float(x) for x in pattern.sheet_mm)
    outlines, creases, layers, _, labels = sheet_content(pattern, sheet, options)
    segments, crease = crease_segments(creases, layers, options)
    seg_layers = np.asarray(layers)[crease] if len(crease) else np.empty(0, str)
    colours = {k: _colour(v) for k, v in options.colour_map().items()}
    out = [f"<?xml version='1.0' encoding='UTF-8'?>\n<svg xmlns='{_SVG}' xmlns:inkscape='{_INKSCAPE}' version='1.1' "
           f"width='{W:g}mm' height='{H:g}mm' viewBox='0 0 {W:g} {H:g}'>",
           f"<title>{html.escape(title or 'cko crease pattern')}</title>"]
    for layer in LAYERS:
        out.append(f"<g id='{layer}' inkscape:groupmode='layer' inkscape:label='{layer}' fill='none' "
                   f"stroke='{colours[layer]}' stroke-width='{HAIRLINE_MM:g}'>")
        if layer == "CUT":
            out += [f"<path d='{_closed_path(o.exterior.coords, H)}'/>" for o in outlines]
        mine = seg_layers == layer
        if np.any(mine):
            out.append(f"<path d='{_subpaths(segments[mine], H)}'/>")
        if layer == "NOTES":
            out += [_text(lb.xy[0], H - lb.xy[1], lb.height, lb.text, lb.angle, colours[layer]) for lb in labels]
            if title:
                out.append(f"<text x='2' y='2' font-size='3' font-family='sans-serif' dominant-baseline='hanging' "
                           f"fill='{colours[layer]}' stroke='none'>{html.escape(title)}</text>")
        out.append("</g>")
    out.append("</svg>\n")
    return "\n".join(out)


def _text(x, y, size, text, angle, colour):
    turn = f" transform='rotate({-float(angle):.4f} {x:.4f} {y:.4f})'" if angle else ""
    return (f"<text x='{x:.4f}' y='{y:.4f}' font-size='{size:.4f}' font-family='sans-serif' text-anchor='middle' "
            f"dominant-baseline='middle' fill='{colour}' stroke='none'{turn}>{html.escape(text)}</text>")


@dataclass(frozen=True)
class CutterSvg:
    """A cutter SVG as re-read: ``size`` (width, height) as written (with units), ``view_box`` (4,) floats,
    ``layers`` the labels of the layer groups in order, ``strokes`` label -> colour, ``outlines`` the CUT
    paths' rings (each ``(k, 2)``, sheet mm, y up), ``segments`` (S, 2, 2) every other subpath's segment and
    ``segment_layers`` (S,) its layer, ``texts`` the number of texts and ``unexpected`` the elements that
    are none of these."""

    size: tuple
    view_box: np.ndarray
    layers: list
    strokes: dict
    outlines: list
    segments: np.ndarray
    segment_layers: np.ndarray
    texts: int
    unexpected: int


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_MOVE_LINE = re.compile(rf"M({_NUMBER}) ({_NUMBER})L({_NUMBER}) ({_NUMBER})")
_POINT = re.compile(rf"[ML] ?({_NUMBER}) ({_NUMBER})")


def read_cutter_svg(path):
    """Re-read a cutter SVG with the standard library's XML parser: :class:`CutterSvg`.

    Only what :func:`cutter_svg` writes is understood (path data of ``M x y L x y`` subpaths, or one closed
    ``M .. L .. Z`` ring per CUT path); anything else is counted in ``unexpected``.
    """
    root = ElementTree.parse(path).getroot()
    W, H = (float(x) for x in root.get("viewBox", "0 0 nan nan").split()[2:4])
    layers, strokes, rings, segs, seg_layers = [], {}, [], [], []
    texts = unexpected = 0
    for g in root:
        tag = g.tag.rpartition("}")[2]
        if tag == "title":
            continue
        label = g.get(f"{{{_INKSCAPE}}}label")
        if tag != "g" or g.get(f"{{{_INKSCAPE}}}groupmode") != "layer" or label not in LAYERS:
            unexpected += 1
            continue
        layers.append(label)
        strokes[label] = g.get("stroke")
        for e in g:
            kind, d = e.tag.rpartition("}")[2], e.get("d", "")
            if kind == "text":
                texts += 1
            elif kind == "path" and label == "CUT" and d.endswith("Z"):
                p = np.array([[float(a), H - float(b)] for a, b in _POINT.findall(d)])
                rings.append(np.concatenate([p, p[:1]]))
            elif kind == "path" and label != "CUT" and _MOVE_LINE.sub("", d) == "":
                s = np.array(_MOVE_LINE.findall(d), float).reshape(-1, 2, 2)
                s[:, :, 1] = H - s[:, :, 1]
                segs.append(s)
                seg_layers += [label] * len(s)
            else:
                unexpected += 1
    view_box = np.array([float(x) for x in root.get("viewBox", "nan nan nan nan").split()])
    return CutterSvg((root.get("width"), root.get("height")), view_box, layers, strokes, rings,
                     np.concatenate(segs) if segs else np.empty((0, 2, 2)), np.array(seg_layers, dtype=object),
                     texts, unexpected)


def verify_cutter_svg(path, *, outlines, creases, layers, lengths, texts, sheet_mm, options=DxfOptions()):
    """Re-read a cutter SVG (:func:`read_cutter_svg`) and compare it with what it should hold.

    Returns
    -------
    list of Check
        True size (``width``/``height`` in mm and the ``viewBox`` the sheet), the four layers with their
        colours and nothing else, ``texts`` texts (the labels and the title), then the drawing checks of the DXF
        (:func:`~cko.fabrication.exchange.dxf.drawing_checks`).
    """
    try:
        svg = read_cutter_svg(path)
    except (OSError, ElementTree.ParseError, ValueError) as exc:
        return [Check(f"SVG re-read ({type(exc).__name__}: {exc})", False, 1, 0)]
    W, H = (float(x) for x in sheet_mm)
    size_ok = svg.size == (f"{W:g}mm", f"{H:g}mm") and np.allclose(svg.view_box, [0.0, 0.0, W, H], rtol=0,
                                                                   atol=tol.DXF_LENGTH_ATOL_MM)
    colours = {k: _colour(v) for k, v in options.colour_map().items()}
    bad_layers = int(svg.layers != list(LAYERS)) + sum(svg.strokes.get(k) != colours[k] for k in LAYERS) \
        + svg.unexpected
    missing = abs(svg.texts - texts)
    checks = [Check(f"SVG true size: width and height in mm, viewBox the sheet ({W:g} x {H:g} mm; 0 = yes)",
                    size_ok, 0 if size_ok else 1, 0),
              Check("SVG layers CUT, MOUNTAIN, VALLEY, NOTES (Inkscape layers) in their colours, nothing else "
                    "(wrong)", bad_layers == 0, bad_layers, 0),
              Check("SVG labels on NOTES (missing or extra)", missing == 0, missing, 0)]
    shapes = [shapely.Polygon(r) for r in svg.outlines]
    return checks + drawing_checks("SVG", svg.segments, svg.segment_layers, shapes, 0, outlines=outlines,
                                   creases=creases, layers=layers, lengths=lengths, sheet_mm=sheet_mm,
                                   options=options)


def write_cutter_svg(pattern, path, *, sheet=0, options=DxfOptions(), title=None):
    """Write sheet ``sheet`` of ``pattern`` as a cutter SVG to ``path`` and verify it: the parameters, the
    result (:class:`~cko.fabrication.exchange.formats.Written`) and the errors of :func:`write_dxf
    <cko.fabrication.exchange.dxf.write_dxf>`; nothing unverified ever has the final name."""
    check_cuttable(pattern, options)
    outlines, creases, layers, lengths, labels = sheet_content(pattern, sheet, options)
    text = cutter_svg(pattern, sheet, options, title)
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        checks = verify_cutter_svg(tmp, outlines=outlines, creases=creases, layers=layers, lengths=lengths,
                                   texts=len(labels) + bool(title), sheet_mm=pattern.sheet_mm, options=options)
        require_verified(path, checks, "SVG")
    return Written([os.fspath(path)], checks)


def write(job, directory):
    """The SVG format's writer (:mod:`~cko.fabrication.exchange.formats`): ``crease_pattern.svg``, or
    ``crease_pattern_<k>.svg`` per sheet, with the DXF's options and titles.

    Returns
    -------
    Written
    """
    return write_sheets(job, directory, "svg", write_cutter_svg)
