r"""The viscoelastic normal problem on the BEM surface: a generalized-Maxwell rubber
(docs/model.md §8.7).

The rubber's relaxation modulus is the :class:`~meso_macro.meso.viscoelastic.Prony` series
``E(t) = E_inf + Σ_k E_k exp(-t/t_k)`` with a constant Poisson's ratio, so every Fourier mode
of the half-space relaxes with the same function: with ``K_1`` the compliance of a unit
Young's modulus (:class:`~.influence.Influence` times ``E``), the surface displacement ``w``
and the pressure ``p`` obey

.. math::  K_1 p(t) = \int_0^t E(t-s)\, dw(s) = E_\infty w(t) + \sum_k E_k h_k(t),

``h_k = ∫ exp(-(t-s)/t_k) dw(s)`` the internal variables, one field per Prony term.  A time
step is then an elastic contact problem of modulus ``E_eff`` with the history as a shift of
the displacement (:func:`step_normal`), solved by :func:`~.normal.solve_normal`.

Public API: :class:`ViscoState`, :func:`initial_state`, :func:`effective_modulus`,
:func:`step_normal`, :func:`slide_on`, :data:`SCHEMES`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from ...errors import InputError
from ..viscoelastic import Prony
from .normal import NormalSolution, solve_normal
from .options import BemOptions, NormalOptions
from .surface import BemSurface
from .tangential import StepResult, TangentialState
from .tangential import step as tangential_step

__all__ = ["SCHEMES", "ViscoState", "initial_state", "effective_modulus", "step_normal",
           "slide_on"]

#: The time integrations of the Maxwell branches: ``exponential`` (the default: exact for
#: ``w`` linear in the step, second order; the scheme of
#: :func:`~meso_macro.meso.viscoelastic.hereditary_step`) and ``backward_euler`` (Bugnicourt
#: et al. 2017, Tamaas's ``MaxwellViscoelastic``; first order in the step).
SCHEMES = ("backward_euler", "exponential")


class ViscoState(NamedTuple):
    """The history of a viscoelastic surface after a step.

    time : s; w : (ny, nx) mm, the surface displacement (into the solid, mean 0);
    h : (K, ny, nx) mm, the internal variables ``h_k = ∫ exp(-(t-s)/t_k) dw(s)``;
    pressure : (ny, nx) MPa, the last pressure (the next solve's warm start).
    """

    time: float
    w: np.ndarray
    h: np.ndarray
    pressure: np.ndarray


def initial_state(surface: BemSurface, prony: Prony) -> ViscoState:
    """The undisturbed surface at ``t = 0``: no displacement, no history, no pressure."""
    ny, nx = surface.shape
    return ViscoState(0.0, np.zeros((ny, nx)), np.zeros((prony.E.size, ny, nx)),
                      np.zeros((ny, nx)))


def _coefficients(prony: Prony, dt: float, scheme: str):
    """``(a_k, b_k)`` of ``h_k <- a_k h_k + b_k Δw`` over a step ``dt`` (s, >= 0)."""
    if scheme == "backward_euler":
        g = prony.t / (prony.t + dt)
        return g, g
    if scheme == "exponential":
        x = dt / prony.t
        b = np.where(x > 1e-8, -np.expm1(-x) / np.where(x > 1e-8, x, 1.0), 1.0 - 0.5 * x)
        return np.exp(-x), b
    raise InputError(f"{scheme!r} is not a scheme; allowed: {', '.join(SCHEMES)}",
                     key="scheme")


def effective_modulus(prony: Prony, dt: float, scheme: str = "exponential") -> float:
    """The step's modulus ``E_eff = E_inf + Σ_k E_k b_k`` (MPa).

    ``b_k = t_k/(t_k + dt)`` (backward Euler) or ``t_k (1 - e^{-dt/t_k})/dt`` (exponential);
    ``E_eff`` falls from the glassy ``E_inf + Σ E_k`` at ``dt = 0`` to ``E_inf`` as
    ``dt -> inf``.
    """
    _, b = _coefficients(prony, float(dt), scheme)
    return float(prony.E_inf + np.dot(prony.E, b))


def step_normal(surface: BemSurface, prony: Prony, state: ViscoState, fn: float, dt: float,
                tol: float = 1e-8, scheme: str = "exponential",
                options: NormalOptions | None = None) -> tuple[NormalSolution, ViscoState]:
    """One time step of the viscoelastic normal contact under the mean pressure ``fn``.

    Parameters
    ----------
    surface : BemSurface
        The map; its ``E`` only scales the influence coefficients (the moduli are the
        ``prony``'s, whose ``E_inf`` is ``material.E``).
    prony : Prony
        The relaxation modulus.
    state : ViscoState
        The history at the step's start (:func:`initial_state` at ``t = 0``).
    fn : float
        Mean pressure at the step's end, MPa (> 0).
    dt : float
        The step, s (>= 0; ``0`` is an instantaneous, glassy, load change).
    tol : float
        The normal solve's tolerance (:func:`~.normal.solve_normal`).
    scheme : str
        ``backward_euler`` or ``exponential`` (:data:`SCHEMES`).
    options : NormalOptions, optional
        The normal solver's tuning (None: its defaults).

    Returns
    -------
    solution : NormalSolution
        The step's pressure (mean ``fn``), displacement ``w``, ``d``, ``gap_mean``, ``sr``.
    state : ViscoState
        The history at the step's end.

    Notes
    -----
    Each branch's internal variable advances as ``h_k' = a_k h_k + b_k (w' - w)``:
    backward Euler of ``ḣ_k + h_k/t_k = ẇ`` gives ``a_k = b_k = t_k/(t_k + Δt)``; the
    exponential integration with ``w`` linear in the step gives ``a_k = e^{-Δt/t_k}``,
    ``b_k = t_k (1 - e^{-Δt/t_k})/Δt``.  Then ``K_1 p' = E_eff w' + r`` with
    ``E_eff = E_inf + Σ E_k b_k`` and ``r = Σ_k E_k (a_k h_k - b_k w)``, i.e.

    ``w' = K_{E_eff} p' + w_h``,  ``w_h = -(r - mean r)/E_eff``:

    the elastic problem of modulus ``E_eff`` with the history's displacement ``w_h`` added
    (``solve_normal``'s ``w_extra``; its mean only moves the flat, so it is removed and
    ``w`` keeps mean 0).  The influence coefficients of ``surface`` (modulus ``E_s``) serve
    every step: the solve runs on ``p~ = p E_s/E_eff`` at mean ``fn E_s/E_eff``
    (``K_{E_eff} p = K_{E_s} p~``), and ``p = p~ E_eff/E_s``.  The contact set is the
    moment's; the history is a field over the whole map (docs/model.md §8.7).
    """
    dt = float(dt)
    if not (np.isfinite(dt) and dt >= 0.0):
        raise InputError(f"{dt!r} must be a finite time step >= 0 (s)", key="dt")
    a, b = _coefficients(prony, dt, scheme)
    E_eff = float(prony.E_inf + np.dot(prony.E, b))
    r = np.tensordot(prony.E * a, state.h, axes=1) - float(np.dot(prony.E, b)) * state.w
    w_h = -(r - r.mean()) / E_eff
    ratio = surface.E / E_eff
    p0 = state.pressure if np.any(state.pressure > 0.0) else None
    ns = solve_normal(surface, fn * ratio, tol, p0=p0, w_extra=w_h, options=options)
    p = ns.pressure / ratio
    w = ns.displacement
    h = a[:, None, None] * state.h + b[:, None, None] * (w - state.w)[None]
    sol = ns._replace(pressure=p)
    return sol, ViscoState(state.time + dt, w, h, p)



def slide_on(surface: BemSurface, tstate: TangentialState, normal: NormalSolution, fn: float,
             sx: float, sy: float, tol: float = 1e-8, options: BemOptions | None = None
             ) -> tuple[StepResult, TangentialState]:
    """The Tresca increment to ``s = (sx, sy)`` on the contact set of ``normal``.

    Parameters
    ----------
    surface : BemSurface
    tstate : TangentialState
        The tangential memory at the step's start (:func:`~.tangential.initial_state`).
    normal : NormalSolution
        The normal solution of the moment (:func:`step_normal`'s), at mean pressure ``fn``.
    fn : float
        Its mean pressure, MPa.
    sx, sy : float
        The flat's tangential displacement at the step's end, mm.
    tol : float
        The tangential solve's tolerance.
    options : BemOptions, optional
        The solvers' tuning (None: the defaults); uncoupled only.

    Returns
    -------
    (StepResult, TangentialState)
        ``StepResult.normal_iterations`` is ``normal``'s.

    Notes
    -----
    ``normal`` is handed to :func:`~.tangential.step` as its last solution at this ``fn``,
    which it then takes as it is (an uncoupled increment at an unchanged mean pressure solves
    no normal problem): the Tresca problem runs on the contact set of the moment, with the
    memory rules of docs/model.md §6.3 for points that enter or leave it.  Its compliance is
    the surface's (the relaxed modulus ``E_inf``): the tangential traction has no
    hereditary term (docs/model.md §8.7).
    """
    res, tnew = tangential_step(surface, replace(tstate, normal=normal, fn=float(fn)), fn, sx,
                                sy, tol, options=options)
    return res._replace(normal_iterations=normal.iterations), tnew
