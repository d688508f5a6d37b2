"""Closed forms of the subloading-friction law under monotone sliding (docs/model.md §2).

Constant ``fn``, monotone ``u`` from the virgin state, continuous time: the displacement
``u(R)`` at which the law reaches ``R``, the plastic slip ``r λ(R)`` and the rigid-limit
``R(u)``.  The tests check the return mapping against them.
"""

from __future__ import annotations

import math

import numpy as np

from .params import EVOLUTION, _as_params

_HALF_PI = 0.5 * math.pi


def closed_form_u(R, fn, params):
    """Sliding displacement ``u`` at which the continuous-time law reaches ``R`` (closed form).

    Constant ``fn > 0``, monotone sliding in one direction from the virgin state.  From
    ``T dR = d|ft| = αt (du − dλ)`` and ``dλ = dR/U(R)``:

    * cot: ``u(R) = T R/αt − (2/(π r)) ln cos(π R/2)``; for ``αt → ∞``,
      ``cos(π R/2) = exp(−π r u/2)``.
    * log: ``u(R) = T R/αt − Ei(ln R)/r`` (``Ei`` the exponential integral;
      ``−Ei(ln R) = ∫₀ᴿ dx/(−ln x)``).

    Parameters
    ----------
    R : array_like
        Normal-sliding ratio(s) in [0, 1).
    fn : float
        Normal stress (MPa).
    params : SubloadingParams or dict

    Returns
    -------
    numpy.ndarray
        ``u`` (mm), same shape as ``R``.  Holds for every form with ``T = T(fn)`` and
        ``αt = αt(fn)`` at the constant ``fn``.
    """
    prm = _as_params(params)
    R = np.asarray(R, dtype=np.float64)
    T = float(prm.strength(fn))
    return T * R / float(prm.stiffness_at(fn)) + plastic_slip(R, prm.evolution) / prm.r


def plastic_slip(R, evolution="cot"):
    """``r λ(R)``: the plastic sliding needed to reach ``R`` from 0, times ``r``.

    ``λ(R) = ∫₀ᴿ dR'/U(R')``; ``r λ = −(2/π) ln cos(π R/2)`` (cot) or ``−Ei(ln R)`` (log).

    Parameters
    ----------
    R : array_like
        In [0, 1).
    evolution : {"cot", "log"}

    Returns
    -------
    numpy.ndarray
        Dimensionless, same shape as ``R``.
    """
    from scipy.special import expi

    R = np.asarray(R, dtype=np.float64)
    if evolution == "cot":
        return -(2.0 / math.pi) * np.log(np.cos(_HALF_PI * R))
    if evolution == "log":
        pos = R > 0.0
        return np.where(pos, -expi(np.log(np.where(pos, R, 0.5))), 0.0)
    raise ValueError(f"evolution must be one of {', '.join(EVOLUTION)}, got {evolution!r}")


def closed_form_R_rigid(u, r):
    """``R(u)`` of the cot law for ``αt → ∞``, constant fn, monotone u (docs/model.md §2).

    ``cos(π R/2) = exp(−π r u/2)``, i.e. ``R = (2/π) arccos(exp(−π r u/2))``.

    Parameters
    ----------
    u : array_like
        Sliding displacement from the virgin state (mm), ≥ 0.
    r : float
        Microscopic-sliding parameter (1/mm).

    Returns
    -------
    numpy.ndarray
    """
    u = np.asarray(u, dtype=np.float64)
    return (2.0 / math.pi) * np.arccos(np.exp(-_HALF_PI * r * u))



__all__ = ["closed_form_u", "closed_form_R_rigid", "plastic_slip"]
