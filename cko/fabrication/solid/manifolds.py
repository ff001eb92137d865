"""Checked manifold3d operations: hulls, spheres, unions and the end cut.

manifold3d reports a bad input as an empty manifold plus a status, never as
an exception: every operation that can fail is checked (:func:`_ok`), and a
failure raises :class:`~cko.errors.VerificationError`.

Every part is made at double precision (:func:`_precise`).  manifold3d 4
gives a hull or a sphere the relative precision of a float (1.2e-7 of its
size, ~5e-6 mm on a 40 mm panel): within that, faces count as coplanar and
triangles as degenerate.  The skins of a hinged wall's webs meet along the
rings at distances of that order, and a union at float precision leaves
inverted slivers there (the hinged solid of a random bistable trilayer came
out as 6 bodies, 5 of them of volume -4e-6 mm^3).  manifold3d 3 made hulls
at double precision, as a union of exact polytopes needs; ``_precise`` asks
manifold3d 4 for the same, so both give the same solid (volumes equal to
1e-15).
"""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from ... import tolerances as tol
from ...errors import VerificationError


def _ok(man, what):
    """Raise :class:`VerificationError` unless ``man`` is a non-empty manifold without error status."""
    status = man.status()
    if status != m3.Error.NoError:
        raise VerificationError(f"manifold3d failed to build the {what}: status {status.name}")
    if man.is_empty():
        raise VerificationError(f"manifold3d built an empty {what}")
    return man


def _precise(man):
    """``man`` at the relative precision :data:`~cko.tolerances.SOLID_RELATIVE_PRECISION` (manifold3d >= 4;
    manifold3d 3 makes hulls and spheres at double precision already)."""
    if hasattr(man, "with_precision"):
        return man.with_precision(tol.SOLID_RELATIVE_PRECISION)
    return man


def _hull(points, what):
    """The convex hull of ``points (k, 3)``, mm, at double precision."""
    return _ok(_precise(m3.Manifold.hull_points(np.ascontiguousarray(points, dtype=float))), what)


def _sphere(radius, segments, what="joint template"):
    """A sphere of ``radius`` mm with ``segments`` circular segments, at double precision."""
    return _ok(_precise(m3.Manifold.sphere(radius, segments)), what)


def _hulls(bottom, top, what):
    """One convex hull per part of the corner arrays ``bottom, top (G, 3, 3)``."""
    pts = np.concatenate([bottom, top], axis=1)
    return [_hull(pts[i], f"{what} {i}") for i in range(len(pts))]


def _union(parts, what):
    return _ok(m3.Manifold.batch_boolean(parts, m3.OpType.Add), what)


def _trim(man, slab, what):
    if slab is None:
        return man
    z0, z1 = slab                               # z1 None: cut at the bottom only
    man = man.trim_by_plane((0.0, 0.0, 1.0), z0)
    return _ok(man if z1 is None else man.trim_by_plane((0.0, 0.0, -1.0), -z1), what)
