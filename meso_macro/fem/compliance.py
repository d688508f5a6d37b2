r"""The compliance of the contact candidates at set-up: the leading columns of ``S = P K⁻¹ Pᵀ``.

:func:`cholmod_compliance`
    One CHOLMOD factorisation of ``K`` with the candidates' DOFs ordered last gives the
    leading columns ``S[:, :3b]`` (all 3c rows, the columns of the first ``b`` candidates)
    without a dense ``nc × nc`` transient and without a copy of the factor.
:func:`compliance_by_solves`, :func:`columns_by_solves`
    The same columns by block back-solves of any factorisation (PARDISO, SuperLU); a few of
    them (growing ``S`` when the factor cannot be read).
:func:`expand_in_place`
    From the DOF numbering (nc × lead) to the components' one (3c × 3b), in the same memory.

Notes
-----
Shapes: ``c`` candidates (``3c`` components, ``nc <= 3c`` of them free DOFs), ``b`` of them
with stored columns, ``lead`` their DOFs.  The free candidates' DOFs are split into the near
ones ``B`` (the first ``lead``, radius order) and the far ones ``O`` (the rest).  The factor
is ordered ``[inner (METIS), O, B]``, so that with ``K = L Lᵀ`` the trailing block of ``L``
over ``O ∪ B``,

    T = [[L_OO, 0], [L_BO, L_BB]],

is the Cholesky factor of the Schur complement onto the candidates, and ``L⁻¹ E_B``
(``E_B`` the unit columns of ``B``) is non-zero only in ``B``'s rows, where it is
``L_BB⁻¹``.  So the back-solve ``S[:, B] = L⁻ᵀ L⁻¹ E_B`` ends after the trailing block:

    S_BB = (L_BB L_BBᵀ)⁻¹                      (LAPACK potri, lower triangle, symmetrised)
    S_OB = −L_OO⁻ᵀ L_BOᵀ S_BB                  (a product, then a triangular solve).

``T`` is read from the supernodal factor's own memory
(:func:`meso_macro.fem.cholmod_struct.trailing_factor_block`: a view, no copy); ``S_BB`` is
computed in the output's memory (potri on a copy of ``L_BB`` placed there), ``S_OB`` too.
The only transient besides the factor and the output is ``L_OO`` made contiguous for the
triangular solve (``|O|²``).  Flops: ``2/3 |B|³ + 2 |O| |B|² + |O|² |B|``.  When every
candidate has columns (``O`` empty) this is ``potri`` of the whole trailing block.

Memory, peak at set-up: the factor (whose trailing supernode holds ``T``, ``nc²/2``) plus the
output ``3c × 3b`` plus ``|O|²`` (and a block of 256 rows while spreading): no simplicial
copy of the factor (``Factor.L()``), no dense ``nc × nc`` copy of ``T``, no second copy of the
columns.

Columns added later (the far candidates', when the contact reaches them) need ``T`` alone
too: every candidate row is a trailing row, so ``(K⁻¹)[cand, J] = (T Tᵀ)⁻¹ E_J`` — two dense
triangular solves with the last supernode instead of whole sparse back-solves
(:func:`_columns_by_trailing_solves`).

The condensation is that of docs/model.md §4.  Units: ``K`` N/mm, ``S`` mm/N.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import NumericalError
from .cholmod_struct import last_supernode, trailing_factor_block
from .linalg import Factor, cholmod_analysis

__all__ = ["cholmod_compliance", "columns_by_solves", "compliance_by_solves",
           "expand_in_place", "leading_columns_from_factor"]


def _factor_candidates_last(K, cidx, lead, stats):
    """CHOLMOD supernodal factor of ``K`` ordered ``[inner (METIS), cidx[lead:], cidx[:lead]]``;
    returns ``(factor, perm)`` with ``factor`` the factor of ``K[perm][:, perm]``."""
    from sksparse.cholmod import cholesky

    n = K.shape[0]
    mask = np.ones(n, dtype=bool)
    mask[cidx] = False
    inner = np.flatnonzero(mask)
    K = sp.csr_matrix(K)
    t0 = time.perf_counter()
    p_ii = cholmod_analysis(K[inner][:, inner].tocsc()).P()
    perm = np.concatenate([inner[p_ii], cidx[lead:], cidx[:lead]])
    factor = cholesky(K[perm][:, perm].tocsc(), mode="supernodal", ordering_method="natural")
    stats.time_factor += time.perf_counter() - t0
    stats.factorizations += 1
    if not np.array_equal(factor.P(), np.arange(n)):
        raise NumericalError("cholmod permuted a matrix factorised with the natural ordering")
    return factor, perm


def _trailing_block(factor, m):
    """``L[n-m:, n-m:]`` (m × m, lower triangle) and ``nnz(L)``: a view of the supernodal
    factor, or (another scikit-sparse) a dense copy through ``factor.L()``."""
    block, nnz = trailing_factor_block(factor, m)
    if block is not None:
        return block, nnz
    L = factor.L().tocsc()
    n = L.shape[0]
    nnz = int(L.nnz)
    tail = L[:, n - m:]
    del L
    return sp.csc_matrix((tail.data, tail.indices - (n - m), tail.indptr),
                         shape=(m, m)).toarray(order="F"), nnz


def cholmod_compliance(K, cidx, cpos, shape, stats):
    """Factor ``K`` with the candidates' DOFs last; return ``(factor, S, grow)``.

    Parameters
    ----------
    K : scipy.sparse matrix, shape (nf, nf)
        Free-DOF stiffness, SPD (N/mm).
    cidx : ndarray of int, shape (nc,)
        Free-DOF number of each free candidate component, in the components' order.
    cpos : ndarray of int, shape (nc,)
        Position of each in the 3c vector of components (ascending).
    shape : (int, int)
        ``(3c, 3b)``: the stored columns are those of the components ``< 3b``.
    stats : meso_macro.fem.solver.SolverStats
        Gets ``time_factor``, ``factorizations``, ``nnz_factor``, ``time_setup``.

    Returns
    -------
    factor : meso_macro.fem.linalg.Factor
        Of ``K[perm][:, perm]`` (``perm`` the order above), with the last supernode for
        :meth:`~meso_macro.fem.linalg.Factor.solve_on`.
    S : ndarray, shape (3c, 3b), C order
        ``S[i, j] = (K⁻¹)[dof i, dof j]`` (mm/N), zero rows/columns for non-DOF components.
    grow : callable or None
        ``grow(j0, j1)``: the DOF columns ``j0 … j1−1`` of ``S`` (nc × (j1 − j0), rows by
        DOF) from the factor's trailing block (:func:`_columns_by_trailing_solves`); None
        when the factor could not be read in place (then columns are back-solved).

    Notes
    -----
    Module notes: ``[inner, O, B]`` ordering, ``S_BB`` by potri, ``S_OB`` by a product and a
    triangular solve, all in the output's memory, then :func:`expand_in_place`.
    """
    nc = cidx.size
    lead = int(np.searchsorted(cpos, shape[1]))
    factor, perm = _factor_candidates_last(K, cidx, lead, stats)
    t0 = time.perf_counter()
    T, stats.nnz_factor = _trailing_block(factor, nc)
    S = np.zeros(shape)
    leading_columns_from_factor(T, nc - lead, S.reshape(-1)[:nc * lead].reshape(nc, lead))
    del T
    expand_in_place(S, cpos, lead)
    stats.time_setup += time.perf_counter() - t0
    F = last_supernode(factor)
    fac = Factor("cholmod", K.shape[0], factor, stats.time_factor, stats.nnz_factor, perm=perm,
                 last=F)
    grow = None if F is None or F.shape[0] < nc else _columns_by_trailing_solves(factor, F,
                                                                                 nc, lead)
    return fac, S, grow


def _columns_by_trailing_solves(factor, F, nc, lead):
    """``columns(j0, j1)``: the DOF columns ``j0 … j1−1`` of ``S`` (nc × k, rows by DOF)
    from the last supernode ``F`` (ns × ns, holding the trailing block ``T``) alone.

    Notes
    -----
    The candidates' rows are the trailing ones, so ``(K⁻¹)[cand, J] = (T Tᵀ)⁻¹ E_J``
    exactly: ``L⁻¹ E_J`` lives in the trailing rows, and the trailing rows of the back-solve
    depend only on them.  Two dense triangular solves with ``F`` (contiguous: no copy; the
    zero right-hand side above ``T`` stays zero in the forward solve), ``4 ns² k`` flops
    instead of a whole back-solve's ``4 nnz(L) k``.  ``factor`` is held so that ``F`` stays
    valid.
    """
    ns = F.shape[0]
    no = nc - lead

    def columns(j0, j1, _keep=factor):
        j = np.arange(j0, j1)
        Z = np.zeros((ns, j.size), order="F")
        Z[ns - nc + np.where(j < lead, no + j, j - lead), np.arange(j.size)] = 1.0
        W = sla.blas.dtrsm(1.0, F, Z, lower=1, overwrite_b=1)
        Y = sla.blas.dtrsm(1.0, F, W, lower=1, trans_a=1, overwrite_b=1)[ns - nc:]
        return np.concatenate([Y[no:], Y[:no]])

    return columns


def leading_columns_from_factor(T, no, X):
    """The leading columns of ``(T Tᵀ)⁻¹`` with the trailing ``nb`` rows/columns of ``T``
    first: ``X = [S_BB; S_OB]`` (module notes).

    Parameters
    ----------
    T : ndarray, shape (nc, nc)
        Lower Cholesky factor ordered ``[O, B]`` (only its lower triangle is read; not
        written: it may be a view of the factor).
    no : int
        ``|O|``; ``nb = nc − no``.
    X : ndarray, shape (nc, nb), C order
        Output, rows ordered ``[B, O]``: ``X[:nb] = S_BB`` (symmetric), ``X[nb:] = S_OB``.
    """
    nc = T.shape[0]
    nb = nc - no
    head = X[:nb]
    head[...] = T[no:, no:]
    _potri_c_order(head)
    _symmetrize_lower(head)
    if no == 0:
        return
    tail = X[nb:]
    np.matmul(T[no:, :no].T, head, out=tail)                 # L_BOᵀ S_BB, (no × nb)
    # S_OBᵀ = −(L_BOᵀ S_BB)ᵀ L_OO⁻¹ on the Fortran view of the C-order tail
    res = sla.blas.dtrsm(-1.0, np.asfortranarray(T[:no, :no]), tail.T, side=1, lower=1,
                         overwrite_b=1)
    if not np.shares_memory(res, tail):
        tail.T[...] = res


def _potri_c_order(A):
    """Lower triangle (C order) of ``(L Lᵀ)⁻¹`` in place, ``A`` C-order holding the lower
    factor ``L``: its Fortran view is the upper factor ``U = Lᵀ`` (LAPACK potri, no copy)."""
    if A.shape[0] == 0:
        return
    res, info = sla.lapack.dpotri(A.T, lower=0, overwrite_c=1)
    if info != 0:
        raise NumericalError(f"potri failed on the Schur complement (info {info})")
    if not np.shares_memory(res, A):
        A.T[...] = res


def _symmetrize_lower(A, block=512):
    """Copy the lower triangle of the square ``A`` onto its upper one, block by block (no
    temporary of the matrix's size)."""
    n = A.shape[0]
    for j in range(0, n, block):
        e = min(j + block, n)
        d = A[j:e, j:e]
        d[...] = np.tril(d) + np.tril(d, -1).T
        A[j:e, e:] = A[e:, j:e].T


def expand_in_place(S, cpos, lead, chunk=256):
    """Spread the DOF block held at the start of ``S``'s memory over the components.

    Parameters
    ----------
    S : ndarray, shape (3c, 3b), C order
        On entry its first ``nc · lead`` values are ``X`` (nc × lead, C order: rows and
        columns by DOF); on return ``S[cpos[i], cpos[j]] = X[i, j]`` and zero elsewhere.
    cpos : ndarray of int, shape (nc,)
        Ascending positions of the DOFs among the components.
    lead : int
        Columns of ``X``; ``cpos[:lead] < 3b``.

    Notes
    -----
    Row blocks are moved from the last to the first: a block's rows land at or after
    ``cpos[i₀] · 3b >= i₀ · lead``, beyond every row still to be moved, and the block itself
    is copied out (``chunk × lead``) before its target range is cleared.
    """
    c3, b3 = S.shape
    nc = cpos.size
    if nc == c3 and lead == b3:
        return
    flat = S.reshape(-1)
    cols = cpos[:lead]
    end = flat.size
    for i0 in range(((nc - 1) // chunk) * chunk if nc else -1, -1, -chunk):
        i1 = min(i0 + chunk, nc)
        blk = flat[i0 * lead:i1 * lead].reshape(i1 - i0, lead).copy()
        start = int(cpos[i0]) * b3
        flat[start:end] = 0.0
        S[cpos[i0:i1, None], cols[None, :]] = blk
        end = start
    flat[:end] = 0.0


def columns_by_solves(solve, n, cidx, j0, j1):
    """The DOF columns ``j0 … j1−1`` of ``S`` (nc × (j1 − j0), rows by DOF): ``solve``
    (``K⁻¹`` of (n, k) right-hand sides) on the unit vectors of the DOFs ``cidx[j0:j1]``,
    read at the DOFs ``cidx``."""
    cols = cidx[j0:j1]
    B = np.zeros((n, cols.size))
    B[cols, np.arange(cols.size)] = 1.0
    return solve(B)[cidx]


def compliance_by_solves(fac, cidx, cpos, shape, stats, block=256):
    """``S`` (3c × 3b, as :func:`cholmod_compliance`) by block back-solves of ``fac``
    (:class:`meso_macro.fem.linalg.Factor`), ``block`` right-hand sides at a time; the
    leading block is symmetrised (round-off)."""
    nc = cidx.size
    lead = int(np.searchsorted(cpos, shape[1]))
    S = np.zeros(shape)
    X = S.reshape(-1)[:nc * lead].reshape(nc, lead)
    for j in range(0, lead, block):
        j1 = min(j + block, lead)
        t0 = time.perf_counter()
        X[:, j:j1] = columns_by_solves(fac.solve, fac.n, cidx, j, j1)
        stats.time_solve += time.perf_counter() - t0
        stats.solves += j1 - j
    head = X[:lead]
    for j in range(0, lead, block):            # symmetrise block by block
        e = min(j + block, lead)
        d = head[j:e, j:e]
        d[...] = 0.5 * (d + d.T)
        avg = 0.5 * (head[j:e, e:] + head[e:, j:e].T)
        head[j:e, e:] = avg
        head[e:, j:e] = avg.T
    expand_in_place(S, cpos, lead)
    return S
