"""3D-printable solids (cko.fabrication.solid): closed manifolds of the expected genus, size and volume; files; options.

Every property is measured here independently of ``Solid.checks`` (a fresh
trimesh of the manifold's mesh, genus from the mesh's own counts, bounding
box from the vertices, volume against bounds or models computed from the
facets), then the checks themselves are required to have passed.
"""

import dataclasses
import os
import re

import manifold3d as m3
import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

import cko
import cko.fabrication.exchange.stl
from common import PAPER_DESIGNS, random_tessellation
from cko import tolerances as tol
from cko.errors import FabricationError, VerificationError
from cko.design.mesh import facet_mesh
from cko.fabrication.solid import (
    PANEL_OVERHANG,
    SOLID_MODES,
    Solid,
    SolidOptions,
    make_solid,
    resolve_options,
    solid_checks,
    solid_parts,
)
from cko.fabrication.exchange.stl import can_write_3mf, write_solid
from cko.fabrication.solid.truss import _bar_frames, _truss_flat, _truss_stars
from cko.fabrication.solid.volume import (_VOLUME_SAMPLES, _VOLUME_SAMPLES_PILOT, _containing_counts, _hulls_of,
                                         _overlapping_boxes, _prismatoids, _sample_parts, _slab_ranges,
                                         _union_volume_quadrature, samples_for_tolerance)

PAPER = {
    # name: (spec, scale in mm per design unit)
    "fig10a-developable": ({"name": "h", "kind": "surface", "n": 10, "layers": 6, "developable": True,
                            "surface": {"implicit": "(z + 6)*rho - 54", "rho_range": [0.1, 50], "z": [0, 12]}},
                           8.0),
    "fig8a-hyperboloid": ({"name": "h8", "kind": "surface", "n": 10, "layers": 6, "developable": False,
                           "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}}, 6.0),
    "energy-bilayer": ({"name": "e", "kind": "energy", "n": 10,
                        "targets": [{"h1": 0.6, "h2": 0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0, "barrier": 5e-4}]},
                       30.0),
}


def _random_specs(count=3, seed=20240611, max_cells=150):
    """Surface designs with n in 4..40, layers in 1..20 (product capped for test time), three generator kinds."""
    rng = np.random.default_rng(seed)
    out = {}
    while len(out) < count:
        n, m = int(rng.integers(4, 41)), int(rng.integers(1, 21))
        if n * m > max_cells:
            continue
        kind = len(out) % 3
        if kind == 0:
            surface = {"radius": f"{rng.uniform(2, 5):.3f}*sqrt(1 + {rng.uniform(0.02, 0.2):.3f}*z**2)",
                       "z": [-3.0, 3.0]}
        elif kind == 1:
            surface = {"radius": f"{rng.uniform(3, 6):.3f} - {rng.uniform(0.05, 0.3):.3f}*z", "z": [0.0, 5.0]}
        else:
            surface = {"radius": f"{rng.uniform(0.3, 1.2):.3f}*sin(0.5*z) + {rng.uniform(3, 6):.3f}", "z": [-4.0, 4.0]}
        spec = {"name": f"r{len(out)}", "kind": "surface", "n": n, "layers": m, "developable": False,
                "surface": surface}
        out[f"random-{len(out)}-n{n}-m{m}"] = (spec, 10.0)
    return out


DESIGNS = {**PAPER, **_random_specs()}
_MESHES, _SOLIDS = {}, {}


def mesh_of(name):
    if name not in _MESHES:
        _MESHES[name] = facet_mesh(cko.solve(DESIGNS[name][0]).tessellation)
    return _MESHES[name]


def scale_for(name, mode):
    """The design's scale, doubled until the default hinge fits (sharp creases need large facets)."""
    scale, mesh = DESIGNS[name][1], mesh_of(name)
    if mode == "hinged":
        for _ in range(5):
            try:
                resolve_options(mesh, scale_mm=scale, options=SolidOptions(mode="hinged"))
                break
            except FabricationError:
                scale *= 2
    return scale


def solid_of(name, mode):
    if (name, mode) not in _SOLIDS:
        scale = scale_for(name, mode)
        _SOLIDS[name, mode] = (make_solid(mesh_of(name), scale_mm=scale, options=SolidOptions(mode=mode)), scale)
    return _SOLIDS[name, mode]


def expected_genus(mesh, mode):
    V, E, F = len(mesh.vertices), len(mesh.edges), len(mesh.faces)
    return E - V + 1 if mode == "truss" else 1 - (V - E + F)


def fresh_trimesh(solid):
    out = solid.manifold.to_mesh64()
    return trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts).astype(np.int64),
                           process=False)


def crease_angles(mesh, scale):
    """Length (mm) and angle between the faces (radians) of every crease, from the fold angles."""
    inner = np.isfinite(mesh.fold_angle)
    V = mesh.vertices * scale
    L = np.linalg.norm(V[mesh.edges[inner, 0]] - V[mesh.edges[inner, 1]], axis=1)
    return L, np.radians(180.0 - np.abs(mesh.fold_angle[inner]))


def facet_areas(mesh, scale):
    P = mesh.vertices[mesh.faces] * scale
    return 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)


# ---------------------------------------------------------------------------- every design, every mode
@pytest.mark.slow
@pytest.mark.parametrize("mode", SOLID_MODES)
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_solid_is_a_closed_manifold_of_the_expected_genus_size_and_volume(name, mode):
    mesh = mesh_of(name)
    solid, scale = solid_of(name, mode)
    assert isinstance(solid, Solid) and solid.mode == mode and solid.scale_mm == scale
    # manifold and closed
    assert solid.manifold.status() == m3.Error.NoError and not solid.manifold.is_empty()
    tm = fresh_trimesh(solid)
    assert tm.is_watertight and tm.is_winding_consistent and tm.is_volume
    assert len(solid.manifold.decompose()) == 1 and tm.body_count == 1
    # genus: the tube wall is a torus-like handlebody; the truss has one hole per independent cycle
    g = expected_genus(mesh, mode)
    if mode != "truss":
        assert g == 1
    assert solid.expected_genus == g
    assert solid.manifold.genus() == g
    assert 1 - tm.euler_number / 2 == g
    # bounding box: the design's, scaled, widened by at most the half thickness (truss: joint radius)
    V = mesh.vertices * scale
    o = solid.options
    h = {"shell": o.thickness_mm / 2, "truss": o.joint_radius_mm,
         "hinged": np.hypot(o.thickness_mm / 2, PANEL_OVERHANG * o.web_mm)}[mode]
    atol = tol.SOLID_BBOX_ATOL_MM
    lo, hi = tm.bounds
    assert np.all(lo <= V.min(0) + atol) and np.all(lo >= V.min(0) - h - atol)
    assert np.all(hi >= V.max(0) - atol) and np.all(hi <= V.max(0) + h + atol)
    # volume
    vol = solid.manifold.volume()
    assert vol > 0 and vol == pytest.approx(tm.volume, rel=1e-9)
    parts = solid_parts(mesh, scale_mm=scale, options=solid.options)
    total = sum(p.volume() for group in parts.values() for p in group)
    assert vol <= total * (1 + 1e-9)                         # a union is at most the sum of its parts
    if mode == "shell":
        # panels are right prisms, area x t in all; the two panels of a crease overlap in a wedge of
        # cross-section (t^2/4) cot(alpha/2) (exact away from the vertices, where the joints add a little)
        t = solid.options.thickness_mm
        full = facet_areas(mesh, scale).sum() * t
        L, alpha = crease_angles(mesh, scale)
        model = full - np.sum(L * t ** 2 / 4 / np.tan(alpha / 2))
        assert vol == pytest.approx(model, rel=0.12), (vol / model, vol / full)
    elif mode == "hinged":
        # the panels are disjoint, so the union holds all of their volume (inside the flat ends)
        z0, z1 = V[:, 2].min(), V[:, 2].max()
        panels = sum(p.trim_by_plane((0, 0, 1), z0).trim_by_plane((0, 0, -1), -z1).volume() for p in parts["panels"])
        assert panels <= vol
    else:
        # the joints are disjoint
        assert sum(p.volume() for p in parts["joints"]) < vol
    # and the solid's own checks all passed, including the volume quadrature for panels
    names = [c.name for c in solid.checks]
    assert all(c.passed for c in solid.checks), [c for c in solid.checks if not c.passed]
    assert any("genus" in n for n in names) and any("bounding box" in n for n in names)
    assert any("quadrature" in n for n in names) == (mode != "truss")


def test_solid_checks_recomputes_the_same_verdicts():
    mesh = mesh_of("fig8a-hyperboloid")
    solid, _ = solid_of("fig8a-hyperboloid", "hinged")
    again = solid_checks(solid, mesh)
    assert [(c.name, c.passed) for c in again] == [(c.name, c.passed) for c in solid.checks]
    assert all(c.passed for c in again)


def test_solids_are_in_millimetres():
    mesh = mesh_of("fig8a-hyperboloid")
    a = make_solid(mesh, scale_mm=5.0)
    b = make_solid(mesh, scale_mm=10.0)
    # same panel thickness, double the size: extents double up to the panel's half thickness
    ext_a, ext_b = np.ptp(a.mesh.bounds, axis=0), np.ptp(b.mesh.bounds, axis=0)
    assert np.allclose(ext_b - 2 * ext_a, 0, atol=2 * a.options.thickness_mm)
    assert ext_b[2] == pytest.approx(100.0, abs=1.2)          # z from -5 to 5 design units at 10 mm


# ---------------------------------------------------------------------------- hinged
def test_hinged_panels_touch_only_through_the_webs():
    name = "fig8a-hyperboloid"
    mesh = mesh_of(name)
    solid, scale = solid_of(name, "hinged")
    gap = solid.options.gap_mm
    parts = solid_parts(mesh, scale_mm=scale, options=solid.options)
    panels = parts["panels"]
    assert len(panels) == len(mesh.faces)
    # without the webs the solid falls apart into one body per facet
    alone = m3.Manifold.batch_boolean(panels, m3.OpType.Add)
    assert len(alone.decompose()) == len(mesh.faces)
    # panels that share a crease are at least the gap apart in 3D (not only in their planes)
    faces = [frozenset(f) for f in mesh.faces.tolist()]
    pairs = [(i, j) for i in range(len(faces)) for j in range(i + 1, len(faces)) if len(faces[i] & faces[j]) == 2]
    assert len(pairs) == int(np.sum(np.isfinite(mesh.fold_angle)))
    gaps = np.array([panels[i].min_gap(panels[j], 2 * gap) for i, j in pairs])
    assert gaps.min() >= gap - 1e-9
    assert gaps.min() <= gap + 1e-6          # and the panels go as close as allowed somewhere
    # the creases are sharp: an in-plane inset of g/2 would have made panels collide
    _, alpha = crease_angles(mesh, scale)
    t = solid.options.thickness_mm
    assert np.any(t / 2 / np.tan(alpha / 2) > gap / 2)
    # the webs (with the vertex joints) alone are one body, the tube wall's genus
    webs = m3.Manifold.batch_boolean(parts["webs"] + parts["joints"], m3.OpType.Add)
    assert len(webs.decompose()) == 1 and webs.genus() == 1
    # the joints fill the vertices of the web only: they stay clear of every panel
    assert min(j.min_gap(p, 2 * gap) for j in parts["joints"] for p in panels) > 0


def test_hinged_gap_too_large_is_refused_with_a_gap_that_fits():
    mesh = mesh_of("fig8a-hyperboloid")
    with pytest.raises(FabricationError, match=r"'gap_mm' = 3 is too large.*inradius") as info:
        make_solid(mesh, scale_mm=6.0, options=SolidOptions(mode="hinged", gap_mm=3.0))
    fits = float(re.search(r"gap_mm <= ([0-9.eE+-]+) fits", str(info.value)).group(1))
    assert 0.4 < fits < 3.0
    ok = SolidOptions(mode="hinged", gap_mm=0.98 * fits, web_mm=0.3, nozzle_mm=0.15)
    solid = make_solid(mesh, scale_mm=6.0, options=ok)
    assert solid.genus == 1
    with pytest.raises(FabricationError, match="'gap_mm'"):
        make_solid(mesh, scale_mm=6.0, options=SolidOptions(mode="hinged", gap_mm=1.05 * fits, web_mm=0.3,
                                                            nozzle_mm=0.15))


def test_hinged_refuses_panels_too_thick_for_any_gap_and_webs_as_wide_as_the_gap():
    mesh = mesh_of("fig8a-hyperboloid")
    with pytest.raises(FabricationError, match="no gap fits at thickness_mm = 20"):
        make_solid(mesh, scale_mm=6.0, options=SolidOptions(mode="hinged", thickness_mm=20.0))
    with pytest.raises(FabricationError, match="'web_mm' must be less than gap_mm"):
        make_solid(mesh, scale_mm=6.0, options=SolidOptions(mode="hinged", gap_mm=0.5, web_mm=0.6, nozzle_mm=0.3))


# ---------------------------------------------------------------------------- truss
def test_truss_genus_is_the_cycle_rank_and_the_radii_are_resolved():
    mesh = mesh_of("fig8a-hyperboloid")
    solid, scale = solid_of("fig8a-hyperboloid", "truss")
    assert solid.genus == len(mesh.edges) - len(mesh.vertices) + 1 == 121
    opt = solid.options
    P = mesh.vertices[mesh.faces] * scale
    a, b, c = (np.linalg.norm(P[:, i] - P[:, (i + 1) % 3], axis=1) for i in range(3))
    inradius = 2 * facet_areas(mesh, scale) / (a + b + c)
    assert opt.bar_radius_mm == pytest.approx(min(0.8, inradius.min() / 3))
    assert opt.joint_radius_mm == pytest.approx(1.5 * opt.bar_radius_mm)


@pytest.mark.slow
def test_truss_stars_stitch_into_the_union_of_all_parts():
    mesh = mesh_of("energy-bilayer")
    V, E = mesh.vertices * 30.0, mesh.edges
    frames, L = _bar_frames(V, E)
    stars = _truss_stars(V, E, frames, 0.5, 0.75, 12)
    flat = _truss_flat(V, E, frames, L, 0.5, 0.75, 12)
    assert stars.status() == m3.Error.NoError and stars.genus() == flat.genus() == len(E) - len(V) + 1
    assert stars.volume() == pytest.approx(flat.volume(), rel=1e-9)
    assert (stars - flat).volume() <= 1e-9 * flat.volume() and (flat - stars).volume() <= 1e-9 * flat.volume()


def test_truss_radius_too_large_is_refused():
    mesh = mesh_of("fig8a-hyperboloid")
    with pytest.raises(FabricationError, match=r"'bar_radius_mm' = 100 mm is too large.*inradius"):
        make_solid(mesh, scale_mm=6.0, options=SolidOptions(mode="truss", bar_radius_mm=100.0))
    with pytest.raises(FabricationError, match=r"'joint_radius_mm' = 50 mm is too large.*inradius"):
        make_solid(mesh, scale_mm=6.0, options=SolidOptions(mode="truss", bar_radius_mm=0.5, joint_radius_mm=50.0))


@pytest.mark.slow
def test_truss_bars_of_edges_that_share_no_vertex_must_not_touch():
    # 40 cells, 20 layers at 10 mm: valley creases of neighbouring cells pass within ~0.36 mm
    spec = {"name": "big", "kind": "surface", "n": 40, "layers": 20, "developable": False,
            "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}}
    mesh = facet_mesh(cko.solve(spec).tessellation)
    with pytest.raises(FabricationError, match=r"'bar_radius_mm' = 0.3 mm .* edges that share no vertex"):
        resolve_options(mesh, scale_mm=10.0, options=SolidOptions(mode="truss", bar_radius_mm=0.3))
    opt = resolve_options(mesh, scale_mm=10.0, options=SolidOptions(mode="truss", nozzle_mm=0.1))
    assert 0.1 < opt.bar_radius_mm < 0.3 * 0.8 / 2 * 1.6     # the default is clipped by that clearance
    # with a 0.4 mm nozzle those bars are too thin to print: refused with the scale that allows them
    with pytest.raises(FabricationError, match=r"thinner than 2 nozzle widths .* use scale_mm >= ") as info:
        resolve_options(mesh, scale_mm=10.0, options=SolidOptions(mode="truss"))
    scale = float(re.search(r"scale_mm >= ([0-9.]+)", str(info.value)).group(1))
    assert resolve_options(mesh, scale_mm=scale, options=SolidOptions(mode="truss")).bar_radius_mm >= 0.4
    with pytest.raises(FabricationError, match="thinner than 2 nozzle widths"):
        resolve_options(mesh, scale_mm=0.99 * scale, options=SolidOptions(mode="truss"))


def test_folded_flat_state_builds_a_shell_and_refuses_a_truss():
    # every layer folded flat (h2 = 0): creases at 180 degrees, edges of neighbouring layers on top of each other
    t = cko.solve(DESIGNS["fig8a-hyperboloid"][0]).tessellation
    mesh = facet_mesh(t, 2)
    shell = make_solid(mesh, scale_mm=6.0)
    assert shell.genus == 1 and all(c.passed for c in shell.checks)
    with pytest.raises(FabricationError, match="'bar_radius_mm': no bar radius fits"):
        make_solid(mesh, scale_mm=6.0, options=SolidOptions(mode="truss"))
    with pytest.raises(FabricationError, match="'gap_mm'.*creases folded up to 180.0 deg"):
        make_solid(mesh, scale_mm=6.0, options=SolidOptions(mode="hinged"))


# ---------------------------------------------------------------------------- skin edges crossing on the surface
def _depth(points, part):
    """Depth of points inside a convex manifold (distance to its nearest face plane; negative outside), mm."""
    eq = ConvexHull(np.asarray(part.to_mesh64().vert_properties)[:, :3]).equations
    return -np.max(np.asarray(points) @ eq[:, :3].T + eq[:, 3], axis=1)


def _ring_skin_crossings(mesh, scale, ring, n, half):
    """Where the inner skins (``-half`` along the normal) of two facets on one side of ring ``ring`` cross
    along the ring: ``(v, face_1, face_2, gap, point)`` per vertex of the ring and side, from the mesh alone."""
    V, F = mesh.vertices * scale, mesh.faces
    nrm = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    level = F // n
    out = []
    for other in (ring - 1, ring + 1):
        sides = [f for f in range(len(F)) if sorted(level[f]) in ([ring, ring, other], [other, ring, ring])]
        for v in range(ring * n, ring * n + n):
            (f1, f2) = [f for f in sides if v in F[f]]
            segs = []
            for f in (f1, f2):
                u = next(w for w in F[f] if w != v and w // n == ring)
                segs.append((V[v] - half * nrm[f], V[u] - V[v]))
            (a, da), (b, db) = segs
            # closest points of the two lines: a + s da = b + t db
            st = np.linalg.lstsq(np.stack([da, -db], axis=1), b - a, rcond=None)[0]
            pa, pb = a + st[0] * da, b + st[1] * db
            assert 0 < st[0] < 1 and 0 < st[1] < 1
            out.append((v, f1, f2, np.linalg.norm(pa - pb), (pa + pb) / 2))
    return out


@pytest.mark.parametrize("mode", ["shell", "hinged"])
def test_skin_edges_crossing_on_the_surface_are_cut_away(mode):
    # fig12b (energy trilayer, n = 8) at 40 mm: ring 2 folds by 4 degrees only, and the other way than ring 1,
    # so the wall's inner side is the crease's convex side there.  The inner skin edges of the two panels
    # (hinged: webs) on each side of a ring vertex lie in one plane (rotational symmetry) and cross exactly,
    # at a point no other part reaches: the union touched itself there (1 or 2 shared vertices).
    mesh = facet_mesh(cko.solve(PAPER_DESIGNS["fig12b"]).tessellation)
    scale, opt = 40.0, SolidOptions(mode=mode)
    t, half = opt.thickness_mm, (opt.thickness_mm if mode == "shell" else opt.web_mm) / 2
    crossings = _ring_skin_crossings(mesh, scale, 2, 8, half)
    assert len(crossings) == 16 and max(c[3] for c in crossings) < 1e-9        # exactly, both sides of the ring
    solid = make_solid(mesh, scale_mm=scale, options=opt)
    assert all(c.passed for c in solid.checks), [c for c in solid.checks if not c.passed]
    tm = fresh_trimesh(solid)
    assert tm.is_volume and len(np.unique(tm.vertices, axis=0)) == len(tm.vertices)
    assert len(np.unique(np.asarray(tm.vertices, np.float32), axis=0)) == len(tm.vertices)     # nor in an STL
    parts = solid_parts(mesh, scale_mm=scale, options=opt)
    prisms = parts["panels"] if mode == "shell" else parts["webs"]
    nf = len(mesh.faces)
    for v, f1, f2, _, p in crossings:
        # each crossing is cut away from one of its two prisms, and no other part holds it inside: without the
        # cut it was on the surface, now it is an ordinary point of the other prism's skin edge
        assert min(_depth([p], prisms[f1])[0], _depth([p], prisms[f2])[0]) < -1e-3 * half
        others = [q for f, q in enumerate(prisms) if f not in (f1, f2)] + parts["joints"] + \
            (parts["panels"] if mode == "hinged" else [])
        assert max(_depth([p], q)[0] for q in others) <= 1e-9
    # the cut prisms lie inside their facets' full prisms (within t/2 of the facets) and keep their facets' corners
    V = mesh.vertices * scale
    P = V[mesh.faces]
    nrm = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    cut = [f for f in range(nf) if prisms[f].num_vert() > 6]
    assert len(cut) == 16 and set(cut) <= {c[1] for c in crossings} | {c[2] for c in crossings}   # one per crossing
    for f in cut:
        full = m3.Manifold.hull_points(np.concatenate([P[f] - half * nrm[f], P[f] + half * nrm[f]]))
        X = np.asarray(prisms[f].to_mesh64().vert_properties)[:, :3]
        assert np.min(_depth(X, full)) >= -1e-9
        assert np.min(_depth(P[f], prisms[f])) >= -1e-9                 # the facet stays whole
        assert 0.99 * full.volume() < prisms[f].volume() < full.volume()
    # the bounding box is the design's, to the half thickness
    lo, hi = tm.bounds
    reach = t / 2 if mode == "shell" else np.hypot(t / 2, PANEL_OVERHANG * opt.web_mm)
    assert np.all(lo <= V.min(0) + 1e-9) and np.all(lo >= V.min(0) - reach - 1e-9)
    assert np.all(hi >= V.max(0) - 1e-9) and np.all(hi <= V.max(0) + reach + 1e-9)


@pytest.mark.slow
def test_random_energy_designs_never_touch_themselves():
    # random bistable tessellations (n 4..8, 1..4 layers): most have a ring folded the wall's inner side convex,
    # where the skin edges of neighbouring panels cross exactly (seed 1 touched itself in both modes before)
    cut = 0
    for seed in range(8):
        rng = np.random.default_rng(9000 + seed)
        n, m = int(rng.integers(4, 9)), int(rng.integers(1, 5))
        mesh = facet_mesh(random_tessellation(rng, n, m))
        for mode in ("shell", "hinged"):
            opt = SolidOptions(mode=mode)
            try:
                solid = make_solid(mesh, scale_mm=40.0, options=opt)
            except FabricationError:                        # a hinge too large for a sharp crease: refused
                assert mode == "hinged"
                continue
            assert all(c.passed for c in solid.checks), (seed, mode, [c for c in solid.checks if not c.passed])
            tm = fresh_trimesh(solid)
            assert tm.is_volume and len(np.unique(tm.vertices, axis=0)) == len(tm.vertices), (seed, mode)
            parts = solid_parts(mesh, scale_mm=40.0, options=opt)
            cut += sum(p.num_vert() > 6 for p in parts["panels" if mode == "shell" else "webs"])
    assert cut > 0                                          # the sweep exercises the corner cuts


# ---------------------------------------------------------------------------- volume quadrature
def _random_prisms(rng, count):
    base = rng.uniform(0, 10, (count, 1, 3)) + rng.normal(0, 3, (count, 3, 3))
    normal = np.cross(base[:, 1] - base[:, 0], base[:, 2] - base[:, 0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    t = rng.uniform(0.5, 3, (count, 1, 1))
    return base - normal[:, None] * t / 2, base + normal[:, None] * t / 2


@pytest.mark.slow
def test_volume_quadrature_matches_the_exact_union():
    rng = np.random.default_rng(5)
    bottom, top = _random_prisms(rng, 40)
    exact = m3.Manifold.batch_boolean([m3.Manifold.hull_points(p) for p in np.concatenate([bottom, top], 1)],
                                      m3.OpType.Add).volume()
    est, se, total = _union_volume_quadrature([_prismatoids(bottom, top)])
    assert total > 1.2 * exact                       # heavily overlapping
    assert abs(est - exact) <= 6 * se and abs(est - exact) <= tol.SOLID_VOLUME_RTOL * exact
    # general convex hulls (qhull) mixed with prismatoids, and a slab cut
    clouds = [rng.uniform(0, 10, (1, 3)) + rng.normal(0, 1.5, (9, 3)) for _ in range(15)]
    mixed = [m3.Manifold.hull_points(p) for p in np.concatenate([bottom, top], 1)] + \
        [m3.Manifold.hull_points(c) for c in clouds]
    cut = m3.Manifold.batch_boolean(mixed, m3.OpType.Add).trim_by_plane((0, 0, 1), 3.0).trim_by_plane((0, 0, -1), -7.0)
    est, se, _ = _union_volume_quadrature([_prismatoids(bottom, top), _hulls_of(clouds)], (3.0, 7.0))
    assert abs(est - cut.volume()) <= 6 * se and abs(est - cut.volume()) <= tol.SOLID_VOLUME_RTOL * cut.volume()
    # exact cases: disjoint copies add up, identical copies count once
    far = (bottom[:3] + np.arange(3)[:, None, None] * 100, top[:3] + np.arange(3)[:, None, None] * 100)
    est, _, total = _union_volume_quadrature([_prismatoids(*far)])
    assert est == pytest.approx(total, rel=1e-12)
    twice = _prismatoids(np.concatenate([bottom[:1], bottom[:1]]), np.concatenate([top[:1], top[:1]]))
    est, _, total = _union_volume_quadrature([twice])
    assert est == pytest.approx(total / 2, rel=1e-12)


@pytest.mark.slow
def test_the_pilot_sized_quadrature_keeps_the_checks_tolerance_and_meets_the_exact_union():
    """The solid check draws samples_for_tolerance(...) samples after a pilot: 6 standard-error bounds within
    SOLID_VOLUME_RTOL, so the check is as strict as with all samples, and the estimate meets the exact union."""
    rng = np.random.default_rng(11)
    for count in (10, 40, 120):
        bottom, top = _random_prisms(rng, count)
        groups = [_prismatoids(bottom, top)]
        exact = m3.Manifold.batch_boolean([m3.Manifold.hull_points(p) for p in np.concatenate([bottom, top], 1)],
                                          m3.OpType.Add).volume()
        pilot, _, total = _union_volume_quadrature(groups, samples=_VOLUME_SAMPLES_PILOT, seed=1)
        n = samples_for_tolerance(total, pilot, tol.SOLID_VOLUME_RTOL)
        est, se, _ = _union_volume_quadrature(groups, samples=n)
        if n < _VOLUME_SAMPLES:                                  # sized: the bound fits the tolerance
            assert 6 * se / est <= tol.SOLID_VOLUME_RTOL, (count, n)
        assert abs(est - exact) <= 6 * se and abs(est - exact) <= max(tol.SOLID_VOLUME_RTOL, 6 * se / est) * exact


def test_containing_counts_equal_testing_every_sample_of_every_candidate_pair():
    """_containing_counts visits only the samples in one axis slab of each candidate box (_slab_ranges, sorted
    ranges) and drops those outside a plane by a rounding margin: its counts equal, bitwise, those of testing
    every sample of every candidate pair against the box and all half-spaces, with samples on shared faces,
    edges and corners (coordinates equal to box bounds)."""
    rng = np.random.default_rng(3)
    rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    # prisms tiling a 4 x 4 x 2 grid of unit cubes (two per cube, faces shared exactly), rotated; random ones
    ij = np.array([(i, j, h) for i in range(4) for j in range(4) for h in range(2)], float)
    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 1, 0], [0, 1, 0], [1, 0, 0]]], float)
    bottom = (ij[:, None, None] + tri[None]).reshape(-1, 3, 3)
    bottom, top = bottom @ rot.T, (bottom + [0, 0, 1]) @ rot.T
    rb = rng.uniform(0, 4, (20, 1, 3)) + rng.normal(0, 1, (20, 3, 3))
    normal = np.cross(rb[:, 1] - rb[:, 0], rb[:, 2] - rb[:, 0])
    normal = normal / np.linalg.norm(normal, axis=1)[:, None] * rng.uniform(0.2, 1, (20, 1))
    bottom, top = np.concatenate([bottom, rb - normal[:, None]]), np.concatenate([top, rb + normal[:, None]])
    clouds = [rng.uniform(0, 4, (1, 3)) + rng.normal(0, 0.7, (9, 3)) for _ in range(8)]
    clouds += [np.array([[1, 1, 0], [3, 1, 0], [1, 3, 0], [1, 1, 2], [3, 3, 2]], float) @ rot.T]   # grid corners
    groups = [_prismatoids(bottom, top), _hulls_of(clouds)]
    base = np.cumsum([0] + [len(g.volumes) for g in groups])
    G = base[-1]
    n_i = rng.integers(8, 40, G)
    pts, lo, hi = _sample_parts(groups, base, n_i, rng)
    # and every part's corners and edge midpoints: on the faces, edges and corners of its neighbours
    own = np.repeat(np.arange(G), n_i)
    corners = np.concatenate([g.tets[g.tet_volumes > 0].reshape(-1, 3) for g in groups])
    whose = np.concatenate([np.repeat(np.arange(b0, b1), 4 * (g.tet_volumes > 0).sum(axis=1))
                            for g, b0, b1 in zip(groups, base[:-1], base[1:])])
    mid = (corners + np.roll(corners, 1, axis=0)) / 2
    extra = np.concatenate([corners, mid[np.r_[False, whose[1:] == whose[:-1]]]])
    extra_own = np.concatenate([whose, whose[1:][whose[1:] == whose[:-1]]])
    o = np.argsort(np.concatenate([own, extra_own]), kind="stable")
    pts, n_i = np.concatenate([pts, extra])[o], n_i + np.bincount(extra_own, minlength=G)
    pi, pj = _overlapping_boxes(lo, hi)
    # the slabs: exactly the samples of pi inside pj's box along the axis taken
    start = np.cumsum(n_i) - n_i
    order, axis, first, count = _slab_ranges(np.repeat(np.arange(G), n_i), pts, lo, hi, pi, pj)
    for q in range(len(pi)):
        s = np.arange(start[pi[q]], start[pi[q]] + n_i[pi[q]])
        a, x = axis[q], pts[s, axis[q]]
        want = s[(x >= lo[pj[q], a]) & (x <= hi[pj[q], a])]
        assert np.array_equal(np.sort(order[a, first[q]:first[q] + count[q]]), want), q
    ties = sum(np.isin(pts[:, a], np.concatenate([lo[:, a], hi[:, a]])).sum() for a in range(3))
    assert ties > 100                                       # coordinates equal to box bounds
    # the counts: every sample of every candidate pair tested
    reps = n_i[pi]
    s = np.repeat(start[pi], reps) + np.arange(reps.sum()) - np.repeat(np.cumsum(reps) - reps, reps)
    j = np.repeat(pj, reps)
    ref = np.ones(len(pts))
    on_face = 0
    for gi, g in enumerate(groups):
        m = (j >= base[gi]) & (j < base[gi + 1])
        x, part = pts[s[m]], j[m] - base[gi]
        d = np.einsum("spx,sx->sp", g.normals[part], x)
        inside = np.all(d <= g.offsets[part], axis=1) & np.all((x >= lo[j[m]]) & (x <= hi[j[m]]), axis=1)
        on_face += int(np.sum(np.any(np.abs(d - g.offsets[part]) <= tol.SOLID_DESIGN_CONTACT_RTOL, axis=1) & inside))
        np.add.at(ref, s[m][inside], 1.0)
    assert on_face > 100 and ref.max() >= 4                 # samples on shared faces, and deep overlaps
    assert np.array_equal(_containing_counts(groups, base, n_i, pts, lo, hi, pi, pj), ref)


# ---------------------------------------------------------------------------- files
@pytest.mark.parametrize("mode", SOLID_MODES)
def test_stl_is_written_in_mm_reread_and_closed(tmp_path, mode):
    solid, _ = solid_of("energy-bilayer", mode)
    paths = write_solid(solid, tmp_path, stem="part").paths
    assert paths[0] == os.path.join(tmp_path, "part.stl")
    assert can_write_3mf()                                   # lxml and networkx are dependencies
    assert sorted(os.listdir(tmp_path)) == ["part.3mf", "part.stl"] and len(paths) == 2
    scene = trimesh.load(paths[1])                          # 3MF carries its unit: millimetres
    (part,) = scene.geometry.values()
    assert part.is_volume and np.allclose(part.bounds, solid.mesh.bounds, atol=1e-4)
    assert scene.units == "millimeter"
    F = len(solid.mesh.faces)
    size = os.path.getsize(paths[0])
    assert (size - 84) % 50 == 0 and F - 4 <= (size - 84) // 50 <= F      # binary STL, float32-collapsed slivers
    back = trimesh.load_mesh(paths[0])
    assert len(back.faces) == (size - 84) // 50 and back.is_volume
    assert np.allclose(back.bounds, solid.mesh.bounds, atol=1e-4)
    assert back.volume == pytest.approx(solid.volume, rel=1e-5)


def test_write_solid_never_leaves_a_bad_file_under_the_final_name(tmp_path, monkeypatch):
    solid, _ = solid_of("energy-bilayer", "shell")
    (tmp_path / "model.stl").write_bytes(b"previous")
    broken = dataclasses.replace(solid, mesh=trimesh.Trimesh(solid.mesh.vertices, solid.mesh.faces[1:],
                                                             process=False))
    with pytest.raises(VerificationError, match="not a closed volume"):
        write_solid(broken, tmp_path)
    assert os.listdir(tmp_path) == ["model.stl"]
    assert (tmp_path / "model.stl").read_bytes() == b"previous"
    # a file that fails its re-read check is removed, the previous file stays
    real = cko.fabrication.exchange.stl._verify_file

    def truncating(path, *args):
        with open(path, "r+b") as f:
            f.truncate(os.path.getsize(path) - 50)            # lose the last triangle
            f.seek(80)
            f.write(np.uint32(len(solid.mesh.faces) - 1).tobytes())
        return real(path, *args)

    monkeypatch.setattr(cko.fabrication.exchange.stl, "_verify_file", truncating)
    with pytest.raises(VerificationError, match="failed verification: .*triangles instead of"):
        write_solid(solid, tmp_path)
    assert os.listdir(tmp_path) == ["model.stl"]              # no temporary file left behind
    assert (tmp_path / "model.stl").read_bytes() == b"previous"
    with pytest.raises(FabricationError, match="does not exist"):
        write_solid(solid, tmp_path / "missing")


# ---------------------------------------------------------------------------- options and inputs
@pytest.mark.parametrize("kwargs, message", [
    ({"thickness_mm": -1}, "solid option 'thickness_mm' must be positive, got -1"),
    ({"thickness_mm": 0.0}, "'thickness_mm' must be positive, got 0.0"),
    ({"thickness_mm": True}, "'thickness_mm' must be positive, got True"),
    ({"thickness_mm": "1.2"}, "'thickness_mm' must be positive, got '1.2'"),
    ({"gap_mm": float("nan")}, "'gap_mm' must be positive, got nan"),
    ({"gap_mm": float("inf")}, "'gap_mm' must be positive, got inf"),
    ({"web_mm": -0.4}, "'web_mm' must be positive"),
    ({"mode": "hinged", "web_mm": 1.2}, "'web_mm' must be less than thickness_mm = 1.2, got 1.2"),
    ({"bar_radius_mm": 0}, "'bar_radius_mm' must be positive, got 0"),
    ({"joint_radius_mm": -2.0}, "'joint_radius_mm' must be positive"),
    ({"bar_radius_mm": 1.0, "joint_radius_mm": 0.5}, "'joint_radius_mm' must be at least bar_radius_mm = 1"),
    ({"segments": 2}, "'segments' must be an integer >= 3, got 2"),
    ({"segments": 8.0}, "'segments' must be an integer >= 3, got 8.0"),
    ({"mode": "solid"}, "'mode' must be one of 'shell', 'hinged', 'truss', got 'solid'"),
])
def test_options_are_validated(kwargs, message):
    with pytest.raises(FabricationError, match=re.escape(message)):
        SolidOptions(**kwargs)


def test_defaults_are_the_conventions_starting_points():
    o = SolidOptions()
    assert (o.mode, o.thickness_mm, o.gap_mm, o.web_mm, o.segments, o.nozzle_mm) == ("shell", 1.2, 1.2, 0.8, 16, 0.4)
    assert SolidOptions(nozzle_mm=0.25).web_mm == 0.5 and SolidOptions(nozzle_mm=0.25).gap_mm == 0.75
    assert o.bar_radius_mm is None and o.joint_radius_mm is None


@pytest.mark.parametrize("scale", [0, -5.0, float("nan"), "10"])
def test_scale_must_be_positive(scale):
    with pytest.raises(FabricationError, match="'scale_mm' must be positive"):
        make_solid(mesh_of("energy-bilayer"), scale_mm=scale)


def test_malformed_meshes_are_refused():
    mesh = mesh_of("energy-bilayer")
    fold = mesh.fold_angle.copy()
    fold[np.flatnonzero(mesh.kind == 1)[0]] = np.nan
    with pytest.raises(FabricationError, match="NaN fold angle but bounds 2 face"):
        make_solid(dataclasses.replace(mesh, fold_angle=fold), scale_mm=30.0)
    with pytest.raises(FabricationError, match="missing from the edge list"):
        make_solid(dataclasses.replace(mesh, edges=mesh.edges[1:], kind=mesh.kind[1:],
                                       fold_angle=mesh.fold_angle[1:]), scale_mm=30.0)
    flat = mesh.vertices.copy()
    flat[:, 2] = 0.0
    flat[:, :2] = 0.0
    with pytest.raises(FabricationError, match="degenerate"):
        make_solid(dataclasses.replace(mesh, vertices=flat), scale_mm=30.0)


def test_a_failed_check_is_an_error(monkeypatch):
    monkeypatch.setattr(tol, "SOLID_BBOX_ATOL_MM", -1.0)
    with pytest.raises(VerificationError, match="shell solid failed verification: bounding box"):
        make_solid(mesh_of("energy-bilayer"), scale_mm=30.0)


def test_every_part_is_made_at_double_precision():
    # manifold3d 4 makes hulls and spheres at float precision (1.2e-7 of their size); the union of the hinged
    # webs of rng 9001 then left 5 inverted slivers (6 bodies).  Every part must carry double precision.
    rng = np.random.default_rng(9001)
    n, m = int(rng.integers(4, 9)), int(rng.integers(1, 5))
    mesh = facet_mesh(random_tessellation(rng, n, m))
    for mode in ("shell", "hinged", "truss"):
        parts = solid_parts(mesh, scale_mm=40.0, options=SolidOptions(mode=mode))
        for kind, group in parts.items():
            for p in group:
                if hasattr(p, "get_precision"):                  # manifold3d >= 4: relative precision
                    assert p.get_precision() <= tol.SOLID_RELATIVE_PRECISION, (mode, kind)
                else:                        # manifold3d 3: absolute tolerance, mm, ~1e-12 of the coordinates
                    assert p.get_tolerance() <= 1e-9 * float(np.max(np.abs(p.bounding_box()))), (mode, kind)
    solid = make_solid(mesh, scale_mm=40.0, options=SolidOptions(mode="hinged"))
    assert len(solid.manifold.decompose()) == 1 and solid.manifold.genus() == solid.expected_genus
    assert all(b.volume() > 0 for b in solid.manifold.decompose())


def test_the_3mf_object_is_named_after_the_design(tmp_path):
    import zipfile
    from xml.etree import ElementTree

    solid, _ = solid_of("energy-bilayer", "shell")
    name = "vase & <co> \u00e9"                              # escaped in the XML, read back as given
    write_solid(solid, tmp_path, name=name)
    with zipfile.ZipFile(tmp_path / "model.3mf") as z:
        root = ElementTree.fromstring(z.read("3D/3dmodel.model"))
    objects = [e for e in root.iter() if e.tag.endswith("}object")]
    assert [e.get("name") for e in objects] == [name]        # not trimesh's "geometry_0"
    assert list(trimesh.load(tmp_path / "model.3mf").geometry) == [name]
    # through cko fabricate: the design's name
    t = cko.solve({"name": "bilayer", "kind": "energy", "n": 8,
                   "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}, {"h1": 0.6, "h2": 0.2, "barrier": 2e-3}]}
                  ).tessellation
    cko.fabricate_design(t, tmp_path / "fab", name="bilayer",
                         options=cko.FabricationOptions(scale_mm=40.0, solid="shell"))
    with zipfile.ZipFile(tmp_path / "fab" / "model.3mf") as z:
        root = ElementTree.fromstring(z.read("3D/3dmodel.model"))
    assert [e.get("name") for e in root.iter() if e.tag.endswith("}object")] == ["bilayer"]


@pytest.mark.parametrize("damage", ["renamed", "unnamed", "doubled"])
def test_the_3mf_re_read_refuses_an_object_not_named_after_the_design(tmp_path, damage):
    """The written 3MF's re-read (trimesh's reader) refuses an object renamed, without its name, or a second
    object (a named check of its own, naming what it found)."""
    import re
    import zipfile

    from cko.fabrication.exchange.stl import _verify_file

    solid, _ = solid_of("energy-bilayer", "shell")
    write_solid(solid, tmp_path, name="vase", kinds=("3mf",))
    path = tmp_path / "model.3mf"
    bounds = np.asarray(solid.mesh.bounds)
    checks = _verify_file(str(path), "3mf", len(solid.mesh.faces), bounds, "vase")
    assert [c.name for c in checks if "named after" in c.name]
    with zipfile.ZipFile(path) as z:
        parts = {n: z.read(n) for n in z.namelist()}
    model = parts["3D/3dmodel.model"].decode()
    if damage == "renamed":
        model = model.replace('name="vase"', 'name="other"')
    elif damage == "unnamed":
        model = model.replace(' name="vase"', "")
    else:
        obj = re.search(r"<object .*?</object>", model, re.S).group(0)
        model = model.replace(obj, obj + obj.replace('id="1"', 'id="2"')).replace(
            '<item objectid="1"/>', '<item objectid="1"/><item objectid="2"/>')
    parts["3D/3dmodel.model"] = model.encode()
    with zipfile.ZipFile(path, "w") as z:
        for n, data in parts.items():
            z.writestr(n, data)
    triangles = len(solid.mesh.faces) * (2 if damage == "doubled" else 1)
    with pytest.raises(VerificationError, match="instead of one named 'vase'"):
        _verify_file(str(path), "3mf", triangles, bounds, "vase")


# ---------------------------------------------------------------------------- printable: a flat foot, nozzle widths
def _section_area(tm, z):
    """Area of the cross-section of the trimesh ``tm`` at height ``z``, mm^2 (trimesh and shapely, not manifold3d)."""
    import functools

    import shapely

    section = tm.section(plane_origin=[0.0, 0.0, z], plane_normal=[0.0, 0.0, 1.0])
    loops = [shapely.Polygon(np.asarray(loop)[:, :2]) for loop in section.discrete]
    return float(functools.reduce(shapely.symmetric_difference, loops).area)   # even-odd: holes are holes


@pytest.mark.parametrize("name", ["fig8a-hyperboloid", "energy-bilayer"])
def test_a_truss_stands_on_a_flat_foot_that_holds_the_first_layer(name):
    from cko.fabrication.solid.options import FIRST_LAYER_MIN_AREA_MM2, FIRST_LAYER_MM
    from cko.fabrication.solid.truss import _truss_manifold
    from cko.fabrication.solid.verify import first_layer_contact

    solid, scale = solid_of(name, "truss")
    mesh = mesh_of(name)
    V = mesh.vertices * scale
    lo, hi = solid.mesh.bounds
    assert lo[2] == pytest.approx(V[:, 2].min(), abs=1e-9) and hi[2] == pytest.approx(V[:, 2].max(), abs=1e-9)
    # the bottom ring's bars cut along their axes: a strip 2 sqrt(rb^2 - z^2) wide under every bottom-ring bar
    rb, z = solid.options.bar_radius_mm, FIRST_LAYER_MM / 2
    ring = np.flatnonzero(np.abs(V[:, 2] - V[:, 2].min()) < 1e-9)
    E = mesh.edges[np.isin(mesh.edges, ring).all(axis=1)]
    strips = float(np.sum(np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1))) * 2 * np.sqrt(rb ** 2 - z ** 2)
    area = _section_area(solid.mesh, lo[2] + z)
    assert area >= 0.9 * strips                                   # the joints and crease bars add, overlaps take
    contact = first_layer_contact(solid.manifold, solid.options.nozzle_mm)
    assert FIRST_LAYER_MIN_AREA_MM2 <= contact <= area * (1 + 1e-6)
    check = [c for c in solid.checks if c.name.startswith("first layer")]
    assert len(check) == 1 and check[0].passed and check[0].value == pytest.approx(contact)
    # the truss as it was, standing on its joints' spheres, fails that check
    uncut = _truss_manifold(V, mesh.edges, rb, solid.options.joint_radius_mm, solid.options.segments)
    assert first_layer_contact(uncut, solid.options.nozzle_mm) < FIRST_LAYER_MIN_AREA_MM2


def test_printed_features_are_at_least_two_nozzle_widths():
    mesh = mesh_of("fig8a-hyperboloid")
    with pytest.raises(FabricationError, match=r"'thickness_mm' = 0.6 mm is thinner than 2 nozzle widths "
                                               r"\(0.8 mm at nozzle_mm = 0.4\).*use thickness_mm >= 0.8"):
        resolve_options(mesh, scale_mm=6.0, options=SolidOptions(thickness_mm=0.6))
    resolve_options(mesh, scale_mm=6.0, options=SolidOptions(thickness_mm=0.6, nozzle_mm=0.3))
    with pytest.raises(FabricationError, match=r"'web_mm' = 0.4 mm is thinner than 2 nozzle widths"):
        resolve_options(mesh, scale_mm=24.0, options=SolidOptions(mode="hinged", web_mm=0.4))
    with pytest.raises(FabricationError, match=r"'bar_radius_mm' = 0.3 mm makes bars thinner than 2 nozzle "
                                               r"widths \(0.8 mm across.*use bar_radius_mm >= 0.4"):
        resolve_options(mesh, scale_mm=6.0, options=SolidOptions(mode="truss", bar_radius_mm=0.3))
    for bad in (0, -0.4, "0.4", float("nan")):
        with pytest.raises(FabricationError, match="'nozzle_mm'"):
            SolidOptions(nozzle_mm=bad)
