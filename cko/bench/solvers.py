"""Benchmark suite: each inverse-design solver against the generic baseline.

Problems (the paper's sections 3 and 4), for ``m`` layers of ``n`` cells:

- non-developable curvature programming of the figure 8(a) hyperboloid
  ``R(z) = 3 sqrt(1 + 3 z^2 / 25)``, ``-5 <= z <= 5`` (closed form,
  ``docs/model.md``, "Reduction 1");
- developable curvature programming of the figure 10(c) cone
  ``R(z) = (18 - z) / 2``, ``0 <= z <= 12`` (shooting on (3.9), reduction 2);
- energy programming (4.2) of ``m`` layers cycling through the targets of
  figure 11 (reduction 3: scans and Brent over every branch).

The baseline (``method="baseline"``) hands the paper's formulation to SLSQP
(:mod:`cko.design.baseline`), the analogue of the paper's ``fgoalattain``.
Both are timed on the same problems in the same run (the solver's own
seconds, spec parsing and checks excluded) and judged by the same error,
computed from the returned tessellation by re-evaluating the paper's
equations (:func:`design_error`).  The baseline is run for growing ``m``
while its time, extrapolated from the last run, stays within the budget;
larger ``m`` is recorded as skipped.
"""

from __future__ import annotations

import os

import numpy as np

from ..design import solve
from ..errors import CkoError
from .plots import figure, loglog_plot, save
from .problems import FIG8A, FIG10C, surface_spec
from .records import Record, median_time
from .records import Section

__all__ = ["solvers_section", "design_error", "state_equation_residual", "problem_spec", "PROBLEMS",
           "SURFACE_ERROR", "ENERGY_ERROR"]

LAYERS = (2, 6, 12, 24, 50, 100)
CELLS = (4, 6, 10, 20, 40)
QUICK_LAYERS = (2, 6, 12)
QUICK_CELLS = (4, 10)
#: The baseline's seconds grow about like m**1.5 (SLSQP on 5 m + 1 variables: measured exponents 0.8 from
#: m = 2 to 12 and 1.9 from 50 to 100): a size whose predicted time exceeds the budget is skipped, not started.
BASELINE_GROWTH = 1.5
#: Seconds one baseline run may be expected to take (see :data:`BASELINE_GROWTH`).
BASELINE_BUDGET_S = 45.0

#: Cycle of per-layer energy targets (figure 11: h1, h2 in units of c_1, barrier U/(EA c_1)).
ENERGY_TARGETS = ({"h1": 0.8, "h2": 0.2, "barrier": 1e-3}, {"h1": 0.6, "h2": 0.0, "barrier": 5e-4},
                  {"h1": 0.7, "h2": 0.1, "barrier": 8e-4})

PROBLEMS = {
    "non-developable": "non-developable fig 8a hyperboloid",
    "developable": "developable fig 10c cone",
    "energy": "energy targets (fig 11 cycle)",
}

SURFACE_ERROR = ("largest of: ring distance to the target generator / largest radius (3.7); relative residual of "
                 "the state equations (3.2)-(3.5); for developable designs the angle-sum defect (3.9) in rad and the "
                 "height mismatch (3.6) / span")
ENERGY_ERROR = ("largest of: relative error of barriers and heights (heights / c_1) against the targets (4.2); "
                "relative residual of the state equations (3.2)-(3.5)")


def problem_spec(kind, m, n):
    """The design spec of benchmark problem ``kind`` with ``m`` layers of ``n`` cells."""
    if kind == "non-developable":
        return surface_spec("f8a", FIG8A, m, n)
    if kind == "developable":
        return surface_spec("f10c", FIG10C, m, n, developable=True)
    if kind == "energy":
        return {"name": f"energy-{m}x{n}", "kind": "energy", "n": n,
                "targets": [dict(ENERGY_TARGETS[i % len(ENERGY_TARGETS)]) for i in range(m)]}
    raise ValueError(f"unknown benchmark problem {kind!r}")


def state_equation_residual(t):
    """Largest relative residual of (3.2)-(3.5) over the layers and both designed states.

    ``|h_k^2 + R_i^2 + R_{i+1}^2 - 2 R_i R_{i+1} cos(phi_k) - c_i^2| / c_i^2`` and
    ``|sin(phi_k + pi/n) - lambda_i|`` for ``k = 1, 2``, ``lambda_i`` from the
    cell (below (2.15)).  Dimensionless.
    """
    R = np.asarray(t.radii, float)
    Ri, Rj = R[:-1], R[1:]
    c = np.asarray(t.c, float)
    lam = np.asarray(t.units.lam, float)
    worst = 0.0
    for h, phi in ((t.h1, t.phi1), (t.h2, t.phi2)):
        h, phi = np.asarray(h, float), np.asarray(phi, float)
        length = np.abs(h * h + Ri * Ri + Rj * Rj - 2 * Ri * Rj * np.cos(phi) - c * c) / (c * c)
        twist = np.abs(np.sin(phi + np.pi / t.n) - lam)
        worst = max(worst, float(np.max(length)), float(np.max(twist)))
    return worst


def design_error(result):
    """Error of a :class:`~cko.design.DesignResult` (see :data:`SURFACE_ERROR`, :data:`ENERGY_ERROR`)."""
    t, spec = result.tessellation, result.spec
    err = state_equation_residual(t)
    if spec["kind"] == "energy":
        return max(err, float(result.solver["residual"]))
    err = max(err, result.fit["max_ring_error"] / float(np.max(t.radii)))
    if spec.get("developable"):
        span = spec["surface"]["z"][1] - spec["surface"]["z"][0]
        err = max(err, float(np.ptp(t.units.alpha + t.beta)), abs(float(np.sum(t.h1)) - span) / span)
    return err


def _run(kind, m, n, method, repeat):
    spec = problem_spec(kind, m, n)
    sizes = {"m": m, "n": n}
    definition = ENERGY_ERROR if kind == "energy" else SURFACE_ERROR
    label = "auto" if method == "auto" else "baseline"
    try:
        results = []
        _, wall, _ = median_time(lambda: results.append(solve(spec, method=method)), 1)
        extra_runs = repeat - 1 if wall < 1.0 else (min(2, repeat - 1) if wall < 3.0 else 0)
        for _ in range(extra_runs):
            results.append(solve(spec, method=method))
    except CkoError as exc:
        return Record("solvers", PROBLEMS[kind], label, sizes, None, [], None, definition,
                      {"status": "refused", "reason": str(exc).splitlines()[0][:300]})
    runs = [r.solver["seconds"] for r in results]
    r = results[0]
    return Record("solvers", PROBLEMS[kind], label, sizes, float(np.median(runs)), runs, design_error(r), definition,
                  {"status": "ok" if r.passed else "check failed", "method_detail": r.solver["method"],
                   "failed_checks": [c.name for c in r.checks if not c.passed]})


def solvers_section(out_dir, quick=False, progress=None, budget_s=None):
    """Solvers against the baseline on the same problems in the same run.

    Parameters
    ----------
    out_dir : path
        Where the plots go.
    quick : bool
        ``m`` in (2, 6, 12), ``n`` in (4, 10); the baseline only at ``m = 2``,
        ``n = 10`` (for CI).
    budget_s : float or None
        The baseline skips a size (per problem and ``n``) whose time,
        extrapolated from its last run as ``m**1.5``
        (:data:`BASELINE_GROWTH`), exceeds this (default
        :data:`BASELINE_BUDGET_S`; quick: one size only).

    Returns
    -------
    Section
    """
    say = progress or (lambda msg: None)
    layers, cells = (QUICK_LAYERS, QUICK_CELLS) if quick else (LAYERS, CELLS)
    budget = BASELINE_BUDGET_S if budget_s is None else budget_s
    repeat = 3 if quick else 5
    records = []
    solve(problem_spec("non-developable", 2, 4))                 # warm-up: imports outside the timings
    for kind in PROBLEMS:
        for n in cells:
            last = None                                  # (m, seconds) of the last baseline run
            for m in layers:
                say(f"solvers: {PROBLEMS[kind]}, m = {m}, n = {n}")
                records.append(_run(kind, m, n, "auto", repeat))
                if quick and (m, n) != (2, 10):
                    continue
                if last is not None and last[1] * (m / last[0]) ** BASELINE_GROWTH > budget:
                    records.append(Record("solvers", PROBLEMS[kind], "baseline", {"m": m, "n": n}, None, [], None,
                                          records[-1].error_definition,
                                          {"status": "skipped", "reason": f"baseline took {last[1]:.0f} s at "
                                           f"m = {last[0]}, so about {last[1] * (m / last[0]) ** BASELINE_GROWTH:.0f}"
                                           f" s expected at m = {m} (budget {budget:g} s per run)"}))
                    continue
                rec = _run(kind, m, n, "baseline", 3)
                records.append(rec)
                if rec.seconds is not None:
                    last = (m, rec.seconds)
    figures = [_pareto_plot(records, out_dir), _growth_plot(records, out_dir, 10)]
    return Section("Inverse design: solvers against the baseline", records, _markdown(records, figures), figures,
                   _headlines(records))


def _headlines(records):
    from .tables import fmt

    out = []
    for problem in PROBLEMS.values():
        timed = [(a, b) for a, b in _pairs(records) if a.problem == problem and a.seconds and b.seconds]
        if not timed:
            continue
        ratios = np.array([b.seconds / a.seconds for a, b in timed])
        ours = [a.error for a, _ in timed if a.error is not None]
        base = [b.error for _, b in timed if b.error is not None]
        failed = sum(b.extra.get("status") != "ok" for _, b in timed)
        out.append(f"Inverse design, {problem}: cko {fmt(float(np.median(ratios)))}x faster than the SLSQP baseline "
                   f"(median over {len(timed)} (m, n); range {fmt(float(ratios.min()))}x-{fmt(float(ratios.max()))}x), "
                   f"largest error {fmt(max(ours)) if ours else '-'} against the baseline's "
                   f"{fmt(max(base)) if base else '-'}; the baseline failed a check on {failed} of {len(timed)}.")
    skipped = [r for r in records if r.extra.get("status") == "skipped"]
    if skipped:
        out.append(f"The baseline exceeded its time budget and was skipped at {len(skipped)} larger (m, n); cko "
                   f"solved the whole grid up to m = {max(r.sizes['m'] for r in records if r.method == 'auto')} "
                   f"(slowest: {fmt(max(r.seconds for r in records if r.method == 'auto' and r.seconds))} s).")
    return out


def _pairs(records):
    """(auto, baseline) record pairs of the same problem and sizes where both answered."""
    base = {(r.problem, r.sizes["m"], r.sizes["n"]): r for r in records if r.method == "baseline"}
    out = []
    for r in records:
        if r.method == "auto":
            b = base.get((r.problem, r.sizes["m"], r.sizes["n"]))
            if b is not None:
                out.append((r, b))
    return out


def _pareto_plot(records, out_dir):
    fig, ax = figure()
    markers = {"non-developable fig 8a hyperboloid": "o", "developable fig 10c cone": "s",
               "energy targets (fig 11 cycle)": "^"}
    for problem, mk in markers.items():
        for method, colour in (("auto", "tab:blue"), ("baseline", "tab:red")):
            rs = [r for r in records if r.problem == problem and r.method == method and r.seconds is not None]
            if rs:
                ax.loglog([r.seconds for r in rs], [max(r.error, 1e-17) for r in rs], mk, color=colour,
                          mfc="none" if method == "baseline" else colour, ms=6,
                          label=f"{'cko' if method == 'auto' else 'baseline (SLSQP)'}: {problem}")
    ax.set_xlabel("solver seconds (median)")
    ax.set_ylabel("design error (dimensionless, see definitions)")
    ax.set_title("Inverse design: time against error, every (m, n) measured", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, os.path.join(out_dir, "solvers_pareto.png"))


def _growth_plot(records, out_dir, n):
    series = []
    for problem in PROBLEMS.values():
        for method, style in (("auto", "o-"), ("baseline", "s--")):
            rs = [r for r in records if r.problem == problem and r.method == method and r.sizes["n"] == n
                  and r.seconds is not None]
            if rs:
                series.append((f"{'cko' if method == 'auto' else 'baseline'}: {problem}",
                               [r.sizes["m"] for r in rs], [r.seconds for r in rs], style))
    return loglog_plot(os.path.join(out_dir, "solvers_time_vs_m.png"), series, "layers m",
                       "solver seconds (median)", f"Inverse design: time against m (n = {n})", floor=1e-9)


def growth_exponent(ms, seconds):
    """Least-squares slope of ``log seconds`` against ``log m`` (None with fewer than 3 points)."""
    ms, seconds = np.asarray(ms, float), np.asarray(seconds, float)
    ok = np.isfinite(seconds) & (seconds > 0)
    if ok.sum() < 3:
        return None
    return float(np.polyfit(np.log(ms[ok]), np.log(seconds[ok]), 1)[0])


def _markdown(records, figures):
    """The section's markdown: the comparison with the baseline, cko on the whole grid, the refusals, the figures."""
    lines = ["## Inverse design: solvers against the baseline", "",
             "cko's solvers (`method=\"auto\"`: closed form, shooting on (3.9), branch-complete root finding) and "
             "the baseline (`method=\"baseline\"`: SLSQP on the paper's formulation, as the paper's "
             "`fgoalattain`), same problems, same run.  Seconds are the solver's own (median of up to 5 runs for "
             "cko, up to 3 for the baseline; spec parsing and checks excluded).", "",
             f"Error, surfaces: {SURFACE_ERROR}.", "", f"Error, energy: {ENERGY_ERROR}.", ""]
    lines += _side_by_side(records)
    lines += _grid_tables(records)
    lines += _refusals(records)
    lines += [f"![time against error]({os.path.basename(figures[0])})", "",
              f"![time against m]({os.path.basename(figures[1])})", ""]
    return "\n".join(lines)


def _side_by_side(records):
    """Markdown lines: cko and the baseline on every problem where the baseline ran, and the speed-ups."""
    from .tables import fmt, md_table

    pairs = _pairs(records)
    rows = []
    for a, b in pairs:
        ratio = b.seconds / a.seconds if (a.seconds and b.seconds) else None
        rows.append([a.problem, a.sizes["m"], a.sizes["n"], fmt(a.seconds), fmt(a.error),
                     fmt(b.seconds) if b.seconds is not None else b.extra.get("status", "-"),
                     fmt(b.error), fmt(ratio) + ("x" if ratio else ""),
                     f"{a.extra.get('status', '-')} / {b.extra.get('status', '-')}"])
    lines = ["### Side by side (where the baseline ran)", "",
             md_table(["problem", "m", "n", "cko s", "cko error", "baseline s", "baseline error",
                       "speed-up", "status cko / baseline"], rows), ""]
    timed = [(a, b) for a, b in pairs if a.seconds and b.seconds]
    if timed:
        ratios = np.array([b.seconds / a.seconds for a, b in timed])
        lines += [f"Speed-up over the {len(timed)} problems where both ran: median {fmt(float(np.median(ratios)))}x, "
                  f"range {fmt(float(ratios.min()))}x to {fmt(float(ratios.max()))}x.  Largest cko error "
                  f"{fmt(max(a.error for a, _ in timed))}; largest baseline error "
                  f"{fmt(max(b.error for _, b in timed if b.error is not None))}.", ""]
    skipped = [r for r in records if r.extra.get("status") == "skipped"]
    if skipped:
        lines += [f"The baseline was skipped at {len(skipped)} larger sizes ({skipped[0].extra['reason']}, and "
                  "similar).", ""]
    return lines


def _grid_tables(records):
    """Markdown lines: cko on the whole grid, one table of seconds (error in brackets) per problem, and the
    growth exponents."""
    from .tables import fmt, md_table

    lines = ["### cko on the whole grid (solver seconds; error in brackets)", ""]
    for problem in PROBLEMS.values():
        rs = [r for r in records if r.problem == problem and r.method == "auto"]
        ms = sorted({r.sizes["m"] for r in rs})
        ns = sorted({r.sizes["n"] for r in rs})
        table = []
        for m in ms:
            row = [m]
            for n in ns:
                r = next((x for x in rs if x.sizes == {"m": m, "n": n}), None)
                if r is None or r.seconds is None:
                    row.append("refused" if r is not None else "-")
                else:
                    row.append(f"{fmt(r.seconds)} ({fmt(r.error, 2)})" + ("" if r.extra["status"] == "ok" else " †"))
            table.append(row)
        exps = [growth_exponent([r.sizes["m"] for r in rs if r.sizes["n"] == n],
                                [r.seconds if r.seconds else np.nan for r in rs if r.sizes["n"] == n]) for n in ns]
        lines += [f"**{problem}**", "", md_table(["m \\ n"] + [str(n) for n in ns], table), "",
                  "growth exponent k of seconds ~ m^k: " + ", ".join(
                      f"n = {n}: {fmt(k, 2)}" for n, k in zip(ns, exps)), ""]
    return lines


def _refusals(records):
    """Markdown lines: the refusals (each once) and the first failed checks; none if there are neither."""
    refused = [r for r in records if r.extra.get("status") == "refused"]
    failed = [r for r in records if r.extra.get("status") == "check failed"]
    if not (refused or failed):
        return []
    lines = ["† a check failed (the design is reported, the check says which).  Refusals:", ""]
    seen = set()
    for r in refused:
        key = (r.problem, r.method, r.extra["reason"][:60])
        if key not in seen:
            seen.add(key)
            lines.append(f"- {r.problem}, {r.method}, m = {r.sizes['m']}, n = {r.sizes['n']}: "
                         f"{r.extra['reason']}")
    for r in failed[:12]:
        lines.append(f"- check failed: {r.problem}, {r.method}, m = {r.sizes['m']}, n = {r.sizes['n']}: "
                     + "; ".join(r.extra["failed_checks"]))
    lines.append("")
    return lines
