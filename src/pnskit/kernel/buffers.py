"""Views of one flat float or int buffer, block after block: the compiled step's and the projection's layouts.

Each helper returns the view at offset ``o`` and the offset after it, so that a layout reads as the list of
its blocks (one allocation, no offset arithmetic written out per block)."""

from __future__ import annotations

from numba import njit

__all__ = ["matrix_at", "vector_at"]


@njit(cache=True, inline="always")
def matrix_at(f, o, rows, cols):
    """The (rows, cols) block of buffer ``f`` from offset ``o``, and the offset after it."""
    return f[o:o + rows * cols].reshape((rows, cols)), o + rows * cols


@njit(cache=True, inline="always")
def vector_at(f, o, k):
    """The k entries of buffer ``f`` from offset ``o``, and the offset after them."""
    return f[o:o + k], o + k
