"""Pairs of overlapping axis-aligned boxes by sweep and prune: the candidates of every contact test of a solid."""

from __future__ import annotations

import numpy as np


def _box_pairs(lo, hi, qlo=None, qhi=None, block=1 << 18):
    """Pairs of overlapping boxes, in blocks of about ``block``: ``(i, j)``, ``i != j``, among the boxes
    ``lo, hi (B, 3)`` (each pair once), or ``(query, box)`` for the query boxes ``qlo, qhi``.  Sweep and
    prune along the axis of least overlap, then the full test."""
    ax = int(np.argmin(np.sum(hi - lo, axis=0) / np.maximum(np.ptp(np.concatenate([lo, hi]), axis=0), 1e-300)))
    order = np.argsort(lo[:, ax], kind="stable")
    s = lo[order, ax]
    if qlo is None:
        qlo, qhi = lo[order], hi[order]
        first, owner = np.arange(1, len(order) + 1), order
    else:
        first, owner = np.searchsorted(s, qlo[:, ax] - float(np.max(hi[:, ax] - lo[:, ax])), side="left"), None
    last = np.searchsorted(s, qhi[:, ax], side="right")
    count = np.maximum(last - first, 0)
    ends = np.cumsum(count)
    q = 0
    while q < len(count):
        r = max(int(np.searchsorted(ends, (ends[q - 1] if q else 0) + block, side="right")), q + 1)
        k = count[q:r]
        rows = np.repeat(np.arange(q, r), k)
        j = order[np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k) + np.repeat(first[q:r], k)]
        live = np.all((qlo[rows] <= hi[j]) & (lo[j] <= qhi[rows]), axis=1)
        yield (rows[live] if owner is None else owner[rows[live]]), j[live]
        q = r
