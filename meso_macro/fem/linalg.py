r"""Sparse symmetric positive-definite factorisations for the FE stage (docs/model.md §4).

:func:`factorize` factorises a stiffness once; the returned :class:`Factor` back-solves any
number of right-hand sides (:meth:`Factor.solve`) and right-hand sides that live on a few DOFs
(:meth:`Factor.solve_on`, answering in the factor's own row order :attr:`Factor.perm`).
Backends:

``"cholmod"``
    Supernodal Cholesky of SuiteSparse's CHOLMOD through scikit-sparse 0.4.x (the default
    when importable).
``"pardiso"``
    Intel MKL PARDISO through pypardiso, symmetric positive definite (``mtype=2``), used only
    when asked for or when CHOLMOD is missing and pypardiso is importable.
``"splu"``
    SciPy's SuperLU (the documented fallback, always available): correct, but its factor
    grows much faster with the mesh than a Cholesky factor with a nested-dissection ordering;
    above ``SPLU_WARN_DOFS`` unknowns a warning says so.

The condensed solver's factor of ``K[perm][:, perm]`` (the contact candidates ordered last,
:mod:`meso_macro.fem.compliance`) is a :class:`Factor` too.  Reading CHOLMOD's factor in place
is :mod:`meso_macro.fem.cholmod_struct`; eliminating prescribed DOFs is
:mod:`meso_macro.fem.dirichlet`.
"""
from __future__ import annotations

import time
import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .cholmod_struct import trailing_factor_block

__all__ = ["BACKENDS", "Factor", "SlowSolverWarning", "available_backends", "factorize",
           "cholmod_analysis"]

BACKENDS = ("cholmod", "pardiso", "splu")
#: Above this many unknowns SuperLU is warned against (the default ``warn_dofs``).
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
    """A factorised symmetric positive-definite matrix ``K`` (n × n).

    :func:`factorize` makes one for ``K`` itself; the condensed solver's set-up
    (:func:`meso_macro.fem.compliance.cholmod_compliance`) for ``K[perm][:, perm]``.

    Parameters
    ----------
    backend : str
        ``"cholmod"``, ``"pardiso"`` or ``"splu"``.
    n : int
        Matrix size.
    solver : object
        The backend's factor: a scikit-sparse ``Factor`` (cholmod), a solve function
        (pardiso), a SuperLU object (splu).
    time_factor : float
        Wall time of analysis + numerical factorisation, s.
    nnz_factor : int, optional
        Non-zeros of the factor(s); computed on first access for CHOLMOD when not given.
    perm : ndarray of int, shape (n,), optional
        The backend factorised ``K[perm][:, perm]`` (CHOLMOD with the natural ordering);
        None: ``K`` itself (any fill-reducing ordering is the backend's own business).
    last : ndarray, shape (ns, ns), optional
        The CHOLMOD factor's last supernode ``L[n-ns:, n-ns:]``
        (:func:`~meso_macro.fem.cholmod_struct.last_supernode`), a view valid while the
        factor lives; with it :meth:`solve_on` skips the forward solve of the interior.

    Attributes
    ----------
    backend, n, time_factor
        As given.
    perm : ndarray of int, shape (n,)
        Row ``i`` of the factor's order is DOF ``perm[i]`` (the identity without ``perm``).
    half_solves : int
        Right-hand sides :meth:`solve_on` solved by the backward half alone.
    """

    def __init__(self, backend, n, solver, time_factor, nnz_factor=None, perm=None,
                 last=None):
        self.backend = backend
        self.n = int(n)
        self._solver = solver
        self.time_factor = float(time_factor)
        self._nnz_factor = nnz_factor
        self._permuted = perm is not None
        self.perm = (np.arange(self.n) if perm is None
                     else np.asarray(perm, dtype=np.int64))
        self._inv = np.empty_like(self.perm)
        self._inv[self.perm] = np.arange(self.n)
        self._last = last
        self.half_solves = 0

    @property
    def nnz_factor(self):
        """Non-zeros of the factor, computed on first access for CHOLMOD (from the supernodal
        factor in place, :func:`~meso_macro.fem.cholmod_struct.trailing_factor_block`;
        through a copy, ``L()``, otherwise)."""
        if self._nnz_factor is None and self.backend == "cholmod":
            block, nnz = trailing_factor_block(self._solver, 0)
            self._nnz_factor = nnz if block is not None else int(self._solver.L().nnz)
        return self._nnz_factor

    def solve(self, b):
        """Solve ``K x = b``.

        Parameters
        ----------
        b : array_like, shape (n,) or (n, k)
            One or ``k`` right-hand sides in the DOF order (a block of them back-solves
            several times cheaper per right-hand side than one by one).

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
        if self._permuted:
            x = self._solver(b[self.perm])
            return np.asarray(x, dtype=float).reshape(b.shape)[self._inv]
        if self.backend == "splu":
            x = self._solver.solve(np.ascontiguousarray(b))
        else:
            x = self._solver(b)
        return np.asarray(x, dtype=float).reshape(b.shape)

    def solve_on(self, dofs, y):
        """``K⁻¹ b`` for ``b`` (n, k) zero but on the DOFs ``dofs`` (m,), where it is ``y``
        (m, k); the answer (n, k) in the factor's order (row ``i`` is DOF ``perm[i]``).

        Notes
        -----
        Without ``perm`` this is :meth:`solve` of the scattered ``b``.  With it the answer is
        not permuted back, and when the rows of ``dofs`` all lie in the last supernode (the
        candidates ordered last), the forward solve ``L z = b`` is zero above the first of
        them, ``p₀``, and is one dense triangular solve with the last supernode (``b`` is zero
        above ``p₀`` in it too); only the backward solve ``Lᵀ x = z`` runs over the whole
        factor: about half the flops of a full solve.
        """
        if not self._permuted:
            b = np.zeros((self.n, y.shape[1]))
            b[dofs] = y
            return self.solve(b)
        n = self.n
        pos = self._inv[dofs]
        b = np.zeros((n, y.shape[1]), order="F")
        b[pos] = y
        ns = 0 if self._last is None else self._last.shape[0]
        p0 = int(pos.min(initial=n))
        if ns == 0 or p0 < n - ns:
            return np.asarray(self._solver(b), dtype=float)
        # the whole last supernode (contiguous: no copy of it); b is zero above p0 there
        b[n - ns:] = sla.solve_triangular(self._last, b[n - ns:], lower=True,
                                          check_finite=False)
        self.half_solves += b.shape[1]
        return np.asarray(self._solver.solve_Lt(b, use_LDLt_decomposition=False), dtype=float)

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



def factorize(K, backend="auto", warn_dofs: int = SPLU_WARN_DOFS):
    """Factorise a sparse symmetric positive-definite matrix.

    Parameters
    ----------
    K : scipy.sparse matrix, shape (n, n)
        Symmetric positive definite (e.g. the free-DOF block of the stiffness).  Only one
        triangle is read by CHOLMOD and PARDISO, so an unsymmetric ``K`` is silently
        symmetrised there; SuperLU would solve it as given.
    backend : {"auto", "cholmod", "pardiso", "splu"}, optional
        ``"auto"`` picks the first importable of cholmod, pardiso, splu.
    warn_dofs : int, optional
        SuperLU on more unknowns than this warns.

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
        When SuperLU is used for more than ``warn_dofs`` unknowns.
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
    if backend == "splu" and n > warn_dofs:
        warnings.warn(f"SciPy SuperLU on {n} unknowns (more than {warn_dofs}) is slow and "
                      "memory hungry; install scikit-sparse 0.4.16 for CHOLMOD",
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
