r"""Reading CHOLMOD's supernodal factor in place, through ctypes (docs/model.md §4).

scikit-sparse 0.4 gives a CHOLMOD factor only through ``Factor.L()``, a simplicial SciPy copy of
the whole factor.  The condensed solver needs only the factor's trailing block (the Cholesky
factor of the Schur complement onto the contact candidates, :mod:`meso_macro.fem.compliance`),
so this module finds the ``cholmod_factor`` struct behind a scikit-sparse ``Factor`` and views
its supernodal arrays as NumPy arrays, without a copy:

:func:`trailing_factor_block`
    ``L[n-m:, n-m:]`` (a view when one supernode holds it, else a copy) and ``nnz(L)``.
:func:`last_supernode`
    The last supernode's square block, a view.

Notes
-----
The struct layout read is that of CHOLMOD 3-5 (``cholmod_core.h``), checked against the
factor's size, the memory ``Factor.P()`` views and the supernodal invariants; anything else
gives None and the callers fall back to ``Factor.L()``.
"""
from __future__ import annotations

import ctypes

import numpy as np

__all__ = ["last_supernode", "trailing_factor_block"]

class _CholmodFactorStruct(ctypes.Structure):
    """``cholmod_factor`` of CHOLMOD 3-5 (``cholmod_core.h``), the fields up to ``dtype``."""

    _fields_ = [(name, ctypes.c_size_t) for name in ("n", "minor")] + [
        (name, ctypes.c_void_p) for name in ("Perm", "ColCount", "IPerm")] + [
        ("nzmax", ctypes.c_size_t)] + [
        (name, ctypes.c_void_p) for name in ("p", "i", "x", "z", "nz", "next", "prev")] + [
        (name, ctypes.c_size_t) for name in ("nsuper", "ssize", "xsize", "maxcsize",
                                             "maxesize")] + [
        (name, ctypes.c_void_p) for name in ("super", "pi", "px", "s")] + [
        (name, ctypes.c_int) for name in ("ordering", "is_ll", "is_super", "is_monotonic",
                                          "itype", "xtype", "dtype")]


def _cholmod_struct(factor):
    """The ``cholmod_factor`` behind a scikit-sparse 0.4 ``Factor``, or None.

    The ``Factor`` object holds ``_common`` (a Python object) and the ``cholmod_factor *``
    in its C slots (``__basicsize__``); the pointer is the slot that is not ``_common`` and
    whose struct has the factor's size ``n`` and, as ``Perm``, the very memory that
    ``factor.P()`` views.  Anything else (another scikit-sparse layout) gives None.
    """
    try:
        perm = factor.P()
        common = id(factor._common)
        size = type(factor).__basicsize__
    except Exception:                      # noqa: BLE001 - not a scikit-sparse 0.4 Factor
        return None
    if not isinstance(perm, np.ndarray) or perm.base is None:
        return None                        # P() is a copy: Perm's address is unknown
    for off in range(16, size - 7, 8):
        ptr = ctypes.c_void_p.from_address(id(factor) + off).value
        if not ptr or ptr == common:
            continue
        st = _CholmodFactorStruct.from_address(ptr)
        if st.n == perm.size and st.Perm == perm.ctypes.data:
            return st
    return None


def _supernodes(factor):
    """Supernodal arrays of a real LLᵀ CHOLMOD factor as NumPy views of its memory:
    ``(super, pi, px, s, x)``, or None when ``factor`` is not one (module notes of
    :func:`trailing_factor_block`)."""
    st = _cholmod_struct(factor)
    if (st is None or not st.is_super or not st.is_ll or st.xtype != 1 or st.dtype != 0
            or st.itype not in (0, 2) or st.nsuper < 1):
        return None
    it = ctypes.c_int32 if st.itype == 0 else ctypes.c_int64

    def view(addr, k, ct):
        return np.ctypeslib.as_array((ct * int(k)).from_address(addr))

    sup, pi, px = (view(a, st.nsuper + 1, it) for a in (st.super, st.pi, st.px))
    if sup[-1] != st.n or pi[-1] > st.ssize or px[-1] > st.xsize:
        return None
    return sup, pi, px, view(st.s, st.ssize, it), view(st.x, st.xsize, ctypes.c_double)


def _supernode_block(arrays, s):
    """Dense column-major block (rows × columns) of supernode ``s``, a view of ``x``."""
    sup, pi, px, _, x = arrays
    ncols, nrows = int(sup[s + 1] - sup[s]), int(pi[s + 1] - pi[s])
    return x[px[s]:px[s] + nrows * ncols].reshape(ncols, nrows).T


def last_supernode(factor):
    """The last supernode of a CHOLMOD supernodal factor: ``L[n-k:, n-k:]`` (k × k,
    Fortran order, lower triangle) as a view of the factor's memory, or None.

    The last supernode's rows are its own columns ``n−k … n−1`` (the rows of a column of
    ``L`` are at or below it), so its block is square and contiguous.  Valid only while
    ``factor`` lives; do not write to it.  See :func:`trailing_factor_block`.
    """
    arrays = _supernodes(factor)
    if arrays is None:
        return None
    blk = _supernode_block(arrays, arrays[0].size - 2)
    return blk if blk.shape[0] == blk.shape[1] else None


def trailing_factor_block(factor, m):
    """The trailing ``m × m`` block of the Cholesky factor ``L`` of a CHOLMOD factorisation,
    read from the factor's own memory.

    Parameters
    ----------
    factor : sksparse.cholmod.Factor
        Supernodal LLᵀ factorisation of an n × n matrix (scikit-sparse 0.4).
    m : int
        Size of the trailing block, ``0 <= m <= n``.

    Returns
    -------
    block : ndarray, shape (m, m), Fortran order, or None
        ``L[n-m:, n-m:]``: its lower triangle (the upper one holds whatever CHOLMOD left
        there).  A **view** of the factor's memory when one supernode holds all ``m``
        columns (then it is valid only while ``factor`` lives: do not write to it), else a
        copy.  None when the factor's layout is not the one read here.
    nnz : int
        Non-zeros of ``L`` (as ``factor.L().nnz``).

    Notes
    -----
    scikit-sparse 0.4 gives the factor only through ``L()``, which copies it to a simplicial
    SciPy matrix (a transient of the factor's size).  CHOLMOD's supernodal ``L`` holds, for
    supernode ``s`` with columns ``k₁ … k₂−1`` (``super[s]``, ``super[s+1]``) and row
    pattern ``rows = s[pi[s]:pi[s+1]]`` (its own columns first), the dense column-major
    block ``x[px[s]:]`` of ``len(rows) × (k₂ − k₁)``.  The last supernode has the rows
    ``k₁ … n−1``, so when ``k₁ <= n − m`` the trailing block is a sub-block of it.  The
    struct is found through ctypes (:func:`_cholmod_struct`) and checked against ``n``,
    ``P()``'s memory and the supernodal invariants; the caller falls back to ``L()`` on None.
    """
    arrays = _supernodes(factor)
    if arrays is None:
        return None, 0
    sup, pi, _, rows, _ = arrays
    n = int(sup[-1])
    if not 0 <= m <= n:
        raise ValueError(f"trailing block of size {m} of a factor of size {n}")
    ncols = np.diff(sup)
    nrows = np.diff(pi)
    nnz = int(np.sum(ncols * nrows - ncols * (ncols - 1) // 2))
    k0 = n - int(m)
    if m == 0:
        return np.zeros((0, 0), order="F"), nnz
    first = int(np.searchsorted(sup, k0, side="right")) - 1
    if first == sup.size - 2:              # the last supernode holds every column: a view
        blk = _supernode_block(arrays, first)
        if blk.shape[0] != blk.shape[1]:
            return None, 0
        return blk[k0 - sup[first]:, k0 - sup[first]:], nnz
    out = np.zeros((m, m), order="F")
    for s in range(first, sup.size - 1):
        k1, k2 = int(sup[s]), int(sup[s + 1])
        blk = _supernode_block(arrays, s)
        r = rows[pi[s]:pi[s + 1]]
        j = max(k1, k0)
        keep = r >= k0
        out[(r[keep] - k0)[:, None], np.arange(j - k0, k2 - k0)[None, :]] = blk[keep, j - k1:]
    return out, nnz
