"""Benchmark suite: surface approximation error against the numbers of layers and cells.

For the paper's surfaces of revolution (figure 8: non-developable, figure
10: developable), every ``(m, n)`` of the sweep is solved by
:func:`cko.solve` and measured by the fit it reports:

- ring error: largest distance of a ring to the generator (3.7), relative
  to the largest radius (exact designs: rounding);
- facet error: largest distance of the deployed facets (two triangles per
  cell, split by the valley crease) to the surface, relative to the largest
  radius: how well the folded tube looks like the target.

The time is that of the whole ``cko.solve`` (spec, solver, checks and fit).
From the sweep: how many layers a facet tolerance costs.
"""

from __future__ import annotations

import os

import numpy as np

from ..design import solve
from ..errors import CkoError
from ..design.surface import TargetSurface
from .plots import figure, save
from .problems import FIG8A, surface_spec
from .records import Record, Section, median_time

__all__ = ["surfaces_section", "meridian_error", "SURFACES", "TOLERANCES"]

#: (label, developable, surface spec): the paper's figures 8 and 10, as in config/catalogs/paper.yaml.
SURFACES = [
    ("fig 8a hyperboloid", False, FIG8A),
    ("fig 8b ellipsoid", False, {"implicit": "rho**2/36 + 3*z**2/100 - 1", "rho_range": [0.5, 10], "z": [-5, 5]}),
    ("fig 8c sine", False, {"radius": "2*sin(-0.6*z) + 4", "z": [-5, 5]}),
    ("fig 10a hyperboloid", True, {"implicit": "(z + 6)*rho - 54", "rho_range": [0.1, 50], "z": [0, 12]}),
    ("fig 10b paraboloid", True, {"implicit": "rho**2 + 6*z - 81", "rho_range": [0.1, 50], "z": [0, 12]}),
    ("fig 10c cone", True, {"implicit": "2*rho + z - 18", "rho_range": [0.1, 50], "z": [0, 12]}),
]

LAYERS = (2, 6, 12, 24, 50, 100)
CELLS = (4, 6, 10, 20, 40)
QUICK_LAYERS = (2, 6, 12)
QUICK_CELLS = (10,)

#: Meridian tolerances (relative to the largest radius) for "how many layers does it cost".
TOLERANCES = (1e-2, 1e-3, 1e-4)

FACET_ERROR = "largest distance of the deployed facets to the surface / largest radius"
MERIDIAN_ERROR = ("largest distance of the target generator to the polyline of the rings (R_i, z_i) in the "
                  "meridian plane / largest radius")


def meridian_error(t, surface, samples=4001):
    """Largest distance of the generator ``rho = R(z)`` to the rings' polyline, relative to the largest radius.

    The rings lie on the surface (3.7); between them a tessellation follows
    the chord from ring to ring, so this is how finely the layers resolve
    the profile: it falls like ``1 / m**2`` for a smooth generator.
    """
    z = np.linspace(surface.z1, surface.z2, samples)
    pts = np.c_[surface.radius(z), z]
    ring = np.c_[np.asarray(t.radii, float), t.ring_heights(1)]
    a, ab = ring[:-1], np.diff(ring, axis=0)                                 # segments (m, 2)
    rel = pts[:, None, :] - a[None, :, :]                                    # (samples, m, 2)
    w = np.clip(np.einsum("smk,mk->sm", rel, ab) / np.einsum("mk,mk->m", ab, ab), 0.0, 1.0)
    gap = np.linalg.norm(rel - w[..., None] * ab[None], axis=-1).min(axis=1)
    return float(gap.max() / np.max(t.radii))


def surfaces_section(out_dir, quick=False, progress=None):
    """Fit error against ``m`` and ``n`` for the paper's surfaces, and the time each took.

    Parameters
    ----------
    out_dir : path
    quick : bool
        ``m`` in (2, 6, 12), ``n = 10`` (for CI).

    Returns
    -------
    Section
    """
    say = progress or (lambda msg: None)
    layers, cells = (QUICK_LAYERS, QUICK_CELLS) if quick else (LAYERS, CELLS)
    records = []
    for label, developable, surface in SURFACES:
        surf = TargetSurface.from_spec(surface)
        for n in cells:
            for m in layers:
                say(f"surfaces: {label}, m = {m}, n = {n}")
                spec = surface_spec(label.split()[1], surface, m, n, developable)
                sizes = {"m": m, "n": n}
                try:
                    r, t, runs = median_time(lambda: solve(spec), 1)
                except CkoError as exc:
                    records.append(Record("surfaces", label, "auto", sizes, None, [], None, FACET_ERROR,
                                          {"status": "refused", "reason": str(exc).splitlines()[0][:300]}))
                    continue
                scale = float(np.max(r.tessellation.radii))
                records.append(Record("surfaces", label, "auto", sizes, t, runs,
                                      meridian_error(r.tessellation, surf), MERIDIAN_ERROR,
                                      {"ring_error": r.fit["max_ring_error"] / scale,
                                       "facet_error": r.fit["max_facet_error"] / scale,
                                       "max_twist": float(np.max(r.tessellation.phi1)),
                                                    "solver_seconds": r.solver["seconds"],
                                                    "method_detail": r.solver["method"],
                                                    "status": "ok" if r.passed else "check failed"}))
    figures = [_plot(records, out_dir, cells)]
    return Section("Surface approximation: fit error against layers and cells", records,
                   _markdown(records, figures, layers, cells), figures, _headlines(records, cells))


def _headlines(records, cells):
    from .tables import fmt

    n = 10 if 10 in cells else cells[0]
    parts = []
    for label, _, _ in SURFACES:
        rs = sorted((r for r in records if r.problem == label and r.sizes["n"] == n and r.error is not None),
                    key=lambda r: r.sizes["m"])
        hit = next((r for r in rs if r.error <= 1e-3), None)
        p = growth_order([r.sizes["m"] for r in rs], [r.error for r in rs])
        if rs:
            parts.append(f"{label} " + (f"m = {hit.sizes['m']} ({fmt(hit.seconds, 2)} s)" if hit else
                                        f"not within m <= {rs[-1].sizes['m']}")
                         + ("" if p is None else f", order {fmt(p, 2)}"))
    facets = [r.extra["facet_error"] for r in records if r.error is not None]
    return [f"Surface fit at n = {n}: a meridian tolerance of 1e-3 of the radius costs " + "; ".join(parts)
            + f".  Facet errors stay between {fmt(min(facets), 2)} and {fmt(max(facets), 2)} of the radius "
            "(the faceting of a twisted Kresling layer, not a solver error)."] if parts else []


def _plot(records, out_dir, cells):
    fig, axes = figure(11.0, 4.5, ncols=2)
    n_show = 10 if 10 in cells else cells[0]
    for ax, developable in zip(axes, (False, True)):
        for label, dev, _ in SURFACES:
            if dev != developable:
                continue
            rs = [r for r in records if r.problem == label and r.sizes["n"] == n_show and r.error is not None]
            if rs:
                m = [r.sizes["m"] for r in rs]
                line, = ax.loglog(m, [max(r.error, 1e-17) for r in rs], "o-", ms=4, label=f"{label}: meridian")
                ax.loglog(m, [r.extra["facet_error"] for r in rs], "--", color=line.get_color(), lw=1,
                          label=f"{label}: facets")
        ax.set_xlabel("layers m")
        ax.set_title(f"{'developable (fig 10)' if developable else 'non-developable (fig 8)'}, n = {n_show}",
                     fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    axes[0].set_ylabel("error / largest radius")
    return save(fig, os.path.join(out_dir, "surfaces_error_vs_m.png"))


def _markdown(records, figures, layers, cells):
    """The section's markdown: the error tables, the layers each tolerance costs, the refusals."""
    from .tables import md_table

    lines = ["## Surface approximation: fit error against layers and cells", "",
             "Every design solved by `cko.solve` (spec, solver, checks and fit); seconds are the whole solve.  "
             f"Meridian error: {MERIDIAN_ERROR}.  Ring error (3.7): the rings' distance to the generator, at "
             "rounding level (< 1e-12 of the radius) for every exact design; shown in brackets where it is not.  "
             f"Facet error: {FACET_ERROR}.", "",
             "The facet error has a floor that layers do not lower: thin layers twist by phi1 -> pi/2 - pi/n "
             "(2.12), and a facet spanning that twist cuts inside the surface by up to about "
             f"R (1 - cos((phi1 + 2 pi/n)/2)) (0.41 R at n = 10); {_twist_bound_count(records)}.  "
             "It is the folded tube's faceting, not a solver error.", ""]
    for label, developable, _ in SURFACES:
        table = _error_table([r for r in records if r.problem == label], layers, cells)
        lines += [f"**{label}** ({'developable' if developable else 'non-developable'}): meridian error / "
                  "facet error, seconds", "", md_table(["m \\ n"] + [f"n = {n}" for n in cells], table), ""]
    lines += ["### How many layers a tolerance costs", "",
              "The smallest m of the sweep whose meridian error is within the tolerance (relative to the largest "
              "radius), the time of that solve, and the observed order p of error ~ m^-p (least squares over the "
              "sweep; errors at rounding level left out).", "",
              md_table(["surface", "n"] + [f"meridian error <= {t:g}" for t in TOLERANCES] + ["order p"],
                       _tolerance_rows(records, cells)),
              "", f"![fit error against m]({os.path.basename(figures[0])})", ""]
    refused = [r for r in records if r.error is None]
    if refused:
        lines += ["Refused (the solver's message):", ""]
        for r in refused:
            lines.append(f"- {r.problem}, m = {r.sizes['m']}, n = {r.sizes['n']}: {r.extra['reason']}")
        lines.append("")
    return "\n".join(lines)


def _error_table(rs, layers, cells):
    """Rows ``m, cells...`` of one surface's records ``rs``: meridian error [ring error] / facet error, seconds."""
    from .tables import fmt

    table = []
    for m in layers:
        row = [m]
        for n in cells:
            r = next((x for x in rs if x.sizes == {"m": m, "n": n}), None)
            if r is None:
                row.append("-")
            elif r.error is None:
                row.append("refused")
            else:
                ring = r.extra["ring_error"]
                row.append(f"{fmt(r.error, 2)}" + (f" [{fmt(ring, 2)}]" if ring > 1e-12 else "")
                           + f" / {fmt(r.extra['facet_error'], 2)}, {fmt(r.seconds, 2)} s")
        table.append(row)
    return table


def _tolerance_rows(records, cells):
    """Rows ``surface, n, ...`` : the smallest m (and its seconds) within each of :data:`TOLERANCES`, the order p."""
    from .tables import fmt

    rows = []
    for label, _, _ in SURFACES:
        for n in cells:
            rs = sorted((r for r in records if r.problem == label and r.sizes["n"] == n and r.error is not None),
                        key=lambda r: r.sizes["m"])
            if not rs:
                continue
            row = [label, n]
            for tol in TOLERANCES:
                hit = next((r for r in rs if r.error <= tol), None)
                row.append("not reached" if hit is None else f"m = {hit.sizes['m']} ({fmt(hit.seconds, 2)} s)")
            row.append(fmt(growth_order([r.sizes["m"] for r in rs], [r.error for r in rs]), 2))
            rows.append(row)
    return rows


def twist_sag(r):
    """``1 - cos((phi1_max + 2 pi/n)/2)``: the twist's share of the facet error of record ``r`` (relative)."""
    return 1.0 - np.cos((r.extra["max_twist"] + 2.0 * np.pi / r.sizes["n"]) / 2.0)


def _twist_bound_count(records):
    rs = [r for r in records if r.error is not None]
    below = [r for r in rs if r.extra["facet_error"] <= twist_sag(r)]
    above = [r for r in rs if r.extra["facet_error"] > twist_sag(r)]
    text = f"{len(below)} of {len(rs)} measured facet errors are within it"
    if above:
        text += (f"; the other {len(above)} (m <= {max(r.sizes['m'] for r in above)}) are coarse designs where the "
                 "meridian chord between rings adds to it")
    return text


def growth_order(ms, errors):
    """Least-squares ``p`` of ``error ~ m^-p`` over errors above rounding (None with fewer than 3)."""
    ms, errors = np.asarray(ms, float), np.asarray(errors, float)
    ok = np.isfinite(errors) & (errors > 1e-12)
    if ok.sum() < 3:
        return None
    return float(-np.polyfit(np.log(ms[ok]), np.log(errors[ok]), 1)[0])
