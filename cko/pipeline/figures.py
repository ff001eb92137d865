"""Figures in the spirit of figures 4-7 of the paper (headless matplotlib).

Each figure is readable on its own: axes are labelled with their units,
energies are ``U/(EA c)``, forces ``F/EA`` and torques ``T/(EA c)``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["write_figures", "figure_phase_diagrams", "figure_energy_landscape",
           "figure_tension_curves", "figure_barrier_map"]

_PHASE_COLOURS = ["#ffffff", "#f2d64b", "#5cb85c", "#d9534f", "#9b59b6", "#d0d0d0"]


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def figure_phase_diagrams(path, a=1.0, b=2.0, ns=(6, 8, 10), resolution=400):
    """Figure 4: phases over ``(c, beta)`` for ``a = 1``, ``b = 2`` and ``n = 6, 8, 10``."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    from ..model.classify import PHASES
    from ..model.phase import phase_diagram

    plt = _pyplot()
    c = np.linspace(0.02, 8.0, resolution)
    beta = np.linspace(0.002, np.pi - 0.002, resolution)
    fig, axes = plt.subplots(1, len(ns), figsize=(5 * len(ns), 4.6), constrained_layout=True)
    cmap = ListedColormap(_PHASE_COLOURS)
    for ax, n in zip(np.atleast_1d(axes), ns):
        pd = phase_diagram(n, a, b, c, beta)
        ax.imshow(pd.phase, origin="lower", aspect="auto", cmap=cmap, vmin=-0.5, vmax=5.5,
                  extent=(c[0], c[-1], beta[0], beta[-1]), interpolation="nearest")
        ax.set_xlabel("mountain crease c (length units, a = %g, b = %g)" % (a, b))
        ax.set_ylabel("beta (rad)")
        ax.set_title(f"n = {n}")
    handles = [Patch(facecolor=_PHASE_COLOURS[i], edgecolor="k", label=PHASES[i]) for i in range(len(PHASES))]
    fig.legend(handles=handles, loc="lower center", ncol=3, bbox_to_anchor=(0.5, -0.14), frameon=False)
    fig.suptitle("Phase diagram of stable states (cf. figure 4)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def figure_energy_landscape(path, n=6, a=1.0, b=2.0, c=5.0, beta=1.5):
    """Figure 5: energy surface with the tension and torsion paths and stationary points."""
    from ..model.analysis import analyze_unit
    from ..model.landscape import energy_surface, tension_paths, torsion_paths
    from ..model.unit import Units

    plt = _pyplot()
    units = Units(n, a, b, c, beta)
    r = analyze_unit(n, a, b, c, beta)
    hs = [s.h for s in r.stable_states] + ([r.saddle.h] if r.saddle else [])
    hlo, hhi = max(0.0, min(hs) - 0.6), max(hs) + 0.4
    surf = energy_surface(units, nh=241, nphi=241, hmax=hhi)
    T, S = tension_paths(units), torsion_paths(units)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8))
    fig.subplots_adjust(left=0.055, right=0.985, bottom=0.11, top=0.86, wspace=0.22)   # fixed: no layout engine
    _plot_energy_surface(fig, ax, surf, (hlo, hhi), T, S, r, float(units.phi_s))
    ax.set_title(f"Energy surface, n={n}, a={a:g}, b={b:g}, c={c:g}, beta={beta:g} rad")
    _plot_path_energies(bx, T, S)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_energy_surface(fig, ax, surf, hlim, T, S, r, phi_s):
    """Figure 5(a) on ``ax``: log-energy contours over the heights ``hlim = (hlo, hhi)``, the tension paths
    ``T`` and torsion paths ``S``, the stable states and the saddle of the analysis ``r`` (``phi_s``: the
    largest twist, rad)."""
    keep = surf.h >= hlim[0]
    E = surf.energy[keep]
    # the energy map as an image in 30 bands (a raster: one pixel per grid point, no contour tracing)
    from matplotlib.colors import BoundaryNorm

    L = np.log10(E + 1e-8)
    bands = BoundaryNorm(np.linspace(np.nanmin(L), np.nanmax(L), 31), 256)
    im = ax.imshow(L, origin="lower", aspect="auto", cmap="viridis", norm=bands, interpolation="bilinear",
                   interpolation_stage="data", extent=(surf.phi[0], surf.phi[-1], surf.h[keep][0], surf.h[keep][-1]))
    fig.colorbar(im, ax=ax, label="log10(U/(EA c) + 1e-8)", ticks=bands.boundaries[::5], format="%.1f")
    for p in T:
        ax.plot(p.phi, p.h, "r-", lw=1.6, label="tension path dU/dphi = 0")
    for p in S:
        ax.plot(p.phi, p.h, "w--", lw=1.6, label="torsion path dU/dh = 0")
    for s in r.stable_states:
        ax.plot(s.phi, s.h, "o", color="orange", ms=8, mec="k")
        left = s.phi > 0.5 * phi_s
        ax.annotate(f"({s.h:.4f}, {s.phi:.4f})", (s.phi, s.h), textcoords="offset points",
                    xytext=(-8 if left else 8, 8), ha="right" if left else "left", color="w")
    if r.saddle:
        ax.plot(r.saddle.phi, r.saddle.h, "X", color="red", ms=9, mec="k")
        ax.annotate(f"saddle ({r.saddle.h:.4f}, pi/{np.pi / r.saddle.phi:.3g})", (r.saddle.phi, r.saddle.h),
                    textcoords="offset points", xytext=(6, -14), color="w")
    ax.set_ylim(*hlim)
    ax.set_xlabel("relative twist phi (rad)")
    ax.set_ylabel("height h (length units)")
    hd, lb = ax.get_legend_handles_labels()
    uniq = dict(zip(lb, hd))
    ax.legend(uniq.values(), uniq.keys(), loc="lower left", fontsize=8)


def _plot_path_energies(bx, T, S):
    """Figure 5(b) on ``bx``: the energy along the tension paths ``T`` (against h) and the torsion paths ``S``
    (against phi, on a twin axis)."""
    for p in T:
        bx.plot(p.h, p.energy, "r-", label="tension: energy vs h")
    bx.set_xlabel("height h (length units)  [tension]")
    bx.set_ylabel("U/(EA c)")
    bx2 = bx.twiny()
    for p in S:
        bx2.plot(p.phi, p.energy, "b--", label="torsion: energy vs phi")
    bx2.set_xlabel("relative twist phi (rad)  [torsion]")
    bx.set_title("Energy along the quasi-static paths (cf. figure 5b)", pad=28)
    h1, l1 = bx.get_legend_handles_labels()
    h2, l2 = bx2.get_legend_handles_labels()
    bx.legend(h1[:1] + h2[:1], l1[:1] + l2[:1], loc="upper right")


def figure_tension_curves(path, a=1.0, b=2.0, beta=1.5, ns=(6, 8, 10), cs=(2.9, 3.0, 3.1, 3.2, 3.3)):
    """Figure 6: energy and axial force against height under quasi-static tension."""
    from ..model.landscape import tension_paths
    from ..model.unit import Units, is_valid_unit

    plt = _pyplot()
    fig, axes = plt.subplots(2, len(ns), figsize=(5 * len(ns), 7), constrained_layout=True, sharex="col")
    for j, n in enumerate(ns):
        for c in cs:
            if not is_valid_unit(n, a, b, c, beta):
                continue
            for k, p in enumerate(tension_paths(Units(n, a, b, c, beta))):
                o = np.argsort(p.h)
                lab = f"c = {c:g}" if k == 0 else None
                line, = axes[0, j].plot(p.h[o], p.energy[o], label=lab)
                axes[1, j].plot(p.h[o], p.load[o], color=line.get_color())
        axes[0, j].set_title(f"n = {n}, a = {a:g}, b = {b:g}, beta = {beta:g} rad")
        axes[0, j].set_ylabel("U/(EA c)")
        axes[1, j].set_ylabel("axial force F/EA")
        axes[1, j].axhline(0, color="k", lw=0.5)
        axes[1, j].set_xlabel("height h (length units)")
        axes[0, j].legend(fontsize=8)
    fig.suptitle("Energy and force under quasi-static tension, dU/dphi = 0 (cf. figure 6)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_barrier_map(path, n=6, c=1.0, h2=0.0):
    """Figure 7: energy barrier over ``a/b`` and ``h1`` for ``c = 1``, ``h2 = 0``, ``n = 6``."""
    from ..model.phase import barrier_map

    plt = _pyplot()
    ratio = np.linspace(0.02, 1.0, 300)
    h1 = np.linspace(0.02, 0.98, 300)
    bm = barrier_map(n, c, h2, ratio, h1)
    fig, ax = plt.subplots(figsize=(6.4, 5), constrained_layout=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        logb = np.log10(bm.barrier)
    cs = ax.contourf(bm.ratio, bm.h1, logb, levels=np.arange(-7.0, -1.25, 0.25), cmap="jet", extend="both")
    ax.contour(bm.ratio, bm.h1, logb, levels=np.arange(-7.0, -1.0, 1.0), colors="k", linewidths=0.6)
    fig.colorbar(cs, ax=ax, label="log10 of energy barrier U_max/(EA c)")
    ax.set_xlabel("edge length ratio a/b")
    ax.set_ylabel(f"stable-state height h1 (units of c; h2 = {h2:g})")
    ax.set_title(f"Energy barrier of bistable units, n = {n}, c = {c:g} (cf. figure 7)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(out, progress=None):
    """Write ``figure4_phase_diagram.png`` ... ``figure7_barrier_map.png`` into ``out``.

    Returns the list of paths written.  ``progress`` (callable taking a str)
    is told about each figure as it starts.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        ("figure4_phase_diagram.png", figure_phase_diagrams),
        ("figure5_energy_landscape.png", figure_energy_landscape),
        ("figure6_tension_curves.png", figure_tension_curves),
        ("figure7_barrier_map.png", figure_barrier_map),
    ]
    paths = []
    for i, (name, fn) in enumerate(jobs, 1):
        if progress:
            progress(f"[{i}/{len(jobs)}] {name}")
        tmp = out / (name + ".tmp.png")
        fn(tmp)
        os.replace(tmp, out / name)          # no half-written figure under the final name
        paths.append(str(out / name))
    return paths
