r"""Rate and state: a Dieterich junction with the ageing law, and the law's static–kinetic strength.

Two pure building blocks of friction in time (docs/model.md §8):

**The junction** (``material.junction: rate_state``), the shear strength of one contact,

.. math::  \tau = \tau_0 + a \ln(v/v_0) + b \ln(v_0 \theta / D_c), \qquad
           \dot\theta = 1 - v\theta/D_c  \quad\text{(ageing law)},

with ``θ`` the contact's age (s): the time it has been stuck, renewed over a slip distance
``D_c``.  The logarithm is singular at ``v → 0``; :func:`junction_strength` uses the arcsinh
form (Rice & Ben-Zion 1996),

.. math::  \tau = a\,\mathrm{asinh}\!\left[\frac{v}{2 v_0}\,
           \exp\frac{\tau_0 + b\ln(v_0\theta/D_c)}{a}\right],

which is the log form to a relative ``O((2 v_0/v)^2 e^{-2Ψ/a})`` above ``v_0`` and goes to 0
linearly in ``v`` at rest (a stuck contact carries what its elasticity asks, up to this).

**The law's strength** ``F``: it softens with plastic sliding from a
static ``F_s`` to a kinetic ``F_k`` and recovers at rest (docs/model.md §8.3),

.. math::  \dot F = -\kappa (F/F_k - 1)\,|\dot u^p| + \xi (1 - F/F_s).

:func:`strength_update` integrates it over a step by backward Euler in closed form; its
steady state is exact, ``F_ss(V) = (κV + ξ)/(κV/F_k + ξ/F_s)`` (:func:`steady_strength`).

Units: MPa, mm, s, mm/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class RateState:
    """Junction parameters (``material.rate_state``).

    Attributes
    ----------
    tau0 : float
        Strength at steady sliding at ``v0``, MPa (> 0).
    a, b : float
        Direct and evolution effects, MPa (>= 0).
    v0 : float
        Reference slip speed, mm/s (> 0).
    dc : float
        Critical slip distance, mm (> 0).
    """

    tau0: float
    a: float
    b: float
    v0: float
    dc: float

    @classmethod
    def from_config(cls, section: dict, path=None) -> "RateState":
        """Validate ``material.rate_state`` (every key required, units as the attributes)."""
        out = {}
        for name, positive in (("tau0", True), ("a", False), ("b", False), ("v0", True),
                               ("dc", True)):
            key = f"material.rate_state.{name}"
            if name not in section:
                raise InputError("is required with material.junction: rate_state", path=path,
                                 key=key)
            try:
                x = float(section[name])
            except (TypeError, ValueError):
                raise InputError(f"{section[name]!r} must be a number", path=path,
                                 key=key) from None
            ok = math.isfinite(x) and (x > 0.0 if positive else x >= 0.0)
            if not ok:
                raise InputError(f"{x!r} must be finite and {'> 0' if positive else '>= 0'}",
                                 path=path, key=key)
            out[name] = x
        if out["a"] == 0.0:
            raise InputError("a = 0 leaves the junction without a direct effect: the arcsinh "
                             "regularization needs a > 0", path=path, key="material.rate_state.a")
        return cls(**out)

    def steady(self, v) -> np.ndarray:
        """Steady-sliding strength ``τ_ss(v) = τ0 + (a - b) ln(v/v0)`` (log form), MPa."""
        return self.tau0 + (self.a - self.b) * np.log(np.asarray(v, float) / self.v0)

    def theta_steady(self, v) -> np.ndarray:
        """Steady age ``θ_ss = D_c / v``, s."""
        return self.dc / np.asarray(v, float)


def junction_strength(p: RateState, v, theta) -> np.ndarray:
    """The regularized strength at slip speed ``v`` (mm/s, >= 0) and age ``theta`` (s, > 0).

    Returns ``a asinh(v/(2 v0) exp(Ψ/a))`` with ``Ψ = τ0 + b ln(v0 θ/D_c)``, MPa.
    """
    v = np.asarray(v, float)
    psi = p.tau0 + p.b * np.log(p.v0 * np.asarray(theta, float) / p.dc)
    # asinh(x) = ln(x + sqrt(x^2+1)); for large x write it as ln(2x) + ln1p(...) to stay finite
    lx = np.log(np.maximum(v, 1e-300) / (2.0 * p.v0)) + psi / p.a
    big = lx > 20.0
    x = np.exp(np.where(big, 0.0, lx))
    small = np.arcsinh(x)
    large = math.log(2.0) + lx + np.log1p(np.exp(-2.0 * np.where(big, lx, 0.0)) / 4.0)
    return np.where(v > 0.0, p.a * np.where(big, large, small), 0.0)


def age(p: RateState, theta, v, dt: float) -> np.ndarray:
    """The ageing law over a step at constant slip speed ``v`` (mm/s), exactly.

    ``θ(t+dt) = D_c/v + (θ - D_c/v) exp(-v dt/D_c)``; at ``v = 0`` ``θ + dt``.
    """
    theta = np.asarray(theta, float)
    v = np.asarray(v, float)
    x = v * dt / p.dc
    decay = np.exp(-x)
    # θ_ss (1 - e^{-x}) = dt (1 - e^{-x})/x: finite as v -> 0
    grow = np.where(x > 1e-12, -np.expm1(-x) / np.where(x > 1e-12, x, 1.0), 1.0 - 0.5 * x) * dt
    return np.where(v > 0.0, theta * decay + grow, theta + dt)


def velocity_step_strength(p: RateState, v1: float, v2: float, slip) -> np.ndarray:
    """The log-form strength after a step ``v1 → v2`` at slip ``slip`` (mm) past the step.

    At an imposed slip speed the ageing law is linear in ``θ``, so
    ``θ = D_c/v2 + (D_c/v1 - D_c/v2) exp(-slip/D_c)`` and
    ``τ = τ0 + a ln(v2/v0) + b ln(v0 θ/D_c)``: the peak ``τ_ss(v1) + a ln(v2/v1)`` at the
    step, decaying to ``τ_ss(v2)`` over the length ``D_c``.
    """
    s = np.asarray(slip, float)
    theta = p.dc / v2 + (p.dc / v1 - p.dc / v2) * np.exp(-s / p.dc)
    return p.tau0 + p.a * math.log(v2 / p.v0) + p.b * np.log(p.v0 * theta / p.dc)


def steady_strength(F_s: float, F_k: float, kappa: float, xi: float, V) -> np.ndarray:
    """Steady sliding strength of the static–kinetic law at plastic sliding speed ``V``.

    ``F_ss(V) = (κV + ξ)/(κV/F_k + ξ/F_s)``: ``F_s`` at rest, ``F_k`` as ``V → ∞``.
    """
    V = np.asarray(V, float)
    return (kappa * V + xi) / (kappa * V / F_k + xi / F_s)


def strength_update(F: float, F_s: float, F_k: float, kappa: float, xi: float,
                    dlam: float, dt: float) -> tuple[float, float]:
    """Backward Euler of ``Ḟ = -κ(F/F_k - 1)|u̇^p| + ξ(1 - F/F_s)`` over one step.

    Parameters
    ----------
    F : float
        Strength at the step's start, MPa.
    F_s, F_k : float
        Static and kinetic strengths, MPa (> 0).
    kappa : float
        Softening per unit plastic slip, MPa/mm (>= 0).
    xi : float
        Recovery rate, MPa/s (>= 0).
    dlam : float
        The plastic slip of the step, mm (>= 0).
    dt : float
        The step, s (>= 0).

    Returns
    -------
    F_new : float
        ``(F + ξ dt + κ Δλ) / (1 + ξ dt/F_s + κ Δλ/F_k)``, MPa.
    dF_ddlam : float
        ``∂F_new/∂Δλ`` (the consistent tangent's extra term), MPa/mm.

    Notes
    -----
    The update is linear in ``F_new`` and solved in closed form, so it is unconditionally
    stable; at ``Δλ = V dt`` its fixed point is :func:`steady_strength` exactly, and with
    ``κ = ξ = 0`` ``F`` stays what it was.
    """
    num = F + xi * dt + kappa * dlam
    den = 1.0 + xi * dt / F_s + kappa * dlam / F_k
    F_new = num / den
    return F_new, (kappa - F_new * kappa / F_k) / den
