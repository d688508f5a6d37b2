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

The tangential traction obeys the same hereditary law, ``K_1 q(t) = ∫ E(t-s) du_t(s)``
with ``u_t`` the surface's tangential displacement (:class:`ShearState`): a step's tangential
problem is the elastic one of modulus ``E_eff`` with the history's displacement added
(:func:`shear_step`, :class:`Compliance`), solved on the contact of the moment by
:func:`slide_hereditary` (Tresca) or :func:`~.rate_state.slide_junction`.

Public API: :class:`ViscoState`, :func:`initial_state`, :func:`effective_modulus`,
:func:`step_normal`, :func:`slide_on`, :class:`ShearState`, :class:`Compliance`,
:func:`shear_initial`, :func:`shear_step`, :func:`shear_advance`, :func:`scaled_problem`,
:func:`slide_hereditary`,
:data:`SCHEMES`.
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
from .tangential import StepResult, TangentialState, _memory, _warm, commit
from .tangential import step as tangential_step
from .tresca import solve_tresca

__all__ = ["SCHEMES", "ViscoState", "initial_state", "effective_modulus", "step_normal",
           "slide_on", "ShearState", "Compliance", "shear_initial", "shear_step",
           "shear_advance", "scaled_problem", "slide_hereditary"]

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
    the surface's, elastic; with a history of the tangential traction the increment is
    :func:`slide_hereditary` (docs/model.md §8.7).
    """
    res, tnew = tangential_step(surface, replace(tstate, normal=normal, fn=float(fn)), fn, sx,
                                sy, tol, options=options)
    return res._replace(normal_iterations=normal.iterations), tnew


class ShearState(NamedTuple):
    """The tangential history of a viscoelastic surface: ``w`` (2, ny, nx) mm, the surface's
    tangential displacement (mean 0 per component); ``h`` (K, 2, ny, nx) mm, the internal
    variables ``h_k = ∫ exp(-(t-s)/t_k) dw(s)``."""

    w: np.ndarray
    h: np.ndarray


class Compliance(NamedTuple):
    """The tangential compliance of one step: ``K_eff = K_s / rho`` (``K_s`` the surface's,
    modulus ``E_s``; ``rho = E_eff/E_s``) and the history's displacement ``shift``
    (2, ny, nx) mm, so that ``u_t = K_eff q + shift`` (:func:`shear_step`); ``coefficients``
    the step's ``(a_k, b_k)`` (:func:`shear_advance`)."""

    rho: float
    shift: np.ndarray
    coefficients: tuple


def shear_initial(surface: BemSurface, prony: Prony) -> ShearState:
    """No tangential displacement, no history."""
    ny, nx = surface.shape
    return ShearState(np.zeros((2, ny, nx)), np.zeros((prony.E.size, 2, ny, nx)))


def shear_step(surface: BemSurface, prony: Prony, shear: ShearState, dt: float,
               scheme: str = "exponential") -> Compliance:
    """The tangential compliance of a step ``dt`` (s) from the history ``shear``.

    Notes
    -----
    As :func:`step_normal`: ``h_k' = a_k h_k + b_k (w' - w)`` gives ``K_1 q' = E_eff w' + r``,
    ``r = Σ_k E_k (a_k h_k - b_k w)``, so ``w' = K_{E_eff} q' + shift`` with
    ``shift = -(r - mean r)/E_eff`` (the mean only moves the flat) and
    ``K_{E_eff} = K_s E_s/E_eff``.  At ``dt = 0`` the step is glassy (``E_eff = E_0``).
    """
    a, b = _coefficients(prony, float(dt), scheme)
    E_eff = float(prony.E_inf + np.dot(prony.E, b))
    r = np.tensordot(prony.E * a, shear.h, axes=1) - float(np.dot(prony.E, b)) * shear.w
    shift = -(r - r.mean(axis=(1, 2), keepdims=True)) / E_eff
    return Compliance(E_eff / surface.E, shift, (a, b))


def shear_advance(shear: ShearState, w_new, comp: Compliance) -> ShearState:
    """The history after the step of ``comp`` that ended at the displacement ``w_new``
    (2, ny, nx) mm: ``h_k' = a_k h_k + b_k (w' - w)``."""
    a, b = comp.coefficients
    w_new = np.asarray(w_new, float)
    h = a[:, None, None, None] * shear.h + b[:, None, None, None] * (w_new - shear.w)[None]
    return ShearState(w_new.copy(), h)


def scaled_problem(tstate: TangentialState, on, s, comp: Compliance):
    """``(b, q0)``: the right-hand side and the warm start of an increment to the slide ``s``
    (2,) on the contact set ``on``, posed in ``q~ = q/rho`` on the surface's compliance:
    ``b = s - rel_0 - shift`` (the memory rules of :func:`~.tangential.step`) and the last
    traction with the secant predictor of :func:`~.tangential.step`, over ``rho`` (its
    ``K_s q0`` to be recomputed)."""
    b = s[:, None, None] - _memory(tstate, on) - comp.shift
    q0, _ = _warm(tstate, on, s, tstate.q, False)
    return b, q0 / float(comp.rho)


def slide_hereditary(surface: BemSurface, tstate: TangentialState, normal: NormalSolution,
                     fn: float, s, comp: Compliance, tol: float = 1e-8,
                     options: BemOptions | None = None):
    """The Tresca increment to the slide ``s`` (2,) mm on the contact set of ``normal``, with
    the step's hereditary compliance ``comp`` (:func:`shear_step`).

    Returns
    -------
    (StepResult, TangentialState)
        ``TangentialState.u`` is the surface's whole tangential displacement
        ``K_eff q + shift`` (the next :func:`shear_advance`'s ``w_new``).

    Notes
    -----
    With ``q~ = q/rho`` the step is the elastic Tresca problem of the surface's compliance:
    ``K_s q~ = b - shift`` on the contact (``b = s - rel_0``, the memory rules of
    :func:`~.tangential.step`), ``|q~| <= tau/rho``; then ``q = rho q~`` and
    ``u = K_s q~ + shift`` (:func:`scaled_problem`).  The face CG runs without its
    preconditioner, whose rounds stall on the first sliding step after a hold where plain
    CG converges.
    """
    opt = BemOptions() if options is None else options
    s = np.asarray(s, float).reshape(2)
    on = normal.pressure > 0.0
    b, q0 = scaled_problem(tstate, on, s, comp)
    rho = float(comp.rho)
    ts = solve_tresca(surface.ops, b, on, surface.tau / rho, q0, None, tol,
                      options=replace(opt.tresca, precondition=False))
    q = rho * ts.q
    stick = on & (np.hypot(q[0], q[1]) < surface.tau * (1.0 - 1e-9))
    return commit(tstate, s, normal, float(fn), q, ts.u + comp.shift, stick,
                  (ts.iterations, ts.error, ts.applies, normal.iterations))
