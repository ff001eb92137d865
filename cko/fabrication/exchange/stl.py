"""The solid's files: binary STL and 3MF in mm, each re-read and verified before it appears.

:func:`write` (``model.stl``) and :func:`write_3mf` (``model.3mf``) are the
formats' writers (:mod:`~cko.fabrication.exchange.formats`): the first of them
builds the job's solid (:func:`cko.fabrication.solid.make_solid`, itself
verified) from the facet mesh of the job's state, both write it with
:func:`write_solid`.
"""

from __future__ import annotations

import io
import os
import zipfile
from importlib.util import find_spec
from xml.sax.saxutils import quoteattr

import numpy as np
import trimesh

from ... import tolerances as tol
from ...errors import FabricationError, VerificationError
from ...check import Check
from ...files import atomic_path
from ..points import unique_rows
from ..solid.options import Solid
from .formats import Written

__all__ = ["write", "write_3mf", "write_solid", "can_write_3mf", "prepare_solid"]

def can_write_3mf():
    """True when a 3MF can be written and verified here: cko writes it (:func:`_3mf_bytes`), trimesh's reader,
    which re-reads it, needs lxml and networkx."""
    return find_spec("lxml") is not None and find_spec("networkx") is not None


def write(job, directory):
    """The STL format's writer (:mod:`~cko.fabrication.exchange.formats`): ``model.stl`` of ``job``'s solid,
    verified.

    Returns
    -------
    Written
        The file, the solid's checks (when this writer built the solid: see :func:`_job_solid`) and the
        file's.  (Bars, panels and webs thinner than two nozzle widths are refused before anything is built:
        :class:`~cko.fabrication.solid.SolidOptions` ``nozzle_mm``.)
    """
    return _write_kinds(job, directory, ("stl",))


def write_3mf(job, directory):
    """The 3MF format's writer: ``model.3mf`` of ``job``'s solid (one object named after the design),
    verified as :func:`write`'s STL.  Where trimesh cannot write 3MF (:func:`can_write_3mf`), nothing when
    the 3MF is a default output, and a :class:`~cko.errors.FabricationError` when the user asked for it."""
    if not can_write_3mf():
        if job.options.outputs is not None:                 # asked for, not a default
            raise FabricationError("fabrication option 'outputs': 3mf needs the Python packages lxml and "
                                   "networkx, which are not installed")
        return Written([], [])
    return _write_kinds(job, directory, ("3mf",))


def prepare_solid(job):
    """Build and verify ``job``'s solid once (``job.cache``), and the surface its files hold
    (:func:`_file_mesh`), before the files are written: :class:`Written`, the solid's checks (nothing when it
    was built already; the writers then add none)."""
    solid, written = _job_solid(job)
    _file_mesh(solid)
    return written


def _job_solid(job):
    """``(solid, written)`` for ``job``: the solid is built and verified once per job and shared by the STL and
    the 3MF (``job.cache``); ``written`` holds its checks for the first writer only."""
    from ..solid import make_solid

    if "solid" in job.cache:
        return job.cache["solid"], Written([], [])
    solid = make_solid(job.geometry.facet_mesh(job.states), scale_mm=job.scale_mm, options=job.solid_options)
    job.cache["solid"] = solid
    return solid, Written([], list(solid.checks))


def _write_kinds(job, directory, kinds):
    solid, out = _job_solid(job)
    return out + write_solid(solid, directory, name=job.name, kinds=kinds)


def write_solid(solid: Solid, directory, *, stem="model", name=None, kinds=None):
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
    name : str or None
        The 3MF object's name (slicers list the object by it; default ``stem``).
    kinds : tuple of {"stl", "3mf"} or None
        The files to write (default: ``("stl", "3mf")``, the 3MF only when :func:`can_write_3mf`).

    Returns
    -------
    Written
        ``paths`` ``stem.stl`` (and ``stem.3mf``), ``checks`` each file's
        verification (all passed).

    Examples
    --------
    >>> import os, tempfile, cko
    >>> from cko.design.mesh import facet_mesh
    >>> t = cko.solve({"name": "one", "kind": "energy", "n": 8,
    ...                "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}).tessellation
    >>> solid = cko.make_solid(facet_mesh(t), scale_mm=40.0, options=cko.SolidOptions(mode="shell"))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     w = write_solid(solid, d)
    >>> [os.path.basename(p) for p in w.paths], [c.passed for c in w.checks]
    (['model.stl', 'model.3mf'], [True, True, True, True, True, True, True])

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
    mesh = _file_mesh(solid)
    out = Written([], [])
    if kinds is None:
        kinds = ("stl", "3mf") if can_write_3mf() else ("stl",)
    for kind in kinds:
        out = out + _write_verified(mesh, solid.mesh.bounds, directory, stem, kind, name or stem)
    return out


def _file_mesh(solid):
    """The surface the files hold (:func:`_float32_mesh` of the solid's), checked to be a closed volume; made
    once per solid (the STL and the 3MF share it)."""
    mesh = solid.__dict__.get("_file_mesh")
    if mesh is None:
        mesh = _float32_mesh(solid.mesh)
        if not mesh.is_volume:
            raise VerificationError("the solid's surface rounded to float32 for the file is not a closed volume "
                                    "(parts closer than the rounding touch)")
        solid.__dict__["_file_mesh"] = mesh
    return mesh


def _float32_mesh(mesh):
    """``mesh`` with float32 vertices, equal positions merged and collapsed triangles dropped."""
    verts, inverse = unique_rows(np.asarray(mesh.vertices, dtype=np.float32), return_inverse=True)
    faces = inverse.reshape(-1)[np.asarray(mesh.faces)]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])
    used, faces = np.unique(faces[keep], return_inverse=True)
    return trimesh.Trimesh(verts[used].astype(np.float64), faces.reshape(-1, 3), process=False)


#: The 3MF package's fixed parts (3MF core specification 1.3, Open Packaging Conventions): the content types
#: and the relationship that names the model part.
_3MF_CONTENT_TYPES = ('<?xml version="1.0" encoding="UTF-8"?>\n<Types xmlns="http://schemas.openxmlformats.org/'
                      'package/2006/content-types"><Default Extension="rels" ContentType="application/'
                      'vnd.openxmlformats-package.relationships+xml"/><Default Extension="model" ContentType='
                      '"application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>\n')
_3MF_RELS = ('<?xml version="1.0" encoding="UTF-8"?>\n<Relationships xmlns="http://schemas.openxmlformats.org/'
             'package/2006/relationships"><Relationship Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/'
             '3dmodel" Target="/3D/3dmodel.model" Id="rel0"/></Relationships>\n')
_3MF_MODEL = "3D/3dmodel.model"


def _3mf_bytes(mesh, name):
    """A 3MF package of ``mesh`` (mm) as one object named ``name``: the content types, the relationship and
    the model part, whose vertices are written with 9 significant digits (a float32 reads back as itself)
    and triangles counter-clockwise seen from outside, as the STL's.  Written here, as one format operation
    per array, in a tenth of trimesh's exporter's time; trimesh reads it back (:func:`_verify_file`)."""
    v = np.asarray(mesh.vertices, float)
    f = np.asarray(mesh.faces, np.int64)
    model = "".join([
        '<?xml version="1.0" encoding="UTF-8"?>\n<model unit="millimeter" xml:lang="en-US" '
        'xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02"><resources>',
        f'<object id="1" name={quoteattr(name)} type="model"><mesh><vertices>',
        ('<vertex x="%.9g" y="%.9g" z="%.9g"/>' * len(v)) % tuple(v.ravel().tolist()),
        "</vertices><triangles>",
        ('<triangle v1="%d" v2="%d" v3="%d"/>' * len(f)) % tuple(f.ravel().tolist()),
        '</triangles></mesh></object></resources><build><item objectid="1"/></build></model>\n'])
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:      # level 1: 3x faster, 10% larger
        z.writestr("[Content_Types].xml", _3MF_CONTENT_TYPES)
        z.writestr("_rels/.rels", _3MF_RELS)
        z.writestr(_3MF_MODEL, model.encode("utf-8"))
    return out.getvalue()


def _write_verified(mesh, bounds, directory, stem, kind, name):
    final = os.path.join(directory, f"{stem}.{kind}")
    data = _3mf_bytes(mesh, name) if kind == "3mf" else mesh.export(file_type=kind)
    with atomic_path(final) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
        checks = _verify_file(tmp, kind, len(mesh.faces), bounds, name)
    return Written([final], checks)


def _load_scene(path, **kwargs):
    """trimesh's scene of a file (``trimesh.load_scene``, ``trimesh.load(force="scene")`` where it has none)."""
    load = getattr(trimesh, "load_scene", None)
    return load(path, **kwargs) if load is not None else trimesh.load(path, force="scene", **kwargs)


def _verify_file(path, kind, triangles, bounds, object_name=None):
    """Re-read a written STL/3MF: the triangles written, a closed volume, the solid's bounding box; a 3MF's
    one object named ``object_name``.

    Returns the checks (passed); raises VerificationError naming every failed one.
    """
    back = (_load_scene if kind == "3mf" else trimesh.load_mesh)(path, file_type=kind, process=False)
    # the objects as trimesh's 3MF reader names them: by their ``name`` (made unique), by id without one
    names = list(back.geometry) if isinstance(back, trimesh.Scene) else [None]
    if isinstance(back, trimesh.Scene):
        back = back.to_geometry() if hasattr(back, "to_geometry") else back.dump(concatenate=True)
    # merge exactly equal corners only: a tolerance could fuse distinct vertices
    verts, inverse = unique_rows(np.asarray(back.vertices), return_inverse=True)
    back = trimesh.Trimesh(verts, inverse.reshape(-1)[np.asarray(back.faces)], process=False)
    # float32 rounds each coordinate to within |x| 2^-24
    atol = float(np.max(np.abs(bounds))) * 2.0 ** -23 + tol.SOLID_FILE_BBOX_ATOL_MM
    dev = float(np.max(np.abs(back.bounds - bounds)))
    name = f"{kind.upper()} re-read"
    checks = [Check(f"{name}: triangles written (missing or extra)", len(back.faces) == triangles,
                    abs(len(back.faces) - triangles), 0),
              Check(f"{name}: a closed volume (open)", back.is_volume, 0 if back.is_volume else 1, 0),
              Check(f"{name}: bounding box of the solid (max deviation, mm)", dev <= atol, dev, atol)]
    problems = {0: f"{len(back.faces)} triangles instead of {triangles}", 1: "not a closed volume",
                2: f"bounding box off by {dev:.3g} mm (tolerance {atol:.3g})"}
    if kind == "3mf":
        named = names == [object_name]
        checks.append(Check(f"{name}: one object, named after the design (0 = yes)", named, 0 if named else 1, 0))
        problems[3] = f"objects {names} instead of one named {object_name!r}"
    bad = [problems[i] for i, c in enumerate(checks) if not c.passed]
    if bad:
        raise VerificationError(f"re-read {kind.upper()} file {os.path.basename(path)!r} failed verification: "
                                + ", ".join(bad))
    return checks
