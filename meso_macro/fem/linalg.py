"""Sparse symmetric positive-definite solves for the FE stage.

:func:`factorize` factorises a stiffness once; the returned :class:`Factor` back-solves any
number of right-hand sides.  Backends:

``"cholmod"``
    Supernodal Cholesky of SuiteSparse's CHOLMOD through scikit-sparse 0.4.x (the default
    when importable).  About 1 s for 26k DOFs, 6 s for 95k, 31 s for 286k on a 2-core machine.
``"pardiso"``
    Intel MKL PARDISO through pypardiso, symmetric positive definite (``mtype=2``), used only
    when asked for or when CHOLMOD is missing and pypardiso is importable.
``"splu"``
    SciPy's SuperLU (the documented fallback, always available): correct but slow and memory
    hungry beyond ~30k DOFs (263 s and 10.8 GB at 95k DOFs); a warning says so.

:func:`trailing_factor_block` reads the trailing block of a CHOLMOD supernodal factor in
place (no copy of the factor).  :func:`reduce_dirichlet` and :func:`expand_dirichlet`
eliminate prescribed DOFs.
"""
from __future__ import annotations

import ctypes
import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["BACKENDS", "Factor", "SlowSolverWarning", "available_backends", "factorize",
           "cholmod_analysis", "last_supernode", "trailing_factor_block",
           "node_dofs", "Reduced", "reduce_dirichlet", "expand_dirichlet"]

BACKENDS = ("cholmod", "pardiso", "splu")
#: Above this many unknowns SuperLU is warned against.
SPLU_WARN_DOFS = 30_000


class SlowSolverWarning(UserWarning):
    """The fallback solver is used on a system large enough to be slow and memory hungry."""


def _importable(backend):
    try:
        if backend == "cholmod":
            import sksparse.cholmod  # noqa: F401
        elif backend == "pardiso":
            import pypardiso  # noqa: F401
    except ImportError:
        return False
    return True


def available_backends() -> tuple[str, ...]:
    """Backends importable here, in order of preference (``"splu"`` always last)."""
    return tuple(b for b in BACKENDS if b == "splu" or _importable(b))


class Factor:
    """A factorised symmetric positive-definite matrix.

    Use :func:`factorize` to make one.

    Attributes
    ----------
    backend : str
        ``"cholmod"``, ``"pardiso"`` or ``"splu"``.
    n : int
        Matrix size.
    nnz_factor : int or None
        Non-zeros of the factor(s) (``L`` for Cholesky, ``L + U`` for SuperLU; ``None`` when
        the backend does not say).
    time_factor : float
        Wall time of analysis + numerical factorisation, s.
    """

    def __init__(self, backend, n, solver, time_factor, nnz_factor=None):
        self.backend = backend
        self.n = int(n)
        self._solver = solver
        self.time_factor = float(time_factor)
        self._nnz_factor = nnz_factor

    @property
    def nnz_factor(self):
        """Non-zeros of the factor, computed on first access for CHOLMOD (from the supernodal
        factor in place, :func:`trailing_factor_block`; through a copy, ``L()``, otherwise)."""
        if self._nnz_factor is None and self.backend == "cholmod":
            block, nnz = trailing_factor_block(self._solver, 0)
            self._nnz_factor = nnz if block is not None else int(self._solver.L().nnz)
        return self._nnz_factor

    def solve(self, b):
        """Solve ``K x = b``.

        Parameters
        ----------
        b : array_like, shape (n,) or (n, k)
            One or ``k`` right-hand sides (a block of them back-solves several times cheaper
            per right-hand side than one by one).

        Returns
        -------
        ndarray, shape like ``b``, float64
        """
        b = np.asarray(b, dtype=float)
        if b.ndim not in (1, 2) or b.shape[0] != self.n:
            raise ValueError(f"right-hand side of shape {b.shape}, expected ({self.n},) or "
                             f"({self.n}, k)")
        if b.ndim == 2 and b.shape[1] == 0:
            return np.zeros_like(b)
        if self.backend == "cholmod":
            x = self._solver(b)
        elif self.backend == "pardiso":
            x = self._solver(b)
        else:
            x = self._solver.solve(np.ascontiguousarray(b))
        return np.asarray(x, dtype=float).reshape(b.shape)

    def __repr__(self):
        return (f"Factor(backend={self.backend!r}, n={self.n}, "
                f"time_factor={self.time_factor:.3g} s)")


def _factor_cholmod(K):
    from sksparse.cholmod import cholesky

    return cholesky(sp.csc_matrix(K)), None


def _factor_splu(K):
    from scipy.sparse.linalg import splu

    lu = splu(sp.csc_matrix(K), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    return lu, int(lu.L.nnz + lu.U.nnz)


def _factor_pardiso(K):
    import pypardiso

    solver = pypardiso.PyPardisoSolver(mtype=2)      # real symmetric positive definite
    upper = sp.triu(K, format="csr")
    upper.sort_indices()
    solver.factorize(upper)

    def solve(b):
        return solver.solve(upper, b)

    return solve, None


def cholmod_analysis(A):
    """CHOLMOD's supernodal symbolic analysis of ``A`` with a METIS ordering (AMD when this
    CHOLMOD was built without METIS).

    Parameters
    ----------
    A : scipy.sparse.csc_matrix, shape (n, n)
        Symmetric; only the pattern matters.

    Returns
    -------
    sksparse.cholmod.Factor
        Symbolic factor (``.P()`` the fill-reducing permutation; ``cholesky_inplace``
        factorises a matrix of the same pattern).
    """
    from sksparse.cholmod import CholmodError, analyze

    try:
        return analyze(A, mode="supernodal", ordering_method="metis")
    except CholmodError:                    # built without METIS
        return analyze(A, mode="supernodal", ordering_method="amd")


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


def factorize(K, backend="auto"):
    """Factorise a sparse symmetric positive-definite matrix.

    Parameters
    ----------
    K : scipy.sparse matrix, shape (n, n)
        Symmetric positive definite (e.g. the free-DOF block of the stiffness).  Only one
        triangle is read by CHOLMOD and PARDISO, so an unsymmetric ``K`` is silently
        symmetrised there; SuperLU would solve it as given.
    backend : {"auto", "cholmod", "pardiso", "splu"}, optional
        ``"auto"`` picks the first importable of cholmod, pardiso, splu.

    Returns
    -------
    Factor

    Raises
    ------
    ValueError
        For a non-square matrix or an unknown backend.
    ImportError
        If the named backend is not importable.
    numpy.linalg.LinAlgError
        If the matrix is not positive definite (CHOLMOD), or exactly singular (SuperLU).

    Warns
    -----
    SlowSolverWarning
        When SuperLU is used for more than ``SPLU_WARN_DOFS`` unknowns.
    """
    if K.ndim != 2 or K.shape[0] != K.shape[1]:
        raise ValueError(f"matrix of shape {K.shape} is not square")
    if backend == "auto":
        backend = available_backends()[0]
    if backend not in BACKENDS:
        raise ValueError(f"backend must be 'auto' or one of {BACKENDS}, got {backend!r}")
    if backend != "splu" and not _importable(backend):
        raise ImportError(f"linear-solver backend {backend!r} is not importable here "
                          f"(available: {', '.join(available_backends())})")
    n = K.shape[0]
    if backend == "splu" and n > SPLU_WARN_DOFS:
        warnings.warn(f"SciPy SuperLU on {n} unknowns is slow and memory hungry (263 s and "
                      "10.8 GB at 95k DOFs); install scikit-sparse 0.4.16 for CHOLMOD",
                      SlowSolverWarning, stacklevel=2)
    make = {"cholmod": _factor_cholmod, "pardiso": _factor_pardiso, "splu": _factor_splu}
    t0 = time.perf_counter()
    try:
        solver, nnz = make[backend](K)
    except RuntimeError as err:        # SuperLU reports singularity as RuntimeError
        raise np.linalg.LinAlgError(f"{backend}: {err}") from err
    except Exception as err:
        if type(err).__name__ == "CholmodNotPositiveDefiniteError":
            raise np.linalg.LinAlgError(f"cholmod: {err}") from err
        raise
    return Factor(backend, n, solver, time.perf_counter() - t0, nnz)


# ---------------------------------------------------------------- Dirichlet conditions
def node_dofs(node_ids, components=(0, 1, 2)):
    """Global DOF numbers ``3 * node + component``.

    Parameters
    ----------
    node_ids : array_like of int, shape (k,)
    components : sequence of int, optional
        Subset of ``(0, 1, 2)`` (x, y, z).

    Returns
    -------
    ndarray, shape (k * len(components),), int64
        Node-major: all components of the first node, then the next.
    """
    node_ids = np.asarray(node_ids, dtype=np.int64).reshape(-1)
    comp = np.asarray(components, dtype=np.int64).reshape(-1)
    return (3 * node_ids[:, None] + comp[None, :]).reshape(-1)


@dataclass(frozen=True)
class Reduced:
    """A system with its prescribed DOFs eliminated (see :func:`reduce_dirichlet`).

    Attributes
    ----------
    K_ff : scipy.sparse.csr_matrix, shape (nf, nf)
        Free-free block (symmetric positive definite once rigid motions are suppressed).
    K_fc : scipy.sparse.csr_matrix, shape (nf, nc)
        Free-constrained block; the lift of other prescribed values ``g`` is ``-K_fc @ g``.
    lift : ndarray, shape (nf,) or (nf, k)
        ``-K_fc @ values``: add it to the free-DOF load.
    free : ndarray, shape (nf,), int64
        Free DOFs, ascending.
    fixed : ndarray, shape (nc,), int64
        Prescribed DOFs, ascending (duplicates removed).
    values : ndarray, shape (nc,) or (nc, k)
        Prescribed values, in the order of ``fixed``.
    ndof : int
        Size of the full system.
    """

    K_ff: sp.csr_matrix
    K_fc: sp.csr_matrix
    lift: np.ndarray
    free: np.ndarray
    fixed: np.ndarray
    values: np.ndarray
    ndof: int

    def expand(self, u_free, values=None):
        """Full DOF vector from the free part; see :func:`expand_dirichlet`."""
        return expand_dirichlet(u_free, self.free, self.fixed,
                                self.values if values is None else values, self.ndof)


def _unique_prescribed(fixed_dofs, values, ndof):
    """Sort prescribed DOFs and drop duplicates, refusing conflicting duplicate values."""
    fixed_dofs = np.asarray(fixed_dofs, dtype=np.int64).reshape(-1)
    values = np.asarray(values, dtype=float)
    if values.ndim == 0:
        values = np.full(fixed_dofs.shape, float(values))
    if values.shape[0] != fixed_dofs.shape[0]:
        raise ValueError(f"{fixed_dofs.shape[0]} prescribed DOFs but values of shape "
                         f"{values.shape}")
    if fixed_dofs.size and (fixed_dofs.min() < 0 or fixed_dofs.max() >= ndof):
        raise ValueError(f"prescribed DOFs outside 0..{ndof - 1}")
    order = np.argsort(fixed_dofs, kind="stable")
    fixed_dofs, values = fixed_dofs[order], values[order]
    first = np.ones(fixed_dofs.shape, dtype=bool)
    first[1:] = fixed_dofs[1:] != fixed_dofs[:-1]
    group = np.cumsum(first) - 1
    if not np.array_equal(values, values[first][group]):
        raise ValueError("a DOF is prescribed twice with different values")
    return fixed_dofs[first], values[first]


def reduce_dirichlet(K, fixed_dofs, values=0.0):
    """Eliminate prescribed DOFs from ``K u = f``.

    Parameters
    ----------
    K : scipy.sparse matrix, shape (ndof, ndof)
    fixed_dofs : array_like of int, shape (nc,)
        Prescribed DOFs (any order; repeats allowed when their values agree, e.g. a node both
        on the symmetry plane and on the top face).
    values : float or array_like, shape (nc,) or (nc, k)
        Prescribed values (a scalar for all), in the order of ``fixed_dofs``.

    Returns
    -------
    Reduced
        With ``u[free]`` solving ``K_ff u_f = f[free] + lift`` and ``u[fixed] = values``.

    Notes
    -----
    The reaction at the prescribed DOFs is ``(K @ u - f)[fixed]``.  Prescribed values that
    vary from step to step (load stepping) need only ``K_fc``: the lift is ``-K_fc @ g``.
    """
    K = sp.csr_matrix(K)
    ndof = K.shape[0]
    fixed, vals = _unique_prescribed(fixed_dofs, values, ndof)
    mask = np.ones(ndof, dtype=bool)
    mask[fixed] = False
    free = np.flatnonzero(mask)
    rows = K[free]
    K_ff = rows[:, free].tocsr()
    K_fc = rows[:, fixed].tocsr()
    return Reduced(K_ff=K_ff, K_fc=K_fc, lift=-(K_fc @ vals), free=free, fixed=fixed,
                   values=vals, ndof=ndof)


def expand_dirichlet(u_free, free, fixed, values, ndof):
    """Assemble the full DOF vector.

    Parameters
    ----------
    u_free : ndarray, shape (nf,) or (nf, k)
    free : ndarray, shape (nf,)
    fixed : ndarray, shape (nc,)
    values : float or ndarray, shape (nc,) or (nc, k)
    ndof : int

    Returns
    -------
    ndarray, shape (ndof,) or (ndof, k)
        ``u[free] = u_free`` and ``u[fixed] = values``.
    """
    u_free = np.asarray(u_free, dtype=float)
    u = np.zeros((ndof,) + u_free.shape[1:])
    u[free] = u_free
    u[fixed] = values
    return u
