"""The condensed Newton's preconditioners, GMRES's early exit and inexact Newton corrections.

Closed forms: the eliminated LU solves ``J δ = r`` with the open candidates substituted; the
row-updated LU is the exact inverse of the kept LU's matrix with the rows of the moved
candidates replaced by those of ``J = I + k S`` (Woodbury); a preconditioner rebuilt from its
memo is the same function bit for bit; Newton with corrections solved only to
``FORCING tol |F|`` converges to the exact Newton solution within the tolerance.
"""
from __future__ import annotations

import numpy as np
import pytest

from meso_macro.fem.krylov import gmres
from meso_macro.fem.newton import Linearization, newton
from meso_macro.fem.preconditioner import BlockLU, FixedColumns, RowUpdatedLU, active_components


def _compliance(c, seed=0):
    """A dense SPD compliance (3c × 3c) with a decaying off-diagonal, like a Green's function."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 1.0, (c, 2))
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    G = 1.0 / (1.0 + 20.0 * d)
    A = rng.standard_normal((3 * c, 3 * c)) * 0.05
    return np.kron(G, np.eye(3)) + A @ A.T / (3 * c)


def _blocks(c, seed, open_=()):
    rng = np.random.default_rng(seed)
    k = rng.uniform(0.5, 2.0, (c, 3, 3)) * np.array([[1.0, 0.1, 0.3], [0.1, 1.0, 0.3],
                                                     [0.0, 0.0, 2.0]])
    k[list(open_)] = 0.0
    return k


def _jacobian(S, k, n):
    """``J = I + blockdiag(k) S_pp`` over ``n`` components (k zero-padded to n / 3 blocks)."""
    kk = np.zeros((n // 3, 3, 3))
    kk[:k.shape[0]] = k
    return np.eye(n) + np.einsum("aij,ajn->ain", kk, S[:n, :n].reshape(n // 3, 3, n)).reshape(n, n)


def test_block_lu_in_the_eliminated_form_solves_the_system_with_open_columns_zeroed():
    """``eliminate=True``: the LU of ``I + k S_A`` (columns of open candidates zeroed), whose
    solution is that of ``J δ = r`` after ``δ_open = r_open`` is substituted:
    ``(I + k S_A) δ = r − k S_open r_open``."""
    c = 10
    S = _compliance(c, 3)
    k = _blocks(c, 2, open_=(3, 8))
    r = np.random.default_rng(0).standard_normal(3 * c)
    J = _jacobian(S, k, 3 * c)
    op = ~active_components(k)
    r_open = np.where(op, r, 0.0)
    rhs = r - (J - np.eye(3 * c)) @ r_open
    np.testing.assert_allclose(BlockLU(S, k).solve(rhs), np.linalg.solve(J, r), rtol=1e-10)


def test_row_updated_lu_inverts_the_kept_lu_with_the_moved_candidates_rows_replaced():
    """k moved at candidates 2, 5 (tangent), 4 (open -> touching) and 9 (touching -> open):
    after ``update(k)``, ``apply(v) = P_Q⁻¹ v`` to 1e-10, with ``P_Q`` the kept
    ``P = [[I + k₀ S_00, k₀ S_01], [0, I]]`` whose rows of those candidates are ``J``'s; also
    with two touching candidates beyond the LU's block, which join ``Q`` (their ``Y`` is
    ``P⁻¹ e_j = [−J₀⁻¹ k₀ S_0j; e_j]``)."""
    c, m0 = 14, 12
    S = _compliance(c)
    k0 = _blocks(m0, 1, open_=(4, 11))
    for m in (m0, m0 + 2):
        k = np.concatenate([k0, _blocks(m - m0, 7)]) if m > m0 else k0.copy()
        k[2] *= 0.2
        k[5, :2] *= -1.5
        k[4] = _blocks(1, 3)[0]
        k[9] = 0.0
        k[7] *= 1.001                                    # below the threshold: stays k₀
        pc = RowUpdatedLU(BlockLU(S, k0, eliminate=False), S, threshold=0.1)
        moved = [2, 4, 5, 9] + list(range(m0, m))        # beyond the LU: the touching ones
        assert pc.update(k) == len(moved) and pc.cover == m
        np.testing.assert_array_equal(np.sort(pc.Q), moved)
        n, n0 = 3 * m, 3 * m0
        P = _jacobian(S, k0, n)
        P[n0:] = np.eye(n)[n0:]
        J = _jacobian(S, k, n)
        rows = (3 * pc.Q[:, None] + np.arange(3)).reshape(-1)
        P[rows] = J[rows]
        v = np.random.default_rng(5).standard_normal(n)
        np.testing.assert_allclose(pc.apply(v), np.linalg.solve(P, v), rtol=1e-10, atol=1e-12)


def test_a_preconditioner_rebuilt_from_its_memo_applies_bit_for_bit():
    """Two updates add two groups of candidates, one of them beyond the LU's block;
    ``from_memo(memo())`` repeats the same solves in the same order, so its ``apply`` equals
    the original's exactly (float32 LU)."""
    c, m0 = 16, 13
    S = _compliance(c, 2)
    k0 = _blocks(m0, 4, open_=(12,))
    pc = RowUpdatedLU(BlockLU(S, k0, np.float32, eliminate=False), S, threshold=0.1)
    k1 = np.concatenate([k0, np.zeros((c - m0, 3, 3))])
    k1[[1, 6]] *= 0.3
    pc.update(k1)
    k2 = k1.copy()
    k2[[3, 12, 14]] = _blocks(3, 8)
    pc.update(k2)
    memo = pc.memo()
    assert memo.shape == (15, 11) and set(memo[:, 9]) == {0.0, 1.0, 2.0}
    assert memo[:, 10].sum() == m0 and memo[14, 9] == 2.0
    again = RowUpdatedLU.from_memo(memo, S, threshold=0.1)
    again.update(k2)
    np.testing.assert_array_equal(again.Q, pc.Q)
    v = np.random.default_rng(1).standard_normal(3 * c)
    np.testing.assert_array_equal(again.apply(v), pc.apply(v))


def test_a_kept_preconditioner_reads_the_columns_its_source_grew_to():
    """A row-updated LU over 8 candidates built on a source holding the columns of the first
    10 (of 14): after the source's array is replaced by all 14 candidates' columns (what
    :class:`~meso_macro.fem.columns.ColumnStore` does when it grows; nothing is rebound), an
    update with two candidates touching beyond the stored columns applies exactly (bit for
    bit) what a preconditioner built on all the columns from the start applies."""
    c, m0 = 14, 8
    S = _compliance(c, 4)
    k0 = _blocks(m0, 5, open_=(6,))
    k1 = np.concatenate([k0, np.zeros((2, 3, 3))])
    k1[[1, 3]] *= 0.3
    k2 = np.concatenate([k0, _blocks(c - m0, 9)])
    k2[[1, 3]] *= 0.3
    source = FixedColumns(np.ascontiguousarray(S[:, :30]))
    grown = RowUpdatedLU(BlockLU(source, k0, np.float32, eliminate=False), source, 0.1)
    grown.update(k1)
    source.S = S
    grown.update(k2)
    full = RowUpdatedLU(BlockLU(S, k0, np.float32, eliminate=False), S, 0.1)
    full.update(k1)
    full.update(k2)
    v = np.random.default_rng(2).standard_normal(3 * c)
    np.testing.assert_array_equal(grown.apply(v), full.apply(v))


def test_gmres_gives_up_early_when_the_preconditioner_is_hopeless():
    """``M = diag(1 ... 1e6)`` with the identity as preconditioner converges too slowly: with
    patience 4 GMRES stops after a few iterations unconverged; with ``M`` itself as
    preconditioner it converges in one iteration."""
    n = 200
    d = np.logspace(0, 6, n)
    b = np.ones(n)
    x, its, ok = gmres(lambda v: d * v, lambda v: v, b, 1e-12, 40, patience=4)
    assert not ok and 4 <= its < 40
    x, its, ok = gmres(lambda v: d * v, lambda v: v / d, b, 1e-12, 40, patience=4)
    assert ok and its == 1
    np.testing.assert_allclose(d * x, b, rtol=1e-11)


def _cubic(A, b, err):
    """``R(x) = A x + x³ − b``; ``solve(r, atol)`` returns the exact correction plus an error
    of norm ``err(atol)`` (the worst an iterative solver may leave; none for ``err`` None)."""
    rng = np.random.default_rng(3)

    def evaluate(x):
        J = A + np.diag(3.0 * x ** 2)

        def solve(r, atol=0.0):
            dx = np.linalg.solve(J, r)
            if err is None:
                return dx
            e = rng.standard_normal(r.size)
            return dx + np.linalg.solve(J, err(atol) * e / np.linalg.norm(e))

        return Linearization(A @ x + x ** 3 - b, float(np.linalg.norm(b)), solve)

    return evaluate


@pytest.mark.parametrize("tol", [1e-8, 1e-11])
def test_newton_with_corrections_solved_to_the_forcing_bound_converges_like_exact_newton(tol):
    """Corrections with a linear residual of exactly ``FORCING tol |F|``: Newton converges
    in at most one more iteration than exact Newton, and the two solutions agree to the
    tolerance (|x − x*| <= tol |x*| times the condition number's order)."""
    rng = np.random.default_rng(0)
    A = np.diag(rng.uniform(1.0, 3.0, 30)) + 0.1 * rng.standard_normal((30, 30))
    b = 3.0 * rng.standard_normal(30)
    exact = newton(_cubic(A, b, None), np.zeros(30), tol=tol, max_iter=50)
    inexact = newton(_cubic(A, b, lambda atol: atol), np.zeros(30), tol=tol, max_iter=50)
    assert inexact.iterations <= exact.iterations + 1
    assert inexact.residual <= tol
    np.testing.assert_allclose(inexact.x, exact.x, rtol=0, atol=50 * tol * np.abs(exact.x).max())
