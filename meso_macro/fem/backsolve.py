r"""Displacement fields of converged condensed steps, by block back-solves (docs/model.md §4).

The condensed solver's unknowns are the contact loads ``f``; the free-DOF displacement of a
step is ``u_f = press w + K⁻¹ Pᵀ f`` (``w = K⁻¹ l`` the unit-press field).  :func:`fields`
back-solves the steps in blocks with the one factorisation of ``K``
(:class:`~meso_macro.fem.linalg.Factor`).
"""
from __future__ import annotations

import time

import numpy as np

__all__ = ["fields"]


def fields(factor, w, cidx, cpos, press, xs, stats, block=32):
    """Free-DOF displacements of many converged steps, yielded in blocks.

    Parameters
    ----------
    factor : meso_macro.fem.linalg.Factor
        Of the free-DOF stiffness ``K`` (nf × nf), possibly of a permutation of it.
    w : ndarray, shape (nf,)
        Unit-press field ``K⁻¹ l``.
    cidx, cpos : ndarray of int, shape (nc,)
        Free-DOF number and component position of each free candidate component.
    press : ndarray, shape (T,)
    xs : ndarray, shape (T, 3c)
        Converged contact loads of the steps.
    stats : meso_macro.fem.solver.SolverStats
        Gets ``solves`` (per right-hand side) and ``time_solve``.
    block : int
        Steps per block back-solve.

    Yields
    ------
    start : int
        First step of the block.
    rows : ndarray of int, shape (nf,)
        The free DOF (index into the free DOFs) of each row of ``u_f``: ``factor.perm``.
    u_f : ndarray, shape (nf, k)
        ``press w + K⁻¹ Pᵀ f`` of the block's ``k`` steps, row ``i`` for free DOF
        ``rows[i]``.

    Notes
    -----
    The right-hand side ``Pᵀ f`` lives on the candidates' DOFs, so each block is one
    :meth:`~meso_macro.fem.linalg.Factor.solve_on`, answered in the factor's own row order
    (with the candidates ordered last: the backward half of a solve, no permutation back),
    plus the ``press w`` update in that order.
    """
    press = np.asarray(press, dtype=float)
    xs = np.asarray(xs, dtype=float)
    rows = factor.perm
    w = w[rows]
    for start in range(0, press.size, block):
        fb = xs[start:start + block, cpos].T          # (nc, k)
        t0 = time.perf_counter()
        u_f = factor.solve_on(cidx, fb)
        stats.time_solve += time.perf_counter() - t0
        stats.solves += fb.shape[1]
        for j, p in enumerate(press[start:start + block]):
            u_f[:, j] += p * w
        yield start, rows, u_f
