"""Inverse design solvers (sections 3 and 4 of the paper)."""

from .solve import DesignResult, NotSupportedError, solve

__all__ = ["DesignResult", "NotSupportedError", "solve"]
