"""Point driver: run a friction law along prescribed histories ``p(t)`` or ``fn(t)`` and ``u(t)``.

This is what ``fit`` uses and what the tests check against closed forms.  Histories are given
at ``M`` instants; the law is applied by backward Euler from one instant to the next, optionally
with ``substeps`` equal sub-increments per interval (``p`` and ``u`` interpolated linearly), and
the response is reported at the ``M`` instants.  Several independent points can be driven at
once (the loop over steps runs compiled).

Shapes: one point — ``u`` (M,) (sliding along x) or (M, 2), ``p``/``fn`` scalar or (M,);
``n`` points — ``u`` (M, n, 2), ``p``/``fn`` scalar, (M,), (M, n) or (1, n) (constant
per point).

The first instant is reached from ``u0`` (default 0) and the initial state ``state0`` (default
virgin): with ``u[0] = 0`` and the virgin state the first reported point is ``ft = 0``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from . import coulomb as _coul
from . import asperity as _asp
from . import iwan as _iw
from . import state as _st
from . import subloading as _sub
from .laws import Law


class DriveResult(NamedTuple):
    """Response along the history (leading axis: the M instants)."""

    fn: np.ndarray      #: (M,) or (M, n) normal stress (MPa)
    ft: np.ndarray      #: (M, 2) or (M, n, 2) friction stress (MPa)
    R: np.ndarray       #: (M,) or (M, n) normal-sliding ratio (-)
    state: np.ndarray   #: (n, 3) state after the last instant


@njit(cache=True)
def _drive(kind, p, u, u0, state0, prm, codes, tab, el, substeps):
    """The jitted loop over instants, points and sub-increments; ``kind`` is the registry
    code (0 subloading: ``prm, codes, tab, el`` its kernel arguments; 1 Coulomb: ``prm``)."""
    M, n = p.shape
    fn = np.empty((M, n))
    ft = np.empty((M, n, 2))
    R = np.empty((M, n))
    st = state0.copy()
    up = u0.copy()
    pp = np.zeros(n)
    for i in range(n):
        pp[i] = p[0, i]
    inv = 1.0 / substeps
    f = 0.0
    Cd = np.zeros((3, 3))
    for k in range(M):
        for i in range(n):
            dux = (u[k, i, 0] - up[i, 0]) * inv
            duy = (u[k, i, 1] - up[i, 1]) * inv
            p0 = pp[i]
            p1 = p[k, i]
            for j in range(1, substeps + 1):
                pj = p0 + (p1 - p0) * (j * inv) if j < substeps else p1
                if kind == 0 and codes[3] != 0:
                    T = Tp = at = atp = 0.0
                    if pj > 0.0:
                        T, Tp, at, atp = _sub._forms(prm[0] * pj, prm, codes, tab)
                    if codes[3] == 2:
                        f = _asp.point(pj, dux, duy, st[i], st[i], prm[0], T, Tp, el, Cd,
                                       False)
                    else:
                        f = _iw.point(pj, dux, duy, st[i], st[i], prm[0], T, Tp, at, atp, el,
                                      Cd, False)
                    continue
                if kind == 0:
                    out = _sub._point(pj, dux, duy, st[i, 0], st[i, 1], st[i, 2], prm, codes,
                                      tab)
                    f, fx, fy, r_ = out[0], out[1], out[2], out[3]
                else:
                    out = _coul._point(pj, dux, duy, st[i, 0], st[i, 1], prm[0], prm[1],
                                       prm[2])
                    f, fx, fy, r_ = out[0], out[1], out[2], out[3]
                st[i, 0] = fx
                st[i, 1] = fy
                st[i, 2] = r_
            fn[k, i] = f
            ft[k, i, 0] = st[i, 0]
            ft[k, i, 1] = st[i, 1]
            R[k, i] = st[i, 2]
            up[i, 0] = u[k, i, 0]
            up[i, 1] = u[k, i, 1]
            pp[i] = p1
    return fn, ft, R, st


def _history(x, M, n, name):
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 0:
        return np.full((M, n), float(x))
    if x.ndim == 1 and x.shape[0] == M:
        return np.repeat(x[:, None], n, axis=1)
    if x.ndim == 2 and x.shape[0] in (1, M) and x.shape[1] in (1, n):
        return np.ascontiguousarray(np.broadcast_to(x, (M, n)))
    raise ValueError(f"{name} must be a scalar, ({M},), ({M}, {n}) or (1, {n}); got {x.shape}")


def drive(law: Law, u, p=None, fn=None, state0=None, u0=None, substeps: int = 1) -> DriveResult:
    """Drive ``law`` along prescribed histories.

    Parameters
    ----------
    law : Law
        From :func:`meso_macro.friction.laws.make_law`.
    u : array_like
        Tangential displacement of the flat relative to the rubber (mm): (M,) along x or
        (M, 2) for one point, (M, n, 2) for n points.
    p : array_like, optional
        Normal penetration history (mm): scalar, (M,), (M, n) or (1, n).
    fn : array_like, optional
        Normal stress history (MPa), instead of ``p`` (``p = fn/αn``; ``fn ≤ 0`` is open);
        same shapes as ``p``.
    state0 : (n, 3) array_like, optional
        State before the first instant; default virgin (zeros).  Not modified.
    u0 : (2,) or (n, 2) array_like, optional
        ``u`` before the first instant; default 0.
    substeps : int
        Backward-Euler sub-increments per interval (>= 1).

    Returns
    -------
    DriveResult
        ``fn``, ``ft``, ``R`` at the M instants and the final state; one point gives (M,),
        (M, 2), (M,) arrays.

    Raises
    ------
    ValueError
        Both or neither of ``p`` and ``fn``, inconsistent shapes, ``substeps < 1``.
    """
    if (p is None) == (fn is None):
        raise ValueError("give exactly one of p (penetration) and fn (normal stress)")
    substeps = int(substeps)
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    u = np.asarray(u, dtype=np.float64)
    single = u.ndim in (1, 2)
    if u.ndim == 1:
        u = np.stack([u, np.zeros_like(u)], axis=-1)
    if u.ndim == 2:
        if u.shape[1] != 2:
            raise ValueError(f"u must have shape (M,), (M, 2) or (M, n, 2); got {u.shape}")
        u = u[:, None, :]
    if u.ndim != 3 or u.shape[2] != 2:
        raise ValueError(f"u must have shape (M,), (M, 2) or (M, n, 2); got {u.shape}")
    u = np.ascontiguousarray(u)
    M, n = u.shape[:2]
    if p is None:
        p = _history(fn, M, n, "fn") / law.parameters.alpha_n
    else:
        p = _history(p, M, n, "p")
    ns = law.initial_state(1).shape[1]
    st = law.initial_state(n) if state0 is None else _st.as_state(state0, n, ns).copy()
    if u0 is None:
        u0a = np.zeros((n, 2))
    else:
        u0a = np.ascontiguousarray(np.broadcast_to(np.asarray(u0, np.float64), (n, 2)))
    args = law.parameters.kernel_args()
    if len(args) == 1:                       # Coulomb: no codes, no tables
        args = (args[0], np.zeros(4, np.int64), np.zeros((1, 5)), np.zeros((1, 1)))
    fn_, ft_, R_, stf = _drive(law.type.code, p, u, u0a, st, *args, substeps)
    if single:
        return DriveResult(fn_[:, 0], ft_[:, 0, :], R_[:, 0], stf)
    return DriveResult(fn_, ft_, R_, stf)


__all__ = ["drive", "DriveResult"]
