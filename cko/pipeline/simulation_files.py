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
"""

from __future__ import annotations

import os

from ..errors import FabricationError

__all__ = ["simulate_directory", "plot_compression", "SIMULATION_FILE", "PLOT_FILE"]

SIMULATION_FILE = "simulation.json"
PLOT_FILE = "compression.png"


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
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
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
    fig.suptitle(f"compression: collapse order {[i + 1 for i in sim.collapse_order]} (layers from the bottom), "
                 f"K = {sim.hinge_stiffness:g}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def simulate_directory(directory, *, rings="free", hinge_stiffness=0.0, ring_stiffness_ratio=None, robustness=True,
                       extra=None):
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
                   robustness=robustness)
    with directory_lock(directory):
        with atomic_path(os.path.join(directory, PLOT_FILE)) as tmp:
            plot_compression(sim, t, tmp)
        write_json(os.path.join(directory, SIMULATION_FILE), {**sim.to_dict(), **(extra or {})})
    return sim
