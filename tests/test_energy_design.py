"""Energy programming (section 4): prescribed stable heights and barriers."""

import json
import subprocess

import numpy as np
import pytest
import yaml
from common import valley_barrier
from scipy.optimize import brentq

from cko import InfeasibleDesignError, Units, is_valid_unit, solve, stable_states, zero_energy_states
from cko.design.energy_programming import solve_energy


def energy_spec(n, targets, name="e"):
    return {"name": name, "kind": "energy", "n": n, "targets": [dict(zip(("h1", "h2", "barrier"), t)) for t in targets]}


FIG11 = ([(10, 0.8, h2, 1e-3) for h2 in (0.2, 0.4, 0.6)]            # (a)
         + [(10, h1, 0.2, 1e-3) for h1 in (0.6, 0.7, 0.8)]          # (b)
         + [(10, 0.8, 0.2, u) for u in (2e-3, 4e-3, 6e-3)]          # (c)
         + [(n, 0.6, 0.2, 1e-4) for n in (6, 8, 10)])               # (d)


@pytest.mark.parametrize("n, h1, h2, barrier", FIG11)
def test_figure11_targets_are_met_on_every_branch(n, h1, h2, barrier):
    r = solve(energy_spec(n, [(h1, h2, barrier)]))
    assert r.passed, [c for c in r.checks if not c.passed]
    t = r.tessellation
    assert t.c[0] == pytest.approx(1.0, rel=1e-14)                  # c_1 = 1 (4.1)
    s = stable_states(t.units)
    assert sorted(s.h[0][s.kind[0] >= 0]) == pytest.approx([h2, h1], rel=1e-10, abs=1e-12)
    assert t.barrier[0] == pytest.approx(barrier, rel=1e-10)
    branches = r.solver["branches"]
    # both cone directions (narrowing and widening upward) are found, each valid
    assert len(branches) == 2 and all(b["valid"] for b in branches)
    assert sum(b["chosen"] for b in branches) == 1
    (R1a, R2a), (R1b, R2b) = (b["radii"] for b in branches)
    assert (R1a - R2a) * (R1b - R2b) < 0


def test_figure12_bilayer_collapses_in_order_of_barrier():
    r = solve(energy_spec(10, [(0.6, 0.0, 1e-4), (0.4, 0.0, 5e-4)]))
    assert r.passed
    assert np.allclose(r.tessellation.barrier, [1e-4, 5e-4], rtol=1e-10)
    assert np.allclose(r.tessellation.h1, [0.6, 0.4]) and np.all(r.tessellation.h2 == 0)
    assert len(r.solver["branches"]) >= 2


def _flat_state_unit(n, h1, phi1):
    """``(a, b, beta)`` of the unit with ``c = 1`` and zero-energy states ``(h1, phi1)`` and ``(0, phi_s - phi1)``.

    From the paper alone: (2.13) at both states (``c~ = c``, ``d~ = d``) with ``phi2 = phi_s - phi1``
    ((2.16), (2.17)) gives ``r R = h1^2 / (2 (cos phi1 + cos(phi1 + 2 pi/n)))`` and
    ``r^2 + R^2 = 1 - h1^2 + 2 r R cos phi1``; ``d = d~(h1, phi1)`` (then ``d~(0, phi2) = d`` identically),
    ``beta`` from (2.1), ``a, b`` from (2.3).  One unit per ``phi1``: ``None`` where ``r, R`` are not real.
    """
    s = np.sin(np.pi / n)
    rR = h1 * h1 / (2 * (np.cos(phi1) + np.cos(phi1 + 2 * np.pi / n)))
    sq = 1 - h1 * h1 + 2 * rR * np.cos(phi1)
    if rR <= 0 or sq < 2 * rR * (1 - 1e-15):
        return None
    plus, minus = np.sqrt(sq + 2 * rR), np.sqrt(max(sq - 2 * rR, 0.0))
    r, R = (plus - minus) / 2, (plus + minus) / 2
    a, b = 2 * r * s, 2 * R * s
    d2 = h1 * h1 + sq - 2 * rR * np.cos(phi1 + 2 * np.pi / n)
    return a, b, np.arccos((b * b + 1 - d2) / (2 * b))


def _cylinder_phi1(n, h1):
    """``phi1`` of the cylinder (``r = R``, ``r^2 + R^2 = 2 r R``) in the family of :func:`_flat_state_unit`."""
    return brentq(lambda p: (1 - h1 * h1) * (np.cos(p) + np.cos(p + 2 * np.pi / n)) - h1 * h1 * (1 - np.cos(p)),
                  1e-9, np.pi / 2 - np.pi / n, xtol=1e-15)


def test_the_cylinder_has_the_smallest_barrier_of_its_flat_folding_family():
    """The claim behind figure 12's trilayer at n = 10: with c = 1, h1 = 0.8, h2 = 0 the barrier falls along
    the family of units towards the cylinder, its end (brute force on the paper's energy, no cko code)."""
    n, h1 = 10, 0.8
    end = _cylinder_phi1(n, h1)
    a, b, beta = _flat_state_unit(n, h1, end)
    assert a == pytest.approx(b, rel=1e-6)
    cylinder = valley_barrier(n, a, b, 1.0, beta)[0]
    assert _flat_state_unit(n, h1, end + 1e-3) is None                      # past the cylinder: no unit
    barriers = []
    for phi1 in np.linspace(0.05, end - 1e-3, 10):
        a, b, beta = _flat_state_unit(n, h1, phi1)
        assert is_valid_unit(n, a, b, 1.0, beta)
        barriers.append(valley_barrier(n, a, b, 1.0, beta, grid=401)[0])
    assert np.all(np.diff(barriers) < 0) and barriers[-1] > cylinder


def test_figure12_trilayer():
    targets = [(0.8, 0.0, 6e-4), (0.6, 0.0, 1e-3), (0.4, 0.0, 2e-3)]
    # With n = 10 the first target is just out of reach: the smallest barrier of a
    # unit with c = 1, h1 = 0.8, h2 = 0 is that of the cylinder (R1 = R2),
    # 6.054e-4 > 6e-4 (derived here from the paper's formulas, and shown the smallest by the test above).
    # The caption does not state n; the paper's optimiser minimises (U - target)^2 and would return that
    # nearest design.
    a, b, beta = _flat_state_unit(10, 0.8, _cylinder_phi1(10, 0.8))
    cylinder = valley_barrier(10, a, b, 1.0, beta)[0]
    with pytest.raises(InfeasibleDesignError, match=r"layer 1: barrier 0.0006 is not reachable") as info:
        solve(energy_spec(10, targets))
    lowest = float(str(info.value).split("achievable barriers: [")[1].split(",")[0])
    assert lowest == pytest.approx(cylinder, rel=1e-9) and cylinder > 6e-4
    r = solve(energy_spec(8, targets))
    assert r.passed
    assert np.allclose(r.tessellation.barrier, [6e-4, 1e-3, 2e-3], rtol=1e-10)


def test_unreachable_barrier_is_refused_with_the_achievable_range():
    with pytest.raises(InfeasibleDesignError) as info:
        solve(energy_spec(10, [(0.6, 0.2, 5.0)]))
    msg = str(info.value)
    assert "design 'e': layer 1: barrier 5 is not reachable" in msg and "achievable barriers: [" in msg
    lo, hi = (float(x) for x in msg.split("[")[-1].rstrip("]").split(","))
    assert 0 < lo < hi < 5.0


def test_unreachable_upper_layer_names_that_layer():
    # on the two branches of layer 1 the second layer reaches at most 6.9e-3
    with pytest.raises(InfeasibleDesignError, match=r"layer 2: barrier 0.1 is not reachable.*achievable"):
        solve(energy_spec(10, [(0.6, 0.0, 1e-4), (0.4, 0.0, 0.1)]))


def test_heights_not_below_c1_are_refused():
    with pytest.raises(InfeasibleDesignError, match="c_1 = 1 > h1 > h2"):
        solve(energy_spec(10, [(1.2, 0.0, 1e-3)]))


def _random_energy_tessellation(rng, n, m, draws=20_000):
    """Random valid bistable layers, normalised to c_1 = 1."""
    while True:
        b = rng.uniform(0.3, 1.2, m + 1)
        c, beta = np.empty(m), np.empty(m)
        for i in range(m):
            ci = rng.uniform(0.5, 2.0, draws) if i else np.ones(draws)
            bi = rng.uniform(0.3, 2.8, draws)
            ok = is_valid_unit(n, b[i + 1], b[i], ci, bi)
            ci, bi = ci[ok], bi[ok]
            h, _ = zero_energy_states(Units(n, b[i + 1], b[i], ci, bi))
            s = stable_states(Units(n, b[i + 1], b[i], ci, bi))
            good = np.nonzero(np.all(np.isfinite(h), axis=1) & (h[:, 0] > h[:, 1] + 0.05) & (s.count == 2))[0]
            if good.size == 0:
                break
            c[i], beta[i] = ci[good[0]], bi[good[0]]
        else:
            return b, c, beta


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4))
def test_closed_loop_random_geometry_is_among_the_branches(seed):
    rng = np.random.default_rng(100 + seed)
    n, m = int(rng.integers(5, 14)), int(rng.integers(1, 4))
    b, c, beta = _random_energy_tessellation(rng, n, m)
    u = Units(n, b[1:], b[:-1], c, beta)
    h, _ = zero_energy_states(u)
    s = stable_states(u)
    targets = [{"h1": float(h[i, 0]), "h2": float(h[i, 1]), "barrier": float(s.saddle_energy[i] * c[i])}
               for i in range(m)]
    chosen, branches = solve_energy(n, targets)
    R = b / (2 * np.sin(np.pi / n))
    match = [t for t in branches if np.allclose(t.radii, R, rtol=1e-10)]
    assert len(match) == 1
    t = match[0]
    assert np.allclose(t.c, c, rtol=1e-10) and np.allclose(t.beta, beta, rtol=1e-10)
    assert np.allclose(t.barrier, [x["barrier"] for x in targets], rtol=1e-10)


@pytest.mark.slow
def test_cli_energy_design(tmp_path):
    (tmp_path / "e.yaml").write_text(yaml.safe_dump(energy_spec(10, [(0.6, 0.0, 1e-4), (0.4, 0.0, 5e-4)], "bilayer")))
    p = subprocess.run(["cko", "design", str(tmp_path / "e.yaml"), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    d = json.loads((tmp_path / "o" / "design.json").read_text())
    assert d["kind"] == "energy" and [x["barrier"] for x in d["layers"]] == pytest.approx([1e-4, 5e-4], rel=1e-10)
    assert d["fit"] == {"max_ring_error": None, "max_facet_error": None}
    assert len(d["solver"]["branches"]) >= 2


@pytest.mark.parametrize("n, targets", [
    (10, [(0.6, 0.0, 1e-4), (0.4, 0.0, 5e-4)]),                     # figure 12a
    (8, [(0.8, 0.0, 6e-4), (0.6, 0.0, 1e-3), (0.4, 0.0, 2e-3)]),     # figure 12b targets (n = 8, see above)
])
def test_figure12_compression_landscape_collapses_layers_by_barrier(n, targets):
    from cko import compression_path, reduced_energy
    r = solve(energy_spec(n, targets))
    t = r.tessellation
    p = compression_path(t)
    assert r.compression_path().order == p.order
    m = len(targets)
    barriers = [b for *_, b in targets]
    assert p.order == list(np.argsort(barriers))                     # weakest layer first
    assert len(p.stable_heights) == m + 1
    h1, h2 = np.array([x[0] for x in targets]), np.array([x[1] for x in targets])
    assert p.stable_heights[0] == pytest.approx(h1.sum()) and p.stable_heights[-1] == pytest.approx(h2.sum())
    assert np.all(np.diff(p.stable_heights) < 0) and np.all(np.abs(p.stable_energies) < 1e-6)
    # the first snap's energy peak is the first layer's barrier plus the others' small elastic energy
    first = p.stage == p.order[0]
    assert p.energy[first].max() == pytest.approx(barriers[p.order[0]], rel=0.02)
    assert p.force[first].min() == pytest.approx(p.peak_forces[p.order[0]], rel=1e-12)
    # the reduced energy is the minimum over the twist: never above the designed states' valley
    E, _ = reduced_energy(t.units, t.h1[:, None] * np.ones((1, 3)))
    assert np.all(E < 1e-10)
