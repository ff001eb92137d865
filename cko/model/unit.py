"""Geometry of a CKO unit: one layer of ``n`` congruent quadrilateral cells.

Conventions (``docs/model.md``, "Conventions"): lengths in any consistent
unit (the results scale with them), angles in radians.  A cell has bottom edge
``b``, top edge ``a``, two mountain creases ``c`` and the angle ``beta``
between the bottom edge and a mountain crease; the valley crease is the
diagonal ``d`` (2.1).  In 3D the bottom ring has radius ``R`` and the top ring
radius ``r`` (2.3); a state is the height ``h`` and relative twist ``phi`` of
the top ring, on the domain ``h >= 0``, ``0 <= phi <= phi_s`` (2.6).

A :class:`Units` holds arrays of units (any shape, broadcast together), so
every function of the package works on one unit or on a million.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, cached_property

import numpy as np

from ..errors import InvalidUnitError

__all__ = ["Units", "valley_length", "ring_radius", "flat_cell", "is_valid_unit", "alpha_and_convexity",
           "n_max", "length_exponent"]


@cache
def n_max():
    """Largest ``n`` accepted anywhere: the ``"n"`` maximum of ``cko/schemas/design.schema.json``.

    One constant for the API (:class:`Units`), ``cko analyze`` and design specs,
    read from the schema so that the three cannot disagree.
    """
    import json
    from importlib import resources

    with resources.files("cko").joinpath("schemas", "design.schema.json").open() as f:
        return int(json.load(f)["properties"]["n"]["maximum"])


def length_exponent(*lengths):
    """Exponent ``e`` of the power of two ``2**e`` just above the largest of ``lengths``, elementwise.

    Dividing lengths by ``2**e`` (``np.ldexp(x, -e)``) is exact, so a
    computation done in that unit gives bit for bit the result of the same
    computation in the caller's unit, wherever the latter neither overflows
    nor underflows: the model is scale-free, and its squared and cubed lengths
    (crease lengths squared, ``1/L^3`` in the Hessian) stay near 1 instead of
    leaving the double range for lengths beyond ~1e+-100.  ``e = 0`` where
    the largest is 0, inf or NaN.
    """
    m = lengths[0] if len(lengths) == 1 else np.maximum.reduce(np.broadcast_arrays(*lengths))
    return np.frexp(np.asarray(m, float))[1]


def valley_length(b, c, beta):
    """Length of the valley crease, (2.1): ``d = sqrt(b^2 + c^2 - 2 b c cos beta)``.

    Evaluated as ``sqrt((b - c)^2 + 4 b c sin^2(beta/2))``, a sum of
    non-negative terms, which keeps full relative accuracy for ``beta -> 0``.

    Parameters
    ----------
    b, c : array_like
        Bottom edge and mountain crease lengths (length units).
    beta : array_like
        Angle between them, radians.

    Returns
    -------
    d : ndarray
        Valley crease length (length units).

    Examples
    --------
    >>> round(float(valley_length(3.0, 4.0, np.pi / 2)), 12)
    5.0
    """
    b, c, beta = np.asarray(b, float), np.asarray(c, float), np.asarray(beta, float)
    e = length_exponent(b, c)                  # exact rescaling: no overflow of b c or (b - c)^2
    b, c = np.ldexp(b, -e), np.ldexp(c, -e)
    return np.ldexp(np.sqrt((b - c) ** 2 + 4.0 * b * c * np.sin(0.5 * beta) ** 2), e)


def ring_radius(edge, n):
    """Circumradius of a regular ``n``-gon of side ``edge``, (2.3).

    ``R = b / (2 sin(pi/n))`` for the bottom ring, ``r = a / (2 sin(pi/n))``
    for the top ring.
    """
    return np.asarray(edge, float) / (2.0 * np.sin(np.pi / np.asarray(n, float)))


def flat_cell(a, b, c, beta):
    """Vertices of the flat quadrilateral cell.

    ``B1 = (0, 0)``, ``B2 = (b, 0)``, ``A1 = c (cos beta, sin beta)`` and
    ``A2`` at distance ``c`` from ``B2`` and ``a`` from ``A1``, on the side of
    the valley diagonal ``A1 B2`` away from ``B1``.

    Returns
    -------
    vertices : (..., 4, 2) ndarray
        ``B1, B2, A2, A1`` in counter-clockwise order for a convex cell; NaN
        where the cell does not exist (``|c - a| < d < c + a`` fails).
        Computed in the length unit of :func:`length_exponent` (exact), so
        squared lengths neither overflow nor underflow.
    """
    a, b, c, beta = np.broadcast_arrays(*(np.asarray(x, float) for x in (a, b, c, beta)))
    e = length_exponent(a, b, c)
    if np.any(e):
        return np.ldexp(flat_cell(*(np.ldexp(x, -e) for x in (a, b, c)), beta), e[..., None, None])
    B1 = np.zeros(a.shape + (2,))
    B2 = np.stack([b, np.zeros_like(b)], axis=-1)
    A1 = np.stack([c * np.cos(beta), c * np.sin(beta)], axis=-1)
    D = A1 - B2                                # from B2 to A1, length d
    d = valley_length(b, c, beta)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = D / d[..., None]
        x = (c * c - a * a + d * d) / (2.0 * d)  # along B2->A1
        y = np.sqrt((c - x) * (c + x))           # NaN when the cell does not exist
    # B1 lies to the left of B2->A1 (cross = b c sin(beta) > 0), so A2 goes right.
    right = np.stack([u[..., 1], -u[..., 0]], axis=-1)
    A2 = B2 + x[..., None] * u + y[..., None] * right
    return np.stack([B1, B2, A2, A1], axis=-2)


def _cell_angles(vertices):
    """Interior angles of quadrilaterals ``(..., 4, 2)`` via ``atan2`` (accurate near 0 and pi).

    The cross and dot products are formed in the length unit of
    :func:`length_exponent` (exact), so they neither overflow nor underflow.
    """
    with np.errstate(invalid="ignore"):
        e = length_exponent(np.max(np.abs(vertices), axis=(-2, -1)))
    P = np.ldexp(vertices, -e[..., None, None]) if np.any(e) else vertices
    prev = np.roll(P, 1, axis=-2) - P
    nxt = np.roll(P, -1, axis=-2) - P
    cross = nxt[..., 0] * prev[..., 1] - nxt[..., 1] * prev[..., 0]
    dot = np.sum(nxt * prev, axis=-1)
    ang = np.arctan2(cross, dot)
    return np.where(ang < 0, ang + 2.0 * np.pi, ang)


def alpha_and_convexity(a, b, c, beta):
    """Interior angle ``alpha`` of the flat cell at ``B2`` (3.10) and whether the cell is convex.

    Closed form on the cell's two triangles, with ``atan2`` throughout (no
    ``acos`` near 0 or pi): ``alpha = atan2(c sin(beta), b - c cos(beta)) +
    atan2(4 area(A1 B2 A2), c^2 + d^2 - a^2)``.  Cheaper than building the
    vertices (:func:`flat_cell`), which the angle-sum scans of the
    developable solver call thousands of times.

    Returns
    -------
    alpha : ndarray
        Radians; NaN where the cell does not exist.
    convex : ndarray of bool
    """
    a, b, c, beta = np.broadcast_arrays(*(np.asarray(x, float) for x in (a, b, c, beta)))
    e = length_exponent(a, b, c)               # angles only: work in the unit 2**e (exact)
    if np.any(e):
        a, b, c = (np.ldexp(x, -e) for x in (a, b, c))
    d = valley_length(b, c, beta)
    # Heron, 16 area^2 = ((a + c)^2 - d^2) (d^2 - (a - c)^2), with both factors
    # formed from the inputs instead of from the rounded d: with
    # d^2 = (b - c)^2 + 4 b c sin^2(beta/2),
    #   (a + c)^2 - d^2 = (a + b)(a - b + 2 c) - 4 b c sin^2(beta/2),
    #   d^2 - (a - c)^2 = (b - a)(b + a - 2 c) + 4 b c sin^2(beta/2).
    # Where the triangle A1 B2 A2 is nearly flat (a slender cell, beta -> 0,
    # alpha -> pi) the factors (d + c - a) etc. of the textbook product are
    # differences of d ~ 1 with its rounding ~1e-16, i.e. all noise once they
    # are ~beta^2; here e.g. a = b gives d^2 - (a - c)^2 = 4 b c sin^2(beta/2) exactly.
    s2 = 4.0 * b * c * np.sin(0.5 * beta) ** 2
    with np.errstate(invalid="ignore"):
        area4 = np.sqrt(((a + b) * (a - b + 2.0 * c) - s2) * ((b - a) * (b + a - 2.0 * c) + s2))   # 4 x area
        g1 = np.arctan2(c * np.sin(beta), b - c * np.cos(beta))                 # angle B1 B2 A1
        g2 = np.arctan2(area4, c * c + d * d - a * a)                           # angle A1 B2 A2
        d2 = np.arctan2(area4, d * d + a * a - c * c)                           # angle B2 A1 A2
        alpha = g1 + g2
        at_a1 = (np.pi - beta - g1) + d2
        convex = (alpha < np.pi) & (at_a1 < np.pi) & (area4 > 0) & (beta > 0) & (beta < np.pi)
    return alpha, convex


def is_valid_unit(n, a, b, c, beta):
    """Mask of valid units, the conditions :class:`Units` enforces, without raising.

    ``n`` an integer, ``3 <= n <= n_max()``, lengths finite and in
    ``[LENGTH_MIN, LENGTH_MAX]``, ``0 < beta < pi``, the flat cell exists
    (``|c - a| < d < c + a``) and is strictly convex.
    """
    from ..tolerances import LENGTH_MAX, LENGTH_MIN

    n, a, b, c, beta = np.broadcast_arrays(*(np.asarray(x, float) for x in (n, a, b, c, beta)))
    with np.errstate(invalid="ignore"):
        ok = (n >= 3) & (n <= n_max()) & (n == np.round(n))
    for x in (a, b, c):
        ok &= np.isfinite(x) & (x >= LENGTH_MIN) & (x <= LENGTH_MAX)
    ok &= np.isfinite(beta) & (beta > 0) & (beta < np.pi)
    with np.errstate(invalid="ignore"):
        d = valley_length(b, c, beta)
        ok &= (d < a + c) & (d > np.abs(c - a))
        ok &= np.all(_cell_angles(flat_cell(a, b, c, beta)) < np.pi, axis=-1)
    return ok


def _describe(value):
    # the shortest digits that read back as the value: 1e-301, not 1.0000000000000001e-301; 4, not 4.0
    return repr(float(value)).removesuffix(".0")


@dataclass(frozen=True, eq=False)
class Units:
    """An array of CKO units, validated on construction.

    Parameters
    ----------
    n : int array_like
        Cells per layer, an integer with ``3 <= n <= n_max()`` (the design
        schema's maximum).
    a, b, c : array_like
        Top edge, bottom edge and mountain crease lengths (any length unit,
        in ``[LENGTH_MIN, LENGTH_MAX] = [1e-300, 1e300]``, see
        :mod:`cko.tolerances`; results scale with them exactly).
    beta : array_like
        Angle between bottom edge and mountain crease, radians, in ``(0, pi)``.

    All arguments broadcast to a common shape ``shape``.  Derived quantities
    are attributes computed once: ``d`` (2.1), ``R``, ``r`` (2.3), ``lam``
    (the paper's ``lambda``, below (2.15)), ``phi_s``, ``phi0``, ``c_fs``.

    Raises
    ------
    InvalidUnitError
        If any unit is invalid; the message names the parameter, its value
        and the violated condition (and the index for arrays).

    Examples
    --------
    >>> u = Units(6, 1.0, 2.0, 5.0, 1.5)
    >>> round(float(u.d), 4)
    5.2522
    """

    n: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    beta: np.ndarray

    def __post_init__(self):
        arrays = np.broadcast_arrays(
            np.asarray(self.n), *(np.asarray(x, dtype=float) for x in (self.a, self.b, self.c, self.beta))
        )
        try:
            n_float = arrays[0].astype(float)
        except (TypeError, ValueError, OverflowError):
            raise InvalidUnitError(f"n = {np.ravel(arrays[0])[0]!r} violates the condition: n must be an "
                                   "integer") from None
        is_int = np.isfinite(n_float) & (n_float == np.round(n_float))
        if not np.all(is_int):
            where, i = _first_bad(~is_int)
            raise InvalidUnitError(f"n = {n_float.flat[i]:g}{where} violates the condition: n must be an integer")
        # the range before the cast: 1e300 would wrap to a negative int64
        for bad, cond in ((n_float < 3, "n >= 3"),
                          (n_float > n_max(), f"3 <= n <= {n_max()} (the largest n of the design schema)")):
            if np.any(bad):
                where, i = _first_bad(bad)
                raise InvalidUnitError(f"n = {n_float.flat[i]:g}{where} violates the condition {cond}")
        n = n_float.astype(np.int64)
        object.__setattr__(self, "n", n)
        for name, arr in zip(("a", "b", "c", "beta"), arrays[1:]):
            object.__setattr__(self, name, np.array(arr, dtype=float))
        self._validate()

    # ------------------------------------------------------------------ validity
    def _validate(self):
        from ..tolerances import LENGTH_MAX, LENGTH_MIN

        span = f"{LENGTH_MIN:g} <= {{}} <= {LENGTH_MAX:g} (the supported range of lengths; the model is scale-free: " \
               "express the lengths in another unit)"
        checks = [
            ("n", self.n, self.n >= 3, "n >= 3"),
            ("a", self.a, np.isfinite(self.a) & (self.a > 0), "a > 0 (finite)"),
            ("b", self.b, np.isfinite(self.b) & (self.b > 0), "b > 0 (finite)"),
            ("c", self.c, np.isfinite(self.c) & (self.c > 0), "c > 0 (finite)"),
            ("beta", self.beta, np.isfinite(self.beta) & (self.beta > 0) & (self.beta < np.pi),
             "0 < beta < pi (radians)"),
        ] + [(name, getattr(self, name), (getattr(self, name) >= LENGTH_MIN) & (getattr(self, name) <= LENGTH_MAX),
              span.format(name)) for name in ("a", "b", "c")]
        for name, value, ok, cond in checks:
            if not np.all(ok):
                where, i = _first_bad(~ok)
                raise InvalidUnitError(f"{name} = {_describe(float(value.flat[i]))}{where} "
                                       f"violates the condition {cond}")
        a, c, d = self.a, self.c, self.d
        exists = (d < a + c) & (d > np.abs(c - a))
        if not np.all(exists):
            where, i = _first_bad(~exists)
            raise InvalidUnitError(
                f"a = {float(a.flat[i]):.17g}{where} violates the condition |c - a| < d < c + a: "
                f"no flat cell has top edge a with b = {float(self.b.flat[i]):.17g}, c = {float(c.flat[i]):.17g}, "
                f"beta = {float(self.beta.flat[i]):.17g} (valley crease d = {float(d.flat[i]):.17g})")
        angles = self.cell_angles
        convex = np.all(angles < np.pi, axis=-1)
        if not np.all(convex):
            where, i = _first_bad(~convex)
            k = int(np.argmax(angles.reshape(-1, 4)[i]))
            vertex = ("B1", "B2", "A2", "A1")[k]
            raise InvalidUnitError(
                f"a = {float(a.flat[i]):.17g}{where} violates the condition that the cell is convex: "
                f"with b = {float(self.b.flat[i]):.17g}, c = {float(c.flat[i]):.17g}, "
                f"beta = {float(self.beta.flat[i]):.17g} the interior angle at {vertex} is "
                f"{float(angles.reshape(-1, 4)[i, k]):.6g} rad >= pi")

    # --------------------------------------------------------------- properties
    @property
    def shape(self):
        return self.a.shape

    @property
    def size(self):
        return self.a.size

    @cached_property
    def d(self):
        """Valley crease length, (2.1)."""
        return valley_length(self.b, self.c, self.beta)

    @cached_property
    def sin_pn(self):
        """``sin(pi/n)``."""
        return np.sin(np.pi / self.n)

    @cached_property
    def R(self):
        """Bottom ring radius, (2.3)."""
        return self.b / (2.0 * self.sin_pn)

    @cached_property
    def r(self):
        """Top ring radius, (2.3)."""
        return self.a / (2.0 * self.sin_pn)

    @cached_property
    def rR(self):
        return self.r * self.R

    @cached_property
    def ring_offset_sq(self):
        """``(R - r)^2``: squared horizontal distance of ``A_j`` and ``B_j`` at ``phi = 0``."""
        return (self.R - self.r) ** 2

    @cached_property
    def phi_s(self):
        """Locked twist ``pi - 2 pi / n`` (2.6)."""
        return np.pi - 2.0 * np.pi / self.n

    @cached_property
    def phi0(self):
        """Twist of the stationary point ``(h0, phi0)``: ``pi/2 - pi/n`` (2.12)."""
        return 0.5 * np.pi - np.pi / self.n

    @cached_property
    def lam(self):
        """The paper's ``lambda = (b - 2 c cos beta) sin(pi/n) / a`` (below (2.15))."""
        return (self.b - 2.0 * self.c * np.cos(self.beta)) * self.sin_pn / self.a

    @cached_property
    def one_minus_lam(self):
        """``1 - lambda``, formed from the inputs: ``(a - (b - 2 c cos beta) sin(pi/n)) / a``.

        Its error is ~1e-16 absolute, like ``1 - lambda`` after rounding
        ``lambda``: the rounding of ``cos beta`` (half an ulp) sets it, and no
        double-precision form avoids that -- it is the conditioning of
        ``lambda`` in the inputs, amplified in ``phi_{1,2}`` by
        ``1 / sqrt(2 (1 - lambda))`` (see ``cko.bench.conditioning``).  It is
        the quantity of the merge test ``|1 - lambda| <= LAMBDA_ATOL`` (2.18).
        """
        return (self.a - (self.b - 2.0 * self.c * np.cos(self.beta)) * self.sin_pn) / self.a

    @cached_property
    def lam_minus_sin_pn(self):
        """``lambda - sin(pi/n)`` evaluated without cancellation against ``sin(pi/n)``.

        ``lambda - sin(pi/n) = (b - a - 2 c cos beta) sin(pi/n) / a``: zero
        for isosceles trapezoids (remark 2.1).  ``b - a`` is exact for
        ``b / 2 <= a <= 2 b`` (Sterbenz), so for nearly rectangular cells
        (``a`` close to ``b``, ``beta`` close to ``pi/2``, or a short crease
        ``c``) the error is relative to the result, where ``lambda`` rounded
        first would leave an error ~1e-16 relative to ``sin(pi/n)``.
        """
        return (self.b - self.a - 2.0 * self.c * np.cos(self.beta)) * self.sin_pn / self.a

    @cached_property
    def c_fs(self):
        """Flat-foldable mountain crease ``sqrt(r^2 + R^2 + 2 r R cos(2 pi/n))`` (case 1)."""
        u = self.normalized
        if u is not self:                   # the squares of the lengths may leave the double range
            return np.ldexp(u.c_fs, self.length_exponent)
        return np.sqrt(self.ring_offset_sq + 4.0 * self.rR * np.cos(np.pi / self.n) ** 2)

    @cached_property
    def length_scale_sq(self):
        """``c^2 + r^2 + R^2``: scale of the squared lengths that cancel in ``h^2``."""
        return self.c ** 2 + self.r ** 2 + self.R ** 2

    @cached_property
    def cell_vertices(self):
        """Flat cell ``B1, B2, A2, A1``, shape ``shape + (4, 2)`` (see :func:`flat_cell`)."""
        return flat_cell(self.a, self.b, self.c, self.beta)

    @cached_property
    def cell_angles(self):
        """Interior angles of the flat cell at ``B1, B2, A2, A1``, shape ``shape + (4,)``.

        ``angles[..., 0] == beta`` and ``angles[..., 1]`` is ``alpha`` of (3.10).
        Computed with ``atan2`` of cross and dot products (accurate near 0 and pi).
        """
        return _cell_angles(self.cell_vertices)

    @cached_property
    def alpha(self):
        """Interior angle of the flat cell at ``B2``, (3.10)."""
        return self.cell_angles[..., 1]

    @cached_property
    def is_trapezoid(self):
        """Isosceles trapezoid cells: ``a = b - 2 c cos beta`` (remark 2.1), to tolerance."""
        from ..tolerances import LAMBDA_ATOL
        return np.abs(self.lam_minus_sin_pn) <= LAMBDA_ATOL

    @cached_property
    def is_flat_foldable(self):
        """``c = c_fs`` (case 1): the folded-flat and locked states coincide, to tolerance."""
        from ..tolerances import GEOMETRY_RTOL
        u = self.normalized
        return np.abs(u.c ** 2 - u.c_fs ** 2) <= GEOMETRY_RTOL * u.length_scale_sq

    # ------------------------------------------------------- natural length unit
    @cached_property
    def length_exponent(self):
        """Integer array ``e`` with ``c = m 2**e``, ``1/2 <= m < 1``: each unit's natural length unit ``2**e``."""
        return length_exponent(self.c)

    @cached_property
    def normalized(self):
        """The same units with lengths in their natural unit ``2**length_exponent`` (``1/2 <= c < 1``).

        The model is scale-free (energies are ``U/(EA c)``), and the rescaling
        by a power of two is exact, so every result computed on ``normalized``
        is the caller's result bit for bit after multiplying lengths back by
        ``2**e`` -- except that no squared or cubed length (``c~^2``,
        ``(r R)^2``, ``1/c~^3``) can overflow or underflow: the solvers of
        :mod:`cko.model.states`, :mod:`cko.model.folded_flat` and :mod:`cko.model.energy` run
        on it.  ``self`` when already normalized.
        """
        e = self.length_exponent
        if not np.any(e):
            return self
        new = object.__new__(Units)
        object.__setattr__(new, "n", self.n)
        object.__setattr__(new, "beta", self.beta)
        for name in ("a", "b", "c"):
            object.__setattr__(new, name, np.ldexp(getattr(self, name), -e))
        object.__setattr__(new, "normalized", new)
        return new

    @classmethod
    def trusted(cls, n, a, b, c, beta):
        """Units built without validation, for callers that have checked
        :func:`is_valid_unit` themselves (inner loops of solvers)."""
        new = object.__new__(cls)
        n_arr, *rest = np.broadcast_arrays(np.asarray(n), *(np.asarray(x, float) for x in (a, b, c, beta)))
        object.__setattr__(new, "n", n_arr.astype(np.int64))
        for name, arr in zip(("a", "b", "c", "beta"), rest):
            object.__setattr__(new, name, np.array(arr, dtype=float))
        return new

    def _derived(self, fn):
        """Units whose parameter arrays are ``fn(array)``: already valid, not re-validated."""
        new = object.__new__(Units)
        for name in ("n", "a", "b", "c", "beta"):
            object.__setattr__(new, name, np.asarray(fn(getattr(self, name))))
        if self.__dict__.get("normalized") is self:       # views of normalized units are normalized
            object.__setattr__(new, "normalized", new)
        return new

    def __getitem__(self, index):
        """Sub-array of units."""
        return self._derived(lambda x: x[index])

    def ravel(self):
        """The units as a 1-D array."""
        return self._derived(np.ravel)

    def expand(self):
        """View with a trailing axis of length 1, to broadcast against ``(..., K)`` states."""
        return self._derived(lambda x: x[..., None])


def _first_bad(mask):
    """Return (" (unit i)" or "", flat index) of the first True of ``mask``."""
    flat = np.flatnonzero(np.ravel(mask))
    i = int(flat[0])
    where = "" if np.ndim(mask) == 0 else f" (unit {np.unravel_index(i, np.shape(mask)) if np.ndim(mask) > 1 else i})"
    return where, i
