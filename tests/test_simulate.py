"""``cko simulate`` and ``cko.simulation.simulate``: the record, the files, and refusals of bad input."""

import json

import numpy as np
import pytest

import cko
from cko.files import write_json
from cko.simulation.simulate import simulate
from untrusted import assert_no_partial, assert_refused, run_cko

SPEC = {"name": "fig12a-n6", "kind": "energy", "n": 6,
        "targets": [{"h1": 0.6, "h2": 0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0, "barrier": 5e-4}]}


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim") / "fig12a"
    d.mkdir()
    write_json(d / "design.json", cko.solve(SPEC).to_dict())
    return d


def test_the_record_has_every_field_and_the_rigid_model_is_the_design():
    t = cko.solve(SPEC).tessellation
    s = simulate(t, rings="rigid", robustness=False).to_dict()
    assert set(s) >= {"rings", "hinge_stiffness", "ring_stiffness_ratio", "states", "path", "collapse_order",
                      "barriers_full", "barriers_reduced", "path_peaks", "max_path_deviation_reduced", "robust_up_to_k",
                      "seconds", "bifurcations", "notes"}
    assert len(s["states"]) == t.m + 1 and s["collapse_order"] == [0, 1]
    np.testing.assert_allclose(s["barriers_full"], t.barrier, rtol=1e-8)
    np.testing.assert_allclose(s["barriers_reduced"], t.barrier, rtol=0)
    np.testing.assert_allclose(s["path_peaks"], t.barrier, rtol=1e-8)        # no snap-back: the saddles
    assert s["max_path_deviation_reduced"] <= 1e-9
    path = s["path"]
    assert len(path["force"]) == len(path["energy"]) == len(path["layer_energy"]) == len(path["displacement"])
    assert max(path["residual"]) <= 1e-8 / t.c[0] and path["stop"] == "all layers folded"
    stable = [z["height"] for z in path["load_free_states"] if z["kind"] == "stable"]   # found on the way
    np.testing.assert_allclose(stable, cko.compression_path(t).stable_heights[1:-1], atol=1e-9 * t.c[0])
    # with rigid rings and no hinges the creases hold all the energy
    np.testing.assert_allclose(np.sum(path["layer_energy"], axis=1), path["energy"], rtol=1e-9, atol=1e-18)


@pytest.mark.slow
def test_cko_simulate_writes_the_record_and_the_plot(designed):
    r = run_cko("simulate", designed)
    assert r.code == 0, r.stderr
    assert "collapse order (bottom = 1): 1, 2" in r.stdout and "bistable up to K = " in r.stdout
    sim = json.loads((designed / "simulation.json").read_text())
    assert sim["rings"] == "free" and sim["hinge_stiffness"] == 0.0
    np.testing.assert_allclose(sim["barriers_full"], sim["barriers_reduced"], rtol=1e-3)
    assert all(s["stable_full"] for s in sim["states"]) and sim["robust_up_to_k"] > 0
    # the sweep: at a tenth of the largest K every designed state still has a height near its own, the
    # barriers rise with K (the springs add energy) and near-rigid rings give back the designed barriers
    k_rows = [r for r in sim["sweep"] if r["parameter"] == "hinge_stiffness"]
    ratio_rows = {r["value"]: r for r in sim["sweep"] if r["parameter"] == "ring_stiffness_ratio"}
    assert [r["value"] for r in k_rows] == pytest.approx([sim["robust_up_to_k"] * f for f in (0.1, 1 / 3, 1)])
    assert all(b > r for b, r in zip(k_rows[-1]["barriers"], sim["barriers_reduced"]))
    np.testing.assert_allclose(ratio_rows[1e4]["barriers"], sim["barriers_reduced"], rtol=1e-4)
    assert "sweep ring_stiffness_ratio = 10:" in r.stdout
    assert (designed / "compression.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    from cko.pipeline.simulation_files import GIF_FRAMES

    with Image.open(designed / "compression.gif") as gif:                  # the tube compressing, frame by frame
        assert gif.n_frames == GIF_FRAMES and min(gif.size) >= 100
    assert_no_partial(designed)


@pytest.mark.parametrize("args, needle", [(["--rings", "loose"], "invalid choice"),
                                          (["--hinge-stiffness", "nan"], "hinge-stiffness"),
                                          (["--hinge-stiffness", "-1"], "'hinge_stiffness'"),
                                          (["--ring-stiffness-ratio", "0"], "'ring_stiffness_ratio'"),
                                          (["--steps", "0"], "steps = 0"), (["--steps", "1e9"], "steps"),
                                          (["--steps", "x" * 500], "not a whole number")])
def test_bad_options_are_refused_in_one_line(designed, args, needle):
    assert_refused(run_cko("simulate", designed, *args, "--no-robustness"), 2, needle)


def test_a_short_path_says_it_is_short_and_still_writes_every_file(designed):
    r = run_cko("simulate", designed, "--steps", "10", "--no-robustness")
    assert r.code == 0, r.stderr
    assert "path: 11 points, 10 steps" in r.stdout and "stopped before every layer folded" in r.stdout
    from PIL import Image

    with Image.open(designed / "compression.gif") as gif:                  # as many frames as points
        assert gif.n_frames == 11
    assert_no_partial(designed)


def test_a_picture_that_fails_its_check_exits_3_and_leaves_no_record(tmp_path, monkeypatch, capsys):
    import cko.pipeline.simulation_files as files
    from cko.errors import VerificationError
    from cko.pipeline.cli import main

    def broken(*args, **kwargs):
        raise VerificationError("compression.gif: 3 frames read back instead of 36")

    designed = tmp_path / "fig12a"
    designed.mkdir()
    write_json(designed / "design.json", cko.solve(SPEC).to_dict())
    monkeypatch.setattr(files, "animate_compression", broken)
    assert main(["simulate", str(designed), "--no-robustness", "--steps", "20"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "check failed: compression.gif" in err
    assert not (designed / "simulation.json").exists() and not (designed / "compression.gif").exists()
    assert_no_partial(designed)


def test_a_directory_without_a_design_is_refused(tmp_path):
    assert_refused(run_cko("simulate", tmp_path), 2, "design.json")


def test_the_batch_entry_records_every_outcome(tmp_path):
    from cko.pipeline.batch import simulate_entry

    made = tmp_path / "made"
    made.mkdir()
    write_json(made / "design.json", cko.solve(SPEC).to_dict())
    r = simulate_entry(made, rings="rigid", robustness=False)
    on_disk = json.loads((made / "simulation.json").read_text())
    assert r["status"] == on_disk["status"] == "ok" and on_disk["collapse_order"] == [0, 1]
    not_made = tmp_path / "not-made"
    not_made.mkdir()
    write_json(not_made / "design.json", {"name": "far", "status": "infeasible", "reason": "no design"})
    assert simulate_entry(not_made)["status"] == "skipped"
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "design.json").write_text("{not json")
    r = simulate_entry(broken)
    assert r["status"] == "invalid" and json.loads((broken / "simulation.json").read_text())["status"] == "invalid"
    from PIL import Image

    for d in (not_made, broken):                          # pictures saying why: no earlier run's animation
        assert (d / "compression.png").read_bytes()[:4] == b"\x89PNG"
        with Image.open(d / "compression.gif") as gif:
            assert gif.format == "GIF" and gif.n_frames == 1


@pytest.mark.parametrize("full, reduced, rings, order, expected", [
    ([True, True], [True, True], "free", ([0], [0]), ("yes", "yes")),
    ([True, False], [True, True], "free", ([0], [0]), ("only with rigid rings", "yes")),
    ([True, None], [True, True], "free", ([0], [1]), ("undecided", "no")),
    ([False, True], [False, True], "rigid", ([0], [0]), ("no", "yes")),
])
def test_summary_columns_say_what_the_simulation_found(tmp_path, full, reduced, rings, order, expected):
    from cko.pipeline.summary import _simulation_columns

    states = [{"stable_full": f, "stable_reduced": r} for f, r in zip(full, reduced)]
    write_json(tmp_path / "simulation.json", {"status": "ok", "rings": rings, "states": states,
                                              "collapse_order": order[0], "designed_order": order[1],
                                              "robust_up_to_k": 2.5e-5})
    cols = _simulation_columns(tmp_path)
    assert (cols["stable_full_model"], cols["collapse_as_designed"]) == expected and cols["robust_up_to_k"] == "2.5e-05"
    write_json(tmp_path / "simulation.json", {"status": "skipped", "reason": "design infeasible"})
    assert set(_simulation_columns(tmp_path).values()) == {""}
