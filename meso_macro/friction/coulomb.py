r"""Coulomb friction with elastic (penalty) stick, the verification baseline (docs/model.md §2.7).

Same signature and state layout (:mod:`meso_macro.friction.state`) as the subloading law::

    fn  = αn max(p, 0)                  (p ≤ 0: open, fn = 0, ft = 0, R = 0)
    ft* = ft_n + αt Δu,  s = |ft*|
    stick  if s ≤ μ fn:   ft = ft*
    slip   otherwise:     ft = μ fn ft*/s

The third state column holds the mobilisation ratio ``R = |ft|/(μ fn)`` in [0, 1] (1 while
slipping), the analogue of the subloading law's normal-sliding ratio.  This law is the limit of
the subloading law for ``r → ∞``, ``b → 0`` with ``τ b = μ``: then ``T(fn) = τ(1 − exp(−b fn))
→ μ fn`` and the plastic correction gives ``R = min(1, R*)`` in one step.

Notes
-----
**Trial / check / correct** as above (a radial return on the circle of radius ``μ fn``).

**Tangent** ``C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)`` with ``n = ft*/s``:

* stick: ``∂ft/∂Δu = αt I``, ``∂ft/∂p = 0``;
* slip: ``∂ft/∂Δu = (μ fn αt/s)(I − n nᵀ)``, ``∂ft/∂p = μ αn n``;
* ``∂fn/∂p = αn`` in contact; open: ``C = 0``.

Units: p, u in mm; fn, ft in MPa; αn, αt in MPa/mm; μ dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from .subloading import _prepare, kernel_outputs, store_point


@dataclass(frozen=True)
class CoulombParams:
    """Parameters of the Coulomb law.

    Parameters
    ----------
    mu : float
        Friction coefficient μ (-), >= 0.
    alpha_n : float
        Normal contact stiffness αn (MPa/mm), > 0.
    alpha_t : float
        Tangential (stick) contact stiffness αt (MPa/mm), > 0.
    """

    mu: float
    alpha_n: float
    alpha_t: float

    def __post_init__(self):
        for name in ("mu", "alpha_n", "alpha_t"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ValueError(f"Coulomb parameter {name}={v!r} is not finite")
            object.__setattr__(self, name, v)
        if self.mu < 0.0:
            raise ValueError(f"Coulomb parameter mu must be >= 0, got {self.mu!r}")
        for name in ("alpha_n", "alpha_t"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"Coulomb parameter {name} must be > 0, got "
                                 f"{getattr(self, name)!r}")

    def array(self) -> np.ndarray:
        """``[μ, αn, αt]`` as float64, the kernels' ``prm`` argument."""
        return np.array([self.mu, self.alpha_n, self.alpha_t], np.float64)

    def kernel_args(self) -> tuple:
        """``(prm,)``: the arguments after ``(p, du, state)`` of :func:`kernel`."""
        return (self.array(),)

    @property
    def fn_range(self):
        """None: the Coulomb law has no tabulated range."""
        return None

    def strength(self, fn):
        """Sliding limit ``μ fn`` (MPa), vectorised."""
        return self.mu * np.maximum(np.asarray(fn, dtype=np.float64), 0.0)

    def as_dict(self) -> dict:
        """The parameters as a plain dict."""
        return asdict(self)


@njit(cache=True, inline="always")
def _point(p, dux, duy, ftx, fty, mu, an, at):
    """``(fn, ft_x, ft_y, R, kind, nx, ny, T, s)``; kind 0 open, 1 stick, 2 slip."""
    if not (p > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0
    fn = an * p
    T = mu * fn
    sx = ftx + at * dux
    sy = fty + at * duy
    s = math.hypot(sx, sy)
    if s <= T:
        R = s / T if T > 0.0 else 0.0
        return fn, sx, sy, R, 1, 0.0, 0.0, T, s
    nx = sx / s
    ny = sy / s
    return fn, T * nx, T * ny, 1.0, 2, nx, ny, T, s


@njit(cache=True, inline="always")
def _update(p, du, state, prm, tangent):
    """The vectorised Coulomb return mapping (see :func:`kernel`)."""
    n = p.shape[0]
    mu, an, at = prm[0], prm[1], prm[2]
    fn, ft, C, ns = kernel_outputs(n, tangent)
    for i in range(n):
        f, fx, fy, R, kind, nx, ny, T, s = _point(p[i], du[i, 0], du[i, 1], state[i, 0],
                                                  state[i, 1], mu, an, at)
        store_point(i, f, fx, fy, R, fn, ft, ns)
        if tangent and kind != 0:
            _tangent(C[i], kind, mu, an, at, nx, ny, T, s)
    return fn, ft, C, ns


@njit(cache=True, inline="always")
def _tangent(Ci, kind, mu, an, at, nx, ny, T, s):
    """Write the 3×3 tangent of one point in contact into ``Ci`` (zeros on entry)."""
    Ci[2, 2] = an
    if kind == 1:
        Ci[0, 0] = at
        Ci[1, 1] = at
    else:
        c = at * T / s
        Ci[0, 0] = c * (1.0 - nx * nx)
        Ci[1, 1] = c * (1.0 - ny * ny)
        Ci[0, 1] = -c * nx * ny
        Ci[1, 0] = -c * nx * ny
        Ci[0, 2] = mu * an * nx
        Ci[1, 2] = mu * an * ny


# Module-level kernels with their own numba cache index each (see friction.subloading).
@njit(cache=True)
def _update_with_tangent(p, du, state, prm):
    """The Coulomb return mapping with the tangent ``C`` (n, 3, 3)."""
    return _update(p, du, state, prm, True)


@njit(cache=True)
def _update_without_tangent(p, du, state, prm):
    """The Coulomb return mapping without the tangent (``C`` is (0, 3, 3))."""
    return _update(p, du, state, prm, False)


_KERNELS = {True: _update_with_tangent, False: _update_without_tangent}


def kernel(tangent: bool = True):
    """The jitted Coulomb return mapping ``k(p, du, state, prm) -> (fn, ft, C, state)``.

    ``prm = [μ, αn, αt]`` (:meth:`CoulombParams.kernel_args`); ``C`` is ``(n, 3, 3)`` with the
    tangent compiled in, ``(0, 3, 3)`` without; shapes as
    :func:`meso_macro.friction.subloading.kernel`.
    """
    return _KERNELS[bool(tangent)]


#: The kernel with the tangent (kept name).
update_kernel = _KERNELS[True]


def update(p, du, state, params, tangent=True):
    """Coulomb return mapping over ``n`` contact points (pure).

    Parameters
    ----------
    p : (n,) array_like
        Normal penetration (mm).
    du : (n, 2) array_like
        Increment of the tangential displacement of the flat relative to the rubber (mm).
    state : (n, 3) array_like
        ``[ft_x, ft_y, R]`` at the start of the step; never modified.
    params : CoulombParams or dict
    tangent : bool
        Whether to compute the consistent tangent.

    Returns
    -------
    fn : (n,) ndarray
    ft : (n, 2) ndarray
    C : (n, 3, 3) ndarray or None
    new_state : (n, 3) ndarray
    """
    if isinstance(params, dict):
        params = CoulombParams(**params)
    if not isinstance(params, CoulombParams):
        raise TypeError("params must be a CoulombParams or a dict of its fields")
    p, du, state = _prepare(p, du, state)
    fn, ft, C, ns = kernel(tangent)(p, du, state, params.array())
    return fn, ft, (C if tangent else None), ns


__all__ = ["CoulombParams", "update", "kernel", "update_kernel"]
