r"""Preconditioners of the condensed Newton correction ``J δ = r``, ``J = I + k S``.

The correction of :mod:`meso_macro.fem.condensed` over the leading ``n = 3 m`` components has
``J = I + blockdiag(k) S_pp``: ``k`` (m, 3, 3) the contact tangent blocks (zero for open
candidates: identity rows), ``S_pp`` the compliance block.  Substituting ``δ_open = r_open``
gives the *eliminated* system ``(I + k S_pA) δ = r − k S_{p,open} r_open`` (``S_pA``: the
columns of the open candidates zeroed).

:class:`BlockLU`
    The LU of ``I + k₀ S_pA₀`` (eliminated, ``eliminate=True``) or of ``J₀ = I + k₀ S_00``
    itself (``eliminate=False``) for tangent blocks ``k₀`` over ``n₀ = 3 m₀`` components.
    Float64 for an exact solve, float32 as a preconditioner (half the time and memory;
    GMRES restores float64 accuracy).  The matrix is built by row blocks straight into an
    array of that precision and factorised in place (as ``Mᵀ``, which is Fortran-ordered
    there, then solved transposed): the LU costs ``n₀²`` numbers of its precision, nothing
    more.  Applied to a longer vector (``N > n₀``), it is the
    inverse of ``blockdiag(P₀, I)`` (eliminated), or of ``P = [[J₀, k₀ S_01], [0, I]]``
    (``S_01 = S[:n₀, n₀:N]``: the known coupling to the later candidates).

:class:`RowUpdatedLU`
    The form-``J`` ``BlockLU`` with the rows of the candidates ``Q`` whose tangent moved
    replaced by the current ``J``'s rows (a Woodbury update of rank ``3 |Q|``): candidates that
    switched between stick, slip and open, or closed inside the LU's block or beyond it, are
    exact while the LU stays.

The systems are the condensed Newton corrections of docs/model.md §4.

Notes
-----
Row update.  ``J − P`` has non-zero rows only where ``k`` differs from ``k₀``: the rows of a
candidate ``i < m₀`` are ``(k_i − k₀_i) S_{i,:}`` (activity changes included: no column
changes, because ``J`` is not eliminated), those of a candidate beyond ``m₀`` are
``k_i S_{i,:}``.  Let ``E`` (N × 3q) select the components of ``Q`` (candidates ``< m₀``) and
``S_Q = S[E, :N]`` their rows.  Replacing the rows ``Q`` of ``P`` by ``J``'s gives
``P_Q = P + E Δ_Q S_Q`` with ``Δ_Q = blockdiag(k_Q − k₀_Q)``, and by Woodbury

    P_Q⁻¹ v = z − Y C⁻¹ Δ_Q S_Q z,   z = P⁻¹ v,   Y = P⁻¹ E = [J₀⁻¹ E; 0],
    C = I + Δ_Q G,   G = S_Q Y   (3q × 3q).

``Y`` and ``G`` depend on ``Q`` only, not on the current ``k``: a candidate joins ``Q`` once
(three solves with the kept LU), and at every correction the rows of all of ``Q`` follow the
current tangent at the cost of a (3q)³ LU of ``C``.  One application costs the LU solve and
one product each with ``S_Q`` and ``Y`` (float32, like the LU).

Candidates beyond the LU.  When the contact grows past ``m₀``, a touching candidate ``j``
beyond it joins ``Q`` too: ``P`` (block triangular) differs from ``J`` only in ``j``'s rows
(``e_j`` against ``e_j + k_j S_{j,:}``), and ``Y_j = P⁻¹ e_j = [−J₀⁻¹ k₀ S_0j; e_j]``; so
growth costs the joins, not a new LU, until ``Q`` is too large.

What is not exact.  The rows of the candidates outside ``Q`` keep ``k₀``: their blocks moved
by less than ``threshold`` (relative, Frobenius) since the LU, which GMRES absorbs in a few
iterations.

Determinism.  ``Q`` is kept in groups, in the order they joined, and each group's ``Y`` comes
from the same solves whenever it is rebuilt, so the preconditioner is a function of
``(k₀, groups)`` and the current ``k``: a resumed run that rebuilds it from
:meth:`RowUpdatedLU.memo` applies it bit for bit as the uninterrupted run does.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["BlockLU", "RowUpdatedLU", "FixedColumns", "apply_blocks", "active_components"]

#: Candidates per row block when the LU's matrix is built (its float64 products stay small).
_ROW_BLOCK = 128
#: Right-hand sides from which ``Y`` of a group is one multi-right-hand-side solve (LAPACK's
#: float32 ``getrs`` with a few right-hand sides is slower than as many single solves; one call
#: wins from 6 to 9 right-hand sides on systems of one to three thousand unknowns).
_BATCH = 9


class FixedColumns:
    """An array of compliance columns seen as a column source: ``.S`` is ``S``.

    The preconditioners read the compliance through a source's ``.S`` at every use (the
    condensed solver's :class:`~meso_macro.fem.columns.ColumnStore`, whose array grows);
    a plain array is wrapped in this.
    """

    def __init__(self, S):
        self.S = S


def _source(S):
    """``S`` as a column source (an ndarray is wrapped in :class:`FixedColumns`)."""
    return FixedColumns(S) if isinstance(S, np.ndarray) else S


def apply_blocks(k, v):
    """``blockdiag(k) v`` for blocks ``k`` (m, 3, 3) and ``v`` (3m,) or (3m, j)."""
    m = k.shape[0]
    if v.ndim == 1:
        return np.einsum("aij,aj->ai", k, v.reshape(m, 3)).reshape(-1)
    return np.einsum("aij,ajc->aic", k, v.reshape(m, 3, -1)).reshape(3 * m, -1)


def active_components(k):
    """Components (3m,) of the candidates whose block of ``k`` (m, 3, 3) is not zero."""
    return np.repeat(np.any(k != 0.0, axis=(1, 2)), 3)


class BlockLU:
    """LU of ``I + blockdiag(k₀) S_pA₀`` (eliminated) or of ``J₀ = I + blockdiag(k₀) S_00``
    over the leading ``3 m₀`` components (module notes).

    Parameters
    ----------
    S : ndarray, shape (3c, 3b), 3b >= 3 m₀, or a column source
        Compliance columns (mm/N), or an object whose ``.S`` is that array
        (:class:`~meso_macro.fem.columns.ColumnStore`: read at every use, it may grow).
    k0 : ndarray, shape (m₀, 3, 3)
        Tangent blocks (N/mm); open candidates have zero blocks.
    precision : numpy dtype
        float64 for an exact solve, float32 for a preconditioner.
    eliminate : bool
        True: the columns of the open candidates are zeroed (the eliminated system, solved
        exactly by ``condensed-lu`` and small systems); False: ``J₀`` itself, the form the
        row update of :class:`RowUpdatedLU` needs (``S`` is then kept for the coupling of
        longer vectors, :meth:`apply`, from the source's current array).
    """

    def __init__(self, S, k0, precision=np.float64, eliminate=True):
        src = _source(S)
        S = src.S
        self.k0 = np.array(k0, dtype=float, copy=True)
        self.m = self.k0.shape[0]
        self.mask = active_components(self.k0)
        self.dtype = np.dtype(precision)
        self.eliminate = bool(eliminate)
        n = 3 * self.m
        M = np.empty((n, n), dtype=self.dtype)        # built by row blocks in its precision
        for i0 in range(0, self.m, _ROW_BLOCK):
            i1 = min(i0 + _ROW_BLOCK, self.m)
            blk = np.matmul(self.k0[i0:i1], S[3 * i0:3 * i1, :n].reshape(i1 - i0, 3, n))
            blk = blk.reshape(3 * (i1 - i0), n)
            if self.eliminate:
                blk[:, ~self.mask] = 0.0              # open candidates: eliminated
            M[3 * i0:3 * i1] = blk
        M.flat[::n + 1] += 1.0
        # LAPACK wants Fortran order: the LU of Mᵀ (M's own memory, no copy), solved transposed
        self.lu = sla.lu_factor(M.T, overwrite_a=True, check_finite=False)
        self._src = None if self.eliminate else src

    def solve(self, v):
        """``P₀⁻¹ v`` for ``v`` of shape (3m₀,) or (3m₀, j), float64 out."""
        return self.solve_native(v).astype(float, copy=False)

    def solve_native(self, v):
        """``P₀⁻¹ v`` in the LU's precision (no float64 copy of a many-column answer)."""
        return sla.lu_solve(self.lu, np.asarray(v, dtype=self.dtype), trans=1,
                            check_finite=False)

    def apply(self, v):
        """``P⁻¹ v`` for ``v`` of length ``N >= 3m₀``: ``P = blockdiag(P₀, I)`` (eliminated
        form), or ``[[P₀, k₀ S_01], [0, I]]`` with the known coupling of the first ``m₀``
        candidates to the later ones (``S_01 = S[:3m₀, 3m₀:N]``) in the form of ``J``."""
        out = np.array(v, dtype=float, copy=True)
        n = 3 * self.m
        rhs = out[:n]
        if self._src is not None and out.size > n and np.any(out[n:]):
            rhs = rhs - apply_blocks(self.k0, self._src.S[:n, n:out.size] @ out[n:])
        out[:n] = self.solve(rhs)
        return out


class RowUpdatedLU:
    """The kept :class:`BlockLU` (form of ``J``, ``eliminate=False``) with the rows of the
    candidates ``Q`` replaced by the current tangent's (module notes, "Row update").

    Parameters
    ----------
    base : BlockLU
        LU of ``J₀ = I + k₀ S_00`` over ``m₀`` candidates (float32, not eliminated).
    S : ndarray, shape (3c, 3b), or a column source
        The compliance columns the base was factorised from, or an object whose ``.S`` is
        that array, read at every use (it may grow: the rows ``S_Q`` kept in the LU's
        precision are gathered again whenever its width changed).
    threshold : float
        A candidate ``< m₀`` joins ``Q`` when its block moved from ``k₀`` by more than this
        fraction (Frobenius norm, relative to the larger of the two blocks); a candidate
        beyond the base (``k₀ = 0`` there) when it touches.

    Notes
    -----
    ``Q`` is kept in the order the candidates joined, in groups (one group per
    :meth:`update` that added some, sorted within the group); ``Y`` of a group comes from the
    same solves whenever the group is rebuilt.  The preconditioner is therefore a function of
    ``k₀``, the groups and the current ``k``: :meth:`memo` records them and :meth:`from_memo`
    repeats the same solves.
    """

    def __init__(self, base, S, threshold):
        if base.eliminate:
            raise ValueError("the row update needs the LU of J itself (eliminate=False)")
        self.base = base
        self._src = _source(S)
        self.threshold = float(threshold)
        self.Q = np.zeros(0, dtype=np.int64)
        self._group = np.zeros(0, dtype=np.int64)
        self._Y = np.zeros((3 * base.m, 0), dtype=base.dtype)     # Y's first n₀ rows
        self._SQ = np.zeros((0, self._src.S.shape[1]), dtype=base.dtype)
        self._G = np.zeros((0, 0))
        self._far = (np.zeros(0, dtype=np.int64),) * 2
        self._cur = None                   # (Δ_Q, LU of C) of the last update

    @property
    def m(self):
        """Candidates ``m₀`` of the base LU."""
        return self.base.m

    @property
    def cover(self):
        """Candidates a system must span: ``m₀`` and every member of ``Q``."""
        return max(self.m, int(self.Q.max(initial=-1)) + 1)

    @property
    def k0(self):
        """Tangent blocks of the base LU, (m₀, 3, 3)."""
        return self.base.k0

    @property
    def q(self):
        """Candidates whose rows are updated, ``|Q|``."""
        return int(self.Q.size)

    def memo(self):
        """``(cover, 11)``: the base blocks ``k₀`` flattened (zero beyond ``m₀``), the group
        number (1, 2, ...) in which each candidate joined ``Q`` (0: not a member), and 1.0 on
        the base's ``m₀`` rows."""
        out = np.zeros((self.cover, 11))
        out[:self.m, :9] = self.k0.reshape(self.m, 9)
        out[self.Q, 9] = self._group
        out[:self.m, 10] = 1.0
        return out

    @classmethod
    def from_memo(cls, memo, S, threshold):
        """Rebuild the preconditioner :meth:`memo` described (bit for bit).

        Raises
        ------
        ValueError
            If ``memo`` is not of shape (cover, 11).
        """
        memo = np.asarray(memo, dtype=float)
        if memo.ndim != 2 or memo.shape[1] != 11:
            raise ValueError(f"preconditioner memo of shape {memo.shape}, expected (cover, 11)")
        m0 = int(np.count_nonzero(memo[:, 10]))
        base = BlockLU(S, memo[:m0, :9].reshape(-1, 3, 3), np.float32, eliminate=False)
        pc = cls(base, S, threshold)
        groups = memo[:, 9].astype(np.int64)
        for g in np.unique(groups[groups > 0]):
            pc._join(np.flatnonzero(groups == g))
        return pc

    def _k0(self, nodes):
        """``k₀`` of ``nodes``, zero beyond the base, (len, 3, 3)."""
        out = np.zeros((nodes.size, 3, 3))
        inside = nodes < self.m
        out[inside] = self.k0[nodes[inside]]
        return out

    def moved(self, k):
        """Candidates not in ``Q``, sorted, whose block of ``k`` (m, 3, 3) moved from ``k₀`` by
        more than ``threshold`` (beyond ``m₀``: that touch)."""
        m0 = min(self.m, k.shape[0])
        k1 = k[:m0].reshape(m0, 9)
        k0 = self.k0[:m0].reshape(m0, 9)
        diff = np.linalg.norm(k1 - k0, axis=1)
        ref = np.maximum(np.linalg.norm(k1, axis=1), np.linalg.norm(k0, axis=1))
        out = np.zeros(k.shape[0], dtype=bool)
        out[:m0] = diff > self.threshold * ref
        out[m0:] = np.any(k[m0:] != 0.0, axis=(1, 2))
        out[self.Q[self.Q < k.shape[0]]] = False
        return np.flatnonzero(out)

    @staticmethod
    def _components(nodes):
        """Component indices (3 len(nodes),) of candidates ``nodes``."""
        return (3 * np.asarray(nodes)[:, None] + np.arange(3)).reshape(-1)

    def _identity_part(self, SQ, nodes):
        """``S_Q``-rows times the part of ``Y`` below ``n₀`` for the columns of ``nodes``:
        ``S_Q[:, comps(j)]`` for a member beyond the base (its ``Y`` is ``e_j`` there), zero
        for the others; (rows, 3 len(nodes))."""
        out = np.zeros((SQ.shape[0], 3 * nodes.size))
        far = np.flatnonzero(nodes >= self.m)
        if far.size:
            cols = self._components(far)
            out[:, cols] = SQ[:, self._components(nodes[far])]
        return out

    def _solve_columns(self, nodes):
        """``Y``'s first ``n₀`` rows for ``nodes``: ``J₀⁻¹ e_j`` inside the base,
        ``−J₀⁻¹ k₀ S[:n₀, j]`` beyond it (``P⁻¹ e_j`` of the block-triangular ``P``); one
        solve per right-hand side below ``_BATCH`` of them, one multi-right-hand-side solve
        from ``_BATCH`` on (the choice depends on the group's size only)."""
        n0 = 3 * self.m
        rows = self._components(nodes)
        dt = self.base.dtype
        E = np.zeros((n0, rows.size), dtype=dt, order="F")      # in the LU's precision
        inside = np.flatnonzero(rows < n0)
        E[rows[inside], inside] = 1.0
        outside = np.flatnonzero(rows >= n0)
        if outside.size:
            E[:, outside] = -apply_blocks(self.k0, self._src.S[:n0, rows[outside]])
        if rows.size >= _BATCH:
            return self.base.solve_native(E)
        for i in range(rows.size):
            E[:, i] = self.base.solve_native(E[:, i])
        return E

    def _join(self, nodes):
        """Let ``nodes`` (sorted) join ``Q`` as one group: their columns of ``Y``, their rows
        of ``S``, and ``G = S_Q Y`` extended by the group's rows and columns."""
        n0 = 3 * self.m
        dt = self.base.dtype
        Y = self._solve_columns(nodes)
        self._rows_of_s()
        SQ = self._src.S[self._components(nodes)].astype(dt)
        q0 = self._G.shape[0]
        G = np.empty((q0 + 3 * nodes.size,) * 2)
        G[:q0, :q0] = self._G
        G[:q0, q0:] = self._SQ[:, :n0] @ Y + self._identity_part(self._SQ, nodes)
        G[q0:, :q0] = SQ[:, :n0] @ self._Y + self._identity_part(SQ, self.Q)
        G[q0:, q0:] = SQ[:, :n0] @ Y + self._identity_part(SQ, nodes)
        self._G = G
        self._Y = np.hstack([self._Y, Y])
        self._SQ = np.vstack([self._SQ, SQ])
        self._group = np.concatenate([self._group, np.full(nodes.size, self._group.max(
            initial=0) + 1)])
        self.Q = np.concatenate([self.Q, nodes])
        far = np.flatnonzero(self.Q >= self.m)          # members beyond the base:
        self._far = (self._components(self.Q[far]), self._components(far))  # (z, c) indices
        self._cur = None

    def _rows_of_s(self):
        """``S_Q`` (3q × 3b) in the LU's precision, gathered again from the source when its
        array's width changed (it grew: its stored values are unchanged, so ``Y`` and ``G``
        stay)."""
        S = self._src.S
        if self._SQ.shape[1] != S.shape[1]:
            self._SQ = S[self._components(self.Q)].astype(self.base.dtype)
        return self._SQ

    def update(self, k):
        """Follow the current tangent ``k`` (m, 3, 3), m >= :attr:`cover`: the candidates that
        moved join ``Q``, then ``C = I + Δ_Q G`` (``Δ_Q = k_Q − k₀_Q``) is factorised.

        Returns
        -------
        int
            Candidates that joined ``Q``.
        """
        if k.shape[0] < self.cover:
            raise ValueError(f"tangent of {k.shape[0]} candidates; the preconditioner spans "
                             f"{self.cover}")
        new = self.moved(k)
        if new.size:
            self._join(new)
        if self.q == 0:
            self._cur = None
            return int(new.size)
        dQ = k[self.Q] - self._k0(self.Q)
        C = apply_blocks(dQ, self._G)
        C.flat[::C.shape[0] + 1] += 1.0
        self._cur = (dQ, sla.lu_factor(C, check_finite=False))
        return int(new.size)

    def apply(self, v):
        """``P_Q⁻¹ v = z − Y C⁻¹ Δ_Q S_Q z``, ``z = P⁻¹ v`` (module notes) for ``v`` of the
        length of the system of the last :meth:`update`."""
        z = self.base.apply(v)
        if self._cur is None:
            return z
        dQ, C = self._cur
        w = (self._rows_of_s()[:, :z.size] @ z.astype(self.base.dtype)).astype(float)
        c = sla.lu_solve(C, apply_blocks(dQ, w), check_finite=False)
        z[:3 * self.m] -= self._Y @ c.astype(self.base.dtype)
        if self._far[0].size:                   # members beyond the base: Y = e_j below n₀
            z[self._far[0]] -= c[self._far[1]]
        return z
