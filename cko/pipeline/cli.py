"""Command-line interface: a thin layer over the Python API.

Exit codes: 0 success; 1 an unexpected error, a bug in cko (one line on
stderr; ``CKO_DEBUG=1`` adds the traceback); 2 invalid input or an impossible
request, including an output directory that cannot be written or is busy
(one line on stderr, no traceback); 3 a check or a file verification failed
(``cko design``, ``cko fabricate``: nothing moved into place); 4 infeasible
spec (``cko design``) or no equilibrium path (``cko simulate``).  numpy's floating-point warnings are not printed: every
result is checked, and a message is one line.
"""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import CkoError

__all__ = ["main", "EXIT_OK", "EXIT_INVALID"]

EXIT_OK = 0
#: An unexpected exception: a bug in cko, reported in one line (``CKO_DEBUG=1``: with the traceback).
EXIT_BUG = 1
#: Invalid input: a bad option, a malformed number, an invalid unit or spec.
EXIT_INVALID = 2
#: ``cko design``: a design was made, but a check failed (design.json says which).
EXIT_CHECK_FAILED = 3
#: ``cko design``: no design satisfies the spec (stderr names layer and condition).
EXIT_INFEASIBLE = 4
#: ``cko simulate``: the compression path could not be followed (the reason on stderr).
EXIT_NO_PATH = 4


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code :data:`EXIT_INVALID`."""

    def error(self, message):
        import re

        # argparse quotes the offending value whole: cut long values, keep the rest (the choices) readable
        message = re.sub(r"'([^']{60})[^']+'", lambda m: f"'{m.group(1)}...'", " ".join(message.split()))
        sys.stderr.write(f"{self.prog}: error: {_one_line(message)}\n")
        raise SystemExit(EXIT_INVALID)


def _number(text):
    """A number flag of ``cko fabricate``, any float (NaN too): its range is the option's
    (:func:`cko.inputs.positive_number`, via :class:`~cko.fabrication.fabricate.FabricationOptions`)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _cells(text):
    """``--n``: an integer ``3 <= n <= n_max()`` (the design schema's maximum); 6.5, 1e15, nan, inf refused."""
    from ..inputs import finite_float
    from ..model.unit import n_max

    try:
        value = int(text)
    except ValueError:
        x = finite_float(text, text=True)
        if x is None or x != int(x):
            raise argparse.ArgumentTypeError(f"n = {text.strip()} is not an integer") from None
        value = int(x)
    if not 3 <= value <= n_max():
        raise argparse.ArgumentTypeError(f"n = {text.strip()} violates the condition 3 <= n <= {n_max()} "
                                         "(the design schema's range)")
    return value


def _finite_number(name):
    """A length or angle of ``cko analyze``: a finite number (NaN and inf are invalid input, not a unit)."""
    from ..inputs import finite_number

    def parse(text):
        return finite_number(text, text=True, error=argparse.ArgumentTypeError, what=f"{name} = {text.strip()}")
    return parse


#: ``cko simulate --steps``: at most this many continuation steps (a bound on time and memory).
MAX_PATH_STEPS = 100_000


def _whole_number(name, most):
    """A whole-number flag ``--<name>`` from 1 to ``most``: ``--steps`` (continuation steps, at most
    :data:`MAX_PATH_STEPS`) and ``--jobs`` (processes of ``cko fabricate``: its outputs split into two groups)."""
    def parse(text):
        try:
            n = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text.strip()[:40]!r} is not a whole number") from None
        if not 1 <= n <= most:
            raise argparse.ArgumentTypeError(f"{name} = {n} is outside 1 .. {most}")
        return n
    return parse


def _format_state(i, s):
    return f"  {i}  {s.kind:<12} h = {s.h:<12.6g} phi = {s.phi:<10.6g} energy = {s.energy:.6g}"


def _print_analysis(r, out):
    yes = lambda x: "yes" if x else "no"
    print(f"CKO unit: n = {r.n}, a = {r.a:g}, b = {r.b:g}, c = {r.c:g}, beta = {r.beta:g} rad", file=out)
    print(f"  valley crease d = {r.d:.6g}, lambda = {r.lam:.6g}", file=out)
    case = "does not apply (no zero-energy state)" if r.case is None else r.case
    print(f"classification: {r.classification}", file=out)
    print(f"case (section 2b): {case}", file=out)
    f = r.flags
    print(f"flat-foldable (c = c_fs): {yes(f['flat_foldable'])}; isosceles trapezoid: "
          f"{yes(f['isosceles_trapezoid'])}; self-locking: {yes(f['self_locking'])}", file=out)
    print("stable states (h in the length unit of a, b, c; phi in rad; energy U/(EA c)):", file=out)
    for i, s in enumerate(r.stable_states, 1):
        print(_format_state(i, s), file=out)
    if r.saddle is None:
        print("saddle (h0, phi0): none", file=out)
    else:
        print(f"saddle (h0, phi0) = ({r.saddle.h:.6g}, {r.saddle.phi:.6g}), energy {r.saddle.energy:.6g}", file=out)
    print("energy barrier: " + ("none" if r.barrier is None else f"{r.barrier:.6g} (U/(EA c))"), file=out)


def _cmd_analyze(args, out):
    from ..model.analysis import analyze_unit

    r = analyze_unit(args.n, args.a, args.b, args.c, args.beta)
    if args.json:
        json.dump(r.to_dict(), out)
        out.write("\n")
    else:
        _print_analysis(r, out)


def _cmd_figures(args, out):
    from .figures import write_figures

    for path in write_figures(args.out, progress=lambda msg: print(msg, file=sys.stderr)):
        print(path, file=out)


def _cmd_design(args, out):
    import os

    from ..design import solve
    from ..errors import InfeasibleDesignError
    from ..files import directory_lock, remove_stale_temporaries, write_json

    try:
        result = solve(args.spec, method=args.method)
    except InfeasibleDesignError as exc:
        sys.stderr.write(f"cko design: infeasible: {exc}\n")
        return EXIT_INFEASIBLE
    target = os.path.join(args.out, "design.json")
    # one writer at a time (BusyError), OutputError naming --out if it cannot be written; no half-written file.
    # fabrication.json (what cko fabricate made) stays: the next cko fabricate removes the outputs it lists.
    with directory_lock(args.out, create=True):
        remove_stale_temporaries(args.out)
        write_json(target, result.to_dict())
    return _report_checks("design", result.checks, f"{target}: {result.tessellation.m} layers x "
                          f"{result.tessellation.n} cells, {{passed}}/{{total}} checks passed", out)


def _report_checks(command, checks, summary, out):
    """Print ``summary`` (with ``{passed}``/``{total}``); exit code 3 naming the failed checks."""
    failed = [c.name for c in checks if not c.passed]
    print(summary.format(passed=len(checks) - len(failed), total=len(checks)), file=out)
    if failed:
        sys.stderr.write(f"cko {command}: check failed: " + "; ".join(failed) + "\n")
        return EXIT_CHECK_FAILED
    return EXIT_OK


def _cmd_fabricate(args, out):
    from ..errors import VerificationError
    from ..fabrication.fabricate import fabricate

    overrides = {"scale_mm": args.scale_mm, "crease": args.crease, "solid": args.solid, "sheet_mm": args.sheet,
                 "kerf_mm": args.kerf_mm, "colours": args.colours, "state": args.state, "tab_mm": args.tab_mm,
                 "outputs": args.outputs, "paper": args.paper, "nozzle_mm": args.nozzle_mm}
    try:
        result = fabricate(args.dir, progress=lambda msg: print(f"cko fabricate: {msg}", file=sys.stderr),
                           workers=args.jobs, **overrides)
    except VerificationError as exc:                          # nothing moved into place
        sys.stderr.write("cko fabricate: verification failed: " + " ".join(str(exc).split()) + "\n")
        return EXIT_CHECK_FAILED
    for note in result.notes:
        print(f"note: {note}", file=out)
    for path in result.files:
        print(path, file=out)
    return _report_checks("fabricate", result.checks, "{passed}/{total} fabrication checks passed "
                          f"(scale {result.options['scale_mm']:g} mm per unit)", out)


def _cmd_simulate(args, out):
    from ..errors import VerificationError
    from ..pipeline.simulation_files import GIF_FILE, PLOT_FILE, SIMULATION_FILE, simulate_directory
    from ..simulation.path import PathError

    try:
        sim = simulate_directory(args.dir, rings=args.rings, hinge_stiffness=args.hinge_stiffness,
                                 ring_stiffness_ratio=args.ring_stiffness_ratio,
                                 robustness=not args.no_robustness, max_steps=args.steps)
    except PathError as exc:
        sys.stderr.write(f"cko simulate: no equilibrium path: {_one_line(exc)}\n")
        return EXIT_NO_PATH
    except VerificationError as exc:                          # a picture failed its read-back: nothing kept
        sys.stderr.write(f"cko simulate: check failed: {_one_line(exc)}\n")
        return EXIT_CHECK_FAILED
    import os

    for s in sim.states:
        print(f"state {s['layers_folded'] or 'deployed'}: height {s['height']:.6g}, full model "
              f"{s['verdict_full']} (kernel {s['kernel']}, wavenumber {s['mode_wavenumber']}), reduced "
              f"{s['verdict_reduced']}", file=out)
    print("collapse order (bottom = 1): " + ", ".join(str(i + 1) for i in sim.collapse_order), file=out)
    print("barriers full / designed: " + "; ".join(
        f"{b if b is None else f'{b:.6g}'} / {r:.6g}" for b, r in zip(sim.barriers_full, sim.barriers_reduced)),
        file=out)
    print(f"path: {len(sim.path['height'])} points, {sim.path['stop']}; energy departs from the reduced model's by "
          f"at most {sim.max_path_deviation_reduced:.3g} of the largest barrier", file=out)
    for note in sim.notes:
        print(f"note: {note}", file=out)
    if not args.no_robustness:
        k = sim.robust_up_to_k
        print(f"bistable up to K = {k:.3g}" if k is not None else "not bistable even at the smallest K tested",
              file=out)
        for row in sim.sweep:
            fmt = lambda xs: ", ".join("-" if x is None else f"{x:.4g}" for x in xs)      # noqa: E731
            print(f"sweep {row['parameter']} = {row['value']:.3g}: stable heights {fmt(row['stable_heights'])}; "
                  f"barriers {fmt(row['barriers'])}", file=out)
    for name in (SIMULATION_FILE, PLOT_FILE, GIF_FILE):
        print(os.path.join(args.dir, name), file=out)
    return EXIT_OK


def _cmd_bench(args, out):
    from ..bench import SUITES, run_bench

    suites = None
    if args.suites:
        suites = [x.strip() for x in args.suites.split(",") if x.strip()]
        unknown = [x for x in suites if x not in SUITES]
        if unknown:
            sys.stderr.write(f"cko bench: error: unknown suite(s) {', '.join(unknown)}; choose from "
                             f"{', '.join(SUITES)}\n")
            return EXIT_INVALID
    doc = run_bench(args.out, quick=args.quick, suites=suites,
                    progress=lambda msg: print(f"cko bench: {msg}", file=sys.stderr, flush=True))
    import os

    print(os.path.join(args.out, "REPORT.md"), file=out)
    print(os.path.join(args.out, "bench.json"), file=out)
    print(f"{len(doc['records'])} measurements in {doc['seconds']:.0f} s", file=out)


def build_parser():
    p = _Parser(prog="cko", description="Conical Kresling origami: analysis and design.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    a = sub.add_parser("analyze", help="stable states, classification and barrier of one unit")
    for name, help_ in (("n", "cells per layer (integer, 3 <= n <= the design schema's maximum)"), ("a", "top edge length"),
                        ("b", "bottom edge length"), ("c", "mountain crease length"),
                        ("beta", "angle between bottom edge and mountain crease, radians")):
        a.add_argument(f"--{name}", type=_cells if name == "n" else _finite_number(name), required=True, help=help_)
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.set_defaults(run=_cmd_analyze)
    f = sub.add_parser("figures", help="PNGs in the spirit of figures 4-7 of the paper")
    f.add_argument("--out", required=True, help="output directory")
    f.set_defaults(run=_cmd_figures)
    d = sub.add_parser("design", help="solve a design spec (YAML) into DIR/design.json")
    d.add_argument("spec", help="design spec, YAML")
    d.add_argument("--out", required=True, help="output directory")
    d.add_argument("--method", choices=("auto", "baseline"), default="auto")
    d.set_defaults(run=_cmd_design)
    fb = sub.add_parser("fabricate", help="DXF, FOLD, previews and solids of a design written by `cko design`")
    fb.add_argument("dir", help="directory holding design.json")
    fb.add_argument("--scale-mm", type=_number, help="millimetres per design length unit "
                    "(default: the spec's fabrication.scale_mm, else 10)")
    fb.add_argument("--crease", choices=("line", "perforated"), help="crease style in the DXF (default line)")
    fb.add_argument("--solid", choices=("shell", "hinged", "truss", "none"),
                    help="3D-printable solid (default: shell for non-developable designs, none otherwise)")
    fb.add_argument("--sheet", help="sheet size WxH in mm or A2/A3/A4/letter/tabloid (default A3, 420x297)")
    fb.add_argument("--kerf-mm", type=_number, help="laser kerf; outlines are offset by kerf/2 (default 0)")
    fb.add_argument("--colours", help="DXF colour profile: standard (default) or red-cut")
    fb.add_argument("--tab-mm", type=_number, help="glue tab width (default 5 mm)")
    fb.add_argument("--state", choices=("deployed", "folded"), help="state of the solid and FOLD folded form")
    fb.add_argument("--outputs", help="comma-separated formats to write: dxf, svg, pdf, fold, preview, stl, 3mf, "
                    "or default (all but pdf) and all; e.g. default,pdf or stl,3mf (default: default)")
    fb.add_argument("--paper", help="paper of the print-and-fold PDF: A4 (default) or letter")
    fb.add_argument("--nozzle-mm", type=_number, help="the printer's nozzle: every printed feature of the solid at "
                    "least two nozzle widths (default 0.4 mm)")
    fb.add_argument("--jobs", type=_whole_number("jobs", 2), help="processes to use: 2 makes the crease pattern and its files while "
                    "another process makes the solid (the same files); 1 one after the other (default: 2 where "
                    "two CPUs are available)")
    fb.set_defaults(run=_cmd_fabricate)
    sm = sub.add_parser("simulate", help="nodal bar-and-hinge simulation of a design written by `cko design`: "
                        "DIR/simulation.json, compression.png, compression.gif")
    sm.add_argument("dir", help="directory holding design.json")
    sm.add_argument("--rings", choices=("free", "rigid"), default="free",
                    help="free: only the end rings are rigid plates (default); rigid: every ring (the reduced model)")
    sm.add_argument("--hinge-stiffness", type=_finite_number("hinge-stiffness"), default=0.0,
                    help="K = k / EA of every fold line (default 0, the paper's truss model)")
    sm.add_argument("--ring-stiffness-ratio", type=_finite_number("ring-stiffness-ratio"), default=None,
                    help="axial stiffness of a ring edge over a crease's (default 1000)")
    sm.add_argument("--steps", type=_whole_number("steps", MAX_PATH_STEPS), default=5000,
                    help="largest number of continuation steps of the compression path (default 5000)")
    sm.add_argument("--no-robustness", action="store_true",
                    help="skip the largest-K search and the sweeps of K and of the ring stiffness ratio")
    sm.set_defaults(run=_cmd_simulate)
    bn = sub.add_parser("bench", help="speed against error of every solver, unit analysis, surface fit, "
                        "fabrication and a profile: DIR/REPORT.md + DIR/bench.json")
    bn.add_argument("--out", required=True, help="output directory")
    bn.add_argument("--quick", action="store_true", help="smaller sizes and fewer repeats (under two minutes)")
    from ..bench.report import SUITES as _SUITES
    bn.add_argument("--suites", help=f"comma-separated subset of: {', '.join(_SUITES)} (default: all)")
    bn.set_defaults(run=_cmd_bench)
    return p


def main(argv=None, out=None):
    """Entry point of the ``cko`` console script; returns the exit code."""
    import os
    import warnings

    out = sys.stdout if out is None else out
    args = build_parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            code = args.run(args, out)
    except CkoError as exc:
        sys.stderr.write(f"cko {args.command}: error: {_one_line(exc)}\n")
        return EXIT_INVALID
    except OSError as exc:                  # the environment: an unwritable or full output directory
        where = f": {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"cko {args.command}: error: {exc.strerror or exc}{where}\n")
        return EXIT_INVALID
    except Exception as exc:                # a bug: one line, never a traceback for a user
        if os.environ.get("CKO_DEBUG") == "1":
            raise
        sys.stderr.write(f"cko {args.command}: internal error (a bug in cko; CKO_DEBUG=1 shows the traceback): "
                         f"{type(exc).__name__}: {_one_line(exc)}\n")
        return EXIT_BUG
    return EXIT_OK if code is None else code


def _one_line(exc, limit=1000):
    """An exception's message on one line, at most ``limit`` characters."""
    text = " ".join(str(exc).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


def main_exit():
    """Console-script wrapper: exit with :func:`main`'s code."""
    sys.exit(main())
