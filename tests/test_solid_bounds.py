"""The panel thickness that fits a shell or hinged solid: refused above its limit, built and verified below it.

The limit (:func:`cko.fabrication.solid.build._touching_thickness`,
:data:`cko.tolerances.SOLID_THICKNESS_CLEARANCE_FRACTION`) is read from the
refusal's own advice, then every thickness up to it is fabricated and must
pass its verification, and a little more is refused (a FabricationError, exit
2, never a failed verification).
"""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from common import PAPER_DESIGNS, random_tessellation

import cko
from cko import tolerances as tol
from cko.errors import FabricationError
from cko.design.mesh import facet_mesh
from cko.fabrication.solid import SolidOptions, make_solid, resolve_options
from cko.fabrication.solid.build import _prism_contact
from cko.fabrication.solid.facets import _facets

SMALL = {"name": "small", "kind": "energy", "n": 6,
         "targets": [{"h1": 0.6, "h2": 0.0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0.0, "barrier": 5e-4}]}
BISTABLE = {"name": "bistable", "kind": "energy", "n": 6, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}
FITS = re.compile(r"thickness_mm <= ([0-9.e+-]+) fits")
SCALE = re.compile(r"scale_mm >= ([0-9.e+-]+) fits this thickness")
_MESHES = {}
ROOT = Path(__file__).resolve().parents[1]


def mesh_of(name, states=1):
    if (name, states) not in _MESHES:
        if name.startswith("random-"):
            rng = np.random.default_rng(int(name.split("-")[1]))
            n, m = int(rng.integers(3, 9)), int(rng.integers(1, 5))
            t = random_tessellation(rng, n, m)
        else:
            t = cko.solve({"small": SMALL, "bistable": BISTABLE}.get(name) or PAPER_DESIGNS[name]).tessellation
        _MESHES[name, states] = facet_mesh(t, states)
    return _MESHES[name, states]


def options(mode, t):
    # the geometric limits, whatever the printer: a fine nozzle (resin), so that no thickness is refused as
    # thinner than two nozzle widths; the gap and web of the FDM defaults before nozzle_mm
    return SolidOptions(mode=mode, thickness_mm=t, gap_mm=0.8, web_mm=min(0.4, t / 2), nozzle_mm=0.01)


def refusal(mesh, scale, mode, t):
    with pytest.raises(FabricationError) as e:
        resolve_options(mesh, scale_mm=scale, options=options(mode, t))
    msg = str(e.value)
    assert "\n" not in msg and len(msg) <= 400 and not re.search(r"(?<![\w.])-\d", msg), msg
    return msg


def assert_built(mesh, scale, mode, t):
    solid = make_solid(mesh, scale_mm=scale, options=options(mode, t))
    assert solid.genus == 1 and all(c.passed for c in solid.checks), (t, [c for c in solid.checks if not c.passed])


# ---------------------------------------------------------------------------- the case
@pytest.mark.parametrize("name", ["small", "bistable"])
def test_a_shell_thicker_than_the_tube_is_refused_with_a_thickness_and_a_scale_that_fit(name):
    mesh = mesh_of(name)
    msg = refusal(mesh, 40.0, "shell", 20.0)
    assert msg.startswith("solid option 'thickness_mm' = 20 is too large for this design at this scale: ")
    fits, scale = float(FITS.search(msg).group(1)), float(SCALE.search(msg).group(1))
    assert 1.2 < fits < 20 and 40 < scale
    assert_built(mesh, 40.0, "shell", fits)                                    # the advice works ...
    assert_built(mesh, scale, "shell", 20.0)
    refusal(mesh, 40.0, "shell", 1.01 * fits)                                  # ... and is the limit
    refusal(mesh, 0.99 * scale, "shell", 20.0)
    # the same advice from any thickness above the limit: it is the design's, not the request's
    assert float(FITS.search(refusal(mesh, 40.0, "shell", 1e4)).group(1)) == fits


# ---------------------------------------------------------------------------- below the limit: built
SHELL_DESIGNS = [*PAPER_DESIGNS, "small", "bistable", "random-11", "random-17", "random-23", "random-42"]


@pytest.mark.slow
@pytest.mark.parametrize("name", SHELL_DESIGNS)
def test_every_shell_thickness_up_to_the_limit_is_built_and_verified(name):
    # random-11, -23: n = 3, the panels reach the tube's axis first; the others: panels that share no vertex
    scale = PAPER_DESIGNS[name]["fabrication"]["scale_mm"] if name in PAPER_DESIGNS else 40.0
    mesh = mesh_of(name)
    limit = float(FITS.search(refusal(mesh, scale, "shell", 1e4)).group(1))
    for t in (0.3 * limit, 0.7 * limit, 0.9 * limit, limit):
        assert_built(mesh, scale, "shell", t)
    refusal(mesh, scale, "shell", 1.01 * limit)


@pytest.mark.parametrize("name, first", [("fig11a", 13.0), ("fig12b", 9.0), ("random-0", 13.0), ("random-3", 4.0),
                                         ("random-7", 6.0), ("random-11", 1.2)])
def test_every_hinged_thickness_up_to_the_limit_is_built_and_verified(name, first):
    # hinged: panels of facets that share only a vertex are not cut back from each other, and touch first
    scale = PAPER_DESIGNS[name]["fabrication"]["scale_mm"] if name in PAPER_DESIGNS else 40.0
    mesh = mesh_of(name)
    msg = refusal(mesh, scale, "hinged", first)
    assert "'thickness_mm'" in msg and "in hinged mode" in msg, msg
    limit = float(FITS.search(msg).group(1))
    for t in (0.3 * limit, 0.7 * limit, limit):
        assert_built(mesh, scale, "hinged", t)
    refusal(mesh, scale, "hinged", 1.01 * limit)


def test_a_state_folded_flat_takes_any_thickness():
    # every layer folded flat: the facets overlap in one plane, the design's own contacts, and the panels
    # (vertical prisms) never close the hole
    mesh = mesh_of("small", 2)
    assert np.ptp(mesh.vertices[:, 2]) == 0
    for t in (1.2, 30.0, 100.0):
        assert_built(mesh, 40.0, "shell", t)


# ---------------------------------------------------------------------------- the defaults still fit
def _designs_fabricated_by_the_tests():
    import test_solid

    out = [(spec, scale) for spec, scale in test_solid.DESIGNS.values()]
    out += [(PAPER_DESIGNS[n], 40.0) for n in ("fig12a", "fig11a")]
    out += [(SMALL, 40.0), ({"name": "a", "kind": "energy", "n": 6, "targets": [
        {"h1": 0.6, "h2": 0.2, "barrier": 1e-4}, {"h1": 0.4, "h2": 0.1, "barrier": 1e-4}]}, 40.0)]
    out += [({"name": "hyp-3x8", "kind": "surface", "n": 8, "layers": 3,
              "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-2, 2]}}, 5.0),
            ({"name": "c", "kind": "surface", "n": 6, "layers": 2, "surface": {"radius": "2 + 0.2*z", "z": [0, 2]}},
             10.0)]
    catalog = yaml.safe_load(open(ROOT / "config/catalogs/example.yaml"))
    out.append(({"name": "vase", **catalog["designs"]["vase"]}, 10.0))
    readme = yaml.safe_load(open(ROOT / "config/examples/fig8a-hyperboloid.yaml"))
    out.append((readme, readme["fabrication"]["scale_mm"]))
    # the profiled design (README): 20 x 40 cells at 40 mm, the tightest (1.2 mm of 1.309 mm)
    out.append(({"name": "f8a-20x40", "kind": "surface", "n": 40, "layers": 20,
                 "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}}, 40.0))
    return out


@pytest.mark.slow
def test_the_default_thickness_fits_every_design_the_tests_fabricate():
    meshes = [(facet_mesh(cko.solve(spec).tessellation), scale) for spec, scale in _designs_fabricated_by_the_tests()]
    for seed in range(8):                                          # test_solid's random energy designs
        rng = np.random.default_rng(9000 + seed)
        n, m = int(rng.integers(4, 9)), int(rng.integers(1, 5))
        meshes.append((facet_mesh(random_tessellation(rng, n, m)), 40.0))
    meshes.append((facet_mesh(cko.solve(PAPER_DESIGNS["fig8a"]).tessellation, 2), 6.0))   # folded flat
    for mesh, scale in meshes:
        resolve_options(mesh, scale_mm=scale, options=SolidOptions())
        for k in (1, 2, 4, 8, 16):             # hinged: at the scale where the gap fits, the thickness fits
            try:
                resolve_options(mesh, scale_mm=k * scale, options=SolidOptions(mode="hinged"))
                break
            except FabricationError as e:
                assert "'gap_mm'" in str(e), str(e)


# ---------------------------------------------------------------------------- the contact itself
def test_the_prism_contact_is_exact():
    # two unit right triangles in parallel planes 2 apart, overlapping in plan: they touch at tau = 1;
    # side by side in one plane they never touch; tilted by 90 degrees, at the edge gap over |n . a| = 1
    A = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    nz = np.array([[0.0, 0, 1]])
    assert _prism_contact(A, nz, A + [0, 0, 2], nz)[0] == pytest.approx(1.0)
    assert _prism_contact(A, nz, A + [3, 0, 0], nz)[0] == np.inf
    B = np.array([[[0.0, 0, 0.5], [0, 1, 0.5], [0, 0, 1.5]]]) + [2, 0, 0]
    assert _prism_contact(A, nz, B, np.array([[1.0, 0, 0]]))[0] == pytest.approx(1.0)


def test_the_limit_is_a_fraction_of_the_touching_thickness_and_scales_with_the_design():
    mesh = mesh_of("small")
    fc = _facets(mesh, 40.0)
    from cko.fabrication.solid.build import _touching_thickness

    touch, what = _touching_thickness(fc.normal, mesh.vertices * 40.0, mesh.faces, mesh.edges, fc.P, 1e9)
    assert "share no vertex" in what
    limits = [float(FITS.search(refusal(mesh, s, "shell", 1e4)).group(1)) for s in (40.0, 80.0)]
    assert limits[0] == pytest.approx(tol.SOLID_THICKNESS_CLEARANCE_FRACTION * touch, rel=1e-3)
    assert limits[1] == pytest.approx(2 * limits[0], rel=1e-3)
