"""Previews drawn directly as SVG: the flat pattern and the folded tessellation.

Vector drawings, written as text with numpy (no plotting library): crisp at
any zoom in a browser, a few milliseconds to draw, and small.  The flat
preview draws mountains red, valleys blue and cuts black, as in ORIPA and
Origami Simulator, every sheet side by side at one scale; the 3D preview
shows the facet mesh deployed and folded side by side, in an orthographic
view (elevation 15 degrees, azimuth -60 degrees), facets shaded by their
normal and painted far to near.  Coordinates in the files are mm.  The flat
preview uses only the crease pattern it is given, the 3D preview only the
facet meshes (from a shared :class:`~cko.design.mesh.LazyGeometry` when the
caller has one).

Examples
--------
>>> import cko
>>> from cko.fabrication.crease_pattern import crease_pattern
>>> t = cko.solve({"name": "u", "kind": "energy", "n": 6,
...                "targets": [{"h1": 0.6, "h2": 0.2, "barrier": 1e-4}]}).tessellation
>>> svg = pattern_svg(crease_pattern(t, scale_mm=40))
>>> svg.startswith("<svg") and svg.count("<path") > 2
True
"""

from __future__ import annotations

import html

import numpy as np

__all__ = ["pattern_svg", "model_svg", "placeholder_svg", "PREVIEW_COLOURS", "segments_path", "VIEW"]

#: Preview colours of cut lines and M/V creases (as matplotlib's tab:red / tab:blue, ORIPA's convention).
PREVIEW_COLOURS = {"cut": "#000000", "M": "#d62728", "V": "#1f77b4", "F": "#999999", "notes": "#737373",
                   "frame": "#808080"}
#: Orthographic view of the 3D preview: elevation and azimuth (degrees), as matplotlib's default 3D view.
VIEW = (15.0, -60.0)
_WIDTH_PX = 1100.0                       # drawing width in CSS pixels (the viewBox is in mm)
_TITLE = 0.06                            # title band, as a fraction of the panel height
_LIGHT = np.array([0.4, -0.5, 0.75])
# facet colours, light to dark (matplotlib's Oranges / Greys at 0.25..0.75 and 0.35..0.65)
_OUTSIDE = (np.array([253.0, 208.0, 162.0]), np.array([217.0, 72.0, 1.0]))
_INSIDE = (np.array([217.0, 217.0, 217.0]), np.array([115.0, 115.0, 115.0]))


def _num(a):
    """Numbers of array ``a`` as SVG text (4 decimals, mm: 0.1 um), flat, space-separated."""
    return " ".join(np.char.mod("%.4f", np.asarray(a, float).ravel()))


def segments_path(segments):
    """The SVG path data ``M x0 y0 L x1 y1 ...`` of ``(k, 2, 2)`` line segments (one subpath each).

    Examples
    --------
    >>> segments_path(np.array([[[0, 0], [1, 2]]]))
    'M0.0000 0.0000L1.0000 2.0000'
    """
    s = np.asarray(segments, float).reshape(-1, 4)
    if not len(s):
        return ""
    xs = np.char.mod("%.4f", s)
    return "".join("M" + xs[:, 0] + " " + xs[:, 1] + "L" + xs[:, 2] + " " + xs[:, 3])


def _svg(width_mm, height_mm, body, title, width_px=_WIDTH_PX):
    scale = width_px / width_mm
    return (f"<svg xmlns='http://www.w3.org/2000/svg' version='1.1' viewBox='0 0 {width_mm:.4f} {height_mm:.4f}' "
            f"width='{width_px:.0f}' height='{height_mm * scale:.0f}' font-family='sans-serif'>\n"
            f"<title>{html.escape(title)}</title>\n<rect width='100%' height='100%' fill='white'/>\n"
            + "\n".join(body) + "\n</svg>\n")


def _text(x, y, size, text, anchor="middle", colour="#000000", angle=0.0):
    rotate = f" transform='rotate({-angle:.3f} {x:.4f} {y:.4f})'" if angle else ""
    return (f"<text x='{x:.4f}' y='{y:.4f}' font-size='{size:.4f}' text-anchor='{anchor}' "
            f"dominant-baseline='middle' fill='{colour}'{rotate}>{html.escape(text)}</text>")


def pattern_svg(pattern):
    """SVG (text) of every sheet of a :class:`~cko.fabrication.crease_pattern.CreasePattern`, side by side, mm.

    Each sheet is a panel: its frame (dotted), every piece's outline (a cut, black), its creases
    (one path per assignment: ``M`` red, ``V`` blue, ``F`` grey) and its labels; all panels at
    the same scale, zoomed to what is on the sheet.

    Parameters
    ----------
    pattern : CreasePattern

    Returns
    -------
    str
        A standalone SVG document; its crease paths hold one ``M..L..`` subpath per crease.
    """
    W, H = pattern.sheet_mm
    boxes = []
    for s in range(pattern.sheets):
        mine = [p.outline().bounds for p in pattern.pieces if p.sheet == s]
        lo = np.min([b[:2] for b in mine], axis=0) if mine else np.zeros(2)
        hi = np.max([b[2:] for b in mine], axis=0) if mine else np.array([W, H])
        boxes.append((lo, hi))
    span = max(max(hi - lo) for lo, hi in boxes)
    pad = 0.04 * span
    panel_w = max(hi[0] - lo[0] for lo, hi in boxes) + 2 * pad
    panel_h = max(hi[1] - lo[1] for lo, hi in boxes) + 2 * pad
    band = _TITLE * panel_h / (1 - _TITLE) + pad
    width, height = panel_w * pattern.sheets, panel_h + band
    stroke = span / 1500.0
    body = [_text(width / 2, band * 0.35, band * 0.3, "crease pattern: mountain red, valley blue, cut black (mm)")]
    for s, (lo, hi) in enumerate(boxes):
        x0 = s * panel_w + pad - lo[0]                       # sheet x -> drawing x
        y0 = band + pad + hi[1]                              # drawing y = y0 - sheet y
        flip = f"translate({x0:.4f} {y0:.4f}) scale(1 -1)"
        body.append(_text(s * panel_w + panel_w / 2, band * 0.8, band * 0.25,
                          f"sheet {s + 1} of {pattern.sheets} ({W:g} x {H:g} mm)"))
        body.append(f"<g transform='{flip}' fill='none' stroke-linecap='round'>")
        body.append(f"<rect x='0' y='0' width='{W:.4f}' height='{H:.4f}' stroke='{PREVIEW_COLOURS['frame']}' "
                    f"stroke-width='{stroke:.4f}' stroke-dasharray='{4 * stroke:.4f}'/>")
        labels = []
        for p in (p for p in pattern.pieces if p.sheet == s):
            outline = np.asarray(p.outline().exterior.coords)
            body.append(f"<path class='cut' d='M{_num(outline[:1])}L{_num(outline[1:])}Z' "
                        f"stroke='{PREVIEW_COLOURS['cut']}' stroke-width='{1.2 * stroke:.4f}'/>")
            seg = p.vertices[p.edges[p.crease]]
            kinds = np.asarray(p.crease_assignment)
            for a in ("M", "V", "F"):
                if np.any(kinds == a):
                    body.append(f"<path class='crease {a}' d='{segments_path(seg[kinds == a])}' "
                                f"stroke='{PREVIEW_COLOURS[a]}' stroke-width='{stroke:.4f}'/>")
            for lb in p.labels:
                x, y = x0 + lb.xy[0], y0 - lb.xy[1]
                labels.append(_text(x, y, lb.height, lb.text, colour=PREVIEW_COLOURS["notes"], angle=lb.angle))
        body.append("</g>")
        body += labels
    return _svg(width, height, body, "crease pattern")


def _project(vertices):
    """Orthographic view :data:`VIEW` of ``(V, 3)`` points: screen ``(V, 2)`` (x right, y down) and depth (V,)."""
    elev, azim = np.radians(VIEW)
    right = np.array([-np.sin(azim), np.cos(azim), 0.0])
    toward = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    up = np.cross(toward, right)
    return np.column_stack([vertices @ right, -(vertices @ up)]), vertices @ toward


def _facet_colours(tris):
    """Hex colours of ``(F, 3, 3)`` triangles: orange shades outside, grey where the tube is seen from inside."""
    nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), np.finfo(float).tiny)
    shade = np.clip(nrm @ (_LIGHT / np.linalg.norm(_LIGHT)), 0.0, 1.0)[:, None]
    _, toward = _project(np.eye(3))
    inside = (nrm @ toward < 0)[:, None]
    light = np.where(inside, _INSIDE[0], _OUTSIDE[0])
    dark = np.where(inside, _INSIDE[1], _OUTSIDE[1])
    rgb = np.rint(light + (dark - light) * (0.35 + 0.6 * shade)).astype(int)
    return np.char.add("#", np.char.mod("%06x", (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]))


def model_svg(t, *, scale_mm=1.0, geometry=None):
    """SVG (text) of the facet mesh of tessellation ``t``, deployed (left) and folded (right), in mm.

    Parameters
    ----------
    t : Tessellation
    scale_mm : float
        Millimetres per design length unit.
    geometry : LazyGeometry or None
        Whose facet meshes to use (and share); default a private one.

    Returns
    -------
    str
        A standalone SVG document with one ``<polygon>`` per facet triangle of both states.
    """
    from ..design.mesh import LazyGeometry

    geometry = LazyGeometry(t) if geometry is None else geometry
    panels = []
    for name, state in (("deployed", 1), ("folded", 2)):
        mesh = geometry.facet_mesh(state)
        v = np.asarray(mesh.vertices, float) * scale_mm
        xy, depth = _project(v)
        panels.append((name, v, np.asarray(mesh.faces), xy, depth))
    lo = np.min([p[3].min(axis=0) for p in panels], axis=0)
    hi = np.max([p[3].max(axis=0) for p in panels], axis=0)
    pad = 0.06 * max(hi - lo)
    panel_w, panel_h = hi[0] - lo[0] + 2 * pad, hi[1] - lo[1] + 2 * pad
    band = _TITLE * panel_h / (1 - _TITLE) + pad
    stroke = max(hi - lo) / 2500.0
    body = [_text(panel_w, band * 0.35, band * 0.3, f"{t.m} layers x {t.n} cells (mm), deployed and folded")]
    for k, (name, v, faces, xy, depth) in enumerate(panels):
        order = np.argsort(depth[faces].mean(axis=1))        # far first: the painter's algorithm
        faces = faces[order]
        pts = xy[faces] - lo + [k * panel_w + pad, band + pad]
        colours = _facet_colours(v[faces])
        coords = np.char.mod("%.3f", pts.reshape(-1, 6))
        points = coords[:, 0] + "," + coords[:, 1] + " " + coords[:, 2] + "," + coords[:, 3] + " " + \
            coords[:, 4] + "," + coords[:, 5]
        h = v[:, 2].max() - v[:, 2].min()
        body.append(_text(k * panel_w + panel_w / 2, band * 0.8, band * 0.25, f"{name}: height {h:.4g} mm"))
        body.append(f"<g class='{name}' stroke='#404040' stroke-width='{stroke:.4f}' stroke-linejoin='round'>")
        body.append("\n".join("<polygon points='" + points + "' fill='" + colours + "'/>"))
        body.append("</g>")
    return _svg(2 * panel_w, panel_h + band, body, "model")


def placeholder_svg(title, text):
    """SVG (text) saying why there is no picture: ``title`` in bold, ``text`` wrapped below (at most 6 lines)."""
    import textwrap

    lines = textwrap.wrap(str(text), 80)[:6]
    body = [_text(300, 60, 16, str(title)).replace("<text ", "<text font-weight='bold' ")]
    body += [_text(300, 100 + 16 * i, 11, line) for i, line in enumerate(lines)]
    return _svg(600, max(160, 120 + 16 * len(lines)), body, str(title), width_px=600)
