r"""Linear viscoelastic rubber: a Prony series, its creep compliance, and viscoelastic Hertz.

The relaxation modulus is a generalized Maxwell model (docs/model.md §8.1),

.. math::  E(t) = E_\infty + \sum_k E_k \, e^{-t/t_k},

with ``E_inf`` the relaxed modulus (``material.E``) and the terms ``material.viscoelastic``
``[[E_k, t_k], …]`` (MPa, s).  Poisson's ratio is taken constant, so every contact modulus
(``E*``, ``G*``) relaxes with the same function.

This module is arrays in, arrays out:

- :class:`Prony` holds the series and evaluates ``E(t)`` and the creep compliance ``D(t)``
  (``∫ E(t-s) dD(s) = 1``), itself a sum of exponentials with the *retardation* times;
- :func:`hereditary_step` advances the Prony internal variables of a hereditary integral
  ``σ(t) = ∫ E(t-s) dg(s)`` over one time step with ``g`` linear in the step (exact for
  piecewise-linear ``g``; the scheme of Bugnicourt et al. 2017 is its backward-Euler cousin);
- :func:`lee_radok_radius` is the closed form of a Hertzian contact under a step load held
  (Lee & Radok 1960), the reference of the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Prony:
    """A relaxation modulus ``E(t) = E_inf + Σ E_k exp(-t/t_k)``.

    Attributes
    ----------
    E_inf : float
        Relaxed (long-time) modulus, MPa (> 0).
    E : ndarray, shape (K,)
        Prony moduli, MPa (> 0).
    t : ndarray, shape (K,)
        Relaxation times, s (> 0, distinct).
    """

    E_inf: float
    E: np.ndarray
    t: np.ndarray

    @classmethod
    def from_config(cls, E_inf: float, terms, path=None) -> "Prony":
        """Validate ``material.viscoelastic`` (``[[E_k, t_k], …]``, MPa and s).

        Raises
        ------
        InputError
            A term that is not two finite positive numbers, or two equal times.
        """
        key = "material.viscoelastic"
        arr = np.asarray(terms if terms is not None else [], dtype=object)
        try:
            a = np.asarray(terms if terms is not None else [], dtype=float).reshape(-1, 2)
        except (TypeError, ValueError):
            raise InputError(f"{arr.tolist()!r} must be a list of [E_k, t_k] pairs (MPa, s)",
                             path=path, key=key) from None
        if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
            raise InputError("every Prony term [E_k, t_k] needs E_k > 0 MPa and t_k > 0 s, "
                             f"finite; got {a.tolist()}", path=path, key=key)
        if np.unique(a[:, 1]).size != a.shape[0]:
            raise InputError(f"the relaxation times t_k must be distinct; got {a[:, 1].tolist()}",
                             path=path, key=key)
        if not (math.isfinite(E_inf) and E_inf > 0.0):
            raise InputError(f"{E_inf!r} must be a finite number > 0 (MPa)", path=path,
                             key="material.E")
        order = np.argsort(a[:, 1])
        return cls(float(E_inf), a[order, 0].copy(), a[order, 1].copy())

    @property
    def E0(self) -> float:
        """Instantaneous (glassy) modulus ``E_inf + Σ E_k``, MPa."""
        return float(self.E_inf + self.E.sum())

    def relaxation(self, t) -> np.ndarray:
        """``E(t)``, MPa, at times ``t`` (s, any shape, >= 0)."""
        t = np.asarray(t, dtype=float)
        return self.E_inf + np.sum(self.E * np.exp(-t[..., None] / self.t), axis=-1)

    def retardation(self) -> tuple[np.ndarray, np.ndarray]:
        """The creep compliance as ``D(t) = 1/E_inf - Σ_j c_j exp(-t/λ_j)``.

        Returns
        -------
        lam : ndarray, shape (K,)
            Retardation times λ_j, s (each above the matching relaxation time).
        c : ndarray, shape (K,)
            Their weights, 1/MPa (> 0, summing to ``1/E_inf - 1/E0``).

        Notes
        -----
        In Laplace space ``s Ē(s) = E_inf + Σ E_k s/(s + 1/t_k) =: Ẽ(s)`` and
        ``D̄(s) = 1/(s Ẽ(s))``.  ``Ẽ`` rises between its poles ``-1/t_k``, so it has exactly
        one root ``s_j`` in each interval ``(-1/t_{j}, -1/t_{j+1})`` and one in
        ``(-1/t_K, 0)`` (times sorted ascending; found by bisection to machine precision).
        The residues give ``D(t) = 1/E_inf + Σ_j e^{s_j t}/(s_j Ẽ'(s_j))``.
        """
        poles = -1.0 / self.t                       # ascending times: poles descending in s
        poles = np.sort(poles)                      # ascending s: -1/t_1 < … < -1/t_K
        bounds = np.r_[poles, 0.0]

        def Et(s):
            return self.E_inf + np.sum(self.E * s / (s + 1.0 / self.t))

        roots = []
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            a, b = lo, hi
            span = b - a
            a, b = a + 1e-15 * span, b - 1e-15 * span
            for _ in range(200):
                m = 0.5 * (a + b)
                if Et(m) > 0.0:
                    b = m
                else:
                    a = m
                if b - a <= 4e-16 * max(abs(a), abs(b)):
                    break
            roots.append(0.5 * (a + b))
        s = np.asarray(roots)
        dEt = np.array([np.sum(self.E * (1.0 / self.t) / (sj + 1.0 / self.t) ** 2) for sj in s])
        c = -1.0 / (s * dEt)                        # s < 0, dEt > 0: c > 0
        return -1.0 / s, c

    def creep(self, t) -> np.ndarray:
        """The creep compliance ``D(t)``, 1/MPa, at times ``t`` (s, >= 0)."""
        lam, c = self.retardation()
        t = np.asarray(t, dtype=float)
        return 1.0 / self.E_inf - np.sum(c * np.exp(-t[..., None] / lam), axis=-1)


def hereditary_step(prony: Prony, h, dg, dt: float):
    """Advance ``h_k = ∫ exp(-(t-s)/t_k) dg(s)`` over one step with ``g`` linear in it.

    Parameters
    ----------
    prony : Prony
    h : ndarray, shape (..., K)
        The internal variables at the step's start.
    dg : ndarray, shape (...)
        The increment of ``g`` over the step.
    dt : float
        The step, s (>= 0).

    Returns
    -------
    h_new : ndarray, shape (..., K)
    w : ndarray, shape (K,)
        ``∂h_new/∂dg``: the weights ``t_k (1 - e^{-dt/t_k}) / dt`` (1 at ``dt = 0``).

    Notes
    -----
    ``σ(t) = E_inf g(t) + Σ_k E_k h_k(t)``.  Over a step with ``ġ = dg/dt`` constant,
    ``h_k(t+dt) = e^{-dt/t_k} h_k(t) + ġ t_k (1 - e^{-dt/t_k})``: exact for piecewise-linear
    ``g``, second order in ``dt`` otherwise.  ``dt = 0`` is an instantaneous (glassy) jump.
    """
    decay = np.exp(-dt / prony.t)
    x = dt / prony.t
    w = np.where(x > 1e-8, -np.expm1(-x) / np.where(x > 1e-8, x, 1.0), 1.0 - 0.5 * x)
    h = np.asarray(h, dtype=float)
    return decay * h + np.asarray(dg, dtype=float)[..., None] * w, w


def lee_radok_radius(prony: Prony, F: float, beta: float, nu: float, t) -> np.ndarray:
    """Contact radius of a sphere (tip radius ``beta``) under a step load ``F`` held.

    ``a(t)^3 = (3/4) F beta (1 - nu^2) D(t)`` (Lee & Radok 1960; the contact radius does not
    decrease under a held load).  Units: N, mm, s; returns mm.
    """
    return np.cbrt(0.75 * F * beta * (1.0 - nu * nu) * prony.creep(t))


def hertz_under_load(prony: Prony, beta: float, nu: float, time, F) -> np.ndarray:
    """Contact radius of a viscoelastic sphere driven by the load history ``F(t)``.

    Parameters
    ----------
    prony : Prony
    beta : float
        Tip radius, mm.
    nu : float
        Poisson's ratio (constant).
    time : ndarray, shape (T,)
        Non-decreasing times, s; a repeated time is an instantaneous (glassy) jump.
    F : ndarray, shape (T,)
        Normal load, N (>= 0), with a contact radius that does not recede.

    Returns
    -------
    a : ndarray, shape (T,)
        Contact radius, mm.

    Notes
    -----
    Lee–Radok: with ``g = δ^{3/2}`` (``δ`` the approach) the load is the hereditary integral
    ``F(t) = c ∫ E(t-s) dg(s)``, ``c = 4 √β / (3 (1 - ν²))``, i.e.
    ``F/c = E_inf g + Σ_k E_k h_k``.  Each step (:func:`hereditary_step`, ``g`` linear in the
    step) is linear in the new ``g``:

    ``g_{n+1} = (F_{n+1}/c - Σ E_k e^{-Δt/t_k} h_k + Σ E_k w_k g_n) / (E_inf + Σ E_k w_k)``,

    and ``a = √(β δ)``.  Valid while ``a`` does not decrease (no Ting correction).
    """
    time, F = np.asarray(time, float), np.asarray(F, float)
    c = 4.0 * math.sqrt(beta) / (3.0 * (1.0 - nu * nu))
    h = np.zeros(prony.E.size)
    g = 0.0
    a = np.zeros(time.size)
    t_prev = time[0]
    for n in range(time.size):
        dt = time[n] - t_prev
        decay = np.exp(-dt / prony.t)
        _, w = hereditary_step(prony, h, 0.0, dt)
        g_new = (F[n] / c - np.dot(prony.E, decay * h) + np.dot(prony.E, w) * g) / (
            prony.E_inf + np.dot(prony.E, w))
        h, _ = hereditary_step(prony, h, g_new - g, dt)
        g, t_prev = g_new, time[n]
        a[n] = math.sqrt(beta * max(g, 0.0) ** (2.0 / 3.0))
    return a
