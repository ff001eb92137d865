"""Previews (matplotlib, headless): the flat pattern and the folded tessellation.

The flat preview draws mountains red, valleys blue and cuts black, as in
ORIPA and Origami Simulator; the 3D preview shows the facet mesh deployed and
folded side by side.  Lengths in mm.  The flat preview uses only the crease
pattern it is given, the 3D preview only the facet meshes (from a shared
:class:`~cko.design.mesh.LazyGeometry` when the caller has one).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

__all__ = ["plot_pattern", "plot_model", "PREVIEW_COLOURS"]

#: Preview colours of cut lines and M/V creases.
PREVIEW_COLOURS = {"cut": "black", "M": "tab:red", "V": "tab:blue", "F": "0.6", "notes": "0.45"}


def plot_pattern(pattern, path, *, dpi=150):
    """PNG of every sheet of a :class:`~cko.fabrication.crease_pattern.CreasePattern`, side by side.

    Parameters
    ----------
    pattern : CreasePattern
    path : str or path
        PNG file to write.
    """
    W, H = pattern.sheet_mm
    fig, axes = plt.subplots(1, pattern.sheets, figsize=(min(6.0 * pattern.sheets, 18.0), 5.0), squeeze=False)
    for s, ax in enumerate(axes[0]):
        ax.add_patch(plt.Rectangle((0, 0), W, H, fill=False, lw=0.6, ls=":", color="0.5"))
        for p in (p for p in pattern.pieces if p.sheet == s):
            outline = np.asarray(p.outline().exterior.coords)
            ax.plot(outline[:, 0], outline[:, 1], color=PREVIEW_COLOURS["cut"], lw=0.6)
            crease = p.crease
            seg = p.vertices[p.edges[crease]]
            col = [PREVIEW_COLOURS[a] for a in p.crease_assignment]
            ax.add_collection(LineCollection(seg, colors=col, linewidths=0.5))
            for lb in p.labels:
                # labels sit inside their pieces: leave them out of the layout, which would
                # otherwise measure every one of them twice (tight_layout, bbox_inches)
                ax.text(*lb.xy, lb.text, fontsize=max(2.0, 1.2 * lb.height), rotation=lb.angle,
                        ha="center", va="center", color=PREVIEW_COLOURS["notes"]).set_in_layout(False)
        # zoom to what is on the sheet (the dotted frame is the sheet, when in view)
        mine = [p.outline().bounds for p in pattern.pieces if p.sheet == s]
        lo = np.min([b[:2] for b in mine], axis=0) if mine else np.zeros(2)
        hi = np.max([b[2:] for b in mine], axis=0) if mine else np.array([W, H])
        pad = 0.04 * max(hi - lo)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal")
        ax.set_title(f"sheet {s + 1} of {pattern.sheets} ({W:g} x {H:g} mm)", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("mm", fontsize=7)
    fig.suptitle("crease pattern: mountain red, valley blue, cut black", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def plot_model(t, path, *, scale_mm=1.0, dpi=150, geometry=None):
    """PNG of the facet mesh of tessellation ``t``, deployed (left) and folded (right), in mm.

    ``geometry``: a :class:`~cko.design.mesh.LazyGeometry` of ``t`` whose facet
    meshes to use (and share); default a private one.
    """
    from ..design.mesh import LazyGeometry

    geometry = LazyGeometry(t) if geometry is None else geometry
    fig = plt.figure(figsize=(10, 5))
    meshes = [("deployed", geometry.facet_mesh(1)), ("folded", geometry.facet_mesh(2))]
    lo = np.min([m.vertices.min(axis=0) for _, m in meshes], axis=0) * scale_mm
    hi = np.max([m.vertices.max(axis=0) for _, m in meshes], axis=0) * scale_mm
    for k, (name, mesh) in enumerate(meshes):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        tris = mesh.vertices[mesh.faces] * scale_mm
        nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        elev, azim = np.radians(15.0), np.radians(-60.0)
        view = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
        shade = 0.35 + 0.6 * np.clip(nrm @ np.array([0.4, -0.5, 0.75]), 0, 1)
        colours = plt.cm.Oranges(0.25 + 0.5 * shade)
        inside = nrm @ view < 0                             # faces seen from inside the tube: grey
        colours[inside] = plt.cm.Greys(0.35 + 0.3 * shade[inside])
        ax.add_collection3d(Poly3DCollection(tris, facecolors=colours, edgecolors="0.25", linewidths=0.2))
        ax.view_init(elev=np.degrees(elev), azim=np.degrees(azim))
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo + 1e-12)
        h = (mesh.vertices[:, 2].max() - mesh.vertices[:, 2].min()) * scale_mm
        ax.set_title(f"{name}: height {h:.4g} mm", fontsize=9)
        ax.tick_params(labelsize=6)
    fig.suptitle(f"{t.m} layers x {t.n} cells (mm)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
