r"""Preconditioners of the condensed Newton correction ``(I + k S_pA) δ = r``.

The correction system of :mod:`meso_macro.fem.condensed` over the leading ``n = 3 m``
components is ``M = I + blockdiag(k) S_pA``: ``k`` (m, 3, 3) the contact tangent blocks,
``S_pA`` the compliance block with the columns of the open candidates (``k = 0``) zeroed
(eliminated exactly).  Two preconditioners approximate ``M⁻¹``:

:class:`BlockLU`
    The LU of ``P₀ = I + k₀ S_pA₀`` of an earlier tangent ``k₀`` over ``n₀ = 3 m₀``
    components, extended by the identity to longer vectors.  Float64 for an exact solve,
    float32 as a preconditioner (half the time and memory; GMRES restores float64 accuracy).

:class:`RowUpdatedLU`
    ``BlockLU`` with the rows of the candidates ``Q`` whose tangent moved replaced by the
    current tangent's rows (a Woodbury update of rank ``3 |Q|``), so that the candidates
    that switched between stick, slip and open are exact while the LU stays.

Notes
-----
Row update.  Let ``E`` (n × 3q) select the components of the candidates ``Q`` and
``S_Q = S[E, :n]`` (3q × n) their rows of the compliance.  Replacing the rows ``Q`` of
``P = blockdiag(P₀, I)`` by those of ``M`` gives ``P_Q = P + E D`` with

    D z = k_Q S_Q (a ⊙ z) − k₀_Q S_Q (a₀ ⊙ z)

(``a``, ``a₀`` the active-component masks of ``k`` and ``k₀``), and by Woodbury

    P_Q⁻¹ v = z − Y C⁻¹ D z,   z = P⁻¹ v,   Y = P⁻¹ E (n × 3q),
    C = I + D Y = I + k_Q G − k₀_Q G₀,   G = S_Q (a ⊙ Y),  G₀ = S_Q (a₀ ⊙ Y)   (3q × 3q).

``Y`` and ``G₀`` depend on ``Q`` only (not on the current ``k``): a candidate joins ``Q`` once
(three solves with the kept LU, ``6 n₀²`` flops), and at every correction the rows of all of
``Q`` follow the current tangent at the cost of a (3q)³ LU of ``C``.  One application costs
the LU solve, two products with ``S_Q`` and one with ``Y`` (``≈ n₀² + 9 q n`` multiply-adds).

What is not exact.  The rows of the candidates outside ``Q`` keep ``k₀``: their blocks moved
by less than ``threshold`` (relative, Frobenius) when they were last compared, which GMRES
absorbs in a few iterations; and, in those rows, the columns of the candidates whose
activity changed (all of them are in ``Q``) and of active candidates beyond ``m₀``.

Determinism.  ``Q`` is kept sorted and each candidate's columns of ``Y`` are solved alone,
so the preconditioner is a function of ``(k₀, Q)`` and the current ``k`` only: a resumed
run that rebuilds it from :meth:`RowUpdatedLU.memo` applies it bit for bit as the
uninterrupted run does.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["BlockLU", "RowUpdatedLU", "apply_blocks", "active_components"]

#: Right-hand sides from which ``Y`` of a group is one multi-right-hand-side solve (LAPACK's
#: ``getrs`` with a few right-hand sides is slower than as many single solves).
_BATCH = 16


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
    """LU of ``I + blockdiag(k₀) S_pA₀`` over the leading ``3 m₀`` components (module notes).

    Parameters
    ----------
    S : ndarray, shape (3c, 3b), 3b >= 3 m₀
        Compliance columns (mm/N).
    k0 : ndarray, shape (m₀, 3, 3)
        Tangent blocks (N/mm); open candidates have zero blocks.
    precision : numpy dtype
        float64 for an exact solve, float32 for a preconditioner.
    """

    def __init__(self, S, k0, precision=np.float64):
        self.k0 = np.array(k0, dtype=float, copy=True)
        self.m = self.k0.shape[0]
        self.mask = active_components(self.k0)
        self.dtype = np.dtype(precision)
        n = 3 * self.m
        M = np.matmul(self.k0, S[:n, :n].reshape(self.m, 3, n)).reshape(n, n)
        M[:, ~self.mask] = 0.0                        # open candidates: eliminated
        M.flat[::n + 1] += 1.0
        self.lu = sla.lu_factor(M.astype(self.dtype, copy=False), overwrite_a=True,
                                check_finite=False)

    def solve(self, v):
        """``P₀⁻¹ v`` for ``v`` of shape (3m₀,) or (3m₀, j), float64 out."""
        x = sla.lu_solve(self.lu, np.asarray(v, dtype=self.dtype), check_finite=False)
        return x.astype(float, copy=False)

    def apply(self, v):
        """``blockdiag(P₀, I)⁻¹ v`` for ``v`` of length >= 3m₀."""
        out = np.array(v, dtype=float, copy=True)
        n = 3 * self.m
        out[:n] = self.solve(v[:n])
        return out


class RowUpdatedLU:
    """The kept :class:`BlockLU` with the rows of the candidates ``Q`` replaced by the
    current tangent's (module notes, "Row update").

    Parameters
    ----------
    base : BlockLU
        LU of ``I + k₀ S_pA₀`` (float32).
    S : ndarray, shape (3c, 3b)
        The compliance columns the base was factorised from (read, not copied).
    threshold : float
        A candidate joins ``Q`` when its block moved from ``k₀`` by more than this fraction
        (Frobenius norm, relative to the larger of the two blocks).

    Notes
    -----
    ``Q`` is kept in the order the candidates joined, in groups (one group per
    :meth:`update` that added some, sorted within the group); ``Y`` of a group comes from one
    multi-right-hand-side solve.  The preconditioner is therefore a function of ``k₀``, the
    groups and the current ``k``: :meth:`memo` records the groups and :meth:`from_memo`
    repeats the same solves.
    """

    def __init__(self, base, S, threshold):
        self.base = base
        self.S = S
        self.threshold = float(threshold)
        self.Q = np.zeros(0, dtype=np.int64)
        self._group = np.zeros(0, dtype=np.int64)
        n0 = 3 * base.m
        self._Y = np.zeros((n0, 0), dtype=base.dtype)
        self._SQ = np.zeros((0, S.shape[1]), dtype=base.dtype)
        self._G0 = np.zeros((0, 0))
        self._cur = None                   # (n, k_Q, mask, LU of C) of the last update

    @property
    def m(self):
        """Candidates ``m₀`` of the base LU."""
        return self.base.m

    @property
    def k0(self):
        """Tangent blocks of the base LU, (m₀, 3, 3)."""
        return self.base.k0

    @property
    def q(self):
        """Candidates whose rows are updated, ``|Q|``."""
        return int(self.Q.size)

    def memo(self):
        """``(m₀, 10)``: the base blocks ``k₀`` flattened, then the group number (1, 2, ...)
        in which each candidate joined ``Q`` (0: not a member)."""
        flag = np.zeros((self.m, 1))
        flag[self.Q, 0] = self._group
        return np.hstack([self.k0.reshape(self.m, 9), flag])

    @classmethod
    def from_memo(cls, memo, S, threshold):
        """Rebuild the preconditioner :meth:`memo` described (bit for bit)."""
        memo = np.asarray(memo, dtype=float)
        if memo.ndim == 3:                      # (m₀, 3, 3): no row updated
            memo = memo.reshape(memo.shape[0], 9)
        pc = cls(BlockLU(S, memo[:, :9].reshape(-1, 3, 3), np.float32), S, threshold)
        if memo.shape[1] > 9:
            groups = memo[:, 9].astype(np.int64)
            for g in np.unique(groups[groups > 0]):
                pc._join(np.flatnonzero(groups == g))
        return pc

    def moved(self, k):
        """Candidates (< m₀, not in ``Q``), sorted, whose block of ``k`` (m, 3, 3) moved from
        ``k₀`` by more than ``threshold``."""
        m0 = min(self.m, k.shape[0])
        k1 = k[:m0].reshape(m0, 9)
        k0 = self.k0[:m0].reshape(m0, 9)
        diff = np.linalg.norm(k1 - k0, axis=1)
        ref = np.maximum(np.linalg.norm(k1, axis=1), np.linalg.norm(k0, axis=1))
        out = diff > self.threshold * ref
        out[self.Q[self.Q < m0]] = False
        return np.flatnonzero(out)

    @staticmethod
    def _components(nodes):
        return (3 * np.asarray(nodes)[:, None] + np.arange(3)).reshape(-1)

    def _join(self, nodes):
        """Let ``nodes`` (sorted) join ``Q`` as one group: their ``Y = P⁻¹ E`` (one solve per
        right-hand side below ``_BATCH`` of them, one multi-right-hand-side solve above: the
        choice depends on the group's size only), their rows of ``S``, and ``G₀`` extended
        by the group's rows and columns."""
        n0 = 3 * self.m
        rows = self._components(nodes)
        dt = self.base.dtype
        if rows.size < _BATCH:
            Y = np.zeros((n0, rows.size), dtype=dt)
            for i, j in enumerate(rows):
                e = np.zeros(n0)
                e[j] = 1.0
                Y[:, i] = self.base.solve(e)
        else:
            E = np.zeros((n0, rows.size))
            E[rows, np.arange(rows.size)] = 1.0
            Y = self.base.solve(E).astype(dt)
        if self._SQ.shape[1] != self.S.shape[1]:                  # S grew since
            self._SQ = self.S[self._components(self.Q)].astype(dt)
        SQ = self.S[rows].astype(dt)
        a0 = self.base.mask[:, None]
        G0 = np.empty((self._G0.shape[0] + rows.size,) * 2)
        q0 = self._G0.shape[0]
        G0[:q0, :q0] = self._G0
        G0[:q0, q0:] = self._SQ[:, :n0] @ (Y * a0)
        G0[q0:, :q0] = SQ[:, :n0] @ (self._Y * a0)
        G0[q0:, q0:] = SQ[:, :n0] @ (Y * a0)
        self._G0 = G0
        self._Y = np.hstack([self._Y, Y])
        self._SQ = np.vstack([self._SQ, SQ])
        self._group = np.concatenate([self._group, np.full(nodes.size, self._group.max(
            initial=0) + 1)])
        self.Q = np.concatenate([self.Q, nodes])
        self._cur = None

    def update(self, k):
        """Follow the current tangent ``k`` (m, 3, 3), m >= m₀: the candidates that moved join
        ``Q``, then ``C = I + k_Q G − k₀_Q G₀`` is factorised.

        Returns
        -------
        int
            Candidates that joined ``Q``.
        """
        new = self.moved(k)
        if new.size:
            self._join(new)
        n = 3 * k.shape[0]
        mask = active_components(k)
        if self.q == 0:
            self._cur = (n, None, mask, None)
            return int(new.size)
        if self._SQ.shape[1] != self.S.shape[1]:                  # S grew since
            self._SQ = self.S[self._components(self.Q)].astype(self.base.dtype)
        n0 = 3 * self.m
        change = np.flatnonzero(mask[:n0] != self.base.mask)
        G = self._G0
        if change.size:
            sign = np.where(mask[change], 1.0, -1.0)
            G = G + (self._SQ[:, change] @ (self._Y[change] * sign[:, None])).astype(float)
        kQ = k[self.Q]
        C = apply_blocks(kQ, G) - apply_blocks(self.k0[self.Q], self._G0)
        C.flat[::C.shape[0] + 1] += 1.0
        self._cur = (n, kQ, mask, sla.lu_factor(C, check_finite=False))
        return int(new.size)

    def apply(self, v):
        """``P_Q⁻¹ v`` (module notes) for ``v`` of the length of the last :meth:`update`."""
        z = self.base.apply(v)
        n, kQ, mask, C = self._cur
        if kQ is None:
            return z
        n0 = 3 * self.m
        zz = np.zeros((n, 2), dtype=self.base.dtype)
        zz[:, 0] = np.where(mask, z, 0.0)
        zz[:n0, 1] = np.where(self.base.mask, z[:n0], 0.0)
        w = (self._SQ[:, :n] @ zz).astype(float)
        d = apply_blocks(kQ, w[:, 0]) - apply_blocks(self.k0[self.Q], w[:, 1])
        z[:n0] -= self._Y @ sla.lu_solve(C, d, check_finite=False).astype(self.base.dtype)
        return z
