"""Benchmark suite: the nodal bar-and-hinge simulation (cko.simulation) against the reduced model, its speed
against degrees of freedom, and what the free-ring model says about the paper's catalog.

1. Agreement: with rigid rings and no hinges the nodal model is the paper's reduced model, so its path's
   barriers are the designed ones and its energy the reduced energy at the same layer heights
   (:func:`cko.simulation.simulate.max_path_deviation_reduced`).  Designs: the bilayer and trilayer of
   figure 12, a five-layer design whose path snaps back, and the symmetric hyperboloid of figure 8(a)
   (branch points between mirror layers).
2. Speed: seconds of the whole compression path (:func:`cko.simulation.path.compression`) against the
   coordinates it solves for, rigid and free rings, from the figure 12(b) trilayer (3 x 8) to 20 x 20
   hyperboloids, and a 10 x 20 energy design (cones of alternating radius: many more steps).
3. The paper's catalog with free rings and ``K = 0``: each design's stability in the full model, how far
   its barriers move from the designed ones, and the largest hinge stiffness at which it stays bistable.
"""

from __future__ import annotations

import os

import numpy as np

from .plots import loglog_plot
from .problems import FIG8A, FIG12A, FIG12B, SNAP_BACK, surface_spec
from .records import Record, Section, median_time

__all__ = ["simulation_section"]

ENERGY_10X20 = {"name": "energy-10x20", "kind": "energy", "n": 20,
                "targets": [{"h1": 0.3 + 0.05 * i, "h2": 0, "barrier": 1e-4 * (1 + 0.5 * i)} for i in range(10)]}

AGREEMENT = "largest |barrier_full / designed - 1| over the layers; max_path_deviation_reduced (fraction of " \
            "the largest barrier)"
SPEED = "largest residual force of the path's points (F/EA per length, times c_1)"
CATALOG = "largest |barrier_full / designed - 1| over the layers that snap alone (free rings, K = 0)"


def _agreement(repeat, say):
    from ..design import solve
    from ..errors import CkoError
    from ..simulation.simulate import simulate

    specs = [FIG12A, FIG12B, SNAP_BACK]
    try:
        specs.append({**_paper()["fig8a-hyperboloid"], "name": "fig8a-hyperboloid"})
    except (OSError, KeyError, CkoError):
        pass
    records = []
    for spec in specs:
        say(f"simulate: agreement, {spec['name']}")
        t = solve(spec).tessellation
        sim, sec, runs = median_time(lambda: simulate(t, rings="rigid", robustness=False), repeat)
        errs = [abs(b / d - 1) for b, d in zip(sim.barriers_full, t.barrier) if b is not None]
        err = max(errs) if len(errs) == t.m else None
        records.append(Record("simulate", spec["name"], "rigid rings, K = 0", {"m": t.m, "n": t.n}, sec, runs, err,
                              AGREEMENT, {"max_path_deviation_reduced": sim.max_path_deviation_reduced,
                                          "points": len(sim.path["height"]), "branch_points": len(sim.bifurcations),
                                          "snap_back": bool(np.any(np.diff(sim.path["height"]) > 0)),
                                          "layers_with_a_barrier": len(errs)}))
    return records


def _paper():
    from ..pipeline.catalog import load_catalogs

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return load_catalogs([os.path.join(root, "config", "catalogs", "paper.yaml")])


def _speed_cases(quick):
    cases = [("fig12b 3 x 8", FIG12B)]
    if quick:
        return cases
    for m, n in ((6, 10), (10, 20), (20, 20)):
        cases.append((f"fig8a hyperboloid {m} x {n}", surface_spec("f8a", FIG8A, m, n)))
    cases.append(("energy 10 x 20", ENERGY_10X20))
    return cases


def _speed(quick, repeat, say):
    from ..design import solve
    from ..simulation.nodal import Coordinates, NodalModel
    from ..simulation.path import compression

    records = []
    for name, spec in _speed_cases(quick):
        t = solve(spec).tessellation
        model = NodalModel(t)
        for rings in ("rigid", "free"):
            say(f"simulate: path, {name}, {rings} rings")
            runs = 1 if (rings == "free" and t.m * t.n >= 200) else repeat
            p, sec, all_runs = median_time(lambda: compression(model, rings=rings), runs)
            dof = Coordinates(model, rings, height=True).size
            records.append(Record("simulate", name, f"path, {rings} rings", {"m": t.m, "n": t.n, "dof": dof}, sec,
                                  all_runs, float(np.max(p.residual) * t.c[0]), SPEED,
                                  {"points": len(p.height), "stop": p.stop, "branch_points": len(p.bifurcations),
                                   "limit_points": len(p.limit_points)}))
    return records


def _catalog(say):
    from ..design import solve
    from ..errors import CkoError
    from ..simulation.simulate import simulate

    try:
        paper = _paper()
    except (OSError, CkoError):                            # run outside the source tree: no catalog to read
        return []
    records = []
    for name, spec in paper.items():
        if spec.get("kind") == "unit":
            continue
        try:
            t = solve({"name": name, **spec}).tessellation
        except CkoError:                                   # the catalog's deliberately infeasible entry
            continue
        say(f"simulate: catalog, {name}")
        try:
            sim, sec, runs = median_time(lambda: simulate(t, rings="free"), 1)
        except CkoError as exc:                            # the report says so; the other designs go on
            records.append(Record("simulate", name, "free rings, K = 0", {"m": t.m, "n": t.n}, None, [], None,
                                  CATALOG, {"stable_full": "-", "verdicts": [], "robust_up_to_k": None,
                                            "collapse_as_designed": None, "layers_with_a_barrier": 0,
                                            "notes": [f"no simulation: {exc}"], "max_path_deviation_reduced": None}))
            continue
        alone = [(b, d) for b, d in zip(sim.barriers_full, t.barrier) if b is not None]
        err = max(abs(b / d - 1) for b, d in alone) if alone else None
        stable = [s["stable_full"] for s in sim.states]
        records.append(Record("simulate", name, "free rings, K = 0", {"m": t.m, "n": t.n}, sec, runs, err, CATALOG,
                              {"stable_full": "yes" if all(x is True for x in stable) else
                               ("no" if any(x is False for x in stable) else "undecided"),
                               "verdicts": [s["verdict_full"] for s in sim.states],
                               "robust_up_to_k": sim.robust_up_to_k,
                               "collapse_as_designed": sim.collapse_order == sim.designed_order,
                               "layers_with_a_barrier": len(alone), "notes": sim.notes,
                               "max_path_deviation_reduced": sim.max_path_deviation_reduced}))
    return records


def simulation_section(out_dir, quick=False, progress=None):
    """The nodal simulation: agreement with the reduced model, path seconds against degrees of freedom,
    and the paper's catalog in the free-ring model.

    Parameters
    ----------
    out_dir : path
    quick : bool
        The figure 12 designs only, one run each, no catalog (for CI).

    Returns
    -------
    Section
    """
    say = progress or (lambda msg: None)
    repeat = 1 if quick else 3
    agreement = _agreement(repeat, say) if not quick else _agreement_quick(say)
    speed = _speed(quick, repeat, say)
    catalog = [] if quick else _catalog(say)
    figures = [_plot(speed, out_dir)]
    records = agreement + speed + catalog
    return Section("Nodal simulation: agreement, speed and the paper's catalog", records,
                   _markdown(agreement, speed, catalog, figures, repeat), figures, _headlines(agreement, speed, catalog))


def _agreement_quick(say):
    from ..design import solve
    from ..simulation.simulate import simulate

    say("simulate: agreement, fig12a")
    t = solve(FIG12A).tessellation
    sim, sec, runs = median_time(lambda: simulate(t, rings="rigid", robustness=False), 1)
    err = max(abs(b / d - 1) for b, d in zip(sim.barriers_full, t.barrier))
    return [Record("simulate", FIG12A["name"], "rigid rings, K = 0", {"m": t.m, "n": t.n}, sec, runs, err, AGREEMENT,
                   {"max_path_deviation_reduced": sim.max_path_deviation_reduced, "points": len(sim.path["height"]),
                    "branch_points": 0, "snap_back": False, "layers_with_a_barrier": t.m})]


def _plot(speed, out_dir):
    """Path seconds against coordinates: one line per ring condition through the designs of one family (the
    figure 8a hyperboloid at growing sizes), the other designs as markers of their own."""
    series = []
    for rings, style in (("rigid", "o"), ("free", "s")):
        rs = [r for r in speed if r.method == f"path, {rings} rings"]
        for family in dict.fromkeys(r.problem.rsplit(" ", 3)[0] for r in rs):
            fs = [r for r in rs if r.problem.rsplit(" ", 3)[0] == family]
            line = "-" if rings == "rigid" else "--"
            label = family if len(fs) > 1 else fs[0].problem
            series.append((f"{label}, {rings} rings", [r.sizes["dof"] for r in fs], [r.seconds for r in fs],
                           style + (line if len(fs) > 1 else "")))
    return loglog_plot(os.path.join(out_dir, "simulation_time_vs_dof.png"), series,
                       "coordinates of the path (degrees of freedom)", "seconds (median)",
                       "Nodal simulation: the whole compression path", floor=1e-6)


def _headlines(agreement, speed, catalog):
    from .tables import fmt

    out = []
    errs = [r.error for r in agreement if r.error is not None]
    dev = max(r.extra["max_path_deviation_reduced"] for r in agreement)
    if errs:
        out.append(f"Nodal simulation, rigid rings: barriers equal the designed ones to {fmt(max(errs))} relative "
                   f"and the path's energy the reduced model's to {fmt(dev)} of the largest barrier "
                   f"({len(agreement)} designs, snap-backs and branch points included).")
    tri = next((r for r in speed if r.problem.startswith("fig12b") and "free" in r.method), None)
    big = next((r for r in speed if r.problem == "fig8a hyperboloid 10 x 20" and "free" in r.method), None)
    hard = next((r for r in speed if r.problem == "energy 10 x 20" and "free" in r.method), None)
    if tri:
        out.append(f"Nodal simulation: the figure 12(b) trilayer's whole free-ring compression path takes "
                   f"{fmt(tri.seconds)} s ({tri.sizes['dof']} coordinates, {tri.extra['points']} points)"
                   + (f"; a 10 x 20 hyperboloid's {fmt(big.seconds)} s ({big.sizes['dof']} coordinates)" if big else "")
                   + (f"; the 10 x 20 energy design's {fmt(hard.seconds)} s ({hard.extra['points']} points)"
                      if hard else "") + ".")
    if catalog:
        bistable = [r for r in catalog if r.extra["stable_full"] == "yes"]
        ks = [r.extra["robust_up_to_k"] for r in catalog if r.extra["robust_up_to_k"]]
        out.append(f"Paper's catalog, free rings, K = 0: {len(bistable)} of {len(catalog)} designs have every designed "
                   f"state stable (or stable at zero energy) in the full model; bistable up to K from "
                   f"{fmt(min(ks)) if ks else '-'} to {fmt(max(ks)) if ks else '-'}.")
    return out


def _markdown(agreement, speed, catalog, figures, repeat):
    from .tables import fmt, md_table

    lines = ["## Nodal simulation: agreement, speed and the paper's catalog", "",
             "The nodal bar-and-hinge model (`cko simulate`, `cko.simulation`): every vertex a node, every edge a "
             "bar, every fold line a rotational spring.  With rigid rings and no hinges it is the paper's reduced "
             "model, which is the check of the whole implementation; with free rings only the end rings are rigid "
             f"plates.  Medians of {repeat} run(s), seconds.", "",
             "**Agreement with the reduced model** (rigid rings, K = 0; the whole `cko.simulate` record: stability "
             f"of every designed state, the path, its load-free states).  Error: {AGREEMENT}.", "",
             md_table(["design", "m x n", "seconds", "barrier error", "energy deviation", "points", "snap-back",
                       "branch points"],
                      [[r.problem, f"{r.sizes['m']} x {r.sizes['n']}", r.seconds, r.error,
                        r.extra["max_path_deviation_reduced"], r.extra["points"], r.extra["snap_back"],
                        r.extra["branch_points"]] for r in agreement]), "",
             f"**The whole compression path** (`cko.simulation.path.compression`), seconds against coordinates.  "
             f"Error: {SPEED}.", "",
             md_table(["design", "rings", "m x n", "coordinates", "seconds", "points", "residual", "limit points",
                       "branch points"],
                      [[r.problem, r.method.split(", ")[1], f"{r.sizes['m']} x {r.sizes['n']}", r.sizes["dof"],
                        r.seconds, r.extra["points"], r.error, r.extra["limit_points"], r.extra["branch_points"]]
                       for r in speed]), "",
             f"![path seconds against degrees of freedom]({os.path.basename(figures[0])})", ""]
    free = [r for r in speed if "free" in r.method]
    if len(free) >= 3:
        dof = np.array([r.sizes["dof"] for r in free], float)
        sec = np.array([r.seconds for r in free], float)
        k = float(np.polyfit(np.log(dof), np.log(sec), 1)[0])
        lines += [f"Free rings: seconds grow like (coordinates)^{fmt(k, 2)} over these designs; the number of "
                  "points depends on the design (how far its creases turn), not on its size alone.", ""]
    if catalog:
        lines += ["**The paper's catalog, free rings, K = 0** (`cko simulate DIR`, robustness included).  Error: "
                  f"{CATALOG}.", "",
                  md_table(["design", "m x n", "stable in the full model", "verdicts", "barrier change",
                            "bistable up to K", "collapse as designed", "seconds"],
                           [[r.problem, f"{r.sizes['m']} x {r.sizes['n']}", r.extra["stable_full"],
                             ", ".join(r.extra["verdicts"]), r.error, r.extra["robust_up_to_k"],
                             r.extra["collapse_as_designed"], r.seconds] for r in catalog]), ""]
        noted = [(r.problem, n) for r in catalog for n in r.extra["notes"]]
        if noted:
            lines += ["Notes of the simulations:", ""] + [f"- {p}: {n}" for p, n in noted] + [""]
    return "\n".join(lines)
