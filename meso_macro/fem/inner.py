r"""The inner solve of a condensed Newton correction: ``J δ = r``, ``J = I + k S``.

The corrections of docs/model.md §4.

:class:`InnerSolve` answers :meth:`InnerSolve.correction` for the condensed Newton problem
(:mod:`meso_macro.fem.condensed`) with a dense LU or with preconditioned GMRES, and keeps the
preconditioner between corrections and steps.  Its tuning is one
:class:`~meso_macro.fem.options.CondensedOptions`; the compliance is read from a
:class:`~meso_macro.fem.columns.ColumnStore`.

Notes
-----
Solving over the contact.  The candidates are numbered by distance from the pole, so the
contact zone is a leading block: the system is solved over the leading ``n = 3 m`` components
(``m`` = last active candidate + 1, or the kept preconditioner's size; the few open candidates
inside have ``k = 0``, identity rows), with the strided view ``S[:n, :n]`` (no copy), and the
candidates after them are open (``δ = r``), their columns eliminated into the right-hand side.
The tangent ``k`` is block-diagonal, its normal row (``∂fn/∂p``) is constant and its
tangential rows change for the nodes whose stick/slip state moves, fewer and fewer as Newton
converges.  So the correction is GMRES (:func:`meso_macro.fem.krylov.gmres`) on
``J = I + k S_pp``, preconditioned with the float32 LU of an earlier ``I + k₀ S_pp`` kept
across iterations and steps, whose rows of the candidates whose block moved by more than
``rows_threshold`` follow the current tangent by a Woodbury update
(:class:`~meso_macro.fem.preconditioner.RowUpdatedLU`; candidates that close beyond the
LU's block join that update as well).  A new LU is factorised when none is kept, when more
than ``rows_max`` of its candidates' rows are updated, after a correction that needed more
than ``max(krylov_refresh, n / krylov_refresh_per)`` iterations (an LU costs about ``n / 70``
GMRES iterations: the threshold is about half of that, as the next corrections gain from the
new LU too), and when GMRES gives up (no convergence, or a mean rate too slow after
``krylov_patience`` iterations), after which it reruns; a float64 LU is the last resort.
Systems smaller than ``krylov_min_size`` are solved by a float64 LU of the eliminated system.

Inexact corrections.  GMRES stops at ``|J δ − r| <= max(atol, krylov_tol |r|)`` with the
``atol = FORCING tol |F|`` that :func:`~meso_macro.fem.newton.newton` passes (a tenth of the
residual its convergence test accepts; relative accuracy at most ``krylov_eta_max``): the
convergence and the converged loads are those of exact corrections to the Newton tolerance.

Memo.  The kept preconditioner is described by :meth:`InnerSolve.memo` (``k₀`` and the groups
of updated candidates): checkpoints store it so that a resumed run rebuilds the same
preconditioner and repeats the uninterrupted run bit for bit.  The ``lu`` mode
(``fem.solver_mode = condensed-lu``) factorises the eliminated ``I + k S_pA`` in float64 at
every correction instead (exact to round-off; the reference).
"""
from __future__ import annotations

import time

import numpy as np

from .krylov import gmres
from .options import CondensedOptions
from .preconditioner import BlockLU, RowUpdatedLU, active_components, apply_blocks

__all__ = ["InnerSolve", "MODES"]

#: Inner solves of the Newton correction: preconditioned GMRES, or a dense LU every time.
MODES = ("krylov", "lu")


class InnerSolve:
    """Solve ``J δ = r`` of the condensed Newton corrections (module notes).

    Parameters
    ----------
    store : meso_macro.fem.columns.ColumnStore
        The compliance columns (read at every use; grown when a system reaches beyond).
    stats : meso_macro.fem.solver.SolverStats
        Gets ``dense_factorizations``, ``krylov_iterations``, ``row_updates``,
        ``time_contact_solve``.
    mode : {"krylov", "lu"}
    options : CondensedOptions, optional
    """

    def __init__(self, store, stats, mode="krylov", options=None):
        if mode not in MODES:
            raise ValueError(f"inner solve must be one of {MODES}, got {mode!r}")
        self.store, self.stats, self.mode = store, stats, mode
        self.options = CondensedOptions() if options is None else options
        self._pc = None

    def correction(self, resp, r, atol=0.0):
        """``δ = J⁻¹ r`` for the contact response ``resp`` (its ``k``, (c, 3, 3), and active
        set) and ``r`` (3c,), to ``|J δ − r| <= atol`` when GMRES runs.

        Notes
        -----
        Over the leading ``n = 3 m`` components, ``m`` the last active candidate + 1, or the
        candidates the kept preconditioner spans if more.  For a dense LU (``lu`` mode, small
        systems) the open candidates inside the block are eliminated too,
        ``rhs = r_p − k S_{p,open} r_open``, leaving identity rows; GMRES solves the block of
        ``J`` itself, whose rows differ from the kept LU's only where ``k`` moved.
        """
        act = resp.active()
        dx = np.array(r, dtype=float, copy=True)
        if act.size == 0:
            return dx
        last = int(act[-1]) + 1
        n_lu = 3 * last
        t0 = time.perf_counter()
        if self.mode == "lu" or n_lu < self.options.krylov_min_size:
            dx[:n_lu] = self._direct(resp.k[:last], dx, n_lu)
        else:
            pc = self._pc
            m = last if pc is None else max(last, pc.cover)
            n = 3 * m
            self.store.ensure(n)
            k = resp.k[:m]
            rhs = dx[:n] - apply_blocks(k, self.store.times(slice(0, n), dx, n))
            dx[:n] = self._krylov(k, rhs, pc, atol)
        self.stats.time_contact_solve += time.perf_counter() - t0
        return dx

    def _direct(self, k, r, n):
        """The float64 LU of the eliminated ``I + k S_pA`` over ``n`` components, applied to
        ``r_p − k S_{p,open} r_open``."""
        self.store.ensure(n)
        mask = active_components(k)
        r_open = r.copy()
        r_open[:n][mask] = 0.0
        rhs = r[:n] - apply_blocks(k, self.store.times(slice(0, n), r_open, 0))
        self.stats.dense_factorizations += 1
        return BlockLU(self.store.S, k).solve(rhs)

    def _tolerance(self, rhs, atol):
        """GMRES's relative tolerance: ``krylov_tol``, or ``atol / |rhs|`` within
        ``[krylov_tol, krylov_eta_max]``."""
        o = self.options
        if atol <= 0.0:
            return o.krylov_tol
        return min(o.krylov_eta_max, max(o.krylov_tol,
                                         atol / max(float(np.linalg.norm(rhs)), 1e-300)))

    def _krylov(self, k, rhs, pc, atol=0.0):
        """GMRES on ``(I + k S_pp) y = rhs``, preconditioned with the kept LU ``pc``
        row-updated to ``k``, or with a fresh one from ``k`` when none is kept or the update
        grew past ``rows_max`` of its size; when GMRES fails, once more with a fresh one, and
        a float64 LU if even that fails.  A solve that needed more than
        ``max(krylov_refresh, n / krylov_refresh_per)`` iterations drops the kept LU."""
        o = self.options
        n = rhs.size
        S_pp = self.store.S[:n, :n]
        tol = self._tolerance(rhs, atol)

        def apply_m(v):
            return v + apply_blocks(k, S_pp @ v)

        total = 0
        for attempt in range(2):
            if pc is not None:
                self.stats.row_updates += pc.update(k)
                if pc.q > o.rows_max * pc.m:
                    pc = None
            if pc is None:
                pc = self._refresh(k)
            y, its, ok = gmres(apply_m, pc.apply, rhs, tol, o.krylov_maxiter, o.krylov_patience)
            total += its
            if ok:
                break
            pc = None
        else:
            y = BlockLU(self.store.S, k, eliminate=False).solve(rhs)
        self.stats.krylov_iterations += total
        if total > max(o.krylov_refresh, n // o.krylov_refresh_per):
            self._pc = None
        return y

    def _refresh(self, k):
        """The kept float32 preconditioner: LU of ``I + k S`` over the leading ``3 len(k)``
        components, no rows updated yet."""
        self.stats.dense_factorizations += 1
        self._pc = RowUpdatedLU(BlockLU(self.store, k, np.float32, eliminate=False), self.store,
                                self.options.rows_threshold)
        self._pc.update(k)
        return self._pc

    def memo(self):
        """The kept preconditioner's
        :meth:`~meso_macro.fem.preconditioner.RowUpdatedLU.memo`, (cover, 11): ``k₀``, the
        groups, the base's rows; None when none is kept."""
        return None if self._pc is None else self._pc.memo()

    def restore(self, memo):
        """Keep the preconditioner of ``memo`` (:meth:`memo`; None: none)."""
        if memo is not None:
            self.store.ensure(3 * np.shape(memo)[0])
        self._pc = None if memo is None else RowUpdatedLU.from_memo(
            memo, self.store, self.options.rows_threshold)
