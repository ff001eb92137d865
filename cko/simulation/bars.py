"""Axial bars of the nodal model: energy, gradient and sparse Hessian in closed form.

A bar joins nodes ``p`` and ``q`` with rest length ``L0`` and axial stiffness
``EA / L0``; its energy is ``EA / (2 L0) (L - L0)^2`` (the paper's (2.2) term by
term).  Here every energy is divided by a reference ``EA c_ref`` and a bar
carries a dimensionless weight ``w`` (1 for a crease, the ring-stiffness
ratio for a ring edge), so

``U / (EA c_ref) = sum w (L - L0)^2 / (2 L0 c_ref)``.

With ``e = (x_q - x_p) / L`` the gradient with respect to ``x_q`` is
``w (L - L0) / (L0 c_ref) e`` (minus that for ``x_p``) and the 3 x 3 block of
the Hessian is ``w / (L0 c_ref) [ e e^T + (1 - L0 / L) (I - e e^T) ]``: the
axial stiffness plus the geometric stiffness of a stressed bar.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["bar_lengths", "bar_energy", "compatibility_matrix", "SparsePattern", "pair_pattern"]


def bar_lengths(X, bars):
    """Lengths ``(B,)`` and unit directions ``(B, 3)`` of ``bars`` ``(B, 2)`` of nodes ``X`` ``(N, 3)``."""
    D = X[bars[:, 1]] - X[bars[:, 0]]
    L = np.linalg.norm(D, axis=1)
    return L, D / L[:, None]


class SparsePattern:
    """A fixed sparsity pattern: the entries ``(rows, cols)`` of a matrix assembled again and again.

    The CSR structure (sorted, duplicates merged) is found once; :meth:`matrix` then sums each
    assembly's values into it with one ``np.bincount`` (no COO-to-CSR conversion per call: the
    nodal model's Hessian is assembled at every Newton iteration of the path).

    Parameters
    ----------
    rows, cols : int arrays of one shape
    shape : (int, int)

    Examples
    --------
    >>> p = SparsePattern(np.array([0, 1, 0]), np.array([0, 1, 0]), (2, 2))
    >>> p.matrix(np.array([1.0, 2.0, 3.0])).toarray().tolist()
    [[4.0, 0.0], [0.0, 2.0]]
    """

    def __init__(self, rows, cols, shape):
        key = np.ravel(rows).astype(np.int64) * shape[1] + np.ravel(cols)
        unique, self.slot = np.unique(key, return_inverse=True)
        self.indices = (unique % shape[1]).astype(np.int32)
        self.indptr = np.searchsorted(unique // shape[1], np.arange(shape[0] + 1)).astype(np.int32)
        self.shape = tuple(shape)

    def matrix(self, values):
        """The CSR matrix with ``values`` (same shape as ``rows``) at the pattern's entries, duplicates summed."""
        data = np.bincount(self.slot, weights=np.ravel(values), minlength=len(self.indices))
        return sp.csr_matrix((data, self.indices.copy(), self.indptr.copy()), shape=self.shape)


def pair_pattern(pairs, size, per=2):
    """The :class:`SparsePattern` of ``(B, per, 3, per, 3)`` node blocks of ``pairs`` ``(B, per)`` in a
    ``(size, size)`` matrix (``per = 2``: bars; ``4``: hinges)."""
    dof = 3 * np.asarray(pairs)[:, :, None] + np.arange(3)                # (B, per, 3)
    shape = (len(dof), per, 3, per, 3)
    rows = np.broadcast_to(dof[:, :, :, None, None], shape)
    cols = np.broadcast_to(dof[:, None, None, :, :], shape)
    return SparsePattern(rows, cols, (size, size))


def bar_energy(X, bars, rest_length, weight, c_ref, *, hessian=True, pattern=None):
    """Energy ``sum w (L - L0)^2 / (2 L0 c_ref)`` of the bars, its gradient and Hessian.

    Parameters
    ----------
    X : (N, 3) float
        Node positions (design length unit).
    bars : (B, 2) int
    rest_length : (B,) float
        ``L0``, design length unit.
    weight : (B,) float
        Stiffness relative to a crease of the same rest length (dimensionless).
    c_ref : float
        The reference length of the energy (``c_1``).
    hessian : bool
        Also assemble the Hessian.
    pattern : SparsePattern, optional
        ``pair_pattern(bars, 3 N)``, kept by a caller that assembles many times.

    Returns
    -------
    energy : float
        ``U / (EA c_ref)``, dimensionless.
    grad : (N, 3) float
        Per length unit.
    hess : scipy.sparse.csr_matrix (3N, 3N) or None
        Per length unit squared.

    Examples
    --------
    A bar stretched by 10 %:

    >>> X = np.array([[0.0, 0, 0], [1.1, 0, 0]])
    >>> e, g, H = bar_energy(X, np.array([[0, 1]]), np.array([1.0]), np.array([1.0]), 1.0)
    >>> round(e, 12), g[1].round(12).tolist(), float(H.toarray()[3, 3])
    (0.005, [0.1, 0.0, 0.0], 1.0)
    """
    L, e = bar_lengths(X, bars)
    k = weight / (rest_length * c_ref)                            # per length^2
    stretch = L - rest_length
    energy = float(0.5 * np.sum(k * stretch * stretch))
    f = (k * stretch)[:, None] * e                                # force on node q, per length
    N = len(X)
    grad = np.stack([np.bincount(bars[:, 1], f[:, c], N) - np.bincount(bars[:, 0], f[:, c], N) for c in range(3)],
                    axis=1)
    if not hessian:
        return energy, grad, None
    ee = e[:, :, None] * e[:, None, :]
    K = k[:, None, None] * (ee + (1.0 - rest_length / L)[:, None, None] * (np.eye(3) - ee))   # (B, 3, 3)
    sign = np.array([[1.0, -1.0], [-1.0, 1.0]])
    blocks = sign[None, :, None, :, None] * K[:, None, :, None, :]                            # (B, 2, 3, 2, 3)
    if pattern is None:
        pattern = pair_pattern(bars, 3 * N)
    return energy, grad, pattern.matrix(blocks)


def compatibility_matrix(X, bars):
    """The bars' compatibility matrix ``C`` ``(B, 3N)``: row ``b`` is ``dL_b / dX`` (first-order stretching).

    Its null space restricted to the free coordinates are the first-order
    mechanisms (a motion that stretches no bar to first order).
    """
    _, e = bar_lengths(X, bars)
    B = len(bars)
    cols = (3 * bars[:, :, None] + np.arange(3)).reshape(B, 6)
    vals = np.concatenate([-e, e], axis=1)
    return sp.csr_matrix((vals.ravel(), (np.repeat(np.arange(B), 6), cols.ravel())), shape=(B, 3 * len(X)))
