"""The model is scale-free: no result may depend on the length unit ("never a wrong number presented as success").

Energies are ``U/(EA c)`` and lengths are in any unit, so scaling every
length of a unit or a design by ``10^k`` must scale heights, radii and crease
lengths by ``10^k`` and leave classification, kinds of states, twists,
barriers and checks unchanged -- over the whole supported range of lengths
``[LENGTH_MIN, LENGTH_MAX] = [1e-300, 1e300]`` -- and anything outside that
range, or not a finite number, or an ``n`` that is not an integer of the
design schema's range, is refused with one clear error (exit 2 on the CLI).
Before the fix, ``cko analyze`` called the figure 5 unit at scale 1e150
"multistable (4 states), barrier none" and at 1e-160 "self-locking", and a
fig 8a surface design at scale 1e-120 passed its checks with barriers 1e5
times too large (squared and cubed lengths overflowed or underflowed).
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from common import PAPER_DESIGNS, valley_barrier
from untrusted import assert_refused, run_cko

from cko import analyze_unit
from cko.design.checks import design_checks, energy_targets_met
from cko.model.classify import case_code
from cko.design import solve
from cko.errors import InfeasibleDesignError, InvalidUnitError, SpecError
from cko.design.spec import schema
from cko.model.states import stable_states
from cko.design.tessellation import Tessellation
from cko.tolerances import LENGTH_MAX, LENGTH_MIN
from cko.model.unit import Units, is_valid_unit, n_max

#: The paper's units: figure 5 (bistable, case 2), figure 3 (c = 4 bistable; c = sqrt(7) flat-foldable),
#: and units with one zero-energy state, a prestressed state, a folded-flat state, an isosceles trapezoid.
PAPER_UNITS = [
    (6, 1.0, 2.0, 5.0, 1.5),
    (6, 1.0, 2.0, 4.0, 1.5),
    (6, 1.0, 2.0, float(np.sqrt(7.0)), 1.5),
    (10, 1.0, 2.0, 3.1, 1.5),
    (6, 1.0, 2.0, 5.0, 1.75),
    (6, 1.0, 2.0, 2.0, 1.2),
    (8, 2.0 - 2 * 1.5 * np.cos(1.2), 2.0, 1.5, 1.2),
]

#: Scales 10^k over the supported range, for lengths of order 1.
EXPONENTS = list(range(-299, 300, 13)) + [299]


def _exponents(args, step=1):
    """EXPONENTS keeping every length of the unit inside [LENGTH_MIN, LENGTH_MAX], and both ends of that range."""
    lo, hi = min(args[1:4]), max(args[1:4])
    k_lo, k_hi = int(np.ceil(np.log10(LENGTH_MIN / lo))), int(np.floor(np.log10(LENGTH_MAX / hi)))
    return [k for k in EXPONENTS[::step] if k_lo <= k <= k_hi] + [k_lo, k_hi]


def _random_units(count=40, seed=7):
    rng = np.random.default_rng(seed)
    n = rng.integers(3, 16, 8 * count)
    a, b = rng.uniform(0.3, 3.0, 8 * count), rng.uniform(0.3, 3.0, 8 * count)
    c, beta = rng.uniform(0.2, 6.0, 8 * count), rng.uniform(0.1, 3.0, 8 * count)
    ok = is_valid_unit(n, a, b, c, beta)
    u = Units(n[ok], a[ok], b[ok], c[ok], beta[ok])
    # keep units away from the decision boundaries (merged states, trapezoid, flat-foldable), where the
    # rounding of the scaled inputs (1e-16) may legitimately move a unit across
    far = (np.abs(u.one_minus_lam) > 1e-6) & (np.abs(u.lam_minus_sin_pn) > 1e-6) & \
        (np.abs(u.c - u.c_fs) > 1e-6 * u.c)
    idx = np.flatnonzero(far)[:count]
    return [(int(u.n[i]), float(u.a[i]), float(u.b[i]), float(u.c[i]), float(u.beta[i])) for i in idx]


def _scaled(args, s):
    n, a, b, c, beta = args
    return n, a * s, b * s, c * s, beta


def assert_same_analysis(r, r0, s, rtol=1e-12):
    """``r`` (lengths scaled by ``s``) agrees with ``r0``: same labels, h / s and phi to ``rtol``, same barrier."""
    assert (r.classification, r.case, r.flags) == (r0.classification, r0.case, r0.flags), (s, r, r0)
    assert [x.kind for x in r.stable_states] == [x.kind for x in r0.stable_states], (s, r, r0)
    c = r0.c
    for x, y in zip(r.stable_states, r0.stable_states):
        assert abs(x.h / s - y.h) <= rtol * c and abs(x.phi - y.phi) <= rtol, (s, x, y)
        # zero-energy states are rounding noise (~1e-31): ENERGY_ATOL of cko.tolerances
        assert abs(x.energy - y.energy) <= 1e-12 * abs(y.energy) + 1e-20, (s, x, y)
    assert (r.saddle is None) == (r0.saddle is None)
    if r0.saddle is not None:
        assert abs(r.saddle.h / s - r0.saddle.h) <= rtol * c
    assert (r.barrier is None) == (r0.barrier is None), (s, r.barrier, r0.barrier)
    if r0.barrier is not None:
        assert abs(r.barrier - r0.barrier) <= 1e-9 * r0.barrier, (s, r.barrier, r0.barrier)
    assert abs(r.d / s - r0.d) <= rtol * r0.d and abs(r.lam - r0.lam) <= rtol


# ------------------------------------------------------------------------------------------ unit analysis
@pytest.mark.parametrize("args", PAPER_UNITS, ids=lambda a: "-".join(f"{x:.3g}" for x in a))
def test_paper_units_analyse_the_same_at_every_scale(args):
    r0 = analyze_unit(*args)
    for k in _exponents(args):
        s = 10.0 ** k
        assert_same_analysis(analyze_unit(*_scaled(args, s)), r0, s)


def test_figure5_at_the_scales_of_the_issue():
    r0 = analyze_unit(6, 1.0, 2.0, 5.0, 1.5)
    assert r0.classification == "bistable: two zero-energy states" and round(r0.barrier, 6) == 0.001111
    for s in (1e150, 1e-160, 1e108, 1e-104, 1e300 / 5, 1e-300):
        assert_same_analysis(analyze_unit(*_scaled((6, 1.0, 2.0, 5.0, 1.5), s)), r0, s)


@pytest.mark.slow
def test_random_units_analyse_the_same_at_every_scale():
    units = _random_units()
    assert len(units) >= 30
    for args in units:
        r0 = analyze_unit(*args)
        for k in _exponents(args, step=3):
            s = 10.0 ** k
            assert_same_analysis(analyze_unit(*_scaled(args, s)), r0, s)


def test_scaling_by_powers_of_two_is_exact_for_arrays():
    """The solvers run in each unit's natural unit 2**e, so a power-of-two scale changes no bit."""
    n, a, b, c, beta = (np.array(x) for x in zip(*_random_units(200, seed=11)))
    s0 = stable_states(Units(n, a, b, c, beta))
    code0 = case_code(Units(n, a, b, c, beta))
    for k in (-990, -500, -128, 3, 200, 990):
        u = Units(n, np.ldexp(a, k), np.ldexp(b, k), np.ldexp(c, k), beta)
        s = stable_states(u)
        np.testing.assert_array_equal(s.kind, s0.kind)
        np.testing.assert_array_equal(s.h, np.ldexp(s0.h, k))
        np.testing.assert_array_equal(s.phi, s0.phi)
        np.testing.assert_array_equal(s.energy, s0.energy)
        np.testing.assert_array_equal(s.pass_energy, s0.pass_energy)
        np.testing.assert_array_equal(case_code(u), code0)


@pytest.mark.parametrize("name, value", [("a", 1e-301), ("b", 2e301), ("c", 5e-305), ("a", 5e-324)])
def test_lengths_outside_the_supported_range_are_refused(name, value):
    args = dict(n=6, a=1.0, b=2.0, c=5.0, beta=1.5)
    args[name] = value
    with pytest.raises(InvalidUnitError) as info:
        analyze_unit(**args)
    assert str(info.value).startswith(f"{name} = {value!r} violates the condition "
                                      f"{LENGTH_MIN:g} <= {name} <= {LENGTH_MAX:g}"), info.value
    assert not is_valid_unit(**args)


@pytest.mark.parametrize("name", ["a", "b", "c", "beta"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_nan_and_inf_are_invalid_never_a_result(name, value):
    args = dict(n=6, a=1.0, b=2.0, c=5.0, beta=1.5)
    args[name] = value
    with pytest.raises(InvalidUnitError, match=rf"{name} = "):
        analyze_unit(**args)


@pytest.mark.parametrize("n", [6.5, 1e15, 1e300, -1e300, np.nan, np.inf, -3, 2, 10 ** 30])
def test_api_refuses_n_that_is_not_an_integer_in_range(n):
    with pytest.raises(InvalidUnitError, match=r"^n = "):
        Units(n, 1.0, 2.0, 5.0, 1.5)
    with pytest.raises(InvalidUnitError, match=r"^n = "):
        analyze_unit(n, 1.0, 2.0, 5.0, 1.5)
    assert not is_valid_unit(n, 1.0, 2.0, 5.0, 1.5)


def test_n_range_is_the_design_schemas():
    assert n_max() == schema()["properties"]["n"]["maximum"]
    Units(n_max(), 1.0, 2.0, 5.0, 1.5)
    with pytest.raises(InvalidUnitError, match=rf"n = {n_max() + 1} violates the condition 3 <= n <= {n_max()}"):
        Units(n_max() + 1, 1.0, 2.0, 5.0, 1.5)


# -------------------------------------------------------------------------------------------------- CLI
def _analyze_json(n, a, b, c, beta):
    run = run_cko("analyze", "--n", n, "--a", repr(a), "--b", repr(b), "--c", repr(c), "--beta", repr(beta), "--json")
    assert run.code == 0 and not run.stderr, run
    return json.loads(run.stdout)


@pytest.mark.slow
def test_cli_json_is_scale_free():
    ref = _analyze_json(6, 1.0, 2.0, 5.0, 1.5)
    assert ref["barrier"] == pytest.approx(valley_barrier(6, 1.0, 2.0, 5.0, 1.5)[0], rel=1e-9)   # brute force
    for s in (1e150, 1e-160, 1e-300, 1e299):
        got = _analyze_json(6, 1.0 * s, 2.0 * s, 5.0 * s, 1.5)
        for key in ("classification", "case", "flags"):
            assert got[key] == ref[key], (s, key, got[key])
        assert [x["kind"] for x in got["stable_states"]] == [x["kind"] for x in ref["stable_states"]]
        for x, y in zip(got["stable_states"], ref["stable_states"]):
            assert x["h"] / s == pytest.approx(y["h"], rel=1e-12) and x["phi"] == pytest.approx(y["phi"], abs=1e-12)
        assert got["saddle"]["h"] / s == pytest.approx(ref["saddle"]["h"], rel=1e-12)
        assert got["barrier"] == pytest.approx(ref["barrier"], rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("n", ["6.5", "1e15", "1e300", "nan", "-3", "2", "inf", "10001"])
def test_cli_refuses_n_that_is_not_an_integer_in_range(n):
    run = run_cko("analyze", "--n", n, "--a", "1", "--b", "2", "--c", "5", "--beta", "1.5")
    assert_refused(run, 2, f"n = {n}")
    assert not run.stdout


@pytest.mark.parametrize("args, needle", [
    (["--a", "1e-301", "--b", "2", "--c", "5"], "a = 1e-301"),
    (["--a", "1e300", "--b", "2e300", "--c", "5e300"], "b = 2"),
    (["--a", "inf", "--b", "2", "--c", "5"], "a = inf"),
    (["--a", "1", "--b", "nan", "--c", "5"], "b = nan"),
])
def test_cli_refuses_lengths_out_of_range_or_not_finite(args, needle):
    run = run_cko("analyze", "--n", "6", *args, "--beta", "1.5")
    assert_refused(run, 2, needle)


# ------------------------------------------------------------------------------------------------ designs
def _scaled_spec(name, s):
    """A paper design with every length multiplied by ``s`` (the surface R(z) -> s R(z / s))."""
    spec = copy.deepcopy(PAPER_DESIGNS[name])
    spec.pop("fabrication", None)
    surface = spec["surface"]
    if "radius" in surface:
        surface["radius"] = f"{s!r}*(" + surface["radius"].replace("z", f"(z/{s!r})") + ")"
    else:
        surface["implicit"] = surface["implicit"].replace("rho", f"(rho/{s!r})").replace("z", f"(z/{s!r})")
        surface["rho_range"] = [x * s for x in surface["rho_range"]]
    surface["z"] = [x * s for x in surface["z"]]
    return spec


def assert_same_design(r, r0, s):
    t, t0 = r.tessellation, r0.tessellation
    assert [c.name for c in r.checks] == [c.name for c in r0.checks]
    assert [c.passed for c in r.checks] == [c.passed for c in r0.checks] and r0.passed, r.checks
    np.testing.assert_allclose(t.radii / s, t0.radii, rtol=1e-12)
    np.testing.assert_allclose(t.c / s, t0.c, rtol=1e-12)
    np.testing.assert_allclose(t.h1 / s, t0.h1, rtol=1e-12)
    np.testing.assert_allclose(t.h0 / s, t0.h0, rtol=1e-12)
    np.testing.assert_allclose(t.phi1, t0.phi1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(t.barrier, t0.barrier, rtol=1e-8)


def test_surface_design_fig8a_is_scale_free():
    r0 = solve(_scaled_spec("fig8a", 1.0))
    for k in (-300, -160, -120, -60, 60, 120, 160, 298):
        s = 10.0 ** k
        assert_same_design(solve(_scaled_spec("fig8a", s)), r0, s)


def test_surface_design_of_the_issue_at_1e_minus_120():
    spec = {"name": "tiny", "kind": "surface", "n": 10, "layers": 6,
            "surface": {"radius": "1e-120*3*sqrt(1 + 3*(z*1e120)**2/25)", "z": [-5e-120, 5e-120]}}
    r0 = solve(_scaled_spec("fig8a", 1.0))
    r = solve(spec)
    assert_same_design(r, r0, 1e-120)
    assert np.max(r.tessellation.barrier) < 1e-6            # 3e-8 .. 9e-7, not 2e-3 .. 9e-3


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig10c", "fig10a"])
def test_developable_designs_are_scale_free(name):
    r0 = solve(_scaled_spec(name, 1.0))
    for k in (-250, -120, 120, 250):
        s = 10.0 ** k
        r = solve(_scaled_spec(name, s))
        assert r.solver["method"] == r0.solver["method"] and r.solver["branches"] == r0.solver["branches"]
        assert_same_design(r, r0, s)


@pytest.mark.parametrize("k", [-305, 302])
def test_surface_designs_outside_the_range_are_refused(k):
    with pytest.raises(SpecError, match=r"design 'fig8a': surface: .*supported range of lengths"):
        solve(_scaled_spec("fig8a", 10.0 ** k))


def test_energy_design_is_relative_to_c1_at_every_scale():
    """Energy targets are in units of c_1 (4.1): the design, scaled to any unit, meets them and its checks."""
    spec = copy.deepcopy(PAPER_DESIGNS["fig12a"])
    r0 = solve(spec)
    t0 = r0.tessellation
    assert r0.passed and t0.c[0] == pytest.approx(1.0, rel=1e-14)
    for k in (-299, -150, -120, 120, 150, 299):
        s = 10.0 ** k
        t = Tessellation(t0.n, t0.b * s, t0.c * s, t0.beta, t0.h1 * s, t0.phi1, t0.h2 * s, t0.phi2, t0.z0 * s)
        checks = design_checks(t) + [energy_targets_met(t, spec["targets"])]
        assert [c.passed for c in checks] == [c.passed for c in r0.checks] == [True] * len(checks), checks
        np.testing.assert_allclose(t.barrier, t0.barrier, rtol=1e-9)
        np.testing.assert_allclose(t.h0 / s, t0.h0, rtol=1e-12)


@pytest.mark.parametrize("factor, message", [
    (10.0, r"layer 1: heights must satisfy c_1 = 1 > h1"),
    (1e-120, r"layer 1: no valid bistable unit has c_1 = 1, h1 = 6e-121"),
])
def test_energy_targets_with_scaled_heights_are_refused_clearly(factor, message):
    spec = copy.deepcopy(PAPER_DESIGNS["fig12a"])
    for target in spec["targets"]:
        target["h1"] *= factor
        target["h2"] *= factor
    with pytest.raises(InfeasibleDesignError, match=message):
        solve(spec)


def test_refusals_print_lengths_in_the_specs_unit():
    """A refusal names the lengths of the spec, not those of the solver's internal unit (squares included)."""
    spec = {"name": "tall", "kind": "surface", "n": 10, "layers": 2,
            "surface": {"radius": "1e-200*(0.5 + 0*z)", "z": [0, 3e-200]}}
    with pytest.raises(InfeasibleDesignError) as info:
        solve(spec)
    msg = str(info.value)
    assert "layer 1: h1^2 - h2^2 = 2.25e-400 exceeds" in msg and "R_i = 5e-201" in msg and "h1 = 1.5e-200" in msg, msg


@pytest.mark.slow
def test_cli_design_far_from_size_one(tmp_path):
    import yaml

    spec = {"name": "tiny", "kind": "surface", "n": 10, "layers": 6,
            "surface": {"radius": "1e-150*3*sqrt(1 + 3*(z*1e150)**2/25)", "z": [-5e-150, 5e-150]}}
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(spec))
    run = run_cko("design", str(path), "--out", str(tmp_path / "out"))
    assert run.code == 0 and not run.stderr, run
    design = json.loads((tmp_path / "out" / "design.json").read_text())
    assert all(c["passed"] for c in design["checks"])
    ref = solve(_scaled_spec("fig8a", 1.0)).tessellation
    np.testing.assert_allclose([L["barrier"] for L in design["layers"]], ref.barrier, rtol=1e-8)
    np.testing.assert_allclose([r["radius"] / 1e-150 for r in design["rings"]], ref.radii, rtol=1e-12)
