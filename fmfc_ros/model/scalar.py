"""Python's scalar semantics for numba kernels: ``min``, ``max`` and the clip the control laws
use, written out so that a kernel gives the Python loop's bits (which argument wins a tie
decides the sign of a zero: ``max(-0.0, 0.0)`` is -0.0)."""
from __future__ import annotations

from numba import njit


@njit(cache=True)
def py_max(a, b):
    """Python's ``max(a, b)``: ``a`` unless ``b`` is greater."""
    return b if b > a else a


@njit(cache=True)
def py_min(a, b):
    """Python's ``min(a, b)``: ``a`` unless ``b`` is smaller."""
    return b if b < a else a


@njit(cache=True)
def clip(x, lo, hi):
    """``lo`` below it, ``hi`` above it, else ``x`` (``fmfc_ros.control.position._clip``)."""
    return lo if x < lo else (hi if x > hi else x)
