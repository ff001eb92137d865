"""Target surfaces of revolution (3.1): the generator ``rho = R(z)``, ``z1 <= z <= z2``.

Three sources, as in the design spec: an expression ``R(z)``; an implicit
``f(rho, z) = 0`` (its root in ``rho`` found by a bracketing scan, refused if
not unique); a profile table ``z, radius`` interpolated by a monotone-preserving
C1 spline (PCHIP), so a monotone profile gives a monotone radius (remark 3.2).
Lengths in the spec's unit.

The spec and the profile table may come from someone else: the expressions
are parsed and bounded by :mod:`cko.design.expr`; the table is read by
:func:`cko.inputs.read_text` (a regular UTF-8 file of at most
``LIMITS["profile"]`` bytes, never a FIFO, a device or a directory) and
parsed here, every refusal naming the design, the field and the line, never
the file's content; floating-point warnings of the evaluation are silenced
and its non-finite or non-positive results refused by one :class:`SpecError`.
"""

from __future__ import annotations

import bisect
import io
import os
from dataclasses import dataclass, field

import numpy as np

from .. import tolerances as tol
from ..errors import SpecError
from .expr import compile_expression
from ..inputs import finite_number, read_text, shorten
from ..model.roots import golden_section_min, polish_roots

__all__ = ["TargetSurface"]

#: Samples of the generator used for geometric distances (chord error of the
#: polyline is ~ curvature * (L / 20000)^2 / 8, below 1e-9 L for the paper's surfaces).
GENERATOR_SAMPLES = 20_001
#: Samples of ``rho`` per height used to bracket the roots of an implicit surface.
IMPLICIT_SCAN = 400
#: Heights of the guide of an implicit surface (its roots there, interpolated) when the first call
#: asks for more heights than this.
GUIDE_HEIGHTS = 2049
#: Widest bracket tried around the guide, a fraction of ``rho_range`` on either side; where it
#: holds no sign change the height is scanned.
GUIDE_BRACKET = 0.02
#: Brackets tried around the guide before the widest: ``GUIDE_TRIES``, the first of half-width
#: ``IMPLICIT_GUIDE_RTOL`` of the guide's radius, each ``GUIDE_WIDENING`` times wider than the last.
GUIDE_WIDENING, GUIDE_TRIES = 16, 5
#: Up to this many heights are solved one at a time in Python floats (the same roots, bit for bit):
#: ~35 us a height, against ~300 us for a call of the vectorised polish (~100 numpy calls).
SCALAR_HEIGHTS = 8


@dataclass(frozen=True, eq=False)
class TargetSurface:
    """A surface of revolution ``rho = R(z)`` on ``[z1, z2]``.

    Use :meth:`from_spec`.  ``radius(z)`` is vectorised; ``distance(rho, z)``
    is the Euclidean distance of points of the meridian half-plane to the
    generator curve (length units).
    """

    z1: float
    z2: float
    _radius: object
    description: str
    _cache: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------ construction
    @classmethod
    def from_spec(cls, surface: dict, *, name="design", base_dir=None):
        """Build from the ``surface:`` mapping of a spec (validated by the schema)."""
        where = f"design {name!r}: surface"
        z1, z2 = (float(v) for v in surface["z"])
        if not (np.isfinite(z1) and np.isfinite(z2) and z1 < z2):
            raise SpecError(f"{where}.z must be [z1, z2] with z1 < z2, got {surface['z']!r}")
        given = [k for k in ("radius", "implicit", "profile") if k in surface]
        if len(given) != 1:
            raise SpecError(f"{where}: give exactly one of radius, implicit, profile (got {given or 'none'})")
        kind = given[0]
        if kind == "radius":
            f = compile_expression(surface["radius"], ("z",), field=f"{where}.radius")
            radius = lambda z: f(z=z)  # noqa: E731
            desc = f"R(z) = {surface['radius']}"
        elif kind == "implicit":
            g = compile_expression(surface["implicit"], ("rho", "z"), field=f"{where}.implicit")
            lo, hi = surface.get("rho_range", [0.0, 1e3 * max(1.0, abs(z1), abs(z2), z2 - z1)])
            if not (0.0 <= lo < hi):
                raise SpecError(f"{where}.rho_range must be [lo, hi] with 0 <= lo < hi, got {[lo, hi]!r}")
            radius = _implicit_radius(g, float(lo), float(hi), f"{where}.implicit")
            desc = f"{surface['implicit']} = 0"
        else:
            radius, desc = _profile_radius(surface["profile"], base_dir, z1, z2, f"{where}.profile")
        self = cls(z1, z2, radius, desc)
        self._check_samples(where)
        return self

    def _check_samples(self, where):
        with np.errstate(all="ignore"):
            R, z = self.samples()
            R = np.asarray(R, dtype=float)
            good = np.isfinite(R) & (R > 0)
        if not np.all(good):
            i = int(np.argmin(good))
            raise SpecError(f"{where}: the radius must be finite and > 0 on [z1, z2]; at z = {z[i]:.6g} it is "
                            f"{R[i]:.6g}")

    # ---------------------------------------------------------------- geometry
    def radius(self, z):
        """``R(z)`` (length units), elementwise."""
        return np.asarray(self._radius(np.asarray(z, dtype=float)), dtype=float)

    def samples(self):
        """``(R, z)`` of the generator at :data:`GENERATOR_SAMPLES` heights."""
        if "samples" not in self._cache:
            z = np.linspace(self.z1, self.z2, GENERATOR_SAMPLES)
            self._cache["samples"] = (self._radius(z), z)
        return self._cache["samples"]

    def is_monotone(self):
        """Whether ``R`` is monotone on ``[z1, z2]`` (required for developable designs, remark 3.2)."""
        R, _ = self.samples()
        dR = np.diff(R)
        scale = np.max(np.abs(R))
        slack = tol.MONOTONE_RTOL * scale
        return bool(np.all(dR >= -slack) or np.all(dR <= slack))

    def distance(self, rho, z, refine=False):
        """Distance from points ``(rho, z)`` of the meridian plane to the generator.

        Nearest vertex of the sampled generator by a k-d tree, then the two
        adjacent segments (chord error below ~1e-9 of the size).  With
        ``refine=True`` the foot point is then polished on the true curve by a
        golden-section search over the two sample intervals around it
        (accurate to ~1e-15; for a few points, e.g. rings).  Arrays of any
        shape; length units.
        """
        if refine:
            return self._refined_distance(np.asarray(rho, float), np.asarray(z, float))
        R, Z = self.samples()
        if "tree" not in self._cache:
            from scipy.spatial import cKDTree        # scipy imported on use: fabrication jobs skip it

            self._cache["tree"] = cKDTree(np.c_[R, Z])
        P = np.stack([np.ravel(rho), np.ravel(z)], axis=-1)
        _, k = self._cache["tree"].query(P)
        best = np.full(len(P), np.inf)
        for j0 in (k - 1, k):
            j0 = np.clip(j0, 0, len(R) - 2)
            A = np.c_[R[j0], Z[j0]]
            B = np.c_[R[j0 + 1], Z[j0 + 1]]
            AB = B - A
            t = np.clip(np.einsum("ij,ij->i", P - A, AB) / np.einsum("ij,ij->i", AB, AB), 0.0, 1.0)
            best = np.minimum(best, np.hypot(*(A + t[:, None] * AB - P).T))
        return best.reshape(np.shape(rho))


    def _refined_distance(self, rho, z):
        R, Z = self.samples()
        P = np.stack([np.ravel(rho), np.ravel(z)], axis=-1)
        if "tree" not in self._cache:
            from scipy.spatial import cKDTree        # scipy imported on use: fabrication jobs skip it

            self._cache["tree"] = cKDTree(np.c_[R, Z])
        _, k = self._cache["tree"].query(P)
        lo = Z[np.clip(k - 1, 0, len(Z) - 1)]
        hi = Z[np.clip(k + 1, 0, len(Z) - 1)]
        d2 = lambda zz: (self.radius(zz) - P[:, 0]) ** 2 + (zz - P[:, 1]) ** 2  # noqa: E731
        zz = golden_section_min(d2, lo, hi, iters=80)
        return np.sqrt(d2(zz)).reshape(np.shape(rho))


def _implicit_radius(g, lo, hi, field):
    """``R(z)``: the unique root of ``g(rho, z) = 0`` in ``[lo, hi]`` (refused if none or several).

    The first call scans ``rho`` at :data:`IMPLICIT_SCAN` points for
    :data:`GUIDE_HEIGHTS` heights (or its own heights, if fewer) and keeps a
    PCHIP guide through the roots (:class:`_Guide`).  Later calls bracket each
    root around the guide: half-widths :data:`~cko.tolerances.IMPLICIT_GUIDE_RTOL`
    of the guide's radius, widened :data:`GUIDE_TRIES` times, then
    :data:`GUIDE_BRACKET` of the range of ``rho``, scanning the heights where
    none holds a sign change or that lie outside the guide; the root is then
    polished by Chandrupatla's method (:func:`~cko.model.roots.polish_roots`),
    so every radius is a root of ``g`` to machine precision.  Up to
    :data:`SCALAR_HEIGHTS` heights are solved one at a time in Python floats
    (``g.point``, so ``g`` takes ``(rho, z)`` in this order), more at once;
    both give the same roots, bit for bit.
    """
    grid = np.unique(np.concatenate([np.linspace(lo, hi, IMPLICIT_SCAN // 2),
                                     lo + (hi - lo) * np.geomspace(1e-6, 1.0, IMPLICIT_SCAN // 2)]))
    f = lambda r, zz: g(rho=r, z=zz)  # noqa: E731
    state = {}

    def scan(z):
        return _scanned_roots(f, grid, z, lo, hi, field)

    def radius(z):
        with np.errstate(all="ignore"):          # non-finite values of g: refused by _check_samples, silently
            return _radius(np.asarray(z, float))

    def _radius(z):
        flat = z.ravel()
        if "guide" not in state:
            many = flat.size > GUIDE_HEIGHTS
            zs = np.linspace(np.min(flat), np.max(flat), GUIDE_HEIGHTS) if many else np.unique(flat)
            if zs.size < 2:
                return scan(flat).reshape(z.shape)
            state["guide"] = _Guide(zs, scan(zs))
        guide = state["guide"]
        if flat.size == 1:                                   # the common call: no masks
            root = _guided_root(g, guide, float(flat[0]), lo, hi)
            return (scan(flat) if root is None else np.array([root])).reshape(z.shape)
        inside = guide.holds(flat)
        out = np.empty(flat.size)
        if not inside.all():
            out[~inside] = scan(flat[~inside])
        if inside.any():
            out[inside] = _guided_roots(g, f, guide, flat[inside], lo, hi, scan)
        return out.reshape(z.shape)
    return radius


def _scanned_roots(f, grid, z, lo, hi, field):
    """The root in ``rho`` of ``f(rho, z) = 0`` at each height ``z``, bracketed on ``grid`` (refused unless
    exactly one) and polished by Chandrupatla's method."""
    G = f(grid[None, :], z[:, None])
    s = np.sign(G)
    change = s[:, :-1] * s[:, 1:] < 0
    exact = s == 0
    count = change.sum(axis=1) + exact.sum(axis=1)
    if np.any(count != 1):
        i = int(np.argmax(count != 1))
        raise SpecError(f"{field}: {int(count[i])} roots in rho at z = {z[i]:.6g} within rho_range "
                        f"[{lo:g}, {hi:g}]; give a rho_range that holds exactly one")
    out = np.empty(len(z))
    has_exact = exact.any(axis=1)
    out[has_exact] = grid[np.argmax(exact[has_exact], axis=1)]
    rows = np.nonzero(~has_exact)[0]
    cols = np.argmax(change[rows], axis=1)
    out[rows] = polish_roots(f, grid[cols], grid[cols + 1], G[rows, cols], G[rows, cols + 1], args=(z[rows],))
    return out


class _Guide:
    """The roots of an implicit surface at some heights joined by a PCHIP, to place the brackets of the others.

    ``guide(z)`` for arrays of heights, ``guide.at(z)`` for one (a float, in
    Python arithmetic); both are the spline's value, to rounding.  Outside the
    knots the end cubics continue, but :meth:`holds` tells which heights the
    guide was built for.
    """

    def __init__(self, z, r):
        from scipy.interpolate import PchipInterpolator    # scipy imported on use: fabrication jobs skip it

        spline = PchipInterpolator(z, r)
        self.knots, self.coefficients = spline.x, spline.c   # (k,), (4, k - 1): powers 3, 2, 1, 0 of z - knot
        self._inner = self.knots[1:-1]                         # cubic i holds the heights from knot i
        self._inner_list, self._knots, self._cubics = self._inner.tolist(), self.knots.tolist(), spline.c.T.tolist()

    def holds(self, z):
        """Whether the heights ``z`` lie between the first and the last knot (elementwise)."""
        return (z >= self.knots[0]) & (z <= self.knots[-1])

    def __call__(self, z):
        """The guide's radii at the heights ``z`` (array, any shape)."""
        i = np.searchsorted(self._inner, z, side="right")
        c, s = self.coefficients[:, i], z - self.knots[i]
        return ((c[0] * s + c[1]) * s + c[2]) * s + c[3]

    def at(self, z):
        """The guide's radius at one height ``z`` (float)."""
        i = bisect.bisect_right(self._inner_list, z)
        (c3, c2, c1, c0), s = self._cubics[i], z - self._knots[i]
        return ((c3 * s + c2) * s + c1) * s + c0


def _half_widths(radius, span):
    """Half-widths of the brackets tried around the guide's ``radius`` (float or array), narrowest first:
    ``IMPLICIT_GUIDE_RTOL * radius`` times powers of :data:`GUIDE_WIDENING`, then :data:`GUIDE_BRACKET`
    of ``span``, none wider than that."""
    wide = GUIDE_BRACKET * span
    for k in range(GUIDE_TRIES):
        yield np.minimum(tol.IMPLICIT_GUIDE_RTOL * GUIDE_WIDENING ** k * radius, wide)
    yield np.full(np.shape(radius), wide)


def _changes_sign(fa, fb):
    """Whether ``[a, b]`` with end values ``fa, fb`` holds a root: a sign change or a zero (NaN holds none)."""
    return np.sign(fa) * np.sign(fb) <= 0


def _guided_root(g, guide, z, lo, hi):
    """The root of ``g(rho, z) = 0`` at one height ``z`` (float) bracketed around the guide, or None where
    ``z`` is outside it or no bracket of :func:`_half_widths` holds a sign change.  In Python floats
    (``g.point``): the same steps, so the same root, as :func:`_guided_roots` on arrays."""
    if not guide.holds(z):
        return None
    r0 = guide.at(z)
    f = lambda r: g.point(r, z)  # noqa: E731
    tried = None
    for d in _half_widths(abs(r0), hi - lo):
        d = float(d)
        if d == tried:
            continue                                             # clipped to the widest: already tried
        tried = d
        a, b = min(max(r0 - d, lo), hi), min(max(r0 + d, lo), hi)
        fa, fb = f(a), f(b)
        if _changes_sign(fa, fb):
            return polish_roots(f, a, b, fa, fb)
    return None


def _guided_roots(g, f, guide, zi, lo, hi, scan):
    """The roots of ``f(rho, z) = g(rho=rho, z=z) = 0`` at heights ``zi`` (inside the guide) bracketed around
    the guide, by ``scan`` where no bracket of :func:`_half_widths` holds a sign change.  Up to
    :data:`SCALAR_HEIGHTS` heights one by one (:func:`_guided_root`), more at once."""
    if zi.size <= SCALAR_HEIGHTS:
        roots = [_guided_root(g, guide, z, lo, hi) for z in zi.tolist()]
        failed = [i for i, r in enumerate(roots) if r is None]
        res = np.array([np.nan if r is None else r for r in roots])
        if failed:
            res[failed] = scan(zi[failed])
        return res
    r0 = guide(zi)
    res = np.empty(zi.size)
    todo = np.arange(zi.size)
    found = []                                                   # (indices, a, b, f(a), f(b), heights) of each try
    for d in _half_widths(np.abs(r0), hi - lo):
        r, d, z = (r0, d, zi) if not found else (r0[todo], d[todo], zi[todo])
        a, b = np.clip(r - d, lo, hi), np.clip(r + d, lo, hi)
        fa, fb = f(a, z), f(b, z)
        ok = _changes_sign(fa, fb)
        if ok.all():                                             # the usual case: no copies
            found.append((todo, a, b, fa, fb, z))
            todo = todo[:0]
            break
        found.append((todo[ok], a[ok], b[ok], fa[ok], fb[ok], z[ok]))
        todo = todo[~ok]
    at, a, b, fa, fb, z = found[0] if len(found) == 1 else (np.concatenate(v) for v in zip(*found))
    res[at] = polish_roots(f, a, b, fa, fb, args=(z,))
    if todo.size:
        res[todo] = scan(zi[todo])
    return res


#: Longest accepted field of a profile table, characters (a double needs at most ~25).
PROFILE_FIELD_MAX = 100


def _profile_radius(path, base_dir, z1, z2, field):
    """PCHIP interpolation of a ``z,radius`` CSV table read within bounds (:func:`read_profile`)."""
    if not isinstance(path, str) or not path:
        raise SpecError(f"{field}: expected the path of a CSV file, got {shorten(path, 40)}")
    full = path if base_dir is None or os.path.isabs(path) else os.path.join(base_dir, path)
    z, r, lines = read_profile(full, field)
    if z1 < z[0]:
        raise SpecError(f"{field}: z1 = {z1:g} is below the table's first z (line {lines[0]}); "
                        "the table must cover [z1, z2]")
    if z2 > z[-1]:
        raise SpecError(f"{field}: z2 = {z2:g} is above the table's last z (line {lines[-1]}); "
                        "the table must cover [z1, z2]")
    from scipy.interpolate import PchipInterpolator

    with np.errstate(all="ignore"):
        spline = PchipInterpolator(z, r)

    def radius(zz):
        with np.errstate(all="ignore"):      # overflowing slopes of extreme tables: inf, refused by _check_samples
            return spline(zz)
    return radius, f"profile {path}"


def read_profile(path, field):
    """``(z, radius, line_numbers)`` of a CSV profile table: ``z,radius`` header, then rows of two numbers.

    The file is read by :func:`cko.inputs.read_text` (regular file, size
    limit, UTF-8).  Blank lines and ``#`` comments are skipped; the header
    may be commented (``# z,radius``, as ``numpy.savetxt`` writes it).  Every
    row holds two finite numbers, the radius > 0, ``z`` strictly increasing;
    at least two rows.  Each refusal names ``field`` and the line, never the
    file's content.

    Raises
    ------
    SpecError
    """
    text = read_text(path, field, kind="profile")
    where = f"{field}: {shorten(path, 200)}"
    header = None
    zs, rs, lines = [], [], []
    for k, line in enumerate(io.StringIO(text, newline="\n"), start=1):   # lazily, split at \n only
        body = line.partition("#")[0]
        if header is None:
            named = body if body.strip() else line.lstrip(" \t#")
            if named.count(",") == 1 and [c.strip().lower() for c in named.split(",")] == ["z", "radius"]:
                header = k
                continue
            if not line.strip() or not body.strip():
                continue                                          # blank line or comment before the header
            raise SpecError(f"{where}: line {k}: expected the header line z,radius before the data "
                            "(columns z and radius, comma-separated)")
        if not body.strip():
            continue
        count = body.count(",") + 1                               # before split(): a 16 MB line of commas
        if count != 2:
            raise SpecError(f"{where}: line {k}: expected 2 comma-separated values (z,radius), got {count}")
        cells = body.split(",")
        row = []
        for name, cell in zip(("z", "radius"), cells):
            cell = cell.strip()
            value = cell if len(cell) <= PROFILE_FIELD_MAX else None      # a longer cell is no number
            row.append(finite_number(value, f"{where}: line {k}", text=True, what=f"the {name} value"))
        if row[1] <= 0:
            raise SpecError(f"{where}: line {k}: the radius must be > 0")
        if zs and row[0] <= zs[-1]:
            raise SpecError(f"{where}: line {k}: z must increase strictly (it does not exceed z on line {lines[-1]})")
        zs.append(row[0])
        rs.append(row[1])
        lines.append(k)
    if header is None:
        raise SpecError(f"{where}: no header line z,radius (the table is empty or has no header)")
    if len(zs) < 2:
        raise SpecError(f"{where}: {len(zs)} data row{'' if len(zs) == 1 else 's'} after the header "
                        f"(line {header}); at least two are needed")
    return np.array(zs), np.array(rs), lines
