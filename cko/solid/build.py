"""Building a solid: the plan of its parts, the booleans and the verification.

:func:`make_solid` plans the parts (:func:`_plan`: options checked against the
design, prismatoids and joints, or the truss radii), unions them and verifies
the result (:func:`solid_checks`) before it is returned; a failed check is an
error (:class:`~cko.errors.VerificationError`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from numbers import Real

import numpy as np
import trimesh

from .. import tolerances as tol
from ..errors import FabricationError, VerificationError
from ..mesh import FacetMesh
from .facets import _corner_cuts, _end_slab, _facets, _vertex_joint_points
from .hinged import _hinged_parts
from .manifolds import _hull, _hulls, _sphere, _trim, _union
from .options import PANEL_OVERHANG, Solid, SolidOptions
from .truss import _bar, _bar_circles, _bar_frames, _truss_manifold, _truss_radii
from .verify import _checks
from .volume import _part_groups


@dataclass(frozen=True)
class _Plan:
    """Everything about a solid but the booleans: its parts and what the checks expect."""

    options: SolidOptions           # truss radii resolved
    expected_genus: int
    half_thickness: float           # mm: how far the solid may reach past the design's bounding box
    bottom: np.ndarray | None       # (G, 3, 3) prism parts (shell: panels; hinged: panels then webs), uncut
    top: np.ndarray | None
    n_panels: int
    joints: list                    # shell, hinged: point sets of the vertex joints
    slab: tuple | None              # shell, hinged: the solid is cut to z0 <= z <= z1 (flat ends)
    volume_upper: float             # sum of the parts' volumes, mm^3
    cut: dict                       # shell, hinged: prism index -> points of the prism with corners cut (facets.py)
    groups: list                    # shell, hinged: the parts (cut) as quadrature groups, for the volume check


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
        slab = _end_slab(mesh, scale_mm)
        first = 0 if opt.mode == "shell" else n_panels            # the facet prisms: shell panels, hinged webs
        uncut = _part_groups(bottom, top, {}, joints)
        cut = _corner_cuts(bottom, top, np.asarray(mesh.faces), first, half, uncut, slab,
                           tol.SOLID_SKIN_CROSSING_RTOL * half)
        groups = _part_groups(bottom, top, cut, joints) if cut else uncut     # shared with the volume check
        upper = float(sum(g.volumes.sum() for g in groups))
        reach = opt.thickness_mm / 2 if opt.mode == "shell" else math.hypot(opt.thickness_mm / 2,
                                                                             PANEL_OVERHANG * opt.web_mm)
        return _Plan(opt, 1 - chi, reach, bottom, top, n_panels, joints, slab, upper, cut, groups)
    rb, rj = _truss_radii(fc, V, E, opt)
    opt = SolidOptions(mode="truss", thickness_mm=opt.thickness_mm, gap_mm=opt.gap_mm, web_mm=opt.web_mm,
                       bar_radius_mm=rb, joint_radius_mm=rj, segments=opt.segments)
    L = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)
    bars = 0.5 * opt.segments * rb ** 2 * math.sin(2 * math.pi / opt.segments) * float(np.sum(L))
    joints = float(_sphere(rj, opt.segments).volume()) * len(V)
    return _Plan(opt, len(E) - len(V) + 1, max(rb, rj), None, None, 0, [], None, bars + joints, {}, [])


def _volume_lower_bound(plan, parts):
    """A rigorous lower bound on the union's volume, mm^3: disjoint parts inside it.

    Hinged: the panels (pairwise at least the gap apart), cut to the slab;
    truss: the joints (``2 r_j`` below the shortest edge and the clearances
    of :func:`_truss_radii`); shell: the largest panel cut to the slab.
    """
    opt = plan.options
    if opt.mode == "truss":
        return float(_sphere(opt.joint_radius_mm, opt.segments).volume()) \
            * len(parts["joints"])
    # only the panels reaching past an end plane are cut (a cut copy of any other is the panel itself)
    cut = [_trim(p, plan.slab, "panel").volume() if _crosses(p, plan.slab) else p.volume() for p in parts["panels"]]
    return float(np.sum(cut)) if opt.mode == "hinged" else float(np.max(cut))


def _crosses(man, slab):
    """Whether ``man`` reaches below ``z0`` or above ``z1`` of ``slab`` (None: no slab, False)."""
    if slab is None:
        return False
    box = man.bounding_box()
    return box[2] < slab[0] or box[5] > slab[1]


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
        what = "panel" if opt.mode == "shell" else "panel or web"
        prisms = _hulls(plan.bottom, plan.top, what)
        for i, pts in plan.cut.items():
            prisms[i] = _hull(pts, f"{what} {i} (corners cut)")
        joints = [_hull(p, f"joint {i}")
                  for i, p in enumerate(plan.joints)]
        out = {"panels": prisms[:plan.n_panels], "joints": joints}
        if opt.mode == "hinged":
            out["webs"] = prisms[plan.n_panels:]
        return out
    V = np.asarray(mesh.vertices, float) * scale_mm
    frames, _ = _bar_frames(V, np.asarray(mesh.edges))
    circle = _bar_circles(frames, opt.bar_radius_mm, opt.segments)
    sphere = _sphere(opt.joint_radius_mm, opt.segments)
    return {"bars": [_bar(f[:, 3], f[:, 2], c, 1, "bar") for f, c in zip(frames, circle)],
            "joints": [sphere.translate(tuple(v)) for v in V]}


def solid_parts(mesh: FacetMesh, *, scale_mm, options: SolidOptions = SolidOptions()) -> dict:
    """The convex parts whose union :func:`make_solid` builds, in mm (before the shell's or hinge's end cut).

    Returns
    -------
    dict of str to list of manifold3d.Manifold
        Shell: ``"panels"`` (one per facet, face order; a few with a corner
        cut back where two skin edges would cross on the surface, see
        :mod:`~cko.solid.facets`) and ``"joints"`` (at the vertices whose
        facets are not coplanar); hinged: ``"panels"``, ``"webs"`` (one each
        per facet; the webs' corners cut as the shell panels') and
        ``"joints"``; truss: ``"bars"`` (edge order, unsplit) and
        ``"joints"`` (vertex order).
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
