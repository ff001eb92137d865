"""Inverse design: non-developable curvature programming, (3.2)-(3.7)."""

import json
import subprocess

import numpy as np
import pytest
import yaml
from common import random_bistable_layers

from cko import InfeasibleDesignError, SpecError, Units, is_valid_unit, solve, stable_states, zero_energy_states

FIG8 = {
    # figure 8 of the paper, m = 6, n = 10, h1 uniform, h2 = 0
    "hyperboloid": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]},
    "ellipsoid": {"implicit": "rho**2/36 + 3*z**2/100 - 1", "rho_range": [0.5, 10], "z": [-5, 5]},
    "sinusoid": {"radius": "2*sin(-0.6*z) + 4", "z": [-5, 5]},
}


def spec_for(name, surface, m=6, n=10, **extra):
    return {"name": name, "kind": "surface", "n": n, "layers": m, "developable": False, "surface": surface, **extra}


@pytest.mark.parametrize("name", sorted(FIG8))
def test_figure8_surfaces_are_solved_with_every_check_passing(name):
    r = solve(spec_for(name, FIG8[name]))
    assert r.passed, [c for c in r.checks if not c.passed]
    t = r.tessellation
    assert t.m == 6 and t.n == 10
    assert np.allclose(t.h1, 10 / 6) and np.all(t.h2 == 0)
    # rings on the target surface (3.7) and total height (3.6)
    z = t.ring_heights(1)
    assert z[0] == -5 and z[-1] == pytest.approx(5, abs=1e-14)
    assert r.fit["max_ring_error"] <= 1e-12 * np.max(t.radii)
    # phi2 = phi_s - phi1 and both zero-energy states found by the unit model
    assert np.allclose(t.phi1 + t.phi2, np.pi - 2 * np.pi / 10)
    s = stable_states(t.units)
    assert np.all(s.count == 2) and np.all(s.kind == 0)
    assert np.all(t.barrier > 0) and np.all(np.isfinite(t.h0))
    d = r.to_dict()
    assert set(d) == {"name", "kind", "n", "developable", "layers", "rings", "checks", "fit", "solver", "spec"}
    assert set(d["layers"][0]) == {"b", "a", "c", "beta", "d", "h1", "phi1", "h2", "phi2", "h0", "phi0", "barrier"}
    assert [set(x) for x in d["rings"]][0] == {"z", "radius", "twist"}
    json.dumps(d)


def test_figure8_implicit_and_explicit_forms_give_the_same_design():
    a = solve(spec_for("h", FIG8["hyperboloid"])).tessellation
    b = solve(spec_for("h", {"implicit": "rho**2/9 - 3*z**2/25 - 1", "z": [-5, 5]})).tessellation
    assert np.allclose(a.c, b.c, rtol=1e-12) and np.allclose(a.beta, b.beta, rtol=1e-12)


def test_profile_table_surface(tmp_path):
    z = np.linspace(-5, 5, 41)
    np.savetxt(tmp_path / "p.csv", np.c_[z, 3 * np.sqrt(1 + 3 * z ** 2 / 25)], delimiter=",",
               header="z,radius", comments="")
    spec = spec_for("p", {"profile": "p.csv", "z": [-5, 5]})
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(spec))
    r = solve(str(tmp_path / "p.yaml"))
    ref = solve(spec_for("h", FIG8["hyperboloid"])).tessellation
    assert r.passed and np.allclose(r.tessellation.radii, ref.radii, rtol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_closed_loop_random_geometry_is_recovered(seed, tmp_path):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(4, 16)), int(rng.integers(1, 6))
    b, c, beta = random_bistable_layers(rng, n, m)
    u = Units(n, b[1:], b[:-1], c, beta)
    h, phi = zero_energy_states(u)                      # forward: the unit model
    h1, h2 = h[:, 0], h[:, 1]
    R = b / (2 * np.sin(np.pi / n))
    z = np.concatenate([[0.0], np.cumsum(h1)])
    # a surface through the rings: a table with exactly these knots (PCHIP passes through them)
    np.savetxt(tmp_path / "rings.csv", np.c_[z, R], delimiter=",", header="z,radius", comments="")
    spec = spec_for("loop", {"profile": "rings.csv", "z": [0.0, float(z[-1])]}, m=m, n=n,
                    heights={"deployed": h1.tolist(), "folded": h2.tolist()})
    (tmp_path / "loop.yaml").write_text(yaml.safe_dump(spec))
    r = solve(str(tmp_path / "loop.yaml"))
    t = r.tessellation
    assert np.allclose(t.c, c, rtol=1e-10) and np.allclose(t.beta, beta, rtol=1e-10, atol=1e-12)
    assert np.allclose(t.phi1, phi[:, 0], atol=1e-10) and np.allclose(t.phi2, phi[:, 1], atol=1e-10)
    s = stable_states(t.units)
    assert np.allclose(np.sort(s.h, axis=1)[:, ::-1], np.c_[h1, h2], rtol=1e-10, atol=1e-12)
    # barrier of the design = barrier of the original layers, in U/(EA c_1)
    assert np.allclose(t.barrier, s.saddle_energy * c / c[0], rtol=1e-10)
    assert r.passed


def test_infeasible_heights_are_refused_naming_the_layer():
    spec = spec_for("tall", {"radius": "1", "z": [0, 10]}, m=2)      # cylinder of radius 1, layers 5 tall
    with pytest.raises(InfeasibleDesignError, match=r"design 'tall': layer 1: h1\^2 - h2\^2 = 25 exceeds"):
        solve(spec)


def test_heights_must_sum_to_the_surface_height():
    spec = spec_for("sum", FIG8["hyperboloid"], m=2, heights={"deployed": [4.0, 5.0]})
    with pytest.raises(InfeasibleDesignError, match=r"sum to 9.*\(3\.6\)"):
        solve(spec)


@pytest.mark.parametrize("mutate, needle", [
    (lambda s: s.update(colour="red"), "field 'colour': unknown key"),
    (lambda s: s["surface"].update(radus="1"), "field 'surface.radus': unknown key"),
    (lambda s: s.pop("layers"), "field 'layers': missing"),
    (lambda s: s.update(n=2), "field 'n'"),
    (lambda s: s.update(layers="six"), "field 'layers'"),
    (lambda s: s["surface"].update(z=[5, -5]), "surface.z"),
    (lambda s: s["surface"].update(radius="z.__class__"), "surface.radius: attribute access"),
    (lambda s: s["surface"].update(radius="-1"), "radius must be finite and > 0"),
    (lambda s: s["surface"].update(implicit="rho - 1"), "exactly one of radius, implicit, profile"),
    (lambda s: s.update(heights={"deployed": [1, 2, 3]}), "heights.deployed': 3 values for 6 layers"),
])
def test_invalid_specs_are_refused_naming_design_and_field(mutate, needle):
    spec = spec_for("bad-one", dict(FIG8["hyperboloid"]))
    mutate(spec)
    with pytest.raises(SpecError) as info:
        solve(spec)
    assert "design 'bad-one'" in str(info.value) and needle in str(info.value)


def test_unknown_method_is_refused():
    with pytest.raises(SpecError, match="method must be 'auto' or 'baseline'"):
        solve(spec_for("h", FIG8["hyperboloid"]), method="magic")


@pytest.mark.slow
def test_baseline_reaches_the_closed_form_design_slowly_and_approximately(monkeypatch):
    from cko.design.surface import TargetSurface

    evaluations = []                                   # calls of R(z): the work of each method, not its time
    radius = TargetSurface.radius
    monkeypatch.setattr(TargetSurface, "radius", lambda self, z: (evaluations.append(1), radius(self, z))[1])
    spec = spec_for("h", FIG8["hyperboloid"], m=3)
    exact = solve(spec)
    closed_form = len(evaluations)
    base = solve(spec, method="baseline")
    iterative = len(evaluations) - closed_form
    assert "SLSQP" in base.solver["method"]
    assert np.allclose(base.tessellation.c, exact.tessellation.c, rtol=1e-4)
    assert not np.allclose(base.tessellation.c, exact.tessellation.c, rtol=1e-12, atol=0)    # approximately
    # slowly: the optimiser evaluates the surface once per objective evaluation, hundreds of times more than
    # the closed form's one pass over the rings plus the fit checks (which both methods run)
    assert iterative > 100 * closed_form


# ------------------------------------------------------------------------ CLI

def run(*args):
    return subprocess.run(["cko", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_cli_design_writes_design_json(tmp_path):
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(spec_for("hyp", FIG8["hyperboloid"])))
    p = run("design", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "out"))
    assert p.returncode == 0, p.stderr
    d = json.loads((tmp_path / "out" / "design.json").read_text())
    assert d["name"] == "hyp" and len(d["layers"]) == 6 and len(d["rings"]) == 7
    assert all(c["passed"] for c in d["checks"])
    assert d["layers"][0]["a"] == d["layers"][1]["b"]


@pytest.mark.parametrize("spec, code, needle", [
    (spec_for("x", {"radius": "__import__('os')", "z": [0, 1]}), 2, "surface.radius"),
    ({"name": "x", "kind": "surface", "n": 10}, 2, "field 'layers': missing"),
    (spec_for("tall", {"radius": "1", "z": [0, 10]}, m=2), 4, "layer 1"),
    (spec_for("dev", FIG8["hyperboloid"], developable=True), 4, "not monotone"),
])
def test_cli_design_exit_codes(tmp_path, spec, code, needle):
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(spec))
    p = run("design", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "out"))
    assert p.returncode == code
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr
    assert not (tmp_path / "out" / "design.json").exists()


def test_cli_design_check_failure_exit_3(tmp_path):
    spec = spec_for("fit", FIG8["hyperboloid"])
    spec["surface"]["tolerance"] = 1e-3                  # facets deviate ~1.6: the fit check fails
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(spec))
    p = run("design", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "out"))
    assert p.returncode == 3 and "surface fit" in p.stderr
    d = json.loads((tmp_path / "out" / "design.json").read_text())
    assert [c["passed"] for c in d["checks"]][-1] is False


def test_cli_design_bad_yaml(tmp_path):
    (tmp_path / "s.yaml").write_text("name: [unclosed\n")
    p = run("design", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "out"))
    assert p.returncode == 2 and "not valid YAML" in p.stderr
