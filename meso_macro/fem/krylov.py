r"""Right-preconditioned GMRES for the small dense systems of the condensed Newton.

:func:`gmres` solves ``M x = b`` given only ``v ↦ M v`` and ``v ↦ P⁻¹ v`` (``P ≈ M``), without
restarts, to a relative residual ``tol``; it reports whether it got there, so the caller can
fall back to a direct solve.

Notes
-----
Arnoldi on ``M P⁻¹`` with classical Gram-Schmidt applied twice (CGS2: two BLAS-2 passes per
iteration, orthogonal to working precision), Givens rotations on the Hessenberg matrix ``H``
(``(j+2) × (j+1)``) so that ``|g_{j+1}|`` is the residual norm of the current iterate without
forming it; at the end ``y = H⁻¹ g`` (triangular) and ``x = Z y`` with the stored
``z_j = P⁻¹ v_j`` (flexible form: exact even when ``P⁻¹`` is applied in lower precision).  The
residual is measured in the 2-norm against ``|b|``; for a tolerance below ``CHECK_BELOW`` once
more for the returned ``x`` (one more product with ``M``): convergence is then claimed only if
``|b − M x| <= 10 tol |b|`` (looser tolerances, as an inexact Newton's, trust the recurrence:
its drift is round-off, far below them).  Cost
per iteration: one product with ``M``, one with ``P⁻¹`` and ``4 n j`` flops of
orthogonalisation; memory ``(2 maxiter + 1) n``.  The systems are those of docs/model.md §4.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["gmres"]

#: Tolerances below which a converged solve is checked with one more product with ``M``
#: (the recurrence's residual drifts from the true one by round-off: orders below this).
CHECK_BELOW = 1e-10


def _givens(a, b):
    """Rotation ``(c, s)`` with ``[c s; −s c] [a; b] = [r; 0]``."""
    r = np.hypot(a, b)
    if r == 0.0:
        return 1.0, 0.0
    return a / r, b / r


def _hopeless(ratio, its, tol, maxiter):
    """True when ``its`` iterations reduced the residual by ``ratio`` and that mean rate would
    need more than ``maxiter`` iterations to reach ``tol``."""
    if ratio <= 0.0:
        return False
    if ratio >= 1.0:
        return True
    return its * np.log(tol) / np.log(ratio) > maxiter


def gmres(apply_m, apply_pinv, b, tol, maxiter, patience=None):
    """Solve ``M x = b`` by right-preconditioned GMRES (module notes).

    Parameters
    ----------
    apply_m, apply_pinv : callable
        ``v (n,) -> M v`` and ``v (n,) -> P⁻¹ v``.
    b : ndarray, shape (n,)
    tol : float
        Stop when ``|b − M x| <= tol |b|``.
    maxiter : int
        Largest number of iterations (Krylov dimension).
    patience : int, optional
        Give up early: after ``patience`` iterations, stop as soon as the mean reduction per
        iteration so far, ``(|r_j| / |b|)^(1/j)``, would need more than ``maxiter``
        iterations to reach ``tol`` (a preconditioner too far from ``M``: the caller
        refactorises instead of iterating on).

    Returns
    -------
    x : ndarray, shape (n,)
    iterations : int
    converged : bool
    """
    n = b.size
    beta = float(np.linalg.norm(b))
    if beta == 0.0:
        return np.zeros(n), 0, True
    V = np.empty((maxiter + 1, n))
    Z = np.empty((maxiter, n))
    H = np.zeros((maxiter + 1, maxiter))
    rot = np.zeros((maxiter, 2))
    g = np.zeros(maxiter + 1)
    g[0] = beta
    V[0] = b / beta
    j = -1
    converged = False
    for j in range(maxiter):
        Z[j] = apply_pinv(V[j])
        w = apply_m(Z[j])
        h = V[:j + 1] @ w
        w -= h @ V[:j + 1]
        h2 = V[:j + 1] @ w
        w -= h2 @ V[:j + 1]
        H[:j + 1, j] = h + h2
        H[j + 1, j] = float(np.linalg.norm(w))
        for i in range(j):                          # earlier rotations on the new column
            c, s = rot[i]
            H[i, j], H[i + 1, j] = c * H[i, j] + s * H[i + 1, j], -s * H[i, j] + c * H[i + 1, j]
        c, s = _givens(H[j, j], H[j + 1, j])
        rot[j] = c, s
        H[j, j], H[j + 1, j] = c * H[j, j] + s * H[j + 1, j], 0.0
        g[j], g[j + 1] = c * g[j], -s * g[j]
        if abs(g[j + 1]) <= tol * beta:             # (a happy breakdown lands here too)
            converged = True
            break
        if H[j, j] == 0.0 or not np.isfinite(g[j + 1]):
            break
        if patience is not None and j + 1 >= patience and _hopeless(abs(g[j + 1]) / beta,
                                                                    j + 1, tol, maxiter):
            break
        V[j + 1] = w / np.linalg.norm(w)
    k = j + 1
    y = sla.solve_triangular(H[:k, :k], g[:k], check_finite=False)
    x = y @ Z[:k]
    if converged and tol < CHECK_BELOW:     # the recurrence can drift from the true residual
        converged = bool(np.linalg.norm(b - apply_m(x)) <= 10.0 * tol * beta)
    return x, k, converged
