"""Writing a solid to files: binary STL and 3MF in mm, each re-read and verified before it appears."""

from __future__ import annotations

import os
from importlib.util import find_spec

import numpy as np
import trimesh

from ... import tolerances as tol
from ...errors import FabricationError, VerificationError
from ...files import atomic_path
from ..solid.options import Solid


def can_write_3mf():
    """True when trimesh can write 3MF here (its exporter needs lxml and networkx)."""
    return find_spec("lxml") is not None and find_spec("networkx") is not None


def write_solid(solid: Solid, directory, *, stem="model") -> list:
    """Write the solid as binary STL (mm) and, when :func:`can_write_3mf`, 3MF; verify each file.

    The files hold the solid's surface with its vertices rounded to float32
    (STL's precision): positions that become equal are merged and the
    triangles that collapse with them (edges shorter than the rounding,
    ~1e-5 mm at 100 mm; the booleans leave a few) are dropped, so the file
    reads back as a closed volume.  Each file goes to a temporary file in
    ``directory``, is re-read with trimesh and checked (closed volume, the
    triangle count written, bounding box equal to the solid's within float32
    rounding), and only then moved to its final name with
    :func:`os.replace`: a half-written or unverified file never appears
    under the final name.

    Parameters
    ----------
    solid : Solid
    directory : path-like
        Existing directory.
    stem : str
        File name without extension.

    Returns
    -------
    list of str
        The paths written: ``stem.stl`` (and ``stem.3mf``).

    Raises
    ------
    FabricationError
        ``directory`` does not exist.
    VerificationError
        The rounded surface or a re-read file is not a closed volume with
        the expected triangles and bounding box (the temporary file is
        removed, an existing file of the final name is left as it was).
    """
    directory = os.fspath(directory)
    if not os.path.isdir(directory):
        raise FabricationError(f"output directory {directory!r} does not exist")
    mesh = _float32_mesh(solid.mesh)
    if not mesh.is_volume:
        raise VerificationError("the solid's surface rounded to float32 for the file is not a closed volume "
                                "(parts closer than the rounding touch)")
    paths = [_write_verified(mesh, solid.mesh.bounds, directory, stem, "stl")]
    if can_write_3mf():
        paths.append(_write_verified(mesh, solid.mesh.bounds, directory, stem, "3mf"))
    return paths


def _float32_mesh(mesh):
    """``mesh`` with float32 vertices, equal positions merged and collapsed triangles dropped."""
    verts, inverse = np.unique(np.asarray(mesh.vertices, dtype=np.float32), axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[np.asarray(mesh.faces)]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])
    used, faces = np.unique(faces[keep], return_inverse=True)
    return trimesh.Trimesh(verts[used].astype(np.float64), faces.reshape(-1, 3), process=False)


def _write_verified(mesh, bounds, directory, stem, kind):
    final = os.path.join(directory, f"{stem}.{kind}")
    data = mesh.export(file_type=kind)
    with atomic_path(final) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
        _verify_file(tmp, kind, len(mesh.faces), bounds)
    return final


def _verify_file(path, kind, triangles, bounds):
    back = trimesh.load_mesh(path, file_type=kind, process=False)
    if isinstance(back, trimesh.Scene):
        back = back.to_geometry() if hasattr(back, "to_geometry") else back.dump(concatenate=True)
    # merge exactly equal corners only: a tolerance could fuse distinct vertices
    verts, inverse = np.unique(np.asarray(back.vertices), axis=0, return_inverse=True)
    back = trimesh.Trimesh(verts, inverse.reshape(-1)[np.asarray(back.faces)], process=False)
    problems = []
    if len(back.faces) != triangles:
        problems.append(f"{len(back.faces)} triangles instead of {triangles}")
    if not back.is_volume:
        problems.append("not a closed volume")
    # float32 rounds each coordinate to within |x| 2^-24
    atol = float(np.max(np.abs(bounds))) * 2.0 ** -23 + tol.SOLID_BBOX_ATOL_MM
    dev = float(np.max(np.abs(back.bounds - bounds)))
    if dev > atol:
        problems.append(f"bounding box off by {dev:.3g} mm (tolerance {atol:.3g})")
    if problems:
        raise VerificationError(f"re-read {kind.upper()} file {os.path.basename(path)!r} failed verification: "
                                + ", ".join(problems))
