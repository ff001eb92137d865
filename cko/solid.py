"""3D-printable solids of a tessellation (manifold3d), written as STL (trimesh).

Three models of a :class:`cko.mesh.FacetMesh`, all in millimetres (design
coordinates times ``scale_mm``):

``"shell"``
    A rigid wall: every triangular facet a panel of thickness ``t`` centred
    on the facet (the hull of its three vertices offset by ``+-t/2`` along
    the facet's unit normal), all panels unioned.  Closed tube: genus 1.
``"hinged"``
    Print-in-place: rigid panels of thickness ``t`` separated by a clear gap
    of at least ``g`` across every crease, joined by a thin web of thickness
    ``w`` (``w < g``, ``w < t``) that bends along the crease.  Genus 1.
``"truss"``
    The bar-and-hinge truss of the paper (sections 2 and 4): a cylinder of
    radius ``r_b`` along every edge (rings and creases) and a sphere of
    radius ``r_j`` at every vertex.  Genus ``E - V + 1``, the cycle rank of
    the edge graph: every triangle is a hole.

Two additions keep the shell and the hinged wall from touching themselves
(a surface that touches itself is a valid manifold3d solid, its touching
vertices duplicated, but a non-manifold STL once a reader merges equal
positions):

* a *joint* at every vertex whose facets are not coplanar, the convex hull
  of the panels' (hinged: the webs') corners ``v +- (t/2) n_f`` there.
  Where mountain and valley creases meet, the notches the panels leave on
  the two sides of the wall meet at the vertex itself;
* flat ends: when the boundary rings lie in the planes of the lowest and
  highest vertices (always, for a tessellation), the solid is cut by those
  planes.  The panels' skin edges along a ring lie in one plane (rotational
  symmetry) and cross each other exactly; the cut removes them and gives a
  flat base to print on.

Both stay within ``t/2`` of the facets.  The truss is built as stars (per
vertex the union of its joint and the near halves of its bars) stitched at
the bars' middles, the same solid as the union of all parts but three times
faster on 20 x 40 designs (a global boolean of thousands of acute bar
crossings is the slow part); when bars could touch beyond their middles it
falls back to the global union.

The gap of a hinged crease is a true 3D clearance.  Kresling creases are
folded far from flat (fold angles of 50 to 170 degrees in the deployed
states of the paper's designs, up to 173 degrees with 40 cells), so two panels cut back by ``g/2`` *in their
planes* would still collide on the acute side of the crease.  Each panel is
therefore cut by the plane parallel to the crease's bisector plane (the
plane through the crease halving the dihedral angle) at distance ``g/2`` on
the panel's side: every point of the two panels is at least ``g/2`` from the
bisector plane, so the panels are at least ``g`` apart.  On the facet's
mid-surface this cut lies ``(g/2) / sin(alpha/2)`` from the crease
(``alpha = 180 deg - |fold angle|`` the angle between the faces), on the
acute-side skin farther, on the obtuse-side skin nearer (never past the
crease).  Sharp creases thus need large facets; :func:`make_solid` refuses
(:class:`~cko.errors.FabricationError`) a gap that leaves some panel smaller
than :data:`MIN_PANEL_SCALE` of its facet, and says which gap would fit.
The web of every crease is, on each of its two faces, a slab ``+-w/2`` along
that face's normal covering the face from the crease into the panel; the
strips of the three edges of a face are extended over the whole face, which
covers the neighbourhood of every interior vertex (no holes where creases
meet) and takes one hull per face instead of one per crease side.  Along the
boundary edges the panels overhang the web by :data:`PANEL_OVERHANG` ``w``.  The two
slabs of a crease meet along the crease line, so their union is a bent thin
web; the dihedral wedge between them stays open.

manifold3d reports a bad input as an empty manifold plus a status, never as
an exception: every operation that can fail is checked, and a failure raises
:class:`~cko.errors.VerificationError`.  Every solid is verified
(:func:`solid_checks`) before it is returned; a failed check is an error.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from importlib.util import find_spec
from numbers import Integral, Real

import manifold3d as m3
import numpy as np
import trimesh
from scipy.spatial import ConvexHull, cKDTree

from . import tolerances as tol
from .checks import Check
from .errors import FabricationError, VerificationError
from .files import atomic_path
from .mesh import FacetMesh

__all__ = [
    "DEFAULT_BAR_RADIUS_MM",
    "MIN_PANEL_SCALE",
    "PANEL_OVERHANG",
    "SOLID_MODES",
    "TRUSS_CLEARANCE_FRACTION",
    "Solid",
    "SolidOptions",
    "can_write_3mf",
    "make_solid",
    "resolve_options",
    "solid_checks",
    "solid_parts",
    "write_solid",
]

#: Solid models, see the module docstring.
SOLID_MODES = ("shell", "hinged", "truss")

#: Hinged mode: each panel, cut back from its creases, must keep at least this
#: fraction of its facet's linear size on both skins (the cut-back skin is the
#: facet scaled by ``1 - sum(inset_i / altitude_i)``).  Below a fifth the panel
#: is a sliver that neither stiffens the facet nor prints reliably.
MIN_PANEL_SCALE = 0.2

#: Hinged mode: the panels overhang the boundary edges by this fraction of the
#: web thickness (0.05 mm for the default 0.4 mm web), so that the web's side
#: lies inside the panel: flush, the two sides are coplanar and the union
#: touches itself where the panel ends.  The solid may therefore reach
#: ``hypot(t/2, overhang)`` past the design's bounding box instead of ``t/2``
#: (where the ends are not cut flat).
PANEL_OVERHANG = 0.125

#: Truss mode: the radii must leave at least 20 % of every clearance open:
#: bar and joint radii at most 0.8 x the smallest facet inradius (triangle
#: holes stay open), two bar radii at most 0.8 x the distance between edges
#: that share no vertex, a bar and a joint radius at most 0.8 x the distance
#: of a vertex to an edge not incident on it, two joint radii at most 0.8 x the
#: distance between vertices that share no edge.  Near-touching parts make
#: the union slow and fragile and would print fused.
TRUSS_CLEARANCE_FRACTION = 0.8

#: Truss mode: default bar radius (mm), clipped to a third of the smallest
#: facet inradius (so the default joint, 1.5 x the bar, is at most half of
#: it) and to the clearances of :data:`TRUSS_CLEARANCE_FRACTION`.
DEFAULT_BAR_RADIUS_MM = 0.8

#: Samples of the volume quadrature (:func:`_union_volume_quadrature`): with
#: 2**16 samples allocated by part volume the standard error of the estimate
#: is at most ``0.5 (sum of part volumes / union volume) / 256`` of the union
#: volume, 0.4 % when the parts overlap to half their total volume.
_VOLUME_SAMPLES = 1 << 16


@dataclass(frozen=True)
class SolidOptions:
    """Options of :func:`make_solid`; every length in millimetres.

    Parameters
    ----------
    mode : {"shell", "hinged", "truss"}
        Model, see :mod:`cko.solid`.
    thickness_mm : float
        Panel thickness ``t`` (shell, hinged).  Default 1.2 mm, the
        conventions' starting point for a rigid panel.
    gap_mm : float
        Hinged: smallest clear distance ``g`` between the panels of two faces
        that share a crease.  Default 0.8 mm.
    web_mm : float
        Hinged: web thickness ``w``; must be less than ``thickness_mm`` (and,
        checked by :func:`make_solid` in hinged mode, less than ``gap_mm``,
        so that a web keeps clear of the panel across its crease).  Default
        0.4 mm.
    bar_radius_mm : float or None
        Truss bar radius ``r_b``; None: :data:`DEFAULT_BAR_RADIUS_MM` clipped
        to a third of the smallest facet inradius and to the clearances of
        :data:`TRUSS_CLEARANCE_FRACTION`.
    joint_radius_mm : float or None
        Truss joint (sphere) radius ``r_j >= r_b``; None: ``1.5 r_b``, clipped
        to the clearances (but at least ``r_b``).
    segments : int
        Circular segments of cylinders and spheres (manifold3d rounds a
        sphere's up to a multiple of 4); at least 3.

    Raises
    ------
    FabricationError
        A field is out of range; the message names the option and its value.
    """

    mode: str = "shell"
    thickness_mm: float = 1.2
    gap_mm: float = 0.8
    web_mm: float = 0.4
    bar_radius_mm: float | None = None
    joint_radius_mm: float | None = None
    segments: int = 16

    def __post_init__(self):
        if not isinstance(self.mode, str) or self.mode not in SOLID_MODES:
            raise FabricationError(f"solid option 'mode' must be one of {', '.join(map(repr, SOLID_MODES))}, "
                                   f"got {self.mode!r}")
        for name in ("thickness_mm", "gap_mm", "web_mm"):
            _positive(name, getattr(self, name))
        for name in ("bar_radius_mm", "joint_radius_mm"):
            if getattr(self, name) is not None:
                _positive(name, getattr(self, name))
        if self.web_mm >= self.thickness_mm:
            raise FabricationError(f"solid option 'web_mm' must be less than thickness_mm = {self.thickness_mm:g}, "
                                   f"got {self.web_mm:g}")
        if (self.bar_radius_mm is not None and self.joint_radius_mm is not None
                and self.joint_radius_mm < self.bar_radius_mm):
            raise FabricationError(f"solid option 'joint_radius_mm' must be at least bar_radius_mm = "
                                   f"{self.bar_radius_mm:g}, got {self.joint_radius_mm:g}")
        if isinstance(self.segments, bool) or not isinstance(self.segments, Integral) or self.segments < 3:
            raise FabricationError(f"solid option 'segments' must be an integer >= 3, got {self.segments!r}")


def _positive(name, value):
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value) or value <= 0:
        raise FabricationError(f"solid option '{name}' must be positive, got {value!r}")


@dataclass
class Solid:
    """A verified solid.

    Attributes
    ----------
    manifold : manifold3d.Manifold
        The solid, in millimetres.
    mesh : trimesh.Trimesh
        The same surface (double precision, ``process=False``).
    mode : str
    expected_genus : int
        ``1 - (V - E + F)`` of the facet mesh for shell and hinged (1 for a
        tube), ``E - V + 1`` for the truss.
    checks : list of cko.checks.Check
        :func:`solid_checks`, all passed.
    seconds : float
        Wall time of :func:`make_solid`.
    options : SolidOptions
        The options, with the truss radii resolved to numbers.
    scale_mm : float
        Millimetres per design unit.
    """

    manifold: m3.Manifold
    mesh: trimesh.Trimesh
    mode: str
    expected_genus: int
    checks: list = field(default_factory=list)
    seconds: float = 0.0
    options: SolidOptions = field(default_factory=SolidOptions)
    scale_mm: float = 1.0

    @property
    def volume(self):
        """Volume, mm^3."""
        return float(self.manifold.volume())

    @property
    def genus(self):
        return int(self.manifold.genus())

    @property
    def triangles(self):
        return int(self.manifold.num_tri())


# ---------------------------------------------------------------------------- geometry of the facet mesh
@dataclass(frozen=True)
class _Facets:
    """Per-facet geometry, scaled to mm.  Local edge ``i`` is opposite vertex ``i``."""

    P: np.ndarray          # (F, 3, 3) corners
    normal: np.ndarray     # (F, 3) unit outward normals
    area: np.ndarray       # (F,)
    length: np.ndarray     # (F, 3) edge lengths
    altitude: np.ndarray   # (F, 3) altitude onto each edge
    inward: np.ndarray     # (F, 3, 3) unit in-plane normal of each edge, pointing into the facet
    partner: np.ndarray    # (F, 3) face across each edge, -1 on the boundary
    partner_edge: np.ndarray  # (F, 3) local edge index in the partner face
    edge: np.ndarray       # (F, 3) index into mesh.edges
    inradius: np.ndarray   # (F,)


def _facets(mesh, scale_mm):
    V = np.asarray(mesh.vertices, float)
    F = np.asarray(mesh.faces)
    E = np.asarray(mesh.edges)
    fold = np.asarray(mesh.fold_angle, float)
    if V.ndim != 2 or V.shape[1] != 3 or not np.all(np.isfinite(V)):
        raise FabricationError(f"facet mesh vertices must be a finite (V, 3) array, got shape {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0 or not np.issubdtype(F.dtype, np.integer) \
            or F.min() < 0 or F.max() >= len(V):
        raise FabricationError(f"facet mesh faces must be a non-empty (F, 3) array of vertex indices, "
                               f"got shape {F.shape}")
    if E.ndim != 2 or E.shape[1] != 2 or fold.shape != (len(E),):
        raise FabricationError(f"facet mesh edges must be (E, 2) with one fold angle each, got {E.shape} "
                               f"and {fold.shape}")
    P = V[F] * scale_mm
    cross = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    edges_vec = np.stack([P[:, (i + 2) % 3] - P[:, (i + 1) % 3] for i in range(3)], axis=1)   # edge i: v(i+1) -> v(i+2)
    length = np.linalg.norm(edges_vec, axis=2)
    degenerate = area2 <= 1e-12 * np.max(length, axis=1) ** 2
    if np.any(degenerate):
        f = int(np.argmax(degenerate))
        raise FabricationError(f"facet {f} of the mesh is degenerate (area {area2[f] / 2:.3g} mm^2)")
    normal = cross / area2[:, None]
    inward = np.cross(normal[:, None, :], edges_vec) / length[..., None]
    altitude = area2[:, None] / length
    inradius = area2 / np.sum(length, axis=1)

    # half-edges -> mesh edges -> the face across
    nv = len(V)
    a = np.stack([F[:, (i + 1) % 3] for i in range(3)], axis=1).ravel()
    b = np.stack([F[:, (i + 2) % 3] for i in range(3)], axis=1).ravel()
    he_key = np.minimum(a, b).astype(np.int64) * nv + np.maximum(a, b)
    e_key = np.min(E, axis=1).astype(np.int64) * nv + np.max(E, axis=1)
    order = np.argsort(e_key)
    pos = np.searchsorted(e_key[order], he_key)
    pos = np.minimum(pos, len(E) - 1)
    if len(E) == 0 or np.any(e_key[order][pos] != he_key):
        raise FabricationError("facet mesh: a face side is missing from the edge list")
    he_edge = order[pos]
    count = np.bincount(he_edge, minlength=len(E))
    if np.any(count > 2) or np.any(count == 0):
        raise FabricationError("facet mesh: every edge must bound one or two faces "
                               f"(found {int(count.max())} faces on one edge, {int(np.sum(count == 0))} edges on none)")
    crease = np.isfinite(fold)
    if np.any(crease != (count == 2)):
        e = int(np.flatnonzero(crease != (count == 2))[0])
        raise FabricationError(f"facet mesh: edge {e} has a {'finite' if crease[e] else 'NaN'} fold angle but "
                               f"bounds {count[e]} face(s); creases bound two faces, boundary edges one")
    he_sorted = np.argsort(he_edge, kind="stable")
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    partner = np.full(len(he_edge), -1)
    two = np.flatnonzero(count == 2)
    h1, h2 = he_sorted[start[two]], he_sorted[start[two] + 1]
    partner[h1], partner[h2] = h2, h1
    partner_face = np.where(partner >= 0, partner // 3, -1).reshape(-1, 3)
    partner_edge = np.where(partner >= 0, partner % 3, -1).reshape(-1, 3)
    return _Facets(P, normal, area2 / 2, length, altitude, inward, partner_face, partner_edge,
                   he_edge.reshape(-1, 3), inradius)


def _design_bbox(mesh, scale_mm):
    V = np.asarray(mesh.vertices, float) * scale_mm
    return V.min(axis=0), V.max(axis=0)


# ---------------------------------------------------------------------------- hinged panels
def _hinged_insets(fc, gap, thickness):
    """In-plane cut-back of each panel from each of its edges on the two skins.

    Returns ``(d_out, d_in)``, ``(F, 3)`` mm, for the skins at ``+t/2`` and
    ``-t/2`` along the normal; 0 on boundary edges.  For a crease with inward
    directions ``u_A`` (this face) and ``u_B`` (the other), ``sigma = sin(alpha/2)
    = |u_A - u_B| / 2`` and the skin at height ``h`` is cut at
    ``(g/2) / sigma + h (n_A . u_B) / (2 sigma^2)`` (clamped at 0), the trace of
    the plane parallel to the bisector plane at distance ``g/2``.
    """
    crease = fc.partner >= 0
    pf = np.where(crease, fc.partner, 0)
    pe = np.where(crease, fc.partner_edge, 0)
    uB = fc.inward[pf, pe]                                   # (F, 3, 3)
    uA = fc.inward
    sigma = 0.5 * np.linalg.norm(uA - uB, axis=2)
    nA_uB = np.einsum("fx,fex->fe", fc.normal, uB)
    with np.errstate(divide="ignore", invalid="ignore"):
        base = np.where(crease, (gap / 2) / sigma, 0.0)
        slope = np.where(crease, nA_uB / (2 * sigma ** 2), 0.0)
    base = np.where(np.isfinite(base), base, np.inf)
    slope = np.where(np.isfinite(slope), slope, 0.0)
    h = thickness / 2
    d_out = np.where(crease, np.maximum(base + h * slope, 0.0), 0.0)
    d_in = np.where(crease, np.maximum(base - h * slope, 0.0), 0.0)
    return d_out, d_in


def _inset_triangles(fc, d):
    """Triangles cut back by ``d (F, 3)`` from each edge: ``(F, 3, 3)`` and the scale ``1 - sum d/alt``."""
    delta = d / fc.altitude
    keep = 1.0 - np.sum(delta, axis=1)
    W = np.broadcast_to(delta[:, None, :], (len(d), 3, 3)).copy()     # row i: weights of the corner near vertex i
    idx = np.arange(3)
    W[:, idx, idx] = 1.0 - (np.sum(delta, axis=1)[:, None] - delta)
    return np.einsum("fij,fjx->fix", W, fc.P), keep


def _hinged_keep(fc, gap, thickness):
    d_out, d_in = _hinged_insets(fc, gap, thickness)
    k_out = 1.0 - np.sum(d_out / fc.altitude, axis=1)
    k_in = 1.0 - np.sum(d_in / fc.altitude, axis=1)
    return np.minimum(k_out, k_in)


def _hinged_parts(fc, opt):
    t, g, w = opt.thickness_mm, opt.gap_mm, opt.web_mm
    if w >= g:
        raise FabricationError(f"solid option 'web_mm' must be less than gap_mm = {g:g} in hinged mode (the web "
                               f"of one face would touch the panel across the crease), got {w:g}")
    keep = _hinged_keep(fc, g, t)
    if np.min(keep) < MIN_PANEL_SCALE:
        f = int(np.argmin(keep))
        sharp = _sharpest_fold_deg(fc, f)
        lo, hi = 0.0, g
        if _hinged_keep(fc, 0.0, t).min() < MIN_PANEL_SCALE:
            hint = (f"no gap fits at thickness_mm = {t:g}: use thinner panels or a larger scale")
        else:
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if _hinged_keep(fc, mid, t).min() >= MIN_PANEL_SCALE else (lo, mid)
            hint = f"gap_mm <= {lo:.3g} fits at thickness_mm = {t:g}, or use a larger scale"
        raise FabricationError(
            f"solid option 'gap_mm' = {g:g} is too large for this design at this scale: facet {f} (inradius "
            f"{fc.inradius[f]:.3g} mm, smallest facet inradius {fc.inradius.min():.3g} mm, creases folded up to "
            f"{sharp:.1f} deg) would keep a panel of {max(keep[f], 0.0):.2f} of its size, at least "
            f"{MIN_PANEL_SCALE:g} is needed ({hint})")
    d_out, d_in = _hinged_insets(fc, g, t)
    n = fc.normal[:, None, :]
    # the panels overhang the boundary edges by PANEL_OVERHANG w: flush with the web's side there, the two
    # coplanar faces make the union touch itself where the panel ends
    overhang = np.where(fc.partner >= 0, 0.0, -PANEL_OVERHANG * w)
    top, _ = _inset_triangles(fc, np.where(fc.partner >= 0, d_out, overhang))
    bottom, _ = _inset_triangles(fc, np.where(fc.partner >= 0, d_in, overhang))
    panels = (bottom - n * t / 2, top + n * t / 2)
    web = fc.P
    webs = (web - n * w / 2, web + n * w / 2)
    return panels, webs


def _sharpest_fold_deg(fc, f):
    crease = fc.partner[f] >= 0
    if not np.any(crease):
        return 0.0
    uB = fc.inward[fc.partner[f][crease], fc.partner_edge[f][crease]]
    cosang = np.clip(np.einsum("ex,ex->e", fc.inward[f][crease], uB), -1, 1)
    alpha = np.degrees(np.arccos(cosang))
    return float(np.max(180.0 - alpha))


# ---------------------------------------------------------------------------- truss clearances
def _segment_distance(p0, p1, q0, q1):
    """Smallest distance between segments ``p0 p1`` and ``q0 q1`` (rows), closest-point clamping."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    den = a * e - b * b
    a_s, e_s = np.where(a > 0, a, 1.0), np.where(e > 0, e, 1.0)
    ok = den > 1e-12 * a * e
    s = np.where(ok, np.clip((b * f - c * e) / np.where(ok, den, 1.0), 0, 1), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0, np.clip(-c / a_s, 0, 1), np.where(t > 1, np.clip((b - c) / a_s, 0, 1), s))
    t = np.clip((b * s + f) / e_s, 0, 1)
    return np.linalg.norm(p0 + d1 * s[:, None] - (q0 + d2 * t[:, None]), axis=1)


def _truss_clearances(V, E, reach):
    """Smallest distances, mm, up to ``reach`` (inf beyond): between edges sharing no vertex, from a
    vertex to an edge not incident on it, between vertices sharing no edge."""
    inf = math.inf
    p0, p1 = V[E[:, 0]], V[E[:, 1]]
    L = np.linalg.norm(p1 - p0, axis=1)
    piece = max(reach, 1e-3 * float(np.max(L)))
    k = np.maximum(1, np.ceil(L / piece).astype(int))
    owner = np.repeat(np.arange(len(E)), k)
    j = np.arange(len(owner)) - np.repeat(np.cumsum(k) - k, k)
    s0, s1 = j / k[owner], (j + 1) / k[owner]
    a = p0[owner] + (p1 - p0)[owner] * s0[:, None]
    b = p0[owner] + (p1 - p0)[owner] * s1[:, None]
    mid = 0.5 * (a + b)
    radius = float(np.max(np.linalg.norm(b - a, axis=1))) / 2
    tree = cKDTree(mid)
    pairs = tree.query_pairs(2 * radius + reach, output_type="ndarray")
    c_ee = inf
    if len(pairs):
        ea, eb = E[owner[pairs[:, 0]]], E[owner[pairs[:, 1]]]
        apart = ~((ea[:, :1] == eb).any(axis=1) | (ea[:, 1:] == eb).any(axis=1))
        if np.any(apart):
            pa = pairs[apart]
            c_ee = float(np.min(_segment_distance(a[pa[:, 0]], b[pa[:, 0]], a[pa[:, 1]], b[pa[:, 1]])))
    c_ve = inf
    vtree = cKDTree(V)
    near = vtree.sparse_distance_matrix(tree, radius + reach, output_type="ndarray")
    if len(near):
        vi, pi = near["i"], near["j"]
        far = (E[owner[pi], 0] != vi) & (E[owner[pi], 1] != vi)
        if np.any(far):
            vi, pi = vi[far], pi[far]
            c_ve = float(np.min(_segment_distance(V[vi], V[vi], a[pi], b[pi])))
    c_vv = inf
    vp = vtree.query_pairs(reach, output_type="ndarray")
    if len(vp):
        nv = len(V)
        adj = np.sort(E, axis=1).astype(np.int64)
        adjacent = np.isin(np.sort(vp, axis=1).astype(np.int64) @ np.array([nv, 1]), adj @ np.array([nv, 1]))
        if np.any(~adjacent):
            q = vp[~adjacent]
            c_vv = float(np.min(np.linalg.norm(V[q[:, 0]] - V[q[:, 1]], axis=1)))
    return c_ee, c_ve, c_vv


def _truss_radii(fc, V, E, opt):
    """Bar and joint radii (mm): the options', or the documented defaults; refuse radii that close holes
    or fuse parts that share no vertex (limits of :data:`TRUSS_CLEARANCE_FRACTION`)."""
    phi = TRUSS_CLEARANCE_FRACTION
    r_in = float(fc.inradius.min())
    hole = f"{phi:g} x the smallest facet inradius {r_in:.3g} mm (triangle holes stay open)"

    def refuse(name, value, limit, why):
        if value > limit * (1 + 1e-9):             # a default at its limit passes despite rounding
            default = " (the default, 1.5 x bar_radius_mm)" if name == "joint_radius_mm" \
                and opt.joint_radius_mm is None else ""
            raise FabricationError(f"solid option '{name}' = {value:.4g} mm{default} is too large for this design "
                                   f"at this scale: it must be at most {max(limit, 0.0):.4g} mm, {why}")

    for name in ("bar_radius_mm", "joint_radius_mm"):
        if getattr(opt, name) is not None:
            refuse(name, getattr(opt, name), phi * r_in, hole)
    # clearances matter up to the largest radius sum allowed by the holes
    big = min(max(opt.bar_radius_mm or DEFAULT_BAR_RADIUS_MM, opt.joint_radius_mm or 0.0,
                  1.5 * (opt.bar_radius_mm or DEFAULT_BAR_RADIUS_MM)), phi * r_in)
    c_ee, c_ve, c_vv = _truss_clearances(V, E, 2 * big / phi)
    rb = opt.bar_radius_mm
    if rb is None:
        rj_given = opt.joint_radius_mm
        rb = min(DEFAULT_BAR_RADIUS_MM, r_in / 3, phi * c_ee / 2,
                 phi * c_ve / 2.5 if rj_given is None else min(phi * c_ve - rj_given, rj_given),
                 phi * c_vv / 3 if rj_given is None else math.inf)
        if not rb > 0:
            why = (f"the facets' smallest inradius is {r_in:.3g} mm, edges that share no vertex come within "
                   f"{c_ee:.3g} mm, a vertex comes within {c_ve:.3g} mm of an edge not on it")
            if rj_given is None:
                raise FabricationError(f"solid option 'bar_radius_mm': no bar radius fits this design at this "
                                       f"scale ({why})")
            raise FabricationError(f"solid option 'joint_radius_mm' = {rj_given:g} mm leaves no room for a bar "
                                   f"({why})")
    rj = opt.joint_radius_mm
    if rj is None:
        rj = max(rb, min(1.5 * rb, phi * r_in, phi * c_ve - rb, phi * c_vv / 2))
    refuse("bar_radius_mm", rb, phi * r_in, hole)
    refuse("joint_radius_mm", rj, phi * r_in, hole)
    refuse("bar_radius_mm", rb, phi * c_ee / 2,
           f"{phi:g}/2 x {c_ee:.3g} mm, the smallest distance between edges that share no vertex")
    refuse("bar_radius_mm", rb, phi * c_ve - rj,
           f"{phi:g} x {c_ve:.3g} mm, the smallest distance of a vertex to an edge not on it, minus the joint radius")
    refuse("joint_radius_mm", rj, phi * c_vv / 2,
           f"{phi:g}/2 x {c_vv:.3g} mm, the smallest distance between vertices that share no edge")
    if rj < rb:
        raise FabricationError(f"solid option 'joint_radius_mm' = {rj:g} must be at least the bar radius {rb:g}")
    return float(rb), float(rj)


# ---------------------------------------------------------------------------- manifold helpers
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


# ---------------------------------------------------------------------------- truss
def _bar_frames(V, E):
    """Affine maps (E, 3, 4) taking the unit cylinder (z in [0, 1]) onto each edge, and the lengths (E,)."""
    p0, p1 = V[E[:, 0]], V[E[:, 1]]
    d = p1 - p0
    L = np.linalg.norm(d, axis=1)
    z = d / L[:, None]
    helper = np.where(np.abs(z[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1)[:, None]
    y = np.cross(z, x)
    return np.concatenate([np.stack([x, y, d], axis=2), p0[:, :, None]], axis=2), L


def _tube_triangles(segments, rings, flip=False):
    """Triangles of a closed polygonal tube: ring ``r`` is vertices ``r s .. r s + s - 1``, capped at both ends.

    Outward when the polygons run counter-clockwise about the direction from ring 0 to the last ring.
    """
    s = segments
    k = np.arange(s)
    k1 = (k + 1) % s
    r = np.arange(rings - 1)[:, None] * s
    side = np.concatenate([np.stack([r + k, r + k1, r + s + k1], -1).reshape(-1, 3),
                           np.stack([r + k, r + s + k1, r + s + k], -1).reshape(-1, 3)])
    last = (rings - 1) * s
    cap_a = np.stack([np.zeros(s - 2, int), np.arange(2, s), np.arange(1, s - 1)], 1)
    cap_b = np.stack([np.full(s - 2, last), last + np.arange(1, s - 1), last + np.arange(2, s)], 1)
    tri = np.concatenate([side, cap_a, cap_b])
    return np.ascontiguousarray(tri[:, ::-1] if flip else tri).astype(np.uint64)


def _bar_circles(frames, rb, segments):
    """Polygon offsets (E, s, 3) of every bar, counter-clockwise about its direction."""
    x, y = frames[:, :, 0], frames[:, :, 1]
    phi = 2 * np.pi * np.arange(segments) / segments
    return rb * (np.cos(phi)[None, :, None] * x[:, None, :] + np.sin(phi)[None, :, None] * y[:, None, :])


def _bar(p0, d, circle, divisions, what):
    """A bar from ``p0`` along ``d`` as a polygonal tube with ``divisions`` pieces."""
    s = np.linspace(0.0, 1.0, divisions + 1)
    rings = (p0[None, None, :] + s[:, None, None] * d[None, None, :] + circle[None]).reshape(-1, 3)
    tri = _tube_triangles(len(circle), divisions + 1)
    return _ok(m3.Manifold(m3.Mesh64(np.ascontiguousarray(rings), tri)), what)


def _stars_are_local(V, E, L, rb, rj):
    """True when the bars of a vertex stop touching each other, and its joint ends, before any bar's middle.

    Two bars leaving a vertex at angle ``theta`` touch up to ``2 r_b / sin(min(theta, 90 deg))`` from it.
    Together with the clearances of :func:`_truss_radii` this makes the union of each vertex's joint and
    half-bars (its *star*) meet the other stars only in the bars' middle cross-sections.
    """
    if 2 * rj >= float(np.min(L)):
        return False
    ends = np.concatenate([E[:, 0], E[:, 1]])
    edge = np.concatenate([np.arange(len(E)), np.arange(len(E))])
    direction = np.concatenate([V[E[:, 1]] - V[E[:, 0]], V[E[:, 0]] - V[E[:, 1]]]) / np.concatenate([L, L])[:, None]
    order = np.argsort(ends, kind="stable")
    ends, edge, direction = ends[order], edge[order], direction[order]
    deg = np.bincount(ends, minlength=len(V))
    start = np.cumsum(deg) - deg
    slot = np.arange(len(ends)) - start[ends]
    width = int(deg.max())
    table = np.full((len(V), width), -1)
    table[ends, slot] = np.arange(len(ends))
    reach = []
    for a in range(width):
        for b in range(a + 1, width):
            i, j = table[:, a], table[:, b]
            has = (i >= 0) & (j >= 0)
            i, j = i[has], j[has]
            cosang = np.clip(np.einsum("ij,ij->i", direction[i], direction[j]), -1.0, 1.0)
            sinang = np.where(cosang > 0, np.sqrt(1.0 - cosang ** 2), 1.0)
            with np.errstate(divide="ignore"):
                s_touch = np.where(sinang > 0, 2 * rb / sinang, np.inf)
            reach.append(s_touch - 0.5 * np.minimum(L[edge[i]], L[edge[j]]))
    return not reach or float(np.max(np.concatenate(reach))) < 0


class _StitchFailed(Exception):
    pass


def _truss_stars(V, E, frames, rb, rj, segments):
    """The truss as stitched stars: per vertex the union of its joint and the half of each incident bar
    nearest to it; the stars' mid-bar caps, identical polygons by construction, are removed and the rest
    merged.  Same solid as the union of every part, without a global boolean (3 x faster on 20 x 40)."""
    d, p0 = frames[:, :, 2], frames[:, :, 3]
    circle = _bar_circles(frames, rb, segments)
    ring0, ring_mid, ring1 = p0[:, None] + circle, (p0 + 0.5 * d)[:, None] + circle, (p0 + d)[:, None] + circle
    tri_a, tri_b = _tube_triangles(segments, 2), _tube_triangles(segments, 2, flip=True)
    sphere = _ok(m3.Manifold.sphere(rj, segments), "joint template")
    by_vertex = [[] for _ in range(len(V))]
    for e in range(len(E)):
        by_vertex[E[e, 0]].append(m3.Manifold(m3.Mesh64(np.ascontiguousarray(np.concatenate([ring0[e], ring_mid[e]])),
                                                         tri_a)))
        by_vertex[E[e, 1]].append(m3.Manifold(m3.Mesh64(np.ascontiguousarray(np.concatenate([ring1[e], ring_mid[e]])),
                                                         tri_b)))
    verts, tris, offset = [], [], 0
    for v in range(len(V)):
        star = _ok(m3.Manifold.batch_boolean([sphere.translate(tuple(V[v]))] + by_vertex[v], m3.OpType.Add),
                   f"star of vertex {v}")
        out = star.to_mesh64()
        pos = np.asarray(out.vert_properties)[:, :3]
        verts.append(pos)
        tris.append(np.asarray(out.tri_verts).astype(np.int64) + offset)
        offset += len(pos)
    verts, tris = np.concatenate(verts), np.concatenate(tris)
    # merge exactly equal positions (the mid rings), then drop the caps of every mid ring
    merged, inverse = np.unique(np.concatenate([verts, ring_mid.reshape(-1, 3)]), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    mid_edge = np.full(len(merged), -1)
    mid_edge[inverse[len(verts):]] = np.repeat(np.arange(len(E)), segments)
    tris = inverse[:len(verts)][tris]
    te = mid_edge[tris]
    cap = (te[:, 0] >= 0) & (te[:, 0] == te[:, 1]) & (te[:, 1] == te[:, 2])
    copies = np.bincount(inverse[:len(verts)], minlength=len(merged))
    if int(cap.sum()) != 2 * (segments - 2) * len(E) or np.any(copies[mid_edge >= 0] != 2):
        raise _StitchFailed
    tris = tris[~cap]
    used = np.unique(tris)
    remap = np.full(len(merged), -1)
    remap[used] = np.arange(len(used))
    man = m3.Manifold(m3.Mesh64(np.ascontiguousarray(merged[used]), remap[tris].astype(np.uint64)))
    if man.status() != m3.Error.NoError or man.is_empty():
        raise _StitchFailed
    return man


def _truss_flat(V, E, frames, L, rb, rj, segments):
    """The truss as one union of every bar and joint (fallback of :func:`_truss_stars`)."""
    # long side triangles make the booleans' broad phase quadratic: split bars into pieces
    piece = max(0.5 * float(np.median(L)), 4 * rj)
    divisions = np.maximum(1, np.ceil(L / piece).astype(int))
    circle = _bar_circles(frames, rb, segments)
    parts = [_bar(frames[e, :, 3], frames[e, :, 2], circle[e], int(divisions[e]), f"bar {e}") for e in range(len(E))]
    sphere = _ok(m3.Manifold.sphere(rj, segments), "joint template")
    parts.extend(sphere.translate(tuple(v)) for v in V)
    return _ok(_union(parts, "truss union").simplify(), "simplified truss")


def _truss_manifold(V, E, rb, rj, segments):
    frames, L = _bar_frames(V, E)
    if _stars_are_local(V, E, L, rb, rj):
        try:
            return _truss_stars(V, E, frames, rb, rj, segments)
        except _StitchFailed:
            pass
    return _truss_flat(V, E, frames, L, rb, rj, segments)


# ---------------------------------------------------------------------------- panels, joints, slab
_TETS = np.array([[0, 1, 2, 5], [0, 1, 4, 5], [0, 3, 4, 5]])      # a prism a0 a1 a2 b0 b1 b2 in 3 tetrahedra
_SIDES = np.array([[0, 2, 1], [3, 4, 5], [0, 1, 4], [1, 2, 5], [2, 0, 3]])   # its 5 face planes


def _vertex_joint_points(V, F, normal, half):
    """Point sets of the joints at the vertices whose facets' normals span 3D: ``v +- half n_f``.

    Where mountain and valley creases meet, the notches that the panels
    leave on the two sides of the wall meet at the vertex itself, and the
    union touches itself there (a pinched vertex, non-manifold once an STL
    reader merges positions).  The joint, the convex hull of the panels'
    corners at the vertex, lies within ``half`` of the vertex and fills that
    point.  Returns a list of ``(2 k, 3)`` arrays (vertices with k facets).
    """
    flat = F.ravel()
    order = np.argsort(flat, kind="stable")
    count = np.bincount(flat, minlength=len(V))
    start = np.cumsum(count) - count
    faces = order // 3
    sets = []
    for v in np.flatnonzero(count >= 3):
        n = normal[faces[start[v]:start[v] + count[v]]]
        if np.linalg.svd(n, compute_uv=False)[-1] > 1e-6:
            sets.append(np.concatenate([V[v] + half * n, V[v] - half * n]))
    return sets


def _end_slab(mesh, scale_mm):
    """``(z_bottom, z_top)`` mm when every boundary edge lies in the plane of the lowest or highest vertices
    (the end rings of a tessellation), else None."""
    V = np.asarray(mesh.vertices, float) * scale_mm
    boundary = np.unique(np.asarray(mesh.edges)[~np.isfinite(np.asarray(mesh.fold_angle, float))])
    if len(boundary) == 0:
        return None
    z0, z1 = float(V[:, 2].min()), float(V[:, 2].max())
    eps = 1e-9 * max(float(np.ptp(V, axis=0).max()), 1e-300)
    zb = V[boundary, 2]
    if np.all((np.abs(zb - z0) <= eps) | (np.abs(zb - z1) <= eps)) and z1 - z0 > eps:
        return z0, z1
    return None


def _trim(man, slab, what):
    if slab is None:
        return man
    z0, z1 = slab
    return _ok(man.trim_by_plane((0.0, 0.0, 1.0), z0).trim_by_plane((0.0, 0.0, -1.0), -z1), what)


# ---------------------------------------------------------------------------- volume quadrature
@dataclass(frozen=True)
class _Convex:
    """Convex parts for the quadrature: inside iff ``normals . x <= offsets``; tetrahedra tile each part."""

    normals: np.ndarray      # (G, P, 3)
    offsets: np.ndarray      # (G, P)
    tets: np.ndarray         # (G, T, 4, 3)
    tet_volumes: np.ndarray  # (G, T)

    @property
    def volumes(self):
        return self.tet_volumes.sum(axis=1)


def _prismatoids(bottom, top):
    """Convex hulls of triangle pairs ``(G, 3, 3)`` whose corresponding corners are joined by planar sides."""
    X = np.concatenate([bottom, top], axis=1)
    T = X[:, _TETS]
    tv = np.abs(np.linalg.det(T[:, :, 1:] - T[:, :, :1])) / 6.0          # valid for convex position
    Q = X[:, _SIDES]
    nrm = np.cross(Q[:, :, 1] - Q[:, :, 0], Q[:, :, 2] - Q[:, :, 0])
    nlen = np.linalg.norm(nrm, axis=2, keepdims=True)
    nrm = nrm / np.where(nlen > 0, nlen, 1.0)
    off = np.einsum("gpx,gpx->gp", nrm, Q[:, :, 0])
    flip = np.einsum("gpx,gx->gp", nrm, X.mean(axis=1)) > off
    return _Convex(np.where(flip[..., None], -nrm, nrm), np.where(flip, -off, off), T, tv)


def _hulls_of(point_sets):
    """Convex hulls of point sets (scipy/qhull), padded to a common number of planes and tetrahedra."""
    hulls = [ConvexHull(p) for p in point_sets]
    P = max(len(h.equations) for h in hulls)
    G = len(hulls)
    nrm, off = np.zeros((G, P, 3)), np.ones((G, P))          # padding: 0 . x <= 1
    tets, tv = np.zeros((G, P, 4, 3)), np.zeros((G, P))      # padding: empty tetrahedra, never drawn
    for g, h in enumerate(hulls):
        k = len(h.equations)
        nrm[g, :k], off[g, :k] = h.equations[:, :3], -h.equations[:, 3]
        c = h.points[h.vertices].mean(axis=0)
        tri = h.points[h.simplices]
        tets[g, :k] = np.concatenate([np.broadcast_to(c, (k, 1, 3)), tri], axis=1)
        tv[g, :k] = np.abs(np.linalg.det(tri - c)) / 6.0
    return _Convex(nrm, off, tets, tv)


def _union_volume_quadrature(groups, slab=None, samples=_VOLUME_SAMPLES, seed=0):
    """Volume of a union of convex parts (optionally cut to ``z0 <= z <= z1``), by Monte Carlo, mm^3.

    The union's volume is ``sum_i integral over part i of 1 / k(x)``, ``k(x)``
    the number of parts containing ``x`` (an exact identity); each integral
    is estimated from points drawn uniformly in the part (by tetrahedra),
    ``k`` counted by half-space tests against every part whose bounding box
    overlaps.  With a slab, points outside it count 0.

    Parameters
    ----------
    groups : list of _Convex
    slab : (float, float) or None

    Returns
    -------
    estimate, standard_error_bound, total_part_volume : float
        The bound uses ``Var(1/k) <= 1/4``, independent of the samples.
    """
    vol = np.concatenate([g.volumes for g in groups])
    G, total = len(vol), float(vol.sum())
    base = np.cumsum([0] + [len(g.volumes) for g in groups])
    rng = np.random.default_rng(seed)
    n_i = np.maximum(8, np.round(samples * vol / total).astype(int))
    pts, lo, hi = [], [], []
    for gi, g in enumerate(groups):
        n_g = n_i[base[gi]:base[gi + 1]]
        owner = np.repeat(np.arange(len(n_g)), n_g)
        cum = np.cumsum(g.tet_volumes, axis=1) / g.volumes[:, None]
        tet = np.minimum((rng.random(len(owner))[:, None] > cum[owner]).sum(axis=1), g.tets.shape[1] - 1)
        w = rng.exponential(size=(len(owner), 4))
        w /= w.sum(axis=1, keepdims=True)
        pts.append(np.einsum("sk,skx->sx", w, g.tets[owner, tet]))
        corners = g.tets.reshape(len(n_g), -1, 3)
        live = np.repeat(g.tet_volumes > 0, 4, axis=1)[..., None]
        lo.append(np.where(live, corners, np.inf).min(axis=1))
        hi.append(np.where(live, corners, -np.inf).max(axis=1))
    pts, lo, hi = np.concatenate(pts), np.concatenate(lo), np.concatenate(hi)
    owner = np.repeat(np.arange(G), n_i)
    start = np.cumsum(n_i) - n_i
    # candidate pairs: overlapping bounding boxes
    pi, pj = [], []
    block = max(1, 4_000_000 // G)
    for s in range(0, G, block):
        a, b = np.nonzero(np.all((lo[s:s + block, None] <= hi[None]) & (hi[s:s + block, None] >= lo[None]), axis=2))
        a += s
        pi.append(a[a != b])
        pj.append(b[a != b])
    pi, pj = np.concatenate(pi), np.concatenate(pj)
    k = np.ones(len(owner))
    for gi, g in enumerate(groups):
        sel = (pj >= base[gi]) & (pj < base[gi + 1])
        qi, qj = pi[sel], pj[sel] - base[gi]
        reps = n_i[qi]
        bounds = np.concatenate([[0], np.cumsum(reps)])
        chunk = 1_000_000                                     # sample-part pairs per step (~100 MB)
        p = 0
        while p < len(qi):
            q = max(int(np.searchsorted(bounds, bounds[p] + chunk, side="right")) - 1, p + 1)
            r = reps[p:q]
            s_idx = np.repeat(start[qi[p:q]], r) + (np.arange(int(r.sum())) - np.repeat(np.cumsum(r) - r, r))
            part = np.repeat(qj[p:q], r)
            x = pts[s_idx]
            near = np.all((x >= lo[part + base[gi]]) & (x <= hi[part + base[gi]]), axis=1)   # cheap first cut
            s_idx, part, x = s_idx[near], part[near], x[near]
            inside = np.all(np.einsum("spx,sx->sp", g.normals[part], x) <= g.offsets[part], axis=1)
            np.add.at(k, s_idx[inside], 1.0)
            p = q
    weight = 1.0 / k
    if slab is not None:
        weight = weight * ((pts[:, 2] >= slab[0]) & (pts[:, 2] <= slab[1]))
    mean = np.bincount(owner, weights=weight, minlength=G) / n_i
    estimate = float(np.sum(vol * mean))
    se_bound = float(0.5 * np.sqrt(np.sum(vol ** 2 / n_i)))
    return estimate, se_bound, total


# ---------------------------------------------------------------------------- the solid
@dataclass(frozen=True)
class _Plan:
    """Everything about a solid but the booleans: its parts and what the checks expect."""

    options: SolidOptions           # truss radii resolved
    expected_genus: int
    half_thickness: float           # mm: how far the solid may reach past the design's bounding box
    bottom: np.ndarray | None       # (G, 3, 3) prismatoid parts (shell: panels; hinged: panels then webs)
    top: np.ndarray | None
    n_panels: int
    joints: list                    # shell, hinged: point sets of the vertex joints
    slab: tuple | None              # shell, hinged: the solid is cut to z0 <= z <= z1 (flat ends)
    volume_upper: float             # sum of the parts' volumes, mm^3


def _plan(mesh, scale_mm, options):
    if not isinstance(options, SolidOptions):
        raise FabricationError(f"options must be a SolidOptions, got {type(options).__name__}")
    if isinstance(scale_mm, bool) or not isinstance(scale_mm, Real) or not math.isfinite(scale_mm) or scale_mm <= 0:
        raise FabricationError(f"solid option 'scale_mm' must be positive, got {scale_mm!r}")
    scale_mm = float(scale_mm)
    fc = _facets(mesh, scale_mm)
    V = np.asarray(mesh.vertices, float) * scale_mm
    E = np.asarray(mesh.edges)
    chi = len(V) - len(E) + len(fc.P)
    opt = options
    if opt.mode in ("shell", "hinged"):
        if opt.mode == "shell":
            n = fc.normal[:, None, :] * (opt.thickness_mm / 2)
            bottom, top, n_panels, half = fc.P - n, fc.P + n, len(fc.P), opt.thickness_mm / 2
        else:
            (pb, pt), (wb, wt) = _hinged_parts(fc, opt)
            bottom, top, n_panels, half = np.concatenate([pb, wb]), np.concatenate([pt, wt]), len(pb), opt.web_mm / 2
        joints = _vertex_joint_points(V, np.asarray(mesh.faces), fc.normal, half)
        upper = float(_prismatoids(bottom, top).volumes.sum())
        if joints:
            upper += float(_hulls_of(joints).volumes.sum())
        reach = opt.thickness_mm / 2 if opt.mode == "shell" else math.hypot(opt.thickness_mm / 2,
                                                                             PANEL_OVERHANG * opt.web_mm)
        return _Plan(opt, 1 - chi, reach, bottom, top, n_panels, joints, _end_slab(mesh, scale_mm), upper)
    rb, rj = _truss_radii(fc, V, E, opt)
    opt = SolidOptions(mode="truss", thickness_mm=opt.thickness_mm, gap_mm=opt.gap_mm, web_mm=opt.web_mm,
                       bar_radius_mm=rb, joint_radius_mm=rj, segments=opt.segments)
    L = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)
    bars = 0.5 * opt.segments * rb ** 2 * math.sin(2 * math.pi / opt.segments) * float(np.sum(L))
    joints = float(_ok(m3.Manifold.sphere(rj, opt.segments), "joint template").volume()) * len(V)
    return _Plan(opt, len(E) - len(V) + 1, max(rb, rj), None, None, 0, [], None, bars + joints)


def _volume_lower_bound(plan, parts):
    """A rigorous lower bound on the union's volume, mm^3: disjoint parts inside it.

    Hinged: the panels (pairwise at least the gap apart), cut to the slab;
    truss: the joints (``2 r_j`` below the shortest edge and the clearances
    of :func:`_truss_radii`); shell: the largest panel cut to the slab.
    """
    opt = plan.options
    if opt.mode == "truss":
        return float(_ok(m3.Manifold.sphere(opt.joint_radius_mm, opt.segments), "joint template").volume()) \
            * len(parts["joints"])
    cut = [_trim(p, plan.slab, "panel").volume() if plan.slab else p.volume() for p in parts["panels"]]
    return float(np.sum(cut)) if opt.mode == "hinged" else float(np.max(cut))


def resolve_options(mesh: FacetMesh, *, scale_mm, options: SolidOptions = SolidOptions()) -> SolidOptions:
    """The options :func:`make_solid` would use, checked against the design, without building anything.

    Returns
    -------
    SolidOptions
        ``options`` with the truss radii resolved to numbers (truss mode).

    Raises
    ------
    FabricationError
        As :func:`make_solid`: the options do not fit this design at this scale.
    """
    return _plan(mesh, scale_mm, options).options


def _parts(plan, mesh, scale_mm):
    opt = plan.options
    if opt.mode in ("shell", "hinged"):
        prisms = _hulls(plan.bottom, plan.top, "panel" if opt.mode == "shell" else "panel or web")
        joints = [_ok(m3.Manifold.hull_points(np.ascontiguousarray(p)), f"joint {i}")
                  for i, p in enumerate(plan.joints)]
        out = {"panels": prisms[:plan.n_panels], "joints": joints}
        if opt.mode == "hinged":
            out["webs"] = prisms[plan.n_panels:]
        return out
    V = np.asarray(mesh.vertices, float) * scale_mm
    frames, _ = _bar_frames(V, np.asarray(mesh.edges))
    circle = _bar_circles(frames, opt.bar_radius_mm, opt.segments)
    sphere = _ok(m3.Manifold.sphere(opt.joint_radius_mm, opt.segments), "joint template")
    return {"bars": [_bar(f[:, 3], f[:, 2], c, 1, "bar") for f, c in zip(frames, circle)],
            "joints": [sphere.translate(tuple(v)) for v in V]}


def solid_parts(mesh: FacetMesh, *, scale_mm, options: SolidOptions = SolidOptions()) -> dict:
    """The convex parts whose union :func:`make_solid` builds, in mm (before the shell's or hinge's end cut).

    Returns
    -------
    dict of str to list of manifold3d.Manifold
        Shell: ``"panels"`` (one per facet, face order) and ``"joints"`` (at
        the vertices whose facets are not coplanar); hinged: ``"panels"``,
        ``"webs"`` (one each per facet) and ``"joints"``; truss: ``"bars"``
        (edge order, unsplit) and ``"joints"`` (vertex order).
    """
    return _parts(_plan(mesh, scale_mm, options), mesh, float(scale_mm))


def make_solid(mesh: FacetMesh, *, scale_mm, options: SolidOptions = SolidOptions()) -> Solid:
    """Build and verify the solid of a facet mesh.

    Parameters
    ----------
    mesh : cko.mesh.FacetMesh
        ``vertices (V, 3)`` in design units, ``faces (F, 3)`` counter-clockwise
        seen from outside, ``edges (E, 2)``, ``fold_angle (E,)`` degrees (NaN
        on boundary edges: those bound one face, every other edge two).
    scale_mm : float
        Millimetres per design unit.
    options : SolidOptions

    Returns
    -------
    Solid
        With every check of :func:`solid_checks` passed.

    Raises
    ------
    FabricationError
        ``scale_mm`` is not positive, the mesh is malformed, or the options
        do not fit the design (hinged gap too large for some facet, truss
        radii that would close a triangle hole or fuse parts that share no
        vertex).
    VerificationError
        manifold3d failed, or a check of the result failed.
    """
    t0 = time.perf_counter()
    plan = _plan(mesh, scale_mm, options)
    opt = plan.options
    scale_mm = float(scale_mm)
    if opt.mode in ("shell", "hinged"):
        parts = _parts(plan, mesh, scale_mm)
        union = _union(parts["panels"] + parts.get("webs", []) + parts["joints"], f"{opt.mode} union")
        manifold = _trim(union, plan.slab, f"{opt.mode} solid cut to its end rings")
        lower = _volume_lower_bound(plan, parts)
    else:
        V = np.asarray(mesh.vertices, float) * scale_mm
        manifold = _truss_manifold(V, np.asarray(mesh.edges), opt.bar_radius_mm, opt.joint_radius_mm, opt.segments)
        lower = _volume_lower_bound(plan, {"joints": V})
    out = manifold.to_mesh64()
    tm = trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3].copy(), np.asarray(out.tri_verts).astype(np.int64),
                         process=False)
    solid = Solid(manifold, tm, opt.mode, plan.expected_genus, [], 0.0, opt, scale_mm)
    solid.checks = _checks(solid, mesh, scale_mm, plan, lower)
    failed = [c for c in solid.checks if not c.passed]
    if failed:
        raise VerificationError(f"{opt.mode} solid failed verification: "
                                + "; ".join(f"{c.name}: {c.value:.6g} (tolerance {c.tolerance:.6g})" for c in failed)
                                + _hint(opt.mode, failed))
    solid.seconds = time.perf_counter() - t0
    return solid


def _hint(mode, failed):
    if mode == "shell" or not any("genus" in c.name for c in failed):
        return ""
    if mode == "hinged":
        return "; panels that share no crease probably touch: try thinner panels (thickness_mm) or a larger scale"
    return "; bars or joints that share no vertex probably touch: try a smaller bar_radius_mm / joint_radius_mm"


def solid_checks(solid: Solid, mesh: FacetMesh, scale_mm=None) -> list:
    """Verification of a solid against its facet mesh, as named :class:`~cko.checks.Check` results.

    Parameters
    ----------
    solid : Solid
    mesh : cko.mesh.FacetMesh
        The mesh it was built from.
    scale_mm : float, optional
        Millimetres per design unit; default ``solid.scale_mm``.

    Returns
    -------
    list of Check
        In order: manifold3d status OK and non-empty; closed volume (trimesh
        ``is_volume``); one body; genus equal to ``solid.expected_genus``
        (manifold3d) and from trimesh's Euler characteristic ``1 - chi/2``;
        the surface never touches itself (no two vertices at one position,
        which an STL could not keep apart); volume positive and within
        rigorous bounds (at most the sum of the parts; at least the largest
        shell panel, the sum of the disjoint hinged panels or of the
        disjoint truss joints, inside the end cuts), relative violation;
        shell and hinged: volume equal to the Monte-Carlo quadrature of the
        parts' union within ``max(SOLID_VOLUME_RTOL, 6 x its standard-error
        bound)``; bounding box equal to the design's scaled bounding box to
        ``h`` plus ``SOLID_BBOX_ATOL_MM``, value the largest excursion outside
        ``[design - h, design]`` (low faces) and ``[design, design + h]``
        (high faces), mm, with ``h`` the half thickness (shell), ``hypot(t/2,
        PANEL_OVERHANG w)`` (hinged) or the joint radius (truss).

    Notes
    -----
    The crude reference ``area x t`` is not used for the shell: Kresling
    creases are folded so far (``alpha = 180 deg - |fold|`` down to a few
    degrees) that the two panels of a crease overlap over
    ``(t^2 / 4) cot(alpha / 2)`` per unit length, 7 % to 25 % of
    ``area x t`` on the paper's designs at 5 to 30 mm per unit, 50 % on a
    20 x 40 design at 10 mm.  The quadrature counts the overlaps
    exactly in expectation; its standard error is below 0.5 %, so the 3 %
    tolerance is six standard errors and still catches a wrong thickness, a
    lost group of panels or a union that filled a cavity.
    """
    scale_mm = solid.scale_mm if scale_mm is None else float(scale_mm)
    plan = _plan(mesh, scale_mm, solid.options)
    parts = {"joints": mesh.vertices} if plan.options.mode == "truss" else _parts(plan, mesh, scale_mm)
    return _checks(solid, mesh, scale_mm, plan, _volume_lower_bound(plan, parts))


def _checks(solid, mesh, scale_mm, plan, volume_lower):
    man, tm = solid.manifold, solid.mesh
    checks = []
    status_ok = man.status() == m3.Error.NoError and not man.is_empty()
    checks.append(Check("manifold3d status NoError and non-empty", status_ok, 0.0 if status_ok else 1.0, 0.0))
    is_volume = bool(tm.is_volume)
    checks.append(Check("closed volume (trimesh is_volume; 0 = yes)", is_volume, 0.0 if is_volume else 1.0, 0.0))
    bodies = len(man.decompose())
    checks.append(Check("one body (number of bodies - 1)", bodies == 1, bodies - 1, 0.0))
    genus = int(man.genus())
    checks.append(Check(f"genus equals {plan.expected_genus} (manifold3d; |genus - expected|)",
                        genus == plan.expected_genus, abs(genus - plan.expected_genus), 0.0))
    tg = 1 - int(tm.euler_number) / 2
    checks.append(Check(f"genus equals {plan.expected_genus} (trimesh 1 - euler/2; |genus - expected|)",
                        tg == plan.expected_genus, abs(tg - plan.expected_genus), 0.0))
    positions = np.asarray(tm.vertices)
    shared = len(positions) - len(np.unique(positions, axis=0))
    checks.append(Check("surface never touches itself (vertices sharing a position)", shared == 0, shared, 0.0))
    vol = float(man.volume())
    lo, hi = volume_lower, plan.volume_upper
    rel = max(lo - vol, vol - hi, 0.0) / hi if vol > 0 else math.inf
    bound_tol = 1e-9                                  # double-precision volumes of exact polytopes
    checks.append(Check("volume positive and within the union bounds (relative violation)",
                        vol > 0 and rel <= bound_tol, rel, bound_tol))
    if plan.bottom is not None:
        groups = [_prismatoids(plan.bottom, plan.top)] + ([_hulls_of(plan.joints)] if plan.joints else [])
        est, se, _ = _union_volume_quadrature(groups, plan.slab)
        err = abs(vol - est) / est
        vtol = max(tol.SOLID_VOLUME_RTOL, 6 * se / est)
        checks.append(Check("volume equals the quadrature of the parts' union (relative error)",
                            err <= vtol, err, vtol))
    dlo, dhi = _design_bbox(mesh, scale_mm)
    b = np.asarray(man.bounding_box(), float)
    blo, bhi = b[:3], b[3:]
    h = plan.half_thickness
    excursion = float(np.max(np.concatenate([blo - dlo, dlo - h - blo, dhi - bhi, bhi - dhi - h])))
    checks.append(Check(f"bounding box equals the design's within {h:.4g} mm (largest excursion, mm)",
                        excursion <= tol.SOLID_BBOX_ATOL_MM, excursion, tol.SOLID_BBOX_ATOL_MM))
    return checks


# ---------------------------------------------------------------------------- files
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
