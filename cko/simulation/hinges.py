r"""Dihedral angles of the rotational springs (hinges) of a bar-and-hinge model, with their derivatives.

The construction is the standard one of the bar-and-hinge models (Liu & Paulino 2017, "Nonlinear
mechanics of non-rigid origami: an efficient computational approach", Proc. R. Soc. A 473: 20170348;
Filipov, Liu, Tachi, Schenk & Paulino 2017, "Bar and hinge models for scalable analysis of origami",
Int. J. Solids Struct. 124; the MERLIN code).  A hinge is four node indices ``(i, j, k, l)``: the axis
runs from node ``j`` to node ``k`` and the wing nodes ``i`` and ``l`` span the triangles ``(i, j, k)``
and ``(j, k, l)``, which share the edge ``j-k``.  With

.. math::

    u = r_{ij} = x_i - x_j, \quad e = r_{kj} = x_k - x_j, \quad w = r_{kl} = x_k - x_l, \qquad
    m = u \times e, \quad n = e \times w,

the dihedral angle (radians) is

.. math::

    \theta = \operatorname{atan2}\bigl(|e|\,(m \cdot w),\; m \cdot n\bigr) \bmod 2\pi \in [0, 2\pi),

``pi`` for a flat hinge.  Geometrically ``theta`` is the angle through which the half-plane of wing
``i`` must turn about the axis ``e`` (right-hand rule, from ``j`` to ``k``) to reach the half-plane of
wing ``l``.  Because :math:`m \times n = e\,(m \cdot w)` (as :math:`m \perp e`), the sine term is
:math:`(m \times n) \cdot e / |e| = |m||n| \sin\theta` and the cosine term :math:`m \cdot n =
|m||n| \cos\theta`: this is Liu & Paulino's :math:`\theta = \eta \arccos(m \cdot n / (|m||n|))
\bmod 2\pi`, :math:`\eta = \operatorname{sign}(m \cdot w)`, without the loss of accuracy of
``arccos`` near ``0`` and ``pi`` (there it loses half the digits: about 1e-8 rad instead of 1e-16).

Near ``theta = 0`` or ``2 pi`` (a hinge folded flat, its faces on each other) the two values are one
configuration: every function takes an optional ``reference`` (H,) and returns the branch closest to
it, ``theta = reference + wrap(theta - reference)`` with ``wrap`` into ``(-pi, pi]``, so that a path
(an incremental solver passing the previous step's angles) follows a hinge continuously through the
flat fold, ``theta`` then running below 0 or beyond ``2 pi``.  The derivatives do not depend on the
branch.

Derivatives (closed form; the signs are those of the angle above, checked against finite differences
in ``tests/test_hinges.py``).  With :math:`L = |e|`, :math:`p = u \cdot e / L^2`,
:math:`q = w \cdot e / L^2`:

.. math::

    \frac{\partial\theta}{\partial x_i} = \frac{L}{|m|^2} m, \quad
    \frac{\partial\theta}{\partial x_l} = -\frac{L}{|n|^2} n, \quad
    \frac{\partial\theta}{\partial x_j} = (p - 1) \frac{\partial\theta}{\partial x_i}
        - q \frac{\partial\theta}{\partial x_l}, \quad
    \frac{\partial\theta}{\partial x_k} = (q - 1) \frac{\partial\theta}{\partial x_l}
        - p \frac{\partial\theta}{\partial x_i},

Liu & Paulino's gradient, with this module's signs.  The Hessian is taken with respect to the three
edge vectors ``(u, e, w)``, where :math:`g_u = \partial\theta/\partial u = L m/|m|^2`,
:math:`g_w = \partial\theta/\partial w = L n/|n|^2`, :math:`g_e = -p\,g_u - q\,g_w` and
(:math:`[a]_\times b = a \times b`, :math:`a \otimes b = a b^T`)

.. math::

    H_{uu} &= -\frac{L}{|m|^4} \bigl(m \otimes (e \times m) + (e \times m) \otimes m\bigr), \qquad
    H_{ww} = \frac{L}{|n|^4} \bigl(n \otimes (e \times n) + (e \times n) \otimes n\bigr), \qquad H_{uw} = 0, \\
    H_{ue} &= \frac{m \otimes e}{L |m|^2} + \frac{L [u]_\times}{|m|^2}
        + \frac{2 L\, m \otimes (u \times m)}{|m|^4}, \qquad
    H_{we} = \frac{n \otimes e}{L |n|^2} - \frac{L [w]_\times}{|n|^2}
        - \frac{2 L\, n \otimes (w \times n)}{|n|^4}, \\
    H_{ee} &= -g_u \otimes \frac{u - 2 p e}{L^2} - p H_{ue} - g_w \otimes \frac{w - 2 q e}{L^2} - q H_{we}

(:math:`H_{ab} = \partial g_a / \partial b`; ``H_ee`` is symmetrised, which changes it only by
rounding), and mapped to the twelve coordinates by the constant incidence
``u = x_i - x_j, e = x_k - x_j, w = x_k - x_l``: :math:`H_x = C^T H_{uew} C`.  ``H_uu`` and ``H_ww``
are Liu & Paulino's :math:`\partial^2\theta/\partial x_i^2` and :math:`\partial^2\theta/\partial x_l^2`.

Degenerate wings: where ``|m|`` or ``|n|`` is 0 (a wing node on the axis line, a zero-length axis)
the angle is undefined; :func:`dihedral_angles` then returns whatever ``atan2(0, 0)`` gives (finite,
meaningless) and the derivatives are non-finite (inf or nan), without a warning.  Callers keep
triangles non-degenerate (bars resist that) or check ``np.isfinite``.

Lengths in any consistent unit; angles in radians; the gradient is per unit length, the Hessian per
unit length squared.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidParameterError

__all__ = ["dihedral_angles", "dihedral_derivatives", "hinge_energy"]

_TWO_PI = 2.0 * np.pi

#: Incidence of the edge vectors (u, e, w) on the hinge's nodes (i, j, k, l).
_INCIDENCE = np.array([[1.0, -1.0, 0.0, 0.0],
                       [0.0, -1.0, 1.0, 0.0],
                       [0.0, 0.0, 1.0, -1.0]])


def _inputs(X, hinges):
    """``(X, hinges)`` as float (N, 3) and int (H, 4) arrays; :class:`InvalidParameterError` if not."""
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3:
        raise InvalidParameterError(f"X must have shape (N, 3), got {X.shape}")
    hinges = np.asarray(hinges)
    if hinges.size == 0:
        hinges = hinges.reshape(-1, 4).astype(np.intp)
    if hinges.ndim != 2 or hinges.shape[1] != 4:
        raise InvalidParameterError(f"hinges must have shape (H, 4), got {hinges.shape}")
    if not np.issubdtype(hinges.dtype, np.integer):
        raise InvalidParameterError(f"hinges must hold integer node indices, got dtype {hinges.dtype}")
    if hinges.size and (hinges.min() < 0 or hinges.max() >= X.shape[0]):
        raise InvalidParameterError(f"hinges must index nodes 0 .. {X.shape[0] - 1}, "
                                    f"got {hinges.min()} .. {hinges.max()}")
    return X, hinges


def _per_hinge(name, value, H):
    """``value`` (a scalar or shape (H,)) as a float (H,) array; :class:`InvalidParameterError` if not."""
    a = np.asarray(value, dtype=float)
    if a.ndim > 1 or (a.ndim == 1 and a.shape[0] != H):
        raise InvalidParameterError(f"{name} must be a scalar or have shape ({H},), got {a.shape}")
    return np.broadcast_to(a, (H,))


def _dot(a, b):
    return np.einsum("hi,hi->h", a, b)


def _outer(a, b):
    return a[:, :, None] * b[:, None, :]


def _edges(X, hinges):
    """Edge vectors ``u = x_i - x_j``, ``e = x_k - x_j``, ``w = x_k - x_l``, each (H, 3)."""
    xi, xj, xk, xl = (X[hinges[:, a]] for a in range(4))
    return xi - xj, xk - xj, xk - xl


def _angles(u, e, w, reference):
    """Dihedral angles from the edge vectors: the principal ``atan2`` value put on the requested branch."""
    m, n = np.cross(u, e), np.cross(e, w)
    theta = np.arctan2(np.sqrt(_dot(e, e)) * _dot(m, w), _dot(m, n))  # (-pi, pi]
    if reference is None:
        return np.where(theta < 0.0, theta + _TWO_PI, theta)
    # the integer k with theta + 2 pi k - reference in (-pi, pi]
    turns = np.floor((reference - theta + np.pi) / _TWO_PI)
    return theta + _TWO_PI * turns


def dihedral_angles(X, hinges, reference=None):
    r"""Dihedral angles of the hinges, radians, ``pi`` for a flat hinge.

    Parameters
    ----------
    X : array_like, shape (N, 3)
        Node positions (any length unit).
    hinges : array_like of int, shape (H, 4)
        Node indices ``(i, j, k, l)`` of each hinge: axis from ``j`` to ``k``, wings ``i`` and ``l``.
    reference : array_like, shape (H,) or scalar, optional
        Angles (radians) to follow: each result is the branch ``theta + 2 pi k`` closest to its
        reference, within ``(reference - pi, reference + pi]``.  Without it, ``theta`` is in
        ``[0, 2 pi)``.

    Returns
    -------
    theta : ndarray, shape (H,)
        :math:`\theta = \operatorname{atan2}(|r_{kj}|\,(m \cdot r_{kl}),\ m \cdot n)` with
        :math:`m = r_{ij} \times r_{kj}`, :math:`n = r_{kj} \times r_{kl}` (module docstring), equal to
        Liu & Paulino's :math:`\operatorname{sign}(m \cdot r_{kl}) \arccos(m \cdot n/(|m||n|)) \bmod 2\pi`
        but accurate to rounding at every angle.  The angle of a degenerate hinge (``|m|`` or ``|n|``
        zero) is meaningless.

    Raises
    ------
    InvalidParameterError
        (a ``ValueError``) if ``X``, ``hinges`` or ``reference`` has the wrong shape, ``hinges`` is
        not integer or indexes a node that does not exist.

    Examples
    --------
    A square ``[0, 1] x [-1, 1]`` creased along the x axis, flat, then wing ``l`` folded up by 90
    degrees, then folded through the flat fold and followed with a reference:

    >>> import numpy as np
    >>> X = np.array([[0., 1, 0], [0, 0, 0], [1, 0, 0], [0, -1, 0]])
    >>> hinge = [[0, 1, 2, 3]]
    >>> float(dihedral_angles(X, hinge)[0]) == np.pi
    True
    >>> X[3] = [0, 0, 1]
    >>> np.degrees(dihedral_angles(X, hinge))
    array([90.])
    >>> X[3] = [0, 1, -1e-3]  # wing l on wing i, a little past the flat fold
    >>> dihedral_angles(X, hinge), dihedral_angles(X, hinge, reference=[0.1])
    (array([6.28218531]), array([-0.001]))
    """
    X, hinges = _inputs(X, hinges)
    if reference is not None:
        reference = _per_hinge("reference", reference, hinges.shape[0])
    return _angles(*_edges(X, hinges), reference)


def _skew(v):
    """Cross-product matrices ``[v]_x`` (H, 3, 3) with ``[v]_x a = v x a``."""
    S = np.zeros(v.shape + (3,))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return S


def _s(c):
    """Per-hinge scalars (H,) against (H, 3, 3) blocks."""
    return c[:, None, None]


def _edge_hessian(u, e, w, m, n, L, M2, N2, p, q, gu, gw):
    """Hessian (H, 3, 3, 3, 3) of theta with respect to the edge vectors ``(u, e, w)``, ``[h, a, :, b, :]``."""
    em, en = np.cross(e, m), np.cross(e, n)
    Huu = -_s(L / M2**2) * (_outer(m, em) + _outer(em, m))
    Hww = _s(L / N2**2) * (_outer(n, en) + _outer(en, n))
    Hue = (_outer(m, e) / _s(L * M2) + _s(L / M2) * _skew(u)
           + _s(2.0 * L / M2**2) * _outer(m, np.cross(u, m)))
    Hwe = (_outer(n, e) / _s(L * N2) - _s(L / N2) * _skew(w)
           - _s(2.0 * L / N2**2) * _outer(n, np.cross(w, n)))
    L2 = (L * L)[:, None]
    Hee = (-_outer(gu, (u - 2.0 * p[:, None] * e) / L2) - _s(p) * Hue
           - _outer(gw, (w - 2.0 * q[:, None] * e) / L2) - _s(q) * Hwe)
    H = np.zeros((u.shape[0], 3, 3, 3, 3))
    H[:, 0, :, 0], H[:, 0, :, 1], H[:, 1, :, 0] = Huu, Hue, Hue.transpose(0, 2, 1)
    H[:, 1, :, 1] = 0.5 * (Hee + Hee.transpose(0, 2, 1))
    H[:, 2, :, 1], H[:, 1, :, 2], H[:, 2, :, 2] = Hwe, Hwe.transpose(0, 2, 1), Hww
    return H


def dihedral_derivatives(X, hinges, reference=None):
    r"""Dihedral angles with their gradients and Hessians with respect to the hinges' twelve coordinates.

    Parameters
    ----------
    X, hinges, reference
        As for :func:`dihedral_angles`.

    Returns
    -------
    theta : ndarray, shape (H,)
        :func:`dihedral_angles` (radians).
    grad : ndarray, shape (H, 4, 3)
        :math:`\partial\theta/\partial x_a` for the nodes ``a = i, j, k, l`` of each hinge (radians per
        unit length); the closed form of the module docstring (Liu & Paulino 2017).  It sums
        to zero over the four nodes and has zero moment, :math:`\sum_a x_a \times \partial\theta/\partial
        x_a = 0`.
    hess : ndarray, shape (H, 12, 12)
        :math:`\partial^2\theta/\partial y\,\partial y` with ``y = (x_i, x_j, x_k, x_l)`` flattened node by
        node (``y[3 a + c]`` is coordinate ``c`` of node ``a``); symmetric.

    Derivatives of a degenerate hinge (``|m|`` or ``|n|`` zero) are inf or nan, without a warning.

    Raises
    ------
    InvalidParameterError
        As for :func:`dihedral_angles`.

    Examples
    --------
    A flat rhombus creased along its diagonal on the x axis: lifting either wing tip (+z) closes the
    angle at unit rate (the tips are at unit distance from the axis), lifting an axis node opens it:

    >>> import numpy as np
    >>> X = np.array([[0.5, 1, 0], [0, 0, 0], [1, 0, 0], [0.5, -1, 0]])
    >>> theta, grad, hess = dihedral_derivatives(X, [[0, 1, 2, 3]])
    >>> grad[0, :, 2]
    array([-1.,  1.,  1., -1.])
    >>> hess.shape, bool(np.allclose(hess, hess.transpose(0, 2, 1)))
    ((1, 12, 12), True)
    """
    X, hinges = _inputs(X, hinges)
    if reference is not None:
        reference = _per_hinge("reference", reference, hinges.shape[0])
    u, e, w = _edges(X, hinges)
    theta = _angles(u, e, w, reference)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        m, n = np.cross(u, e), np.cross(e, w)
        L2, M2, N2 = _dot(e, e), _dot(m, m), _dot(n, n)
        L = np.sqrt(L2)
        p, q = _dot(u, e) / L2, _dot(w, e) / L2
        gu, gw = (L / M2)[:, None] * m, (L / N2)[:, None] * n
        ge = -p[:, None] * gu - q[:, None] * gw
        grad = np.einsum("sa,hsc->hac", _INCIDENCE, np.stack([gu, ge, gw], axis=1))
        Hs = _edge_hessian(u, e, w, m, n, L, M2, N2, p, q, gu, gw)
        hess = np.einsum("sa,tb,hsctd->hacbd", _INCIDENCE, _INCIDENCE, Hs).reshape(-1, 12, 12)
    return theta, grad, hess


def hinge_energy(X, hinges, rest_angle, stiffness, reference=None, pattern=None):
    r"""Energy of linear rotational springs on the hinges, with its gradient and sparse Hessian.

    .. math::

        U = \sum_h \tfrac12 k_h (\theta_h - \theta_{0,h})^2, \quad
        \nabla U = \sum_h k_h (\theta_h - \theta_{0,h}) \nabla\theta_h, \quad
        \nabla^2 U = \sum_h k_h \bigl(\nabla\theta_h \nabla\theta_h^T
            + (\theta_h - \theta_{0,h}) \nabla^2\theta_h\bigr),

    each hinge's terms scattered onto its four nodes (duplicate entries summed).

    Parameters
    ----------
    X, hinges
        As for :func:`dihedral_angles`: node positions (N, 3) and hinges (H, 4).
    rest_angle : array_like, shape (H,) or scalar
        Rest angles :math:`\theta_0` (radians, ``pi`` for a hinge flat at rest).
    stiffness : array_like, shape (H,) or scalar
        Spring constants :math:`k_h` (energy per radian squared), the length scaling already applied
        (e.g. ``k * L0`` per hinge).
    reference : array_like, shape (H,) or scalar, optional
        Branch of the angles, as for :func:`dihedral_angles`.  Without it ``theta`` is in ``[0, 2 pi)``:
        a hinge near the flat fold (``theta`` near 0 or ``2 pi``) needs a reference (the previous step's
        angles, or ``rest_angle``) for its energy to be continuous.
    pattern : cko.simulation.bars.SparsePattern, optional
        ``pair_pattern(hinges, 3 N, per=4)``, kept by a caller that assembles many times.

    Returns
    -------
    energy : float
        :math:`U`.
    grad : ndarray, shape (N, 3)
        :math:`\partial U / \partial X`.
    hess : scipy.sparse.csr_matrix, shape (3N, 3N)
        :math:`\partial^2 U / \partial y^2` with ``y = X.ravel()`` (``y[3 a + c]`` is coordinate ``c`` of
        node ``a``); symmetric.

    A degenerate hinge (``|m|`` or ``|n|`` zero) makes the gradient and Hessian non-finite, even with
    zero stiffness.

    Raises
    ------
    InvalidParameterError
        As for :func:`dihedral_angles`, or if ``rest_angle`` or ``stiffness`` has the wrong shape.

    Examples
    --------
    A flat square (rest angle ``pi``) folded by 90 degrees, unit stiffness:

    >>> import numpy as np
    >>> X = np.array([[0., 1, 0], [0, 0, 0], [1, 0, 0], [0, 0, 1]])
    >>> U, g, K = hinge_energy(X, [[0, 1, 2, 3]], rest_angle=np.pi, stiffness=1.0)
    >>> bool(np.isclose(U, (np.pi / 2) ** 2 / 2)), g.shape, K.shape, type(K).__name__
    (True, (4, 3), (12, 12), 'csr_matrix')
    >>> bool(np.allclose(g.sum(axis=0), 0.0))
    True
    """
    X, hinges = _inputs(X, hinges)
    H, N = hinges.shape[0], X.shape[0]
    rest_angle = _per_hinge("rest_angle", rest_angle, H)
    stiffness = _per_hinge("stiffness", stiffness, H)
    theta, g, h = dihedral_derivatives(X, hinges, reference)
    delta = theta - rest_angle
    force = stiffness * delta
    dofs = (3 * hinges[:, :, None] + np.arange(3)).reshape(H, 12)
    with np.errstate(invalid="ignore", over="ignore"):
        g = g.reshape(H, 12)
        grad = np.bincount(dofs.ravel(), weights=(force[:, None] * g).ravel(), minlength=3 * N)
        blocks = stiffness[:, None, None] * _outer(g, g) + force[:, None, None] * h
    if pattern is None:
        from .bars import pair_pattern

        pattern = pair_pattern(hinges, 3 * N, per=4)
    hess = pattern.matrix(blocks)
    return float(0.5 * np.sum(stiffness * delta**2)), grad.reshape(N, 3), hess
