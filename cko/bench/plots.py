"""Plots of ``REPORT.md`` (matplotlib, Agg backend, PNG at 110 dpi)."""

from __future__ import annotations

import numpy as np

__all__ = ["loglog_plot", "figure", "save"]


def figure(width=7.0, height=4.5, ncols=1):
    """A new matplotlib figure and ``ncols`` axes (sharing y) on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(1, ncols, figsize=(width, height), sharey=ncols > 1)


def save(fig, path):
    """Write ``fig`` to ``path`` (PNG) and free it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def loglog_plot(path, series, xlabel, ylabel, title, floor=1e-17):
    """Log-log plot of ``series``: a list of ``(label, x, y, style)``.

    Values of ``y`` at or below ``floor`` (errors at double-precision
    rounding or exactly zero) are drawn at ``floor`` so they stay visible.
    """
    fig, ax = figure()
    for label, x, y, style in series:
        x = np.asarray(x, float)
        y = np.maximum(np.asarray(y, float), floor)
        ok = np.isfinite(x) & np.isfinite(y) & (x > 0)
        if ok.any():
            ax.loglog(x[ok], y[ok], style, label=label, ms=6)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return save(fig, path)
