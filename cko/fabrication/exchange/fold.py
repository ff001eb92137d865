"""FOLD 1.2 files (edemaine/fold): the crease pattern and the folded form in one file.

The key frame is the ``creasePattern`` (2D, mm, the nested pieces side by
side sheet after sheet); ``file_frames[0]`` is the ``foldedForm`` with the same
vertices, edges and faces in 3D (deployed state, mm).  Every edge has the
same length in both frames (:func:`fold_isometry`): the file itself proves
that the pattern folds into the design.  ``edges_foldAngle`` is in degrees,
positive valley, negative mountain, 0 on the boundary; ``faces_vertices``
run counter-clockwise in the crease pattern.  Custom keys are namespaced
``cko:``.
"""

from __future__ import annotations

import json

import numpy as np

from ... import tolerances as tol
from ...design.checks import Check
from ...files import atomic_path
from ...design.mesh import EDGE_KINDS, LazyGeometry

__all__ = ["fold_document", "fold_isometry", "write_fold", "SHEET_GAP_MM"]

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

    W, _ = pattern.sheet_mm
    geometry = LazyGeometry(t) if geometry is None else geometry
    V3 = geometry.vertices(states).reshape(-1, 3) * pattern.scale_mm
    coords2, coords3, edges, assign, fold, kind, faces, piece_of_face, vid = [], [], [], [], [], [], [], [], []
    base = 0
    for k, p in enumerate(pattern.pieces):
        offset = np.array([p.sheet * (W + SHEET_GAP_MM), 0.0])
        coords2.append(p.vertices + offset)
        coords3.append(V3[p.vertex_id])
        vid.append(p.vertex_id)
        edges.append(p.edges + base)
        assign.append(p.assignment)
        fold.append(np.where(p.boundary, 0.0, p.fold_angle))
        kind.append([EDGE_KINDS[c] for c in p.kind])
        faces.append(p.faces + base)
        piece_of_face += [k] * len(p.faces)
        base += len(p.vertices)
    edges_vertices = np.concatenate(edges).tolist()
    faces_vertices = np.concatenate(faces).tolist()
    topo = {"edges_vertices": edges_vertices, "faces_vertices": faces_vertices}
    cp = {
        "file_spec": 1.2,
        "file_creator": f"cko {__version__}",
        "file_title": title,
        "file_classes": ["singleModel"],
        "frame_title": "crease pattern",
        "frame_classes": ["creasePattern"],
        "frame_attributes": ["2D", "manifold", "orientable", "convexFaces", "noCuts", "noJoins"],
        "frame_unit": "mm",
        "vertices_coords": np.concatenate(coords2).tolist(),
        **topo,
        "edges_assignment": np.concatenate(assign).tolist(),
        "edges_foldAngle": np.concatenate(fold).tolist(),
        "edges_cko:kind": sum(kind, []),
        "vertices_cko:tessellationVertex": np.concatenate(vid).tolist(),
        "faces_cko:piece": piece_of_face,
        "cko:pieces": [p.name for p in pattern.pieces],
        "file_frames": [{
            "frame_title": "folded form (deployed)" if states in (1, "deployed") else "folded form",
            "frame_classes": ["foldedForm"],
            "frame_attributes": ["3D", "manifold", "orientable", "convexFaces", "noCuts", "noJoins"],
            "frame_unit": "mm",
            "frame_parent": 0,
            "frame_inherit": False,
            "vertices_coords": np.concatenate(coords3).tolist(),
            **topo,
            "edges_assignment": np.concatenate(assign).tolist(),
            "edges_foldAngle": np.concatenate(fold).tolist(),
        }],
    }
    return cp


def fold_isometry(doc):
    """Largest relative difference of an edge's length between the two frames of a FOLD object.

    Returns
    -------
    Check
        Passed when every edge keeps its length to :data:`cko.tolerances.FOLD_ISOMETRY_RTOL`.
    """
    e = np.asarray(doc["edges_vertices"], int)
    folded = doc["file_frames"][0]
    e3 = np.asarray(folded.get("edges_vertices", doc["edges_vertices"]), int)
    flat = np.asarray(doc["vertices_coords"], float)
    solid = np.asarray(folded["vertices_coords"], float)
    same_topology = e.shape == e3.shape and bool(np.all(e == e3))
    L2 = np.linalg.norm(flat[e[:, 0]] - flat[e[:, 1]], axis=1)
    L3 = np.linalg.norm(solid[e[:, 0]] - solid[e[:, 1]], axis=1)
    err = float(np.max(np.abs(L2 - L3) / L3)) if same_topology else np.inf
    return Check("FOLD frames isometric (max relative edge-length difference)", err <= tol.FOLD_ISOMETRY_RTOL,
                 err, tol.FOLD_ISOMETRY_RTOL)


def write_fold(doc, path):
    """Write a FOLD object as JSON (atomically), re-read it and check its isometry.

    Returns
    -------
    Check
    """
    from ...errors import VerificationError

    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            json.dump(doc, f)
        with open(tmp) as f:
            check = fold_isometry(json.load(f))
        if not check.passed:
            raise VerificationError(f"{path}: {check.name}: {check.value:g} > {check.tolerance:g}")
    return check
