r"""The tuning of the condensed solver, in one dataclass (docs/model.md §4).

:class:`CondensedOptions` holds every tuning number of
:class:`~meso_macro.fem.condensed.CondensedSolver`: how many columns of the compliance ``S`` are
stored (:mod:`meso_macro.fem.columns`), when the inner solve of a Newton correction is a dense
LU or preconditioned GMRES and when its kept preconditioner is refreshed
(:mod:`meso_macro.fem.inner`), and how accurately the tangent predictor is solved.  None of
them changes the converged solution beyond the Newton tolerance; they trade memory and time.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CondensedOptions"]


@dataclass(frozen=True)
class CondensedOptions:
    """Tuning of the condensed solver.

    Attributes
    ----------
    lead_fraction : float
        The columns of ``S`` computed at set-up are those of the candidates within this
        fraction of the candidate radius (rounded up to ``lead_chunk`` candidates); ``>= 1``
        computes all of ``S``.
    lead_chunk : int
        Candidates whose columns are back-solved together when the contact loads or the
        active set reach beyond the stored ones (on a fixed grid of such chunks).
    krylov_tol : float
        GMRES's relative residual when no looser absolute one is asked for.
    krylov_maxiter : int
        GMRES iterations before the fallback (a fresh LU, then a float64 LU).
    krylov_refresh, krylov_refresh_per : int
        A correction that needed more than ``max(krylov_refresh, n // krylov_refresh_per)``
        GMRES iterations (``n`` unknowns) drops the kept LU.
    krylov_eta_max : float
        Largest relative accuracy of an inexact correction.
    krylov_patience : int
        Iterations after which GMRES gives up when its mean rate is too slow.
    predictor_tol : float
        Relative accuracy of the tangent predictor's solve (a starting iterate: Newton
        corrects it).
    rows_threshold : float
        A candidate's rows of the kept LU follow the current tangent once its block moved by
        more than this (relative, Frobenius).
    rows_max : float
        More than this fraction of the kept LU's candidates updated, and the LU is
        refactorised.
    krylov_min_size : int
        Below this many unknowns the corrections are dense LUs in every mode (GMRES's
        per-iteration overhead exceeds a small LU).
    """

    lead_fraction: float = 0.8
    lead_chunk: int = 64
    krylov_tol: float = 1e-12
    krylov_maxiter: int = 40
    krylov_refresh: int = 10
    krylov_refresh_per: int = 130
    krylov_eta_max: float = 0.1
    krylov_patience: int = 4
    predictor_tol: float = 1e-6
    rows_threshold: float = 0.1
    rows_max: float = 0.3
    krylov_min_size: int = 450
