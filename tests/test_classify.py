import numpy as np
import pytest

from cko import CASES, PHASES, Units, analyze_unit, case_code, is_valid_unit, phase_code, stable_states
from common import grid_mountain_pass


@pytest.mark.parametrize("n, kinds, case", [
    # figure 6 at c = 3.1 (a = 1, b = 2, beta = 1.5): "two zero-energy minima" (n = 6),
    # "one zero-energy minimum and one non-zero-energy minimum" (n = 8), "only one
    # zero-energy minimum" (n = 10)
    (6, ["zero-energy", "zero-energy"], "2"),            # c = 3.1 > c_fs = sqrt(7)
    (8, ["zero-energy", "folded-flat"], "3(ii)"),
    (10, ["zero-energy"], "3(iii)"),
])
def test_figure6_classes_at_c_3_1(n, kinds, case):
    r = analyze_unit(n, 1.0, 2.0, 3.1, 1.5)
    assert [s.kind for s in r.stable_states] == kinds
    assert r.case == case


def test_paper_cases_agree_with_the_states_found():
    """Case 2 and 3(i): two zero-energy states; 3(ii): zero-energy + folded-flat;
    3(iii): monostable; no zero-energy state: no case (paper's cases do not apply)."""
    rng = np.random.default_rng(7)
    N = 60_000
    n = rng.integers(3, 40, N)
    a, c, beta = rng.uniform(0.3, 3.0, N), rng.uniform(0.3, 8.0, N), rng.uniform(0.05, 3.1, N)
    ok = is_valid_unit(n, a, 2.0, c, beta)
    u = Units(n[ok], a[ok], 2.0, c[ok], beta[ok])
    case, phase = case_code(u), phase_code(stable_states(u))
    expect = {0: {2}, 1: {2}, 2: {2}, 3: {3}, 4: {1}, -1: {5}}
    seen = set()
    for k, allowed in expect.items():
        got = set(np.unique(phase[case == k]).tolist())
        assert got <= allowed, (CASES[k] if k >= 0 else None, [PHASES[g] for g in got])
        seen |= got
    assert seen == {1, 2, 3, 5}                 # the sample visits every region of figure 4


@pytest.mark.slow
@pytest.mark.parametrize("args", [
    (6, 1.0, 2.0, 5.0, 1.5),
    (8, 1.0, 2.0, 3.1, 1.5),
    (13, 1.27, 1.0, 3.94, 1.545),
    (6, 1.0, 1.0, 1.5, 1.2),
])
def test_barrier_is_the_mountain_pass_of_the_energy_surface(args):
    r = analyze_unit(*args)
    s1, s2 = r.stable_states
    level = grid_mountain_pass(*args, (s1.h, s1.phi), (s2.h, s2.phi))
    # No lattice path is lower than the exact pass, and the lattice pass is
    # close above it (the valleys are narrow in h, so a lattice path runs a
    # little up their walls: 1% at 801 x 801 nodes).
    assert level >= r.barrier + min(s1.energy, s2.energy) - 1e-12
    assert r.barrier == pytest.approx(level - min(s1.energy, s2.energy), rel=1e-2)


def test_classification_says_when_the_papers_cases_do_not_apply():
    r = analyze_unit(13, 1.27, 1.0, 3.94, 1.545)
    assert r.case is None
    assert r.classification == ("bistable: one folded-flat state and one contact state "
                                "(no zero-energy state: the paper's cases do not apply)")
    assert r.barrier is not None and r.barrier > 0
