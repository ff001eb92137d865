"""Markdown tables and number formatting for ``REPORT.md``."""

from __future__ import annotations

import math

__all__ = ["fmt", "md_table"]


def fmt(x, digits=3):
    """A number to ``digits`` significant figures (``-`` for None, ``inf``/``nan`` spelled out)."""
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return f"{x:,d}"
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf"
    if x == 0:
        return "0"
    if 1e3 <= abs(x) < 1e7:
        return f"{x:,.0f}"
    if 1e-3 <= abs(x) < 1e3:
        return f"{x:.{digits}g}"
    return f"{x:.{max(0, digits - 1)}e}"


def md_table(header, rows, align=None):
    """A GitHub-flavoured Markdown table; numbers right-aligned unless ``align`` says otherwise."""
    align = align or ["l"] + ["r"] * (len(header) - 1)
    sep = ["---:" if a == "r" else ":---" for a in align]
    out = ["| " + " | ".join(str(h) for h in header) + " |", "| " + " | ".join(sep) + " |"]
    for row in rows:
        out.append("| " + " | ".join(fmt(v) if not isinstance(v, str) else v for v in row) + " |")
    return "\n".join(out)
