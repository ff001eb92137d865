"""FOLD 1.2 files (edemaine/fold): the crease pattern and the folded form in one file.

The key frame is the ``creasePattern`` (2D, mm, the nested pieces side by
side sheet after sheet, as cut); ``file_frames[0]`` is the ``foldedForm``: the
tube as designed, one connected surface in 3D (the state asked for, mm): the
tessellation's ``(m + 1) n`` vertices (a vertex of the pattern on several
pieces, or on both sides of a seam, is one vertex there), its ``3 m n + n``
edges (``2 m n`` mountain and valley creases, ``(m - 1) n`` on the inner rings,
``2 n`` on the end rings, its boundary) and ``2 m n`` triangles: the glue seams
are ordinary creases.  ``vertices_cko:tessellationVertex`` maps each
pattern vertex to its folded vertex, and every pattern edge has the length of
its folded edge (:func:`fold_isometry`): the file itself proves that the
pattern folds into the design.  ``edges_foldAngle`` is in degrees,
positive valley, negative mountain, 0 on the boundary; ``faces_vertices``
run counter-clockwise in the crease pattern.  Custom keys are namespaced
``cko:``.
"""

from __future__ import annotations

import json
import os

import numpy as np

from ... import tolerances as tol
from ...check import Check
from ...files import atomic_path
from ...inputs import is_design_name
from ...design.mesh import EDGE_KINDS, LazyGeometry
from .formats import Written

__all__ = ["fold_document", "fold_isometry", "write", "write_fold", "SHEET_GAP_MM"]

#: Gap between sheets laid side by side in the crease-pattern frame (mm).
SHEET_GAP_MM = 20.0


def fold_document(pattern, t, *, states=1, title="cko design", geometry=None):
    """The FOLD object of a crease pattern and its tessellation.

    Parameters
    ----------
    pattern : CreasePattern
    t : Tessellation
        The design the pattern was laid out from (for the 3D frame).
    states : int or str
        State of the folded-form frame (default deployed).
    title : str
        ``file_title``.
    geometry : LazyGeometry or None
        Shared 3D geometry of ``t`` (its vertices of ``states`` are the only
        3D quantity used); default a private one.  The crease
        pattern frame is the pattern's own layout, never recomputed.

    Returns
    -------
    dict
        JSON-ready FOLD 1.2 object.
    """
    from ... import __version__

    geometry = LazyGeometry(t) if geometry is None else geometry
    arrays = _pieces_arrays(pattern)
    topo = {"edges_vertices": arrays["edges"], "faces_vertices": arrays["faces"]}
    creases = {"edges_assignment": arrays["assignment"], "edges_foldAngle": arrays["fold_angle"]}
    attributes = ["manifold", "orientable", "convexFaces", "noCuts", "noJoins"]
    mesh = geometry.facet_mesh(states)
    boundary = ~np.isfinite(mesh.fold_angle)
    folded = {
        "frame_title": "folded form (deployed)" if states in (1, "deployed") else "folded form",
        "frame_classes": ["foldedForm"],
        "frame_attributes": ["3D"] + attributes,
        "frame_unit": "mm",
        "frame_parent": 0,
        "frame_inherit": False,
        "vertices_coords": (np.asarray(mesh.vertices) * pattern.scale_mm).tolist(),
        "edges_vertices": np.asarray(mesh.edges).tolist(),
        "faces_vertices": np.asarray(mesh.faces).tolist(),
        "edges_assignment": mesh.assignment.tolist(),
        "edges_foldAngle": np.where(boundary, 0.0, mesh.fold_angle).tolist(),
    }
    return {
        "file_spec": 1.2,
        "file_creator": f"cko {__version__}",
        "file_title": title,
        "file_classes": ["singleModel"],
        "frame_title": "crease pattern",
        "frame_classes": ["creasePattern"],
        "frame_attributes": ["2D"] + attributes,
        "frame_unit": "mm",
        "vertices_coords": arrays["coords2"],
        **topo,
        **creases,
        "edges_cko:kind": arrays["kind"],
        "vertices_cko:tessellationVertex": arrays["vertex_id"],
        "faces_cko:piece": arrays["piece_of_face"],
        "cko:pieces": [p.name for p in pattern.pieces],
        "file_frames": [folded],
    }


def _pieces_arrays(pattern):
    """The pieces of ``pattern`` numbered one after the other, as JSON-ready lists.

    ``coords2`` side by side sheet after sheet (mm), ``edges`` and ``faces``
    renumbered, ``assignment``, ``fold_angle`` (0 on the boundary), ``kind``,
    ``vertex_id`` (each vertex's tessellation vertex), ``piece_of_face``.
    """
    W, _ = pattern.sheet_mm
    parts = {k: [] for k in ("coords2", "edges", "assignment", "fold_angle", "faces", "vertex_id")}
    kind, piece_of_face, base = [], [], 0
    for k, p in enumerate(pattern.pieces):
        parts["coords2"].append(p.vertices + np.array([p.sheet * (W + SHEET_GAP_MM), 0.0]))
        parts["vertex_id"].append(p.vertex_id)
        parts["edges"].append(p.edges + base)
        parts["assignment"].append(p.assignment)
        parts["fold_angle"].append(np.where(p.boundary, 0.0, p.fold_angle))
        parts["faces"].append(p.faces + base)
        kind += [EDGE_KINDS[c] for c in p.kind]
        piece_of_face += [k] * len(p.faces)
        base += len(p.vertices)
    out = {k: np.concatenate(v).tolist() for k, v in parts.items()}
    return {**out, "kind": kind, "piece_of_face": piece_of_face}


def fold_isometry(doc):
    """Largest relative difference between a pattern edge's length and its folded edge's, in a FOLD object.

    Each edge of the crease-pattern frame is mapped to the folded-form frame by
    ``vertices_cko:tessellationVertex`` (the identity when the folded frame has
    the pattern's own vertices); the images must be edges of the folded frame
    and cover every one of them, or the check fails (infinite error).

    Returns
    -------
    Check
        Passed when every edge keeps its length to :data:`cko.tolerances.FOLD_ISOMETRY_RTOL`.
    """
    e = np.asarray(doc["edges_vertices"], int)
    folded = doc["file_frames"][0]
    e3 = np.asarray(folded.get("edges_vertices", doc["edges_vertices"]), int).reshape(-1, 2)
    flat = np.asarray(doc["vertices_coords"], float)
    solid = np.asarray(folded["vertices_coords"], float)
    image = np.asarray(doc.get("vertices_cko:tessellationVertex", np.arange(len(flat))), int)[e]
    err = np.inf
    if len(image) and image.min() >= 0 and image.max() < len(solid):
        n = len(solid)
        keys = np.unique(np.sort(e3, axis=1) @ np.array([n, 1]))
        mapped = np.sort(image, axis=1) @ np.array([n, 1])
        if len(keys) == len(e3) and np.array_equal(np.unique(mapped), keys):    # the same edges, each once
            L2 = np.linalg.norm(flat[e[:, 0]] - flat[e[:, 1]], axis=1)
            L3 = np.linalg.norm(solid[image[:, 0]] - solid[image[:, 1]], axis=1)
            err = float(np.max(np.abs(L2 - L3) / L3))
    return Check("FOLD frames isometric (max relative edge-length difference)", err <= tol.FOLD_ISOMETRY_RTOL,
                 err, tol.FOLD_ISOMETRY_RTOL)


def write_fold(doc, path):
    """Write a FOLD object as JSON (atomically), re-read it and check its isometry (:func:`fold_isometry`).

    Returns
    -------
    Written
        ``paths`` ``[path]``, ``checks`` the isometry check (passed).

    Raises
    ------
    VerificationError
        The re-read file's two frames differ in an edge length (nothing is left under ``path``).

    Examples
    --------
    >>> import os, tempfile, cko
    >>> t = cko.solve({"name": "one", "kind": "energy", "n": 8,
    ...                "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}).tessellation
    >>> doc = fold_document(cko.crease_pattern(t, scale_mm=40.0), t)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     w = write_fold(doc, os.path.join(d, "pattern.fold"))
    >>> w.checks[0].passed, w.checks[0].value < 1e-9
    (True, True)
    """
    from ...errors import VerificationError

    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            f.write(json.dumps(doc))        # the same text as json.dump, from the C encoder (dump streams in Python)
        with open(tmp) as f:
            check = fold_isometry(json.load(f))
        if not check.passed:
            raise VerificationError(f"{path}: {check.name}: {check.value:g} > {check.tolerance:g}")
    return Written([os.fspath(path)], [check])


def write(job, directory):
    """The FOLD format's writer (:mod:`~cko.fabrication.exchange.formats`): ``pattern.fold`` and the same
    document as ``<design>.fold``.

    The crease pattern and the folded form of ``job.states``, titled with the design's name.  Origami
    Simulator names a model after its file: ``<design>.fold`` opens as the design (``pattern.fold``, the
    name every design shares, stays for scripts and links).

    Returns
    -------
    Written
    """
    doc = fold_document(job.pattern, job.tessellation, states=job.states, title=f"cko {job.name}",
                        geometry=job.geometry)
    out = write_fold(doc, os.path.join(directory, "pattern.fold"))
    if job.name != "pattern" and is_design_name(job.name):     # a plain file name (the schema's): never a path
        out = out + write_fold(doc, os.path.join(directory, f"{job.name}.fold"))
    return out
