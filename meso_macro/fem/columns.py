r"""The store of the compliance's leading columns, grown on demand (docs/model.md §4).

:class:`ColumnStore` owns ``S[:, :3b]`` (3c × 3b, all rows): the columns of the first ``b``
candidates by radius of the compliance ``S = P K⁻¹ Pᵀ`` of the contact candidates.  Everything
that reads ``S`` (the condensed Newton problem, its inner solves, the kept preconditioner)
reads it from the store's :attr:`ColumnStore.S` at the time of use, so a grown ``S`` is seen by
all of them: nothing holds an older array.

Notes
-----
Memory.  The columns computed at set-up are those of the candidates within ``lead_fraction``
of the candidate radius, rounded up to ``lead_chunk`` candidates (:func:`initial_lead`).  That
is all the solver reads while the contact loads ``f`` and the active set stay within them:
``S f`` needs the columns up to ``f``'s last non-zero (all rows: the gaps of every candidate are
exact), the correction the block ``S[:3m, :3m]``.  When either reaches beyond ``3b``
(:meth:`ColumnStore.ensure`), the next ``lead_chunk`` candidates' columns are solved,
``S[:, J] = P K⁻¹ Pᵀ E_J`` (with the factor's trailing block alone when it can be read,
:mod:`meso_macro.fem.compliance`; by back-solves of the factorisation otherwise), on a fixed
grid of chunks, so that a column's value does not depend on when it was computed (a resumed
run repeats the uninterrupted one).

Shapes: ``c`` candidates (``3c`` components), ``nc <= 3c`` of them free DOFs (``cidx`` their
free-DOF numbers, ``cpos`` their positions among the components, ascending).  Units: mm/N.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .compliance import cholmod_compliance, columns_by_solves, compliance_by_solves
from .linalg import factorize

__all__ = ["ColumnStore", "initial_lead"]


def initial_lead(cs, fraction, chunk):
    """Candidates whose columns of ``S`` are computed at set-up: those within ``fraction``
    of the candidate radius, rounded up to ``chunk`` (all of them for ``fraction >= 1``)."""
    if fraction >= 1.0 or cs.n == 0:
        return cs.n
    b = int(np.count_nonzero(cs.r <= fraction * cs.radius))
    return min(cs.n, max(chunk, -(-b // chunk) * chunk))


class ColumnStore:
    """The leading columns of the compliance, grown on demand (module notes).

    Parameters
    ----------
    S : ndarray, shape (3c, 3b), C order
        The columns computed at set-up (zero rows/columns for non-DOF components).
    cidx, cpos : ndarray of int, shape (nc,)
        Free-DOF number and component position of each free candidate component.
    chunk : int
        Candidates per growth, on a fixed grid.
    solve : callable
        ``K⁻¹ B`` for (nf, k) right-hand sides (the back-solve path of a growth).
    nf : int
        Free DOFs.
    stats : meso_macro.fem.solver.SolverStats
        Gets ``grown_columns``, ``s_columns`` and, for back-solves, ``solves``, ``time_solve``.
    from_factor : callable, optional
        ``from_factor(j0, j1)``: the DOF columns ``j0 … j1−1`` (nc × (j1 − j0)) from the
        factor's trailing block (:func:`~meso_macro.fem.compliance.cholmod_compliance`);
        None: back-solves.
    """

    def __init__(self, S, cidx, cpos, chunk, solve, nf, stats, from_factor=None):
        self._S = S
        self.cidx, self.cpos = cidx, cpos
        self.chunk = int(chunk)
        self.n_candidates = S.shape[0] // 3
        self._solve, self.nf = solve, int(nf)
        self.stats = stats
        self.from_factor = from_factor
        self._b = stats.s_columns = S.shape[1] // 3

    @classmethod
    def build(cls, K, cidx, cpos, shape, backend, chunk, stats, block=256):
        """Factorise ``K`` and compute the columns of ``shape = (3c, 3b)``; returns
        ``(factor, store)``: with CHOLMOD from the trailing factor block
        (:func:`~meso_macro.fem.compliance.cholmod_compliance`), otherwise by block
        back-solves of :func:`~meso_macro.fem.linalg.factorize`'s factor, ``block``
        right-hand sides at a time."""
        if backend == "cholmod":
            fac, S, grow = cholmod_compliance(K, cidx, cpos, shape, stats)
        else:
            t0 = time.perf_counter()
            fac = factorize(sp.csc_matrix(K), backend=backend)
            stats.time_factor += time.perf_counter() - t0
            stats.factorizations += 1
            stats.nnz_factor = int(fac.nnz_factor or 0)
            S, grow = compliance_by_solves(fac, cidx, cpos, shape, stats, block), None
        return fac, cls(S, cidx, cpos, chunk, fac.solve, K.shape[0], stats, grow)

    @property
    def S(self):
        """The stored leading columns, (3c, 3b) (mm/N)."""
        return self._S

    @property
    def columns(self):
        """Number of candidates whose columns are stored, ``b``."""
        return self._b

    def ensure(self, n):
        """Grow ``S`` so that it holds the first ``n`` component columns, ``chunk``
        candidates at a time on a fixed grid (so that a column's value never depends on when
        it was computed)."""
        need = -(-int(n) // 3)
        if need <= self._b:
            return
        stop = min(self.n_candidates, -(-need // self.chunk) * self.chunk)
        old = self._S
        self._S = np.zeros((old.shape[0], 3 * stop))
        self._S[:, :old.shape[1]] = old
        del old
        for start in range(self._b, stop, self.chunk):
            j0, j1 = np.searchsorted(self.cpos, [3 * start,
                                                 3 * min(start + self.chunk, stop)])
            if self.from_factor is not None:             # from the factor's trailing block
                X = self.from_factor(j0, j1)
            else:
                X = self._solved(j0, j1)
            self._put_columns(X, j0)
            self.stats.grown_columns += int(j1 - j0)
        self._b = self.stats.s_columns = stop

    def _solved(self, j0, j1):
        """The DOF columns ``j0 … j1−1`` by back-solves of the unit vectors, counted."""
        t0 = time.perf_counter()
        X = columns_by_solves(self._solve, self.nf, self.cidx, j0, j1)
        self.stats.time_solve += time.perf_counter() - t0
        self.stats.solves += int(j1 - j0)
        return X

    def _put_columns(self, X, j0):
        """Store the DOF columns ``X`` (nc × k), starting at DOF column ``j0``, by
        component."""
        cols = self.cpos[j0:j0 + X.shape[1]]
        for i in range(0, X.shape[0], 512):
            self._S[self.cpos[i:i + 512, None], cols[None, :]] = X[i:i + 512]

    def times(self, rows, v, start):
        """``S[rows, start:] @ v[start:]``, reading only the columns up to ``v``'s last
        non-zero (grown to reach them), or only ``v``'s non-zero columns when they are fewer
        than a quarter of those."""
        nz = np.flatnonzero(v[start:])
        if nz.size == 0:
            return np.zeros(self._S[rows, 0].shape)
        end = start + int(nz[-1]) + 1
        self.ensure(end)
        if 4 * nz.size < end - start:
            cols = start + nz
            return self._S[rows][:, cols] @ v[cols]
        return self._S[rows, start:end] @ v[start:end]
