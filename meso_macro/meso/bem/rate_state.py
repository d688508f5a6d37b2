r"""The rate-and-state junction on the BEM surface: one increment's traction field
(docs/model.md §8.8).

With ``material.junction: rate_state`` every contact point (pixel) of the BEM surface is a
Dieterich junction with the ageing law (:mod:`meso_macro.friction.rate_state`): its traction
``q_i`` (MPa) and its slip increment ``Δs_i`` (mm, the residual ``b - K_t q`` of the
Tresca problem, :mod:`.tresca`) are parallel, and

.. math::  |q_i| = \tau(|Δs_i|/Δt,\ θ_i^{new}(|Δs_i|)),

the arcsinh-regularized strength at the point's own slip rate, ``θ_i^{new}`` its age after the
ageing law over the step at that constant rate (the relation GW's asperities obey with
``A_i = 1``, :func:`meso_macro.meso.junction.slip_step`).  ``θ_i`` is the age of the contact
at that pixel: set to ``D_c/v0`` when the pixel enters the contact, and carried while it stays.
A loaded point always slips a little (the strength vanishes at rest): creep.

The relation ``Δs_i(q_i)`` is monotone, the gradient of a convex potential ``Φ_i(q_i)``, so
the increment minimizes ``½ q·K_t q - b·q + Σ_i Φ_i(q_i)`` over the contact set: a smooth
elastic part and a separable, very steep one (``Δs ∝ e^{|q|/a}``).  :func:`solve_junction`
minimizes it by accelerated proximal gradients (FISTA with backtracking and adaptive
restart); the proximal step of ``Φ_i`` is the asperity's scalar equation above with
``k_e`` the step's stiffness, so the steepness is handled exactly at each point and the
iteration count depends on the elastic operator only.

Public API: :class:`JunctionStep`, :class:`JunctionSolution`, :func:`solve_junction`,
:func:`slide_junction`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ...errors import NumericalError
from ...friction.rate_state import RateState, age
from ..junction import slip_root
from .normal import NormalSolution
from .options import JunctionOptions
from .surface import BemSurface
from .tangential import StepResult, TangentialState, _memory, _warm, commit
from .tresca import solve_tresca
from .viscoelastic import scaled_problem

__all__ = ["JunctionStep", "JunctionSolution", "solve_junction", "slide_junction",
           "STICK_RATE"]

#: A point whose slip rate is below this share of the flat's speed is drawn as stuck.
STICK_RATE = 1e-2


class JunctionStep(NamedTuple):
    """The junctions' side of one increment: ``rs`` the :class:`RateState`, ``theta``
    (ny, nx) the ages at the step's start (s, > 0 on the contact set), ``dt`` the step (s;
    0: instantaneous, no slip), ``rest`` seconds of further ageing after it at the slip
    rate of the step (a capped slide, :func:`~.history.slide_cut`; 0: none) and
    ``compliance`` the step's hereditary tangential compliance
    (:class:`~.viscoelastic.Compliance`; None: the surface's elastic one)."""

    rs: RateState
    theta: np.ndarray
    dt: float
    rest: float = 0.0
    compliance: object = None


class JunctionSolution(NamedTuple):
    """One increment: ``q``, ``u = K_t q`` (2, ny, nx) MPa, mm; ``slip`` (ny, nx) mm, the
    magnitude of the slip increment; ``theta`` (ny, nx) s, the age at the step's end (the
    input's off the contact set); iterations, error, applies (of ``K_t``); ``norm`` the
    estimate of ``|K_t|`` on the set it ended with (mm/MPa; None: a stick solve)."""

    q: np.ndarray
    u: np.ndarray
    slip: np.ndarray
    theta: np.ndarray
    iterations: int
    error: float
    applies: int
    norm: float | None = None


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _prox(z, on, ke, A, dt, theta, ylog, tau0, a, b, v0, dc):
    """The proximal step of the junction potentials at ``z`` (2, ny, nx): per contact point
    ``|x| = |z| - ke Δs = A τ(Δs/dt, θ_new(Δs))``, ``x ∥ z`` (``A``: the strength's factor in
    the solved traction's units).  Returns ``(x, Δs, θ_new)``; ``ylog`` (ny, nx), the
    points' last ``ln Δs`` (their Newton's first guess), is updated."""
    ny, nx = on.shape
    x = np.zeros_like(z)
    ds = np.zeros(on.shape)
    th = theta.copy()
    for i in prange(ny):
        for j in range(nx):
            if not on[i, j]:
                continue
            n = np.sqrt(z[0, i, j] ** 2 + z[1, i, j] ** 2)
            if not n > 0.0:
                th[i, j] = theta[i, j] + dt
                continue
            s, tau, t = slip_root(ylog[i, j], n, ke, A, dt, theta[i, j], tau0, a, b, v0, dc)
            ylog[i, j] = np.log(s)
            f = A * tau / n
            x[0, i, j], x[1, i, j] = z[0, i, j] * f, z[1, i, j] * f
            ds[i, j], th[i, j] = s, t
    return x, ds, th


def _estimate_norm(ops, on, iters: int) -> float:
    """The largest eigenvalue of ``K_t`` restricted to ``on`` by ``iters`` steps of the power
    iteration (mm/MPa), from below: a start for the backtracking, which raises it where it is
    short."""
    rng = np.random.default_rng(0)
    v = np.where(on, rng.standard_normal((2,) + on.shape), 0.0)
    lam = 0.0
    for _ in range(iters):
        n = float(np.sqrt(np.sum(v * v)))
        if n == 0.0:
            return float(ops.tangential_norm)
        v /= n
        w = np.where(on, ops.tangential_stack(v, False), 0.0)
        lam = float(np.sum(v * w))
        v = w
    return lam


def solve_junction(ops, b, on, step: JunctionStep, warm=None, tol: float = 1e-8,
                   options: JunctionOptions | None = None, norm: float | None = None
                   ) -> JunctionSolution:
    """Tractions of one increment of the rate-and-state contact on the contact set ``on``.

    Parameters
    ----------
    ops : Influence
    b : ndarray (2, ny, nx)
        ``s - rel_0`` (as :func:`~.tresca.solve_tresca`), mm.
    on : ndarray (ny, nx) of bool
    step : JunctionStep
        The junctions, their ages and the step ``dt`` (``0``: an instantaneous step, no slip:
        the stick solve); ``rest`` is not read here.  With a ``compliance`` the solve is in
        the scaled traction ``q/rho`` of the surface's compliance (``b`` already shifted,
        :func:`slide_junction`), the strength scaled by ``1/rho``.
    warm : tuple, optional
        ``(q0, u0)`` (2, ny, nx): a warm start and ``K_t q0`` (``u0`` None: computed).
    tol : float
        On ``eps`` (Notes).
    options : JunctionOptions, optional
        The iteration limit and the power iteration (None: the defaults).
    norm : float, optional
        A first estimate of the largest eigenvalue of ``K_t`` on ``on`` (mm/MPa; None: a
        power iteration).

    Returns
    -------
    JunctionSolution

    Raises
    ------
    NumericalError
        Non-finite values or ``eps > tol`` after ``max_iter`` iterations.

    Notes
    -----
    FISTA on ``f(q) + Σ Φ_i(q_i)``, ``f = ½ q·K_t q - b·q``, ``∇f = -r = K_t q - b``:

    1. *Trial.*  ``y = x_k + β_k (x_k - x_{k-1})`` (momentum ``β_k = (t_{k-1} - 1)/t_k``,
       ``t_k = (1 + √(1 + 4 t_{k-1}²))/2``), ``K_t y`` by linearity;
       ``z = y + (b - K_t y)/L``, ``L`` the estimate of ``|K_t|`` on the set (``norm``,
       else a power iteration of 12 applications).
    2. *Correct.*  ``x_{k+1} = prox(z)``: per point the scalar root of
       ``|z_i| - Δs_i/L = τ(Δs_i/Δt, θ_new(Δs_i))`` (bracketed Newton in ``ln Δs_i``,
       :func:`meso_macro.meso.junction.slip_root`, started from the point's last root),
       ``x_i = τ z_i/|z_i|``.
    3. *Check.*  One application gives ``K_t x_{k+1}``.  Backtracking: with
       ``d = x_{k+1} - y``, ``d·K_t d > L |d|²`` doubles ``L`` and redoes the step from
       ``y``.  Restart: ``d·(x_{k+1} - x_k) < 0`` (the step against the momentum) sets
       ``t = 1``.
    4. *Stop* at ``eps = L |x - prox(x + r/L)| / |b_I| < tol``, the fixed-point residual of the
       proximal map at ``x`` (zero exactly at the solution; a displacement relative to
       ``b``, the measure of :func:`~.tresca.solve_tresca`).  The slip and the ages are the
       ones of that last proximal step, at the converged traction.

    ``dt = 0`` solves full stick (:func:`~.tresca.solve_tresca` with an infinite bound); the
    ages are kept.
    """
    opt = JunctionOptions() if options is None else options
    rs, dt = step.rs, float(step.dt)
    q0, u0 = (None, None) if warm is None else warm
    if not dt > 0.0:
        ts = solve_tresca(ops, b, on, np.inf, q0, u0, tol)
        return JunctionSolution(ts.q, ts.u, np.zeros(on.shape),
                                np.asarray(step.theta, float).copy(), ts.iterations, ts.error,
                                ts.applies)
    max_iter = int(opt.max_iter)
    A = 1.0 if step.compliance is None else 1.0 / float(step.compliance.rho)
    theta = np.ascontiguousarray(np.where(on, step.theta, 1.0), dtype=np.float64)
    par = (rs.tau0, rs.a, rs.b, rs.v0, rs.dc)
    bn = float(np.sqrt(np.sum(b[:, on] ** 2)))
    bn = bn if bn > 0.0 else 1.0
    x = np.zeros_like(b) if q0 is None else np.where(on, q0, 0.0)
    applies = 0
    if u0 is None or q0 is None:
        ux, applies = ops.tangential_stack(x, False), 1
    else:
        ux = np.asarray(u0, float)
    L = _estimate_norm(ops, on, opt.power_iterations) if norm is None else float(norm)
    applies += 0 if norm is not None else opt.power_iterations
    L = max(L, 1e-300)
    ylog = np.full(on.shape, np.nan)
    xp, up = x, ux
    t = 1.0
    err = np.inf
    for k in range(1, max_iter + 1):
        tn = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        beta = (t - 1.0) / tn
        y = x + beta * (x - xp)
        uy = ux + beta * (ux - up)
        while True:
            z = np.ascontiguousarray(np.where(on, y + (b - uy) / L, 0.0))
            xn, _, _ = _prox(z, on, 1.0 / L, A, dt, theta, ylog, *par)
            un = ops.tangential_stack(xn, False)
            applies += 1
            d = xn - y
            dd = float(np.sum(d * d))
            if float(np.sum(d * (un - uy))) <= L * dd * (1.0 + 1e-12) or dd == 0.0:
                break
            L *= 2.0
        if not np.isfinite(dd):
            raise NumericalError(f"rate-and-state BEM solve: non-finite values at iteration {k}")
        restart = float(np.sum(d * (xn - x))) < 0.0
        xp, up, x, ux = x, ux, xn, un
        t = 1.0 if restart else tn
        if L * np.sqrt(dd) / bn < tol:                  # the step's gradient map is small:
            z = np.ascontiguousarray(np.where(on, x + (b - ux) / L, 0.0))   # check at x
            xc, slip, th = _prox(z, on, 1.0 / L, A, dt, theta, ylog, *par)
            err = L * float(np.sqrt(np.sum((x - xc) ** 2))) / bn
            if err < tol:
                return JunctionSolution(x, ux, slip, np.where(on, th, theta), k, err, applies,
                                        L)
    raise NumericalError(f"rate-and-state BEM solve: error {err:.3g} > tol {tol:g} after "
                         f"{max_iter} iterations")


def slide_junction(surface: BemSurface, tstate: TangentialState, normal: NormalSolution,
                   fn: float, s, step: JunctionStep, tol: float = 1e-8,
                   options: JunctionOptions | None = None):
    """The rate-and-state increment to the flat's slide ``s`` (2,) mm on the contact set of
    ``normal`` (the normal solution of the moment at mean pressure ``fn``).

    Parameters
    ----------
    surface : BemSurface
    tstate : TangentialState
        The tangential memory at the step's start (:func:`~.tangential.initial_state`).
    normal : NormalSolution
    fn : float
        MPa.
    s : array_like (2,)
        The flat's tangential displacement at the step's end, mm.
    step : JunctionStep
        The junctions, the ages at the step's start (read on the points that stay in
        contact), the step ``dt`` (> 0 when the flat moves) and the ``rest`` of ageing after
        it.
    tol, options
        :func:`solve_junction`'s.

    Returns
    -------
    (StepResult, TangentialState, theta)
        ``StepResult.stick``: the contact points slipping at less than :data:`STICK_RATE` of
        the flat's increment over the step (all of them when it rests); ``theta`` (ny, nx)
        the ages at the step's end (after ``rest``), ``D_c/v0`` off the contact.

    Notes
    -----
    The memory rules are the Tresca increment's (docs/model.md §6.3,
    :func:`~.tangential.step`): points that stay keep ``rel_0`` and their age, points that
    enter stick where they are and start at ``θ = D_c/v0``, points that leave release ``q``.
    With ``step.compliance`` (a viscoelastic rubber) the increment is solved in ``q/rho``
    on ``b - shift`` (:func:`~.viscoelastic.scaled_problem`) and
    ``TangentialState.u`` is the whole tangential displacement ``K_eff q + shift``.
    """
    rs, dt = step.rs, float(step.dt)
    s = np.asarray(s, float).reshape(2)
    on = normal.pressure > 0.0
    fresh = rs.dc / rs.v0
    th0 = np.where(on & tstate.contact, step.theta, fresh)
    comp = step.compliance
    if comp is None:
        b = s[:, None, None] - _memory(tstate, on)
        warm = _warm(tstate, on, s, tstate.q, False)
    else:
        b, q0 = scaled_problem(tstate, on, s, comp)
        warm = (q0, None)
    norm = tstate.norm if np.array_equal(on, tstate.contact) else None
    sol = solve_junction(surface.ops, b, on, step._replace(theta=th0), warm, tol,
                         options=options, norm=norm)
    ds = float(np.hypot(*(s - tstate.s)))
    stick = on & ((sol.slip <= STICK_RATE * ds) if ds > 0.0 else True)
    q, u = (sol.q, sol.u) if comp is None else (comp.rho * sol.q, sol.u + comp.shift)
    res, new = commit(tstate, s, normal, float(fn), q, u, stick,
                      (sol.iterations, sol.error, sol.applies, normal.iterations))
    new = replace(new, norm=sol.norm if sol.norm is not None else norm)
    th = sol.theta
    if step.rest > 0.0:
        v = sol.slip / dt if dt > 0.0 else np.zeros(on.shape)
        th = age(rs, th, v, step.rest)
    return res, new, np.where(on, th, fresh)
