import json
import os
import subprocess
import sys

import numpy as np
import pytest

from cko.pipeline.cli import main

KEYS = {"n", "a", "b", "c", "beta", "d", "lambda", "classification", "case", "stable_states", "saddle", "barrier"}


def run(*args):
    """Run the installed console script as a user would."""
    return subprocess.run(["cko", *args], capture_output=True, text=True, timeout=120)


def test_analyze_json_contract_figure5():
    p = run("analyze", "--n", "6", "--a", "1", "--b", "2", "--c", "5", "--beta", "1.5", "--json")
    assert p.returncode == 0, p.stderr
    obj = json.loads(p.stdout)                        # exactly one JSON object
    assert KEYS <= set(obj)
    assert obj["n"] == 6 and obj["beta"] == 1.5 and obj["case"] == "2"
    assert obj["classification"] == "bistable: two zero-energy states"
    assert [s["kind"] for s in obj["stable_states"]] == ["zero-energy", "zero-energy"]
    for s in obj["stable_states"]:
        assert set(s) == {"h", "phi", "energy", "kind"}
    assert obj["stable_states"][0]["h"] == pytest.approx(4.8924, abs=1e-4)
    assert obj["stable_states"][0]["phi"] == pytest.approx(0.1791, abs=1e-4)   # radians
    assert set(obj["saddle"]) == {"h", "phi", "energy"}
    assert obj["saddle"]["phi"] == pytest.approx(np.pi / 3)
    assert obj["barrier"] == pytest.approx(obj["saddle"]["energy"])
    assert obj["d"] == pytest.approx(np.sqrt(29 - 20 * np.cos(1.5)))
    assert obj["lambda"] == pytest.approx((2 - 10 * np.cos(1.5)) / 2)


def test_analyze_json_nulls_for_a_monostable_unit():
    p = run("analyze", "--n", "10", "--a", "1", "--b", "2", "--c", "3.1", "--beta", "1.5", "--json")
    obj = json.loads(p.stdout)
    assert obj["saddle"] is None and obj["barrier"] is None
    assert len(obj["stable_states"]) == 1 and obj["case"] == "3(iii)"


def test_analyze_json_case_null_without_zero_energy_state():
    p = run("analyze", "--n", "6", "--a", "1", "--b", "2", "--c", "5", "--beta", "1.75", "--json")
    obj = json.loads(p.stdout)
    assert obj["case"] is None and obj["stable_states"][0]["kind"] == "prestressed"


def test_analyze_text_output_states_units():
    p = run("analyze", "--n", "6", "--a", "1", "--b", "2", "--c", "5", "--beta", "1.5")
    assert p.returncode == 0
    assert "bistable: two zero-energy states" in p.stdout and "rad" in p.stdout and "U/(EA c)" in p.stdout


@pytest.mark.slow
@pytest.mark.parametrize("args, needle", [
    (["--n", "2", "--a", "1", "--b", "2", "--c", "5", "--beta", "1.5"], "n = 2"),
    (["--n", "6", "--a", "1", "--b", "2", "--c", "5", "--beta", "4"], "beta = 4"),
    (["--n", "6", "--a", "10", "--b", "2", "--c", "5", "--beta", "1.5"], "convex"),
    (["--n", "6", "--a", "x", "--b", "2", "--c", "5", "--beta", "1.5"], "--a"),
    (["--n", "6", "--b", "2", "--c", "5", "--beta", "1.5"], "--a"),
    (["--n", "6", "--a", "nan", "--b", "2", "--c", "5", "--beta", "1.5"], "a = nan"),
    (["--n", "6.5", "--a", "1", "--b", "2", "--c", "5", "--beta", "1.5"], "integer"),
    (["--n", "6", "--a", "1", "--b", "2", "--c", "5", "--beta", "1.5", "--bogus"], "--bogus"),
])
def test_bad_input_exit_code_2_one_line_no_traceback(args, needle):
    p = run("analyze", *args, "--json")
    assert p.returncode == 2
    assert p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]
    assert "Traceback" not in p.stderr


def test_main_is_the_same_in_process():
    import io
    out = io.StringIO()
    assert main(["analyze", "--n", "6", "--a", "1", "--b", "2", "--c", "5", "--beta", "1.5", "--json"], out=out) == 0
    assert json.loads(out.getvalue())["case"] == "2"


def test_python_m_cko_works():
    p = subprocess.run([sys.executable, "-m", "cko", "analyze", "--n", "6", "--a", "1", "--b", "2", "--c", "5",
                        "--beta", "1.5", "--json"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and json.loads(p.stdout)["n"] == 6


@pytest.mark.slow
def test_figures_are_written_and_are_real_pictures(tmp_path):
    import matplotlib.image as mpimg
    p = run("figures", "--out", str(tmp_path / "figs"))
    assert p.returncode == 0, p.stderr
    names = sorted(os.listdir(tmp_path / "figs"))
    assert names == ["figure4_phase_diagram.png", "figure5_energy_landscape.png",
                     "figure6_tension_curves.png", "figure7_barrier_map.png"]
    for name in names:
        img = mpimg.imread(tmp_path / "figs" / name)
        assert img.shape[0] > 300 and img.shape[1] > 500
        # not blank: many distinct colours, and plenty of non-white pixels
        rgb = (img[..., :3] * 255).astype(int).reshape(-1, 3)
        assert len(np.unique(rgb[::7], axis=0)) > 50
        assert np.mean(np.all(rgb > 245, axis=1)) < 0.97
    assert "[4/4]" in p.stderr                       # progress on stderr
