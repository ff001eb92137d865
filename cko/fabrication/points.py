"""Exactly equal points merged, fast: what ``np.unique(points, axis=0)`` gives, by one lexsort."""

from __future__ import annotations

import numpy as np

__all__ = ["unique_rows"]


def unique_rows(points, return_inverse=False):
    """The distinct rows of ``points (N, D)`` in lexicographic order, and optionally each row's index in them.

    The same result as ``np.unique(points, axis=0, return_inverse=...)`` (rows equal when every coordinate
    compares equal, so ``-0.0 == 0.0``), by a lexsort of the columns instead of a sort of the rows as
    structured records: about ten times faster on the tens of thousands of vertices of a solid.

    Parameters
    ----------
    points : (N, D) array
    return_inverse : bool

    Returns
    -------
    unique : (U, D) array
    inverse : (N,) int array, only with ``return_inverse``
        ``unique[inverse] == points``.

    Examples
    --------
    >>> u, inv = unique_rows(np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 0.0]]), return_inverse=True)
    >>> u.tolist(), inv.tolist()
    ([[0.0, 2.0], [1.0, 0.0]], [1, 0, 1])
    """
    points = np.asarray(points)
    if len(points) == 0:
        empty = points[:0]
        return (empty, np.zeros(0, np.intp)) if return_inverse else empty
    order = np.lexsort(points.T[::-1])
    ordered = points[order]
    new = np.empty(len(points), bool)
    new[0] = True
    np.any(ordered[1:] != ordered[:-1], axis=1, out=new[1:])
    unique = ordered[new]
    if not return_inverse:
        return unique
    inverse = np.empty(len(points), np.intp)
    inverse[order] = np.cumsum(new) - 1
    return unique, inverse
