r"""Newton's method with a consistent tangent and a backtracking line search (docs/model.md §4).

:func:`newton` drives any problem given as ``evaluate(x) -> Linearization`` (residual, the
force it is measured against, a solve with the consistent tangent, the model's state at the
iterate): explicit iteration limit, NaN guard, convergence when the force residual relative to
the contact reaction ``|R| / |F|`` is below ``tol``; returns a :class:`NewtonResult`, raises
:class:`NewtonError`.  The FE's two linear solvers that build such problems live in
:mod:`meso_macro.fem.solver` (protocol), :mod:`meso_macro.fem.condensed` and
:mod:`meso_macro.fem.refactor`.

The line search breaks the two-cycles that open/closed and stick/slip switches of edge nodes
cause.  Units: forces N.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import NumericalError

__all__ = ["Linearization", "NewtonResult", "NewtonError", "newton"]


@dataclass(frozen=True)
class Linearization:
    """Residual and linear solver at one Newton iterate.

    Attributes
    ----------
    residual : ndarray, shape (N,)
        Force residual (N).
    reference : float
        Force the residual is measured against (N): the norm of the contact reaction.
    solve : callable
        ``solve(r, atol=0) -> dx`` with ``J dx = r`` (``J`` the consistent tangent); the next
        iterate is ``x − dx``.  An iterative solve may stop at ``|J dx − r| <= atol`` (N;
        inexact Newton, see :func:`newton`); a direct one ignores ``atol``.
    response : object
        The model's state at this iterate (here a :class:`~.contact.ContactResponse`).
    noise : float
        Round-off level of the residual (N): an iterate with ``|R| <= noise`` cannot be
        improved in floating point and counts as converged (a barely touching contact or a
        very stiff penalty makes ``tol |F|`` unattainable).
    """

    residual: np.ndarray
    reference: float
    solve: Callable[..., np.ndarray]
    response: object = None
    noise: float = 0.0


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of :func:`newton`.

    Attributes
    ----------
    x : ndarray
        Converged unknowns.
    iterations : int
        Newton corrections taken (linear solves).
    history : tuple of float
        Relative residual ``|R| / max(|F|, floor)`` at every iterate, the first one before any
        correction; the last one is the converged value.  (A returned result is converged:
        failures raise :class:`NewtonError`.)
    final : Linearization
        The linearization at the converged iterate (its ``response`` is the converged state).
    evaluations : int
        Residual evaluations (iterates plus line-search trials).
    """

    x: np.ndarray
    iterations: int
    history: tuple
    final: Linearization
    evaluations: int = 0

    @property
    def residual(self) -> float:
        """Final relative residual."""
        return float(self.history[-1])


class NewtonError(NumericalError):
    """Newton failed (no convergence within the limit, divergence, NaN, singular tangent).

    Attributes
    ----------
    reason : str
    history : tuple of float
        Relative residuals reached.
    """

    def __init__(self, reason, history=()):
        self.reason = reason
        self.history = tuple(history)
        tail = ", ".join(f"{h:.2e}" for h in self.history[-4:])
        super().__init__(f"Newton: {reason}" + (f" (last residuals {tail})" if tail else ""))


#: Inexact Newton: a correction's linear residual may be this fraction of the force the
#: convergence test accepts, ``FORCING tol |F|`` (module :func:`newton`, Notes).
FORCING = 0.1


def newton(evaluate, x0, *, tol, max_iter, floor=1e-300, diverge=1e8,
           min_step=1.0 / 64.0) -> NewtonResult:
    """Newton's method with a consistent tangent and a backtracking line search.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(x) -> Linearization`` at the iterate ``x``.
    x0 : ndarray, shape (N,)
        Starting iterate (not modified).
    tol : float
        Convergence when ``|R|₂ <= tol max(reference, floor)`` or ``|R|₂ <= noise`` (the
        linearization's round-off level).
    max_iter : int
        Largest number of corrections.
    floor : float, optional
        Absolute force (N) below which the reference is not allowed to fall (no contact: the
        residual is then measured against ``floor``).
    diverge : float, optional
        Give up when the relative residual exceeds ``diverge`` times the first one.
    min_step : float, optional
        Smallest line-search step length.

    Returns
    -------
    NewtonResult

    Raises
    ------
    NewtonError
        Non-finite residual or correction, singular tangent, divergence, or no convergence in
        ``max_iter`` corrections.

    Notes
    -----
    Correction ``dx = J(x_k)⁻¹ R(x_k)``, update ``x_{k+1} = x_k − α dx`` with the first
    ``α = 1, 1/2, 1/4, ... >= min_step`` that decreases the residual,
    ``|R(x_{k+1})| <= (1 − 10⁻⁴ α) |R(x_k)|`` (Armijo on ``|R|``), else ``α = min_step``.
    Near the solution ``α = 1`` is accepted and the convergence is quadratic; far from it the
    line search breaks the two-cycles that stick/slip and open/closed switches of the contact
    nodes otherwise cause.  The residual is checked before each correction, so
    ``iterations`` counts the linear solves and ``history`` has ``iterations + 1`` entries.

    Inexact corrections.  The correction is asked for only to ``|J dx − R| <= η``,
    ``η = FORCING · tol · max(|F|, floor)`` (a direct solve ignores it): then
    ``R(x − dx) = R − J dx + O(|dx|²)`` is within ``η`` of the exact Newton step's residual,
    a tenth of what the convergence test accepts, so the convergence and the converged
    solution are those of exact Newton to the tolerance, while the early and the last
    corrections (a large ``|R|``, or ``|R|`` already near ``tol |F|``) need far fewer
    iterations of an iterative linear solver than a solve to round-off.
    """
    x = np.array(x0, dtype=float, copy=True)
    history = []
    floor = max(float(floor), 1e-300)
    evaluations = 1
    lin = evaluate(x)
    for k in range(max_iter + 1):
        norm = float(np.linalg.norm(lin.residual))
        rel = norm / max(float(lin.reference), floor)
        if not np.isfinite(rel):
            raise NewtonError(f"non-finite residual at iteration {k}", history)
        history.append(rel)
        if rel <= tol or norm <= lin.noise:
            return NewtonResult(x=x, iterations=k, history=tuple(history), final=lin,
                                evaluations=evaluations)
        if k == max_iter:
            break
        if k > 0 and rel > diverge * max(history[0], tol):
            raise NewtonError(f"diverging at iteration {k}", history)
        try:
            dx = lin.solve(lin.residual, FORCING * tol * max(float(lin.reference), floor))
        except (np.linalg.LinAlgError, RuntimeError, ValueError) as err:
            raise NewtonError(f"singular tangent at iteration {k}: {err}", history) from None
        if not np.all(np.isfinite(dx)):
            raise NewtonError(f"non-finite correction at iteration {k}", history)
        alpha = 1.0
        while True:
            trial_x = x - alpha * dx
            trial = evaluate(trial_x)
            evaluations += 1
            trial_norm = float(np.linalg.norm(trial.residual))
            if trial_norm <= (1.0 - 1e-4 * alpha) * norm or alpha <= min_step:
                break
            alpha *= 0.5
        x, lin = trial_x, trial
    raise NewtonError(f"no convergence in {max_iter} iterations", history)
