"""``cko simulate DIR``: the nodal simulation of a made design, written as ``simulation.json`` and ``compression.png``.

``DIR/design.json`` (written by ``cko design``) is read and checked
(:mod:`cko.design.record`), the design simulated (:func:`cko.simulation.simulate.simulate`),
and the two files written atomically under the directory's lock:

``simulation.json``
    The record (:class:`~cko.simulation.simulate.Simulation`), strict JSON.
``compression.png``
    Energy and force against the top's displacement, the energy of each
    layer's creases, with the reduced model's path (:func:`cko.compression_path`)
    beside the nodal one.
``compression.gif``
    The tube compressing along the path (:data:`GIF_FRAMES` frames, read back
    before it counts as written).
"""

from __future__ import annotations

import os

from ..errors import FabricationError

__all__ = ["simulate_directory", "plot_compression", "animate_compression", "SIMULATION_FILE", "PLOT_FILE",
           "GIF_FILE", "GIF_FRAMES"]

SIMULATION_FILE = "simulation.json"
PLOT_FILE = "compression.png"
GIF_FILE = "compression.gif"
#: Frames of ``compression.gif``: path points evenly spaced in arc length of the top's height.
GIF_FRAMES = 36


def animate_compression(sim, model, path, *, frames=GIF_FRAMES, fps=8):
    """``compression.gif``: the facet mesh at ``frames`` points of the path (fewer if the path has fewer), side
    view; returns the frame count.

    Raises
    ------
    VerificationError
        The written GIF does not read back with ``frames`` frames.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.animation import FuncAnimation, PillowWriter
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from PIL import Image

    from ..errors import VerificationError

    P = np.asarray(sim.positions)
    H = np.asarray(sim.path["height"])
    travel = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(H)) + 1e-300)])
    picks = np.arange(len(H)) if len(H) <= frames else \
        np.unique(np.searchsorted(travel, np.linspace(0.0, travel[-1], frames)).clip(0, len(H) - 1))
    frames = len(picks)                                      # a short path (--steps): every point, fewer frames
    faces = model.faces
    lo, hi = P.reshape(-1, 3).min(axis=0), P.reshape(-1, 3).max(axis=0)
    fig = plt.figure(figsize=(4, 4))
    ax = fig.add_subplot(projection="3d")

    def draw(k):
        ax.clear()
        X = P[picks[k]]
        ax.add_collection3d(Poly3DCollection(X[faces], facecolors="tab:orange", edgecolors="0.3", linewidths=0.3,
                                             alpha=0.9))
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo + 1e-12)
        ax.view_init(elev=12, azim=-60)
        ax.set_axis_off()
        ax.set_title(f"point {picks[k]} of {len(H) - 1}: height {H[picks[k]]:.4g}, force "
                     f"{sim.path['force'][picks[k]]:+.3g} EA", fontsize=8)   # no two frames alike: none merged

    FuncAnimation(fig, draw, frames=frames).save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    with Image.open(path) as im:
        count = getattr(im, "n_frames", 1)
    if count != frames:
        raise VerificationError(f"{GIF_FILE}: {count} frames read back instead of {frames}")
    return count


def plot_compression(sim, t, path):
    """``compression.png`` of a :class:`~cko.simulation.simulate.Simulation` of tessellation ``t``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..design.compression import compression_path

    p = sim.path
    ref = compression_path(t)
    d0 = float(np.sum(t.h1))
    # the reduced model's stages in which every other layer stays on its stable branch (the others it
    # does not follow: a flat layer carries the force in contact, which it has not)
    keep = np.asarray(ref.sequential)[ref.stage]
    ref_d, ref_e, ref_f = (np.where(keep, x, np.nan) for x in (d0 - ref.height, ref.energy, ref.force))
    rows = 2 if sim.sweep else 1
    fig, grid = plt.subplots(rows, 3, figsize=(13, 4 * rows), squeeze=False)
    axes = grid[0]
    axes[0].plot(p["displacement"], p["energy"], color="tab:blue", label=f"nodal ({sim.rings} rings)")
    axes[0].plot(ref_d, ref_e, ls="--", color="0.4", label="reduced model (sequential stages)")
    axes[0].set_ylabel("energy U / (EA c_1)")
    axes[1].plot(p["displacement"], p["force"], color="tab:red", label=f"nodal ({sim.rings} rings)")
    axes[1].plot(ref_d, ref_f, ls="--", color="0.4", label="reduced model (sequential stages)")
    axes[1].axhline(0.0, color="0.7", lw=0.6)
    axes[1].set_ylabel("axial force F / EA (negative: compression)")
    layer_energy = np.asarray(p["layer_energy"])
    for i in range(layer_energy.shape[1]):
        axes[2].plot(p["displacement"], layer_energy[:, i], label=f"layer {i + 1}")
    axes[2].set_ylabel("energy of each layer's creases, U / (EA c_1)")
    for ax in axes:
        ax.set_xlabel("displacement of the top (design length units)")
        ax.legend(fontsize=7)
        ax.tick_params(labelsize=7)
    if sim.sweep:
        _plot_sweep(sim, t, grid[1])
    fig.suptitle(f"compression: collapse order {[i + 1 for i in sim.collapse_order]} (layers from the bottom), "
                 f"K = {sim.hinge_stiffness:g}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_sweep(sim, t, axes):
    """The bottom row of ``compression.png``: barriers and stable heights against ``K`` and the ring ratio."""
    import numpy as np

    def series(parameter, key):
        rows = [r for r in sim.sweep if r["parameter"] == parameter]
        x = np.array([r["value"] for r in rows])
        y = np.array([[np.nan if v is None else v for v in r[key]] for r in rows], float)
        return x, y

    for ax, parameter, label in ((axes[0], "hinge_stiffness", "hinge stiffness K = k / EA"),
                                 (axes[1], "ring_stiffness_ratio", "ring stiffness ratio (ring edge / crease)")):
        x, y = series(parameter, "barriers")
        if len(x):
            for i in range(y.shape[1]):
                ax.plot(x, y[:, i] / t.barrier[i], marker="o", label=f"layer {i + 1}")
        ax.axhline(1.0, color="0.6", lw=0.6, ls="--")
        ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("barrier, full model / designed")
        ax.set_title("no free rings: no ratio to sweep" if not len(x) else "", fontsize=8)
    x, y = series("hinge_stiffness", "stable_heights")
    for j in range(y.shape[1]):
        axes[2].plot(x, y[:, j], marker="o", label="deployed" if j == 0 else f"{j} folded")
    axes[2].set_xscale("log")
    axes[2].set_xlabel("hinge stiffness K = k / EA")
    axes[2].set_ylabel("height the designed state relaxes to (design units)")
    from matplotlib.ticker import NullFormatter

    for ax in axes:
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.legend(fontsize=7)
        ax.tick_params(labelsize=7)


def simulate_directory(directory, *, rings="free", hinge_stiffness=0.0, ring_stiffness_ratio=None, robustness=True,
                       extra=None, max_steps=5000):
    """Simulate the design in ``directory``; write ``simulation.json`` and ``compression.png``; return the record.

    ``extra``: fields added to ``simulation.json`` (the batch adds its ``name``, ``status`` and ``reason``).

    Raises
    ------
    FabricationError
        ``design.json`` is missing, malformed, or its design was not made (the message names it).
    InvalidParameterError
        A bad option.
    PathError
        The compression path could not be followed.
    BusyError, OutputError
        The directory is being written by another cko process, or cannot be written.
    """
    from ..design.record import check_design, design_path, design_tessellation, not_made, read_json_object
    from ..files import atomic_path, directory_lock, write_json
    from ..simulation.nodal import DEFAULT_RING_STIFFNESS_RATIO
    from ..simulation.simulate import simulate

    directory = os.fspath(directory)
    path = design_path(directory)
    design = read_json_object(path)
    if not_made(design):
        raise FabricationError(f"design {design.get('name')!r} was not made ({design['status']}): nothing to simulate")
    check_design(design, path)
    t = design_tessellation(design, path)
    ratio = DEFAULT_RING_STIFFNESS_RATIO if ring_stiffness_ratio is None else ring_stiffness_ratio
    sim = simulate(t, rings=rings, hinge_stiffness=hinge_stiffness, ring_stiffness_ratio=ratio,
                   robustness=robustness, max_steps=max_steps)
    from ..simulation.nodal import NodalModel

    with directory_lock(directory):
        with atomic_path(os.path.join(directory, PLOT_FILE)) as tmp:
            plot_compression(sim, t, tmp)
        with atomic_path(os.path.join(directory, GIF_FILE)) as tmp:
            animate_compression(sim, NodalModel(t), tmp)
        write_json(os.path.join(directory, SIMULATION_FILE), {**sim.to_dict(), **(extra or {})})
    return sim
