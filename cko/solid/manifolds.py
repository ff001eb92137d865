"""Checked manifold3d operations: hulls, unions and the end cut.

manifold3d reports a bad input as an empty manifold plus a status, never as
an exception: every operation that can fail is checked (:func:`_ok`), and a
failure raises :class:`~cko.errors.VerificationError`.
"""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from ..errors import VerificationError


def _ok(man, what):
    """Raise :class:`VerificationError` unless ``man`` is a non-empty manifold without error status."""
    status = man.status()
    if status != m3.Error.NoError:
        raise VerificationError(f"manifold3d failed to build the {what}: status {status.name}")
    if man.is_empty():
        raise VerificationError(f"manifold3d built an empty {what}")
    return man


def _hulls(bottom, top, what):
    """One convex hull per part of the corner arrays ``bottom, top (G, 3, 3)``."""
    pts = np.ascontiguousarray(np.concatenate([bottom, top], axis=1))
    return [_ok(m3.Manifold.hull_points(pts[i]), f"{what} {i}") for i in range(len(pts))]


def _union(parts, what):
    return _ok(m3.Manifold.batch_boolean(parts, m3.OpType.Add), what)


def _trim(man, slab, what):
    if slab is None:
        return man
    z0, z1 = slab
    return _ok(man.trim_by_plane((0.0, 0.0, 1.0), z0).trim_by_plane((0.0, 0.0, -1.0), -z1), what)
