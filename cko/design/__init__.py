"""Inverse design solvers (sections 3 and 4 of the paper)."""

from .solve import DesignResult, solve

__all__ = ["DesignResult", "solve"]
