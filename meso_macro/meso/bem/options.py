r"""The tuning of the BEM solvers, as frozen values passed in (docs/model.md §6.2, §6.3).

:class:`NormalOptions` tunes the Polonsky-Keer normal solve (:mod:`.normal`),
:class:`TrescaOptions` the face CG of the Tresca problem (:mod:`.tresca`),
:class:`JunctionOptions` the rate-and-state increment (:mod:`.rate_state`), and
:class:`BemOptions` holds both with the increment's coupled fixed point (:mod:`.tangential`)
and the ``kn`` difference (:mod:`.campaign`).  The defaults are the values every stage runs
with; none of the numbers changes a converged solution beyond the solver's tolerance, they
trade iterations and time.  Every solver takes ``options=None`` (the defaults); a study of a
variant passes its own (``bench/bem_solvers.py``), so no module state is ever changed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["BemOptions", "NormalOptions", "TrescaOptions"]


@dataclass(frozen=True)
class NormalOptions:
    """Tuning of :func:`~.normal.solve_normal`.

    Attributes
    ----------
    max_iter : int
        Iteration limit of one solve (when the call gives none).
    restart_after : int
        Iterations without a new lowest error after which the conjugate directions restart
        (``delta = 0``).
    single_tol : float
        Tolerances at or above this are reached with single-precision transforms (relative
        rounding ~1e-7), then verified by one double-precision evaluation.
    """

    max_iter: int = 5000
    restart_after: int = 20
    single_tol: float = 1e-6


@dataclass(frozen=True)
class TrescaOptions:
    """Tuning of :func:`~.tresca.solve_tresca`.

    Attributes
    ----------
    max_iter : int
        Limit on the face CG iterations of one solve, summed over its rounds (when the call
        gives none).
    single_tol : float
        Tolerances at or above this are reached with single-precision transforms, then
        ``u`` is recomputed in double precision and the error checked again.
    descent : float
        After a face change, and after any step with sliding points (their tangents turn),
        the carried direction ``t`` must keep ``r . t > descent r . z`` (downhill), else it
        restarts from the (preconditioned) residual ``z``.
    inner : float
        Each round's CG runs to ``max(tol / 2, inner eps) |b_I|`` of the reduced residual.
    release : float
        A sliding point is released when its slip increment along the traction is below
        ``-release |r|`` (a clear reversal; a slip turning sideways keeps sliding).
    precondition : bool
        Precondition the face CG with the whole grid's inverse compliance
        (:class:`~.tresca.Precond`; never on full contact); False: plain CG, the comparison
        of ``python -m bench.bem_solvers --sections precond`` (docs/bem.md).
    precond_refresh : float
        The preconditioner's mean terms are recomputed when the free set has changed by
        more than this share of its points since they were last computed.
    defer : float
        The displacement ``K_t dq`` of the retraction onto the circles is deferred to a
        later application while ``|K_t| |dq|`` (summed) stays below this share of the face
        CG's target residual; 0: applied at every step.
    """

    max_iter: int = 5000
    single_tol: float = 1e-6
    descent: float = 0.1
    inner: float = 0.1
    release: float = 0.05
    precondition: bool = True
    precond_refresh: float = 0.02
    defer: float = 0.1


@dataclass(frozen=True)
class JunctionOptions:
    """Tuning of the rate-and-state increment (:func:`~.rate_state.solve_junction`).

    Attributes
    ----------
    max_iter : int
        Most FISTA iterations (each one application of ``K_t``); beyond them the solve
        raises NumericalError.
    power_iterations : int
        Applications of the power iteration that estimates ``|K_t|`` on a new contact set.
    """

    max_iter: int = 20000
    power_iterations: int = 12


@dataclass(frozen=True)
class BemOptions:
    """Tuning of a BEM increment (:func:`~.tangential.step`) and of a friction test
    (:func:`~.campaign.run_campaign`).

    Attributes
    ----------
    normal : NormalOptions
    tresca : TrescaOptions
    coupled_max_rounds : int
        Fixed-point rounds of the coupled (normal <-> tangential) solve.
    coupled_edge_share : float
        The coupled fixed point is accepted when the contact set changes by at most this
        share of its pixels (at least 2) between rounds, or when it returns to a set of an
        earlier round; the tangential solve is then redone on the final set.
    kn_eps : float
        Relative pressure perturbation of the central difference of ``kn``.
    """

    normal: NormalOptions = field(default_factory=NormalOptions)
    tresca: TrescaOptions = field(default_factory=TrescaOptions)
    coupled_max_rounds: int = 30
    coupled_edge_share: float = 1e-3
    kn_eps: float = 0.02
