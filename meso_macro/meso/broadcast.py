"""Per-asperity arguments of the numba kernels: a float (uniform) or an (N,) array.

A kernel argument such as the tip radius is either one float shared by every asperity or an
(N,) array with one value per asperity.  numba compiles one specialisation per type of the
same source, so the uniform surface runs exactly the arithmetic of the scalar code (bit for
bit) while a measured surface runs the per-asperity one.  The helpers below are resolved at
compile time (``overload``, inlined):

* ``at(b, i)``: ``b[i]`` for an array, ``b`` for a float;
* ``weighted(w, i, x)``: ``w[i] * x`` for an array, ``x`` for a float (a uniform factor is
  taken out of the sum by the caller, as the scalar code always did);
* ``unit_or(b)``: ``1.0`` for an array (the factor stays inside the sum), ``b`` for a float;
* ``take(b, i0, i1)``: ``b[i0:i1]`` for an array, ``b`` for a float;
* ``gather(b, i0, perm)``: ``b[i0 + perm]`` for an array, ``b`` for a float.
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.extending import overload


def _is_array(b) -> bool:
    return isinstance(b, types.Array)


def at(b, i):  # pragma: no cover - numba resolves it through the overload
    """``b[i]`` (array) or ``b`` (float); usable inside njit code only."""
    raise NotImplementedError


def weighted(w, i, x):  # pragma: no cover
    """``w[i] * x`` (array) or ``x`` (float); usable inside njit code only."""
    raise NotImplementedError


def unit_or(b):  # pragma: no cover
    """``1.0`` (array) or ``b`` (float); usable inside njit code only."""
    raise NotImplementedError


def take(b, i0, i1):  # pragma: no cover
    """``b[i0:i1]`` (array) or ``b`` (float); usable inside njit code only."""
    raise NotImplementedError


def gather(b, i0, perm):  # pragma: no cover
    """``b[i0 + perm]`` (array) or ``b`` (float); usable inside njit code only."""
    raise NotImplementedError


@overload(at, inline="always")
def _at(b, i):
    return (lambda b, i: b[i]) if _is_array(b) else (lambda b, i: b)


@overload(weighted, inline="always")
def _weighted(w, i, x):
    return (lambda w, i, x: w[i] * x) if _is_array(w) else (lambda w, i, x: x)


@overload(unit_or, inline="always")
def _unit_or(b):
    return (lambda b: 1.0) if _is_array(b) else (lambda b: b)


@overload(take, inline="always")
def _take(b, i0, i1):
    return (lambda b, i0, i1: b[i0:i1]) if _is_array(b) else (lambda b, i0, i1: b)


def _gather_array(b, i0, perm):
    out = np.empty(perm.shape[0])
    for j in range(perm.shape[0]):
        out[j] = b[i0 + perm[j]]
    return out


@overload(gather, inline="always")
def _gather(b, i0, perm):
    return _gather_array if _is_array(b) else (lambda b, i0, perm: b)


def kernel_arg(values):
    """A per-asperity value as a kernel argument: a float stays a float, an array becomes a
    C-contiguous float64 array."""
    if isinstance(values, np.ndarray):
        return np.ascontiguousarray(values, dtype=np.float64)
    return float(values)
