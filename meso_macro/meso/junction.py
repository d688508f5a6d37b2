"""One step of a rate-and-state asperity junction: the slip, the stress and the new age
(docs/model.md §8.8; the law and its closed forms: :mod:`meso_macro.friction.rate_state`).

Compiled scalar functions called per asperity by :mod:`.kernel_time`.  Units: MPa, mm, s, N.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Most Newton iterations of :func:`slip_step` (bracketed, with bisection).
JUNCTION_ITER = 100


@njit(cache=True, error_model="numpy")
def _lnsinh(x):
    """``ln sinh x`` for ``x > 0``: ``x - ln 2`` beyond ``x = 20`` (relative error below
    ``e^{-40}``)."""
    if x > 20.0:
        return x - 0.6931471805599453
    return math.log(math.sinh(x))


@njit(cache=True, error_model="numpy")
def _aged(theta, ds, dt, dc):
    """``(θ_new, dθ_new/dΔs)``: the ageing law over a step at constant slip rate ``Δs/dt``,
    exactly: ``θ e^{-x} + dt (1 - e^{-x})/x``, ``x = Δs/D_c``."""
    x = ds / dc
    em = math.expm1(-x)
    e = em + 1.0
    if x > 1e-6:
        f = -em / x
        fp = (x * e + em) / (x * x)
    else:
        f = 1.0 - 0.5 * x + x * x / 6.0
        fp = -0.5 + x / 3.0
    return theta * e + dt * f, -theta * e / dc + dt * fp / dc


@njit(cache=True, error_model="numpy")
def slip_step(qn, ke, A, dt, theta, du, tau0, a, b, v0, dc):
    """The slip ``Δs`` and junction stress ``τ`` of one step of a rate-and-state asperity.

    Solves ``qn - ke Δs = A τ`` with ``τ = a asinh(Δs/(2 v0 dt) e^{Ψ/a})``,
    ``Ψ = τ0 + b ln(v0 θ_new(Δs)/D_c)``: with ``y = ln Δs`` and ``τ(y) = (qn - ke e^y)/A``,
    Newton on ``G(y) = y + Ψ/a - ln(2 v0 dt) - ln sinh(τ(y)/a)`` (increasing, nearly linear for
    a creeping contact, convex for a sliding one), bracketed in ``(ln(qn/ke) - 100,
    ln(qn/ke))`` with bisection when a step leaves the bracket.  Started from the smaller of
    the step's imposed slip ``du`` and the creep slip at ``τ = qn/A``.  Returns
    ``(Δs, τ, θ_new)``.
    """
    c2 = math.log(2.0 * v0 * dt)
    y = c2 + _lnsinh(qn / A / a) - (tau0 + b * math.log(v0 * theta / dc)) / a
    if du > 0.0:
        y = min(y, math.log(du))
    return slip_root(y, qn, ke, A, dt, theta, tau0, a, b, v0, dc)


@njit(cache=True, error_model="numpy")
def slip_root(y, qn, ke, A, dt, theta, tau0, a, b, v0, dc):
    """:func:`slip_step`'s root from the first guess ``y = ln Δs`` (any value: one outside the
    bracket ``(ln(qn/ke) - 100, ln(qn/ke))`` starts at ``ln(qn/ke) - 0.7``); returns
    ``(Δs, τ, θ_new)``.  The BEM's junction field (:mod:`meso_macro.meso.bem.rate_state`)
    starts it from the point's last slip."""
    c2 = math.log(2.0 * v0 * dt)
    yhi = math.log(qn / ke)
    ylo = yhi - 100.0
    if not ylo < y < yhi:
        y = yhi - 0.7
    for _ in range(JUNCTION_ITER):
        ds = math.exp(y)
        tau = (qn - ke * ds) / A
        if not tau > 0.0:
            yhi = y
            y = 0.5 * (ylo + yhi)
            continue
        th, thp = _aged(theta, ds, dt, dc)
        x = tau / a
        G = y + (tau0 + b * math.log(v0 * th / dc)) / a - c2 - _lnsinh(x)
        if G > 0.0:
            yhi = y
        else:
            ylo = y
        coth = 1.0 / math.tanh(x) if x < 20.0 else 1.0
        dG = 1.0 + (b / a) * (thp / th) * ds + coth / a * ke * ds / A
        step = G / dG if dG > 0.0 else np.inf
        if abs(step) <= 1e-13:                 # converged (before the bracket's test)
            break
        yn = y - step
        if not (ylo < yn < yhi):
            yn = 0.5 * (ylo + yhi)
        y = yn
        if yhi - ylo <= 1e-13:
            break
    ds = math.exp(y)
    tau = (qn - ke * ds) / A
    th, _ = _aged(theta, ds, dt, dc)
    return ds, tau, th
