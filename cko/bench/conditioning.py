"""Conditioning of the closed forms: the textbook formula against the form ``cko`` uses.

For every place where ``cko`` evaluates a formula of the paper in a
rearranged, better-conditioned way, this suite sweeps the parameter that
makes the textbook form lose digits (the *closeness*: how near the unit is to
the degenerate case), evaluates both forms in double precision from the same
double inputs, and measures each against a 50-digit reference (mpmath) of
the paper's formula evaluated from those same inputs.  The ``cko`` column
calls the package's own functions, so it measures the shipped code.

Forms (paper equation, degenerate limit):

1. ``phi_1`` of (2.15) as ``lambda -> 1`` (states merging, (2.18));
2. ``phi_1`` of (2.15) as ``lambda -> sin(pi/n)`` (isosceles trapezoid, remark 2.1);
3. ``h_1^2`` of (2.16) for a short crease on wide rings (``c / R -> 0``);
4. ``1 - lambda`` of a designed layer (reduction 1) as the layer gets thin (``x -> 0``);
5. the valley crease ``d`` of (2.1) for a slender cell (``beta -> 0``, ``b = c``);
6. ``alpha`` of (3.10) for a slender cell (``beta -> 0``: ``acos`` near 1).

Form 1 is the exception, and the table shows it: near ``lambda = 1`` the
error of ``phi_1`` is set by the rounding of ``lambda`` itself (half an ulp
of ``cos beta``, absolute ~1e-16 whichever way ``lambda`` or ``1 - lambda``
is formed), amplified by ``dphi/dlambda = 1 / cos(phi + pi/n) ~ 1 /
sqrt(2 (1 - lambda))``: the conditioning of the problem in its double
inputs, which no double-precision rearrangement beats.  cko's ``atan2`` form
is neutral there (it returns the two states exactly symmetric about
``phi0``); the bound ``8 eps / sqrt(1 - lambda)`` is what both attain.
"""

from __future__ import annotations

import os
import time

import numpy as np

from .records import Record, Section

__all__ = ["conditioning_section", "FORMS", "DIGITS"]

#: Digits of the mpmath reference.
DIGITS = 50
#: Errors below this are printed and plotted as this floor (exact to double precision).
ERROR_FLOOR = 1e-18


def _mp():
    import mpmath

    return mpmath


# ----------------------------------------------------------------------------- the six forms
# Each form: a function closeness -> (naive, cko, reference) of one quantity,
# plus the words of the report.  Inputs are built in double precision; the
# reference is evaluated from the very same doubles at DIGITS digits.

def _phi1_near_one(om):
    """Unit n = 6, b = 2, c = 5, beta = 1.5; a chosen so that 1 - lambda ~ om."""
    from ..model.states import zero_energy_twists
    from ..model.unit import Units

    mp = _mp()
    n, b, c, beta = 6, 2.0, 5.0, 1.5
    a = float((b - 2 * c * np.cos(beta)) * np.sin(np.pi / n) / (1.0 - om))
    u = Units(n, a, b, c, beta)
    naive = float(np.arcsin(u.lam) - np.pi / n)
    cko = float(zero_energy_twists(u)[0])
    with mp.workdps(DIGITS):
        lam = (mp.mpf(b) - 2 * mp.mpf(c) * mp.cos(mp.mpf(beta))) * mp.sin(mp.pi / n) / mp.mpf(a)
        ref = mp.asin(lam) - mp.pi / n
        actual = float(1 - lam)
    return naive, cko, ref, actual


def _phi1_near_sin_pi_n(t):
    """Unit n = 6, a = b = c = 1, beta = pi/2 + t: lambda - sin(pi/n) = 2 sin(t) sin(pi/n)."""
    from ..model.states import zero_energy_twists
    from ..model.unit import Units

    mp = _mp()
    n, a, b, c = 6, 1.0, 1.0, 1.0
    beta = float(np.pi / 2 + t)
    u = Units(n, a, b, c, beta)
    naive = float(np.arcsin(u.lam) - np.pi / n)
    cko = float(zero_energy_twists(u)[0])
    with mp.workdps(DIGITS):
        sn = mp.sin(mp.pi / n)
        lam = (mp.mpf(b) - 2 * mp.mpf(c) * mp.cos(mp.mpf(beta))) * sn / mp.mpf(a)
        ref = mp.asin(lam) - mp.pi / n
        actual = float(lam / sn - 1)
    return naive, cko, ref, actual


def _h1sq_short_crease(ratio):
    """Unit n = 6, a = b = 1 (R = r = 1), beta = 2, c = ratio * R: h_1 ~ 0.88 c."""
    from ..model.states import zero_energy_states
    from ..model.unit import Units

    mp = _mp()
    n, a, b, beta = 6, 1.0, 1.0, 2.0
    sn = np.sin(np.pi / n)
    c = float(ratio * b / (2 * sn))
    u = Units(n, a, b, c, beta)
    R, r = b / (2 * sn), a / (2 * sn)
    phi1 = np.arcsin(u.lam) - np.pi / n                                  # textbook (2.15)
    naive = float(c * c - r * r - R * R + 2 * r * R * np.cos(phi1))      # textbook (2.16)
    h, _ = zero_energy_states(u)
    cko = float(h[0]) ** 2
    with mp.workdps(DIGITS):
        snm = mp.sin(mp.pi / n)
        Rm, rm, cm = mp.mpf(b) / (2 * snm), mp.mpf(a) / (2 * snm), mp.mpf(c)
        lam = (mp.mpf(b) - 2 * cm * mp.cos(mp.mpf(beta))) * snm / mp.mpf(a)
        ref = cm * cm - rm * rm - Rm * Rm + 2 * rm * Rm * mp.cos(mp.asin(lam) - mp.pi / n)
        actual = float(cm / Rm)
    return naive, cko, ref, actual


def _one_minus_lam_thin_layer(x):
    """Layer n = 10 on a cylinder R = 1, h2 = 0, h1 = sqrt(4 R^2 cos(pi/n) x)."""
    from ..design.nondevelopable import layer_geometry

    mp = _mp()
    n, R = 10, np.array([1.0])
    h1 = np.array([np.sqrt(4 * np.cos(np.pi / n) * x)])
    g = layer_geometry(n, R, R, h1, np.zeros(1))
    naive = float(1.0 - np.sin(np.arccos(g["x"][0])))                   # lambda = sin(acos x), then 1 - lambda
    cko = float(g["one_minus_lam"][0])
    with mp.workdps(DIGITS):
        xm = mp.mpf(float(h1[0])) ** 2 / (4 * mp.cos(mp.pi / n))
        ref = 1 - mp.sqrt(1 - xm * xm)
        actual = float(xm)
    return naive, cko, ref, actual


def _valley_slender(beta):
    """Cell b = c = 1, angle beta: d = 2 sin(beta / 2)."""
    from ..model.unit import valley_length

    mp = _mp()
    b = c = 1.0
    naive = float(np.sqrt(b * b + c * c - 2 * b * c * np.cos(beta)))     # textbook (2.1)
    cko = float(valley_length(b, c, beta))
    with mp.workdps(DIGITS):
        bm = mp.mpf(b)
        ref = mp.sqrt(2 * bm * bm - 2 * bm * bm * mp.cos(mp.mpf(beta)))
    return naive, cko, ref, float(beta)


def _alpha_slender(beta):
    """Slender parallelogram cell a = b = 2, c = 1, angle beta -> 0: alpha = pi - beta.

    Both ``acos`` of (3.10) go to +-1 and the triangle A1 B2 A2 goes flat.
    """
    from ..model.unit import alpha_and_convexity

    mp = _mp()
    a, b, c = 2.0, 2.0, 1.0
    d = np.sqrt(b * b + c * c - 2 * b * c * np.cos(beta))                 # textbook (2.1)
    naive = float(np.arccos((b * b + d * d - c * c) / (2 * b * d))
                  + np.arccos((c * c + d * d - a * a) / (2 * c * d)))   # textbook (3.10)
    alpha, convex = alpha_and_convexity(a, b, c, beta)
    assert bool(convex)
    cko = float(alpha)
    with mp.workdps(DIGITS):
        am, bm, cm, be = mp.mpf(a), mp.mpf(b), mp.mpf(c), mp.mpf(beta)
        dm = mp.sqrt(bm * bm + cm * cm - 2 * bm * cm * mp.cos(be))
        ref = (mp.acos((bm * bm + dm * dm - cm * cm) / (2 * bm * dm))
               + mp.acos((cm * cm + dm * dm - am * am) / (2 * cm * dm)))
    return naive, cko, ref, float(beta)


#: (key, title, function, sweep, closeness label, error definition, relative?, naive formula, cko formula, where)
FORMS = [
    ("phi1-lambda-1", "phi_1 as lambda -> 1 (states merging, (2.18))", _phi1_near_one,
     [10.0 ** -k for k in range(2, 16)], "1 - lambda",
     "relative error of phi_1 against the 50-digit asin(lambda) - pi/n", True,
     "asin(lambda) - pi/n, lambda rounded first",
     "phi0 - atan2(sqrt((1 - lambda)(1 + lambda)), lambda), 1 - lambda formed from a, b, c, beta",
     "cko.model.states.zero_energy_twists, Units.one_minus_lam"),
    ("phi1-lambda-sin", "phi_1 as lambda -> sin(pi/n) (isosceles trapezoid, remark 2.1)", _phi1_near_sin_pi_n,
     [10.0 ** -k for k in range(2, 16)], "lambda / sin(pi/n) - 1",
     "relative error of phi_1 against the 50-digit asin(lambda) - pi/n", True,
     "asin(lambda) - pi/n",
     "atan2((lambda - s)(lambda + s) / (lambda cos + s kappa), kappa cos + lambda s), s = sin(pi/n), "
     "lambda - s = (b - a - 2 c cos beta) s / a formed from the inputs",
     "cko.model.states.zero_energy_twists, Units.lam_minus_sin_pn"),
    ("h1sq-short-crease", "h_1^2 for a short crease on wide rings (c / R -> 0)", _h1sq_short_crease,
     [10.0 ** -k for k in range(1, 8)], "c / R",
     "relative error of h_1^2 against the 50-digit (2.16)", True,
     "c^2 - r^2 - R^2 + 2 r R cos(asin(lambda) - pi/n)",
     "(c - |R - r|)(c + |R - r|) - 4 r R sin^2(phi_1 / 2), phi_1 as in the previous row",
     "cko.model.states.zero_energy_states"),
    ("one-minus-lambda-thin", "1 - lambda of a thin designed layer (x = (h1^2 - h2^2) / (4 R R' cos(pi/n)) -> 0)",
     _one_minus_lam_thin_layer, [10.0 ** -k for k in range(1, 11)], "x",
     "relative error of 1 - lambda against the 50-digit 1 - sqrt(1 - x^2)", True,
     "1 - sin(acos x)",
     "x^2 / (1 + sqrt((1 - x)(1 + x)))",
     "cko.design.nondevelopable.layer_geometry (decides 'too thin to be bistable')"),
    ("valley-slender", "valley crease d of (2.1) for a slender cell (beta -> 0, b = c)", _valley_slender,
     [10.0 ** -k for k in range(1, 13)], "beta (rad)",
     "relative error of d against the 50-digit (2.1)", True,
     "sqrt(b^2 + c^2 - 2 b c cos beta)",
     "sqrt((b - c)^2 + 4 b c sin^2(beta / 2))",
     "cko.model.unit.valley_length"),
    ("alpha-slender", "alpha of (3.10) for a slender cell (beta -> 0: acos near 1)", _alpha_slender,
     [10.0 ** -k for k in range(1, 13)], "beta (rad)",
     "absolute error of alpha (rad) against the 50-digit (3.10)", False,
     "acos((b^2 + d^2 - c^2) / (2 b d)) + acos((c^2 + d^2 - a^2) / (2 c d))",
     "atan2(c sin beta, b - c cos beta) + atan2(4 area(A1 B2 A2), c^2 + d^2 - a^2), 16 area^2 = "
     "((a + b)(a - b + 2 c) - 4 b c sin^2(beta/2)) ((b - a)(b + a - 2 c) + 4 b c sin^2(beta/2))",
     "cko.model.unit.alpha_and_convexity"),
]


#: Remarks printed under a form's table.
NOTES = {
    "phi1-lambda-1": (
        "No gain, and none is possible in double precision: both columns stay below "
        "`8 eps / sqrt(1 - lambda)` and grow like it. "
        "The error comes from the rounding of lambda itself (half an ulp of cos(beta), ~1e-16 absolute "
        "however lambda or 1 - lambda is formed), amplified by dphi/dlambda = 1 / sqrt(1 - lambda^2): the "
        "conditioning of phi_1 in the double inputs. The atan2 form is kept because it returns the two states "
        "exactly symmetric about phi0 (phi_{1,2} = phi0 -+ delta); states closer than LAMBDA_ATOL = 1e-11 in "
        "lambda are merged into one (2.18) by `zero_energy_states`, not shown here."),
    "phi1-lambda-sin": (
        "Below |lambda - sin(pi/n)| = LAMBDA_ATOL (1e-11) `zero_energy_states` snaps the states onto the walls "
        "phi = 0 and phi_s (isosceles trapezoid); the column shows the form itself (`zero_energy_twists`)."),
    "h1sq-short-crease": (
        "The textbook loses 2 log10(R / c) digits (r^2 + R^2 cancels against 2 r R cos); cko's form cancels only "
        "terms of size c^2, and its phi_1 is the near-wall form of the previous table."),
    "alpha-slender": (
        "atan2 instead of acos is not enough here: the second triangle A1 B2 A2 goes flat, and Heron's factors "
        "(d + c - a) etc. formed from the rounded d are pure noise once they are ~beta^2. cko forms both factors "
        "of 16 area^2 from the inputs (for a = b one of them is 4 b c sin^2(beta/2), exact). Below beta = 1e-8 "
        "the textbook cos(beta) rounds to 1 and returns alpha = pi exactly: its error is then beta itself, "
        "100 % of pi - alpha."),
    "one-minus-lambda-thin": (
        "cko compares this quantity with LAMBDA_ATOL to refuse layers too thin to be bistable; the textbook "
        "value is all rounding for x < 1e-8."),
}


def _error(value, ref, relative):
    mp = _mp()
    with mp.workdps(DIGITS):
        if not np.isfinite(value):
            return float("inf")
        err = abs(mp.mpf(value) - ref)
        return float(err / abs(ref)) if relative else float(err)


def _digits(naive, cko):
    return float(np.log10(max(naive, ERROR_FLOOR) / max(cko, ERROR_FLOOR)))


def _fmt(e):
    if not np.isfinite(e):
        return "inf (no answer)"
    return "< 1e-18 (exact)" if e < ERROR_FLOOR else f"{e:.2e}"


def _plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13.5, 8.0), constrained_layout=True)
    for ax, (form, pts) in zip(axes.ravel(), rows):
        key, title, _, _, label, edef, relative, *_ = form
        x = np.array([p["closeness"] for p in pts])
        for method, style in (("naive", "o-"), ("cko", "s-")):
            y = np.array([p[method] for p in pts])
            y = np.where(np.isfinite(y), np.maximum(y, ERROR_FLOOR), 1.0)
            ax.loglog(x, y, style, label="textbook form" if method == "naive" else "cko form", markersize=4)
        ax.axhline(np.finfo(float).eps, color="grey", lw=0.8, ls=":", label="machine epsilon")
        ax.set_title(title, fontsize=8.5)
        ax.set_xlabel(f"closeness: {label} (dimensionless)" if "rad" not in label else f"closeness: {label}")
        ax.set_ylabel("relative error (dimensionless)" if relative else "absolute error (rad)")
        ax.invert_xaxis()
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Error against a 50-digit reference as the unit approaches the degenerate case "
                 "(errors below 1e-18 drawn at 1e-18)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def conditioning_section(out_dir: str, quick: bool = False, progress=None) -> Section:
    """Sweep each better-conditioned form against its textbook formula; write ``conditioning.png``.

    Parameters
    ----------
    out_dir : str
        Directory for the plot (created if missing).
    quick : bool
        Every other point of each sweep (the extremes kept).
    progress : callable or None
        Called with a short message as the sweep starts.

    Returns
    -------
    Section
        One :class:`Record` per form, closeness and method (``"naive"`` or
        ``"cko"``); ``error`` as defined by ``error_definition``; ``seconds``
        the time of one double-precision evaluation of both forms (s).
    """
    os.makedirs(out_dir, exist_ok=True)
    if progress:
        progress("conditioning: textbook and cko forms against 50-digit references")
    records, rows = [], []
    md = ["## Conditioning: better-conditioned forms", "",
          "Where a formula of the paper loses digits near a degenerate unit, cko evaluates a rearranged form. "
          "Each table sweeps the *closeness* to the degenerate case, evaluates the textbook formula and cko's "
          "own function in double precision from the same double inputs, and measures both against the "
          "textbook formula evaluated at 50 digits (mpmath) from those inputs. *Digits gained* is "
          "log10(naive error / cko error) (errors below 1e-18 count as 1e-18). The textbook form loses digits "
          "in proportion to log10(1 / closeness) (or twice that); cko's stays at machine precision.", ""]
    for form in FORMS:
        key, title, fn, sweep, label, edef, relative, naive_f, cko_f, where = form
        xs = sweep[::2] + ([sweep[-1]] if len(sweep) % 2 == 0 else []) if quick else sweep
        pts = []
        for x in xs:
            t0 = time.perf_counter()
            naive, cko, ref, actual = fn(x)
            seconds = time.perf_counter() - t0
            en, ec = _error(naive, ref, relative), _error(cko, ref, relative)
            pts.append({"closeness": actual, "naive": en, "cko": ec})
            for method, err, formula in (("naive", en, naive_f), ("cko", ec, cko_f)):
                records.append(Record(section="conditioning", problem=title, method=method,
                                      sizes={"closeness": actual}, seconds=seconds, runs=[seconds], error=err,
                                      error_definition=edef,
                                      extra={"form": key, "formula": formula, "closeness": label,
                                             "closeness_requested": x, "code": where if method == "cko" else None}))
        rows.append((form, pts))
        md += [f"### {title}", "",
               f"Textbook: `{naive_f}`. cko (`{where}`): `{cko_f}`. Error: {edef}.", ""]
        if key in NOTES:
            md += [NOTES[key], ""]
        md += [f"| closeness ({label}) | naive error | cko error | digits gained |", "|---:|---:|---:|---:|"]
        for p in pts:
            md.append(f"| {p['closeness']:.3g} | {_fmt(p['naive'])} | {_fmt(p['cko'])} | "
                      f"{_digits(p['naive'], p['cko']):.1f} |")
        md.append("")
    path = os.path.join(out_dir, "conditioning.png")
    _plot(rows, path)
    md += [f"![Conditioning: error against closeness, textbook and cko forms]({os.path.basename(path)})", "",
           f"Plot: `{os.path.basename(path)}`, one panel per form, log-log error against closeness "
           "(closeness decreasing to the right).", ""]
    return Section(title="Conditioning: better-conditioned forms", records=records, markdown="\n".join(md),
                   figures=[path], headlines=_headlines(rows))


def _headlines(rows):
    """One measured sentence per form: the errors at the sweep's worst point for the textbook form."""
    out = []
    for form, pts in rows:
        key, title, *_ , label = form[:5]
        worst = max(pts, key=lambda p: p["naive"] if np.isfinite(p["naive"]) else np.inf)
        gained = _digits(worst["naive"], worst["cko"])
        if key == "phi1-lambda-1":
            out.append(f"Conditioning, {title}: no double-precision form gains (the rounding of lambda, amplified "
                       f"by 1/sqrt(1 - lambda), sets both): at {label} = {worst['closeness']:.2g} the textbook "
                       f"error is {_fmt(worst['naive'])}, cko's {_fmt(worst['cko'])}.")
        else:
            out.append(f"Conditioning, {title}: at {label} = {worst['closeness']:.2g} the textbook error is "
                       f"{_fmt(worst['naive'])}, cko's {_fmt(worst['cko'])} ({gained:.1f} digits gained).")
    return out
