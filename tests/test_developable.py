"""Developable curvature programming: (3.2)-(3.7) with (3.9)."""

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

from cko import InfeasibleDesignError, SpecError, solve
from cko.design.nondevelopable import layer_geometry
from cko.model.unit import _cell_angles, flat_cell

FIG10 = {
    # figure 10 of the paper: m = 6, n = 10, 0 <= z <= 12
    "hyperboloid": {"implicit": "(z + 6)*rho - 54", "rho_range": [0.1, 50], "z": [0, 12]},
    "paraboloid": {"implicit": "rho**2 + 6*z - 81", "rho_range": [0.1, 50], "z": [0, 12]},
    "cone": {"implicit": "2*rho + z - 18", "rho_range": [0.1, 50], "z": [0, 12]},
}


def dev_spec(name, surface, m=6, n=10):
    return {"name": name, "kind": "surface", "n": n, "layers": m, "developable": True, "surface": surface}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FIG10))
def test_figure10_surfaces_have_exact_developable_designs(name):
    r = solve(dev_spec(name, FIG10[name]))
    assert r.passed, [c for c in r.checks if not c.passed]
    t = r.tessellation
    names = [c.name for c in r.checks]
    assert any(n.startswith("developability") for n in names)
    # (3.9): one angle sum for every layer, to 1e-12; rings on the surface; sum of heights (3.6)
    s = t.units.alpha + t.beta
    assert np.ptp(s) <= 1e-12
    assert r.fit["max_ring_error"] <= 1e-12 * np.max(t.radii)
    assert t.h1.sum() == pytest.approx(12.0, rel=1e-14) and np.all(t.h2 == 0)
    # interior vertex angle sums (3.8): alpha_i + beta_i + gamma_{i-1} + delta_{i-1} = 2 pi
    assert np.allclose((s[1:] + (2 * np.pi - s[:-1])), 2 * np.pi, atol=1e-12)


def test_cone_design_is_self_similar():
    t = solve(dev_spec("cone", FIG10["cone"])).tessellation
    ratio = t.h1[1:] / t.h1[:-1]
    assert np.ptp(ratio) <= 1e-10                        # heights in geometric progression
    assert np.ptp(t.beta) <= 1e-10                       # constant beta


def test_non_monotone_radius_is_refused_with_remark_3_2():
    spec = dev_spec("sin", {"radius": "2*sin(-0.6*z) + 4", "z": [-5, 5]})
    with pytest.raises(InfeasibleDesignError, match=r"design 'sin'.*not monotone.*remark 3.2"):
        solve(spec)


def test_heights_are_not_prescribed_for_developable_designs():
    spec = dev_spec("h", FIG10["cone"])
    spec["heights"] = {"deployed": 2.0}
    with pytest.raises(SpecError, match="field 'heights'"):
        solve(spec)


def _angle_sum(n, R0, R1, h):
    g = layer_geometry(n, np.array([R0]), np.array([R1]), np.array([h]), np.zeros(1))
    s = np.sin(np.pi / n)
    ang = _cell_angles(flat_cell(2 * R1 * s, 2 * R0 * s, g["c"], g["beta"]))
    return float(ang[0, 1] + g["beta"][0])


@pytest.mark.parametrize("seed", range(4))
def test_closed_loop_random_developable_geometry_is_recovered(seed, tmp_path):
    """Rings built forward to satisfy (3.9) -> a surface through them -> exact recovery."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(6, 14)), int(rng.integers(2, 6))
    R = [rng.uniform(4.0, 8.0)]
    h = rng.uniform(0.6, 1.4, m)
    S = None
    for i in range(m):
        if S is None:                                     # layer 1 fixes the constant
            R.append(R[0] * rng.uniform(0.8, 0.95))
            S = _angle_sum(n, R[0], R[1], h[0])
            continue
        R.append(brentq(lambda r: _angle_sum(n, R[i], r, h[i]) - S, 0.6 * R[i], R[i] * (1 - 1e-9)))
    z = np.concatenate([[0.0], np.cumsum(h)])
    np.savetxt(tmp_path / "rings.csv", np.c_[z, R], delimiter=",", header="z,radius", comments="")
    spec = dev_spec("loop", {"profile": "rings.csv", "z": [0.0, float(z[-1])]}, m=m, n=n)
    (tmp_path / "loop.yaml").write_text(yaml.safe_dump(spec))
    r = solve(str(tmp_path / "loop.yaml"))
    t = r.tessellation
    assert r.passed
    assert np.allclose(t.ring_heights(1), z, rtol=0, atol=1e-10 * z[-1])
    assert np.allclose(t.radii, R, rtol=1e-10)


@pytest.mark.slow
def test_many_layers():
    r = solve(dev_spec("cone100", {"radius": "(18 - z)/2", "z": [0, 12]}, m=100))
    assert r.passed and r.tessellation.m == 100
    assert np.ptp(r.tessellation.units.alpha + r.tessellation.beta) <= 1e-12


def test_one_layer_and_cylinders_are_developable_in_closed_form():
    one = solve(dev_spec("one", {"radius": "(18 - z)/2", "z": [0, 3]}, m=1))
    assert one.passed and one.tessellation.h1[0] == pytest.approx(3.0)
    cyl = solve(dev_spec("cyl", {"radius": "5", "z": [0, 3]}, m=3))
    assert cyl.passed and np.allclose(cyl.tessellation.h1, 1.0)
    assert np.allclose(cyl.tessellation.units.alpha + cyl.tessellation.beta, np.pi)   # parallelograms
    with pytest.raises(InfeasibleDesignError, match="layer 1: h1\\^2 - h2\\^2"):
        solve(dev_spec("tall", {"radius": "(18 - z)/2", "z": [0, 12]}, m=1))


def test_widening_surface():
    r = solve(dev_spec("widen", {"radius": "3 + z/4", "z": [0, 12]}))
    assert r.passed and np.all(np.diff(r.tessellation.radii) > 0)


@pytest.mark.slow
def test_without_an_exact_design_the_least_squares_design_is_returned():
    # 6 layers cannot follow this steep-then-flat generator exactly (the shooting finds no root)
    spec = dev_spec("steep", {"radius": "9 - 8*(z/12)**0.3", "z": [0, 12]})
    r = solve(spec)
    t = r.tessellation
    assert "least squares" in r.solver["method"] and r.solver["branches"] == 0
    # developability and (3.2)-(3.6) exact
    assert np.ptp(t.units.alpha + t.beta) <= 1e-12
    assert t.h1.sum() == pytest.approx(12.0, rel=1e-12)
    # the error is reported, bounded, and the ring-fit check says it is not exact
    err = r.fit["max_ring_error"]
    assert 0 < err < 0.25 * np.max(t.radii)
    fit = [c for c in r.checks if c.name.startswith("surface fit")][0]
    assert not fit.passed and fit.value == pytest.approx(err / np.max(t.radii))


@pytest.mark.slow
def test_least_squares_design_is_a_local_minimum():
    from cko.design.developable import _rings_from_parameters
    from cko.design.surface import TargetSurface
    surf = TargetSurface.from_spec({"radius": "9 - 8*(z/12)**0.3", "z": [0, 12]})
    t = solve(dev_spec("steep", {"radius": "9 - 8*(z/12)**0.3", "z": [0, 12]})).tessellation
    p = np.concatenate([[t.radii[0], float(t.units.alpha[0] + t.beta[0])], t.h1[:-1]])

    def cost(q):
        R, h = _rings_from_parameters(10, surf, 6, q)
        if R is None:
            return np.inf                          # outside the feasible set (no valid cells)
        z = np.concatenate([[0.0], np.cumsum(h)])
        return float(np.sum(surf.distance(R, z, refine=True) ** 2))

    base = cost(p)
    rng = np.random.default_rng(0)
    feasible = 0
    for _ in range(12):
        q = p + 1e-4 * rng.standard_normal(p.size) * np.abs(p)
        c = cost(q)
        feasible += np.isfinite(c)
        assert c >= base * (1 - 1e-6)
    assert feasible >= 4


def test_least_squares_solver_recovers_an_exact_design():
    from cko.design.developable import least_squares_developable
    from cko.design.surface import TargetSurface
    surf = TargetSurface.from_spec({"radius": "(18 - z)/2", "z": [0, 12]})
    t = least_squares_developable(surf, 10, 6)
    exact = solve(dev_spec("cone", {"radius": "(18 - z)/2", "z": [0, 12]})).tessellation
    assert np.allclose(t.radii, exact.radii, rtol=1e-7) and np.allclose(t.h1, exact.h1, rtol=1e-7)


@pytest.mark.slow
def test_cli_least_squares_design_exits_3(tmp_path):
    import subprocess
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(dev_spec("steep", {"radius": "9 - 8*(z/12)**0.3", "z": [0, 12]})))
    p = subprocess.run(["cko", "design", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 3 and "surface fit" in p.stderr
    assert (tmp_path / "o" / "design.json").exists()


def test_cone_with_two_layers_of_four_cells_is_found_exactly():
    # Regression (found by `cko bench`: the SLSQP baseline reached it, the
    # shooting did not): the figure 10(c) cone with m = 2, n = 4 has an exact
    # developable design whose feasible window of S is only 0.065 rad wide, and
    # the approximate scan puts its sign change a scan cell away from the exact
    # one.  Expected: the exact design (rings on the cone, (3.9) to 1e-12 rad,
    # heights summing to the span), not a refusal and not a near miss.
    r = solve({"name": "cone-2x4", "kind": "surface", "n": 4, "layers": 2, "developable": True,
               "surface": {"radius": "(18 - z)/2", "z": [0, 12]}})
    t = r.tessellation
    assert r.passed, [c.name for c in r.checks if not c.passed]
    assert float(np.ptp(t.units.alpha + t.beta)) <= 1e-12
    assert abs(float(np.sum(t.h1)) - 12.0) <= 1e-12
    assert np.allclose(t.radii, (18 - t.ring_heights(1)) / 2, rtol=1e-13)
