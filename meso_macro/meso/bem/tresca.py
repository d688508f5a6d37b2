"""The Tresca tangential contact problem on a fixed contact set: a projected CG (model.md §6).

One solve finds the traction ``q`` (2, ny, nx) of one sliding increment: on the contact set
``I`` the relative displacement of the flat and the surface, ``rel = s - u(q)``, is ``rel_0``
(its value at the last step) wherever ``|q| < tau`` (stick), and where ``|q| = tau`` (slip)
``q`` is parallel to the slip increment ``rel - rel_0``; ``q = 0`` off ``I``.  With
``b = s - rel_0`` (2, ny, nx) this is the convex problem ``min 1/2 q.K_t q - b.q`` over
``|q_i| <= tau`` on ``I`` (maximum dissipation), whose residual ``r = b - K_t q`` is the slip
increment.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...errors import NumericalError

#: Iteration limit of one tangential solve.
MAX_ITER = 5000


class TrescaSolution(NamedTuple):
    """``q`` (2, ny, nx) MPa, ``u = K_t q`` (2, ny, nx) mm, iterations, error, the number of
    tangential applications of the influence (each 2 forward + 2 inverse real FFTs)."""

    q: np.ndarray
    u: np.ndarray
    iterations: int
    error: float
    applies: int


def _apply(ops, q):
    return np.stack(ops.tangential(q[0], q[1]))


def _project(q, on, tau):
    """``q`` onto the discs ``|q| <= tau`` on ``on`` and zero off it (in place); returns the
    mask of the points moved."""
    n = np.sqrt(q[0] ** 2 + q[1] ** 2)
    over = on & (n > tau)
    if over.any():
        f = tau / n[over]
        q[0][over] *= f
        q[1][over] *= f
    return over


def solve_tresca(ops, b, on, tau: float, q0=None, u0=None, tol: float = 1e-8,
                 max_iter: int = MAX_ITER) -> TrescaSolution:
    """Tractions of one increment of the Tresca problem on the contact set ``on``.

    Parameters
    ----------
    ops : Influence
    b : ndarray (2, ny, nx)
        ``s - rel_0``: the flat's displacement minus the stored relative displacement, mm
        (only its values on ``on`` are used).
    on : ndarray (ny, nx) of bool
        Contact set ``I``.
    tau : float
        Shear strength, MPa (``np.inf``: full stick).
    q0, u0 : ndarray (2, ny, nx), optional
        Warm start and its displacement ``K_t q0`` (saves one application).
    tol : float
        On ``eps`` (Notes).
    max_iter : int

    Returns
    -------
    TrescaSolution

    Raises
    ------
    NumericalError
        Non-finite values or ``eps > tol`` after ``max_iter`` iterations.

    Notes
    -----
    Polonsky-Keer's constrained CG transposed to the disc constraint: conjugate directions
    ``t = r + delta (R / R_old) t`` on the interior set ``F = I & {|q| < tau}``,
    ``R = sum_F |r|^2``, step ``a = sum_F r.t / sum_F t.K_t t``; boundary points whose slip
    increment points inwards (``r.q < 0``) re-enter with ``q += a r`` and reset the conjugacy
    (``delta = 0``); boundary points slipping outwards turn along ``r``
    (``q <- tau (q + a r) / |q + a r|``); then ``q`` is projected onto the discs.  Error:
    ``eps = sqrt(sum_F |r|^2 + sum_S |r_perp|^2) / sqrt(sum_I |b|^2)`` with ``S`` the slipping
    points and ``r_perp`` the part of ``r`` normal to ``q`` (both zero at the solution).
    ``K_t q`` is kept up to date with one application per iteration plus one when points
    were projected.
    """
    q = np.zeros_like(b) if q0 is None else np.where(on, q0, 0.0)
    _project(q, on, tau)
    u = _apply(ops, q) if (u0 is None or q0 is None) else u0.copy()
    applies = 0 if (u0 is not None and q0 is not None) else 1
    bn = float(np.sqrt(np.sum(b[:, on] ** 2)))
    if bn == 0.0:
        bn = 1.0
    t = np.zeros_like(b)
    R_old, delta, err = 1.0, 0.0, np.inf
    for it in range(1, max_iter + 1):
        r = np.where(on, b - u, 0.0)
        nq2 = q[0] ** 2 + q[1] ** 2
        bnd = on & (nq2 >= (tau * (1.0 - 1e-12)) ** 2)
        rq = r[0] * q[0] + r[1] * q[1]
        slip = bnd & (rq > 0.0)
        back = bnd & ~slip
        free = on & ~bnd
        perp2 = np.where(slip, (r[0] ** 2 + r[1] ** 2) - rq * rq / np.where(slip, nq2, 1.0),
                         0.0)
        err = float(np.sqrt(np.sum(r[:, free | back] ** 2) + np.sum(perp2))) / bn
        if not np.isfinite(err):
            raise NumericalError(f"tangential BEM solve: non-finite values at iteration {it}")
        if err < tol:
            break
        R = float(np.sum(r[:, free] ** 2))
        beta = delta * R / R_old if R_old > 0 else 0.0
        t = np.where(free, r + beta * t, 0.0)
        R_old = R
        ct = _apply(ops, t)
        applies += 1
        tct = float(np.sum(t * ct))
        a = float(np.sum(r[:, free] * t[:, free])) / tct if tct > 0 else 0.0
        q_old = q.copy()
        q += a * t
        u += a * ct
        moved = back | slip
        if back.any():
            q[:, back] += a * r[:, back]
            delta = 0.0
        else:
            delta = 1.0
        if slip.any():
            q[:, slip] += a * r[:, slip]
        moved |= _project(q, on, tau)
        if moved.any():
            dq = np.where(moved, q - q_old - a * t, 0.0)
            if float(np.abs(dq).max()) > 1e-14 * min(tau, float(np.abs(q).max()) + 1e-300):
                u += _apply(ops, dq)
                applies += 1
    else:
        raise NumericalError(f"tangential BEM solve: error {err:.3g} > tol {tol:g} after "
                             f"{max_iter} iterations")
    return TrescaSolution(q, u, it, err, applies)
