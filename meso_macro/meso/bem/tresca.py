"""The Tresca tangential contact problem on a fixed contact set: a projected CG (docs/model.md §6).

One solve finds the traction ``q`` (2, ny, nx) of one sliding increment: on the contact set
``I`` the relative displacement of the flat and the surface, ``rel = s - u(q)``, is ``rel_0``
(its value at the last step) wherever ``|q| < tau`` (stick), and where ``|q| = tau`` (slip)
``q`` is parallel to the slip increment ``rel - rel_0``; ``q = 0`` off ``I``.  With
``b = s - rel_0`` (2, ny, nx) this is the convex problem ``min 1/2 q.K_t q - b.q`` over
``|q_i| <= tau`` on ``I`` (maximum dissipation), whose residual ``r = b - K_t q`` is the slip
increment.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import numpy as np

from ...errors import NumericalError
from . import face

#: Iteration limit of one tangential solve.
MAX_ITER = 5000
#: CG iterations per face before the sliding points' curvature terms are refreshed.
FACE_ITER = 40
#: Try the whole CG step, projected, before the feasible (cut) step when it lowers f.
EXPAND = True
#: Tolerances at or above this are reached with single-precision transforms, then ``u`` is
#: recomputed in double precision and the error checked again (docs/model.md §6.3).
SINGLE_TOL = 1e-6
#: Restart the conjugate directions whenever a point reaches its circle (the classical
#: active-set CG; kept for the side-by-side comparison of ``bench/bem_solvers.py``).  False:
#: the point joins the sliding set and the directions carry on, reduced to the new face.
RESTART_ON_HIT = False
#: After a face change the carried direction ``t`` must keep ``r . t > DESCENT |r|^2``
#: (downhill), else it restarts from ``r``.
DESCENT = 0.1
#: Each outer round's CG runs to ``max(tol / 2, INNER eps) |b_I|`` of the reduced residual.
INNER = 0.1
#: A sliding point is released when its slip increment along the traction is below
#: ``-RELEASE |r|`` (a clear reversal; a slip turning sideways keeps sliding).
RELEASE = 0.05


class TrescaSolution(NamedTuple):
    """``q`` (2, ny, nx) MPa, ``u = K_t q`` (2, ny, nx) mm, iterations, error, the number of
    tangential applications of the influence (each 2 forward + 2 inverse real FFTs)."""

    q: np.ndarray
    u: np.ndarray
    iterations: int
    error: float
    applies: int


def _apply(ops, q, single: bool = False):
    """``K_t q`` (2, ny, nx): float64, or float32 with ``single``."""
    return ops.tangential_stack(q, single)


def _proj(y, on, tau):
    """``y`` projected onto the discs ``|y| <= tau`` on ``on``, zero off it (a new array)."""
    n = np.sqrt(y[0] ** 2 + y[1] ** 2)
    f = np.where(on, np.minimum(1.0, tau / np.maximum(n, 1e-300)), 0.0)
    return y * f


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
        Limit on the inner CG iterations summed over the outer ones.

    Returns
    -------
    TrescaSolution

    Raises
    ------
    NumericalError
        Non-finite values or ``eps > tol`` after ``max_iter`` iterations.

    Notes
    -----
    An active-set method on the faces of the constraint set (Polyak's CG with release at
    the face's minimum), the Tresca discs turning the face of a sliding point into its
    circle:

    1. the sliding set ``S`` (``|q| = tau``) starts from the warm start's points on their
       circle; ``F = I \\ S`` are free (both components);
    2. conjugate gradients on the face (:func:`_cg`): ``r = b - K_t q`` restricted to ``F``
       and to the circle's tangent on ``S``, the Hessian ``K_t`` plus the curvature term
       ``lambda_i / tau`` on ``S`` (``lambda_i = r_i . e_i``), the sliding points put back on
       their circle after each step; a step that would take free points out of their discs
       is taken whole and projected onto the discs when that lowers
       ``f = 1/2 q.K_t q - b.q``, else cut to the largest feasible one; the points put on
       their circle join ``S`` (restart);
    3. at the face's minimum, points of ``S`` with ``lambda_i <= 0`` (slip increment against
       the traction) are released to ``F``.

    Error ``eps = |q - P(q + c r)| / (c |b_I|)`` (``P`` the projection onto the discs,
    ``c = 1 / K_t,ii`` the inverse self-compliance of a pixel): zero exactly at the
    solution, in units of displacement relative to ``b``.  The inner CG runs to
    ``max(tol/2, eps/10) |b_I|``.  Cost: one application of ``K_t`` per CG iteration plus
    one per step that moved sliding points.
    """
    q = np.zeros_like(b) if q0 is None else np.where(on, q0, 0.0)
    q_in = q.copy()
    moved = _project(q, on, tau)
    if u0 is None or q0 is None:
        u, applies = _apply(ops, q), 1
    elif moved.any():
        u, applies = u0 + _apply(ops, q - q_in), 1
    else:
        u, applies = u0.copy(), 0
    bn = float(np.sqrt(np.sum(b[:, on] ** 2)))
    bn = bn if bn > 0.0 else 1.0
    c = 1.0 / ops.tangential_diag
    nq = np.sqrt(q[0] ** 2 + q[1] ** 2)
    slide = on & (nq >= tau * (1.0 - 1e-12))        # the sliding points of this solve
    inner, err, face_done = 0, np.inf, False
    single = tol >= SINGLE_TOL
    while True:
        r, e2 = face.kkt_residual(q, u, b, on, c, tau)
        err = float(np.sqrt(e2)) / (c * bn)
        if not np.isfinite(err):
            raise NumericalError(f"tangential BEM solve: non-finite values at iteration {inner}")
        if err < tol:
            if not single:
                break
            single = False                          # verify: u exactly, in double precision
            u = _apply(ops, q)
            applies += 1
            continue
        if inner >= max_iter:
            raise NumericalError(f"tangential BEM solve: error {err:.3g} > tol {tol:g} after "
                                 f"{inner} iterations")
        if face_done:                               # at the face's minimum: release the
            lam = (r[0] * q[0] + r[1] * q[1]) / tau  # sliding points whose slip increment
            nr = np.sqrt(r[0] ** 2 + r[1] ** 2)     # clearly opposes their traction stick
            slide = slide & (lam > -RELEASE * nr)
        free = on & ~slide
        cap = FACE_ITER if (slide.any() and RESTART_ON_HIT) else max_iter - inner
        k, u, q, hit, face_done = _cg(partial(_apply, ops, single=single), b,
                                      (free, slide, on), q, u, tau,
                                      max(0.5 * tol, INNER * err) * bn,
                                      min(cap, max_iter - inner))
        slide = slide | hit
        inner += max(k, 1)
        applies += k
    return TrescaSolution(q, u, inner, err, applies)


def _cg(apply, b, sets, q, u, tau, atol: float, max_iter: int):
    """Conjugate gradients on the face: ``(K_t q) = b`` on ``free``, its tangential part on
    the sliding points ``slide`` (``|q| = tau``, turning only; their Hessian carries the
    circle's curvature term ``lambda_i / tau``, ``lambda_i = r_i . e_i`` the slip increment
    along the traction, so the step lengths account for the retraction onto the circle).
    After each step the sliding points are put back on their circle.  A step that would take
    free points out of their discs is taken whole and projected when that lowers ``f``, else
    cut at the first disc; the points put on their circle join the sliding set and the
    directions carry on, reduced to the new face (:data:`RESTART_ON_HIT`: return instead).
    Stops at ``|r| <= atol`` (reduced residual) or after ``max_iter`` applications.
    Returns ``(applications, u, q, joined, solved)`` with ``u = K_t q`` (new arrays once a
    step is taken; the inputs are not modified),
    ``joined`` the free points put on their circle and ``solved`` whether the face's
    residual reached ``atol``.  ``apply(t)`` is ``K_t t`` (2, ny, nx); ``sets = (free, slide,
    on)`` (ny, nx) bool."""
    free, slide, on = sets
    free, slide = free.copy(), slide.copy()
    joined = np.zeros(free.shape, bool)
    r, rr, curv, f_q = face.face_terms(q, u, b, free, slide, on, tau)
    t = r.copy()
    k = 0
    while rr > atol * atol and k < max_iter:
        ct = apply(t)
        k += 1
        tct, rt = face.step_terms(t, ct, curv, r)
        # no curvature along t: on full contact a uniform traction costs no elastic energy
        # (K_t q = 0), so f falls linearly along t: go to the first disc, turning the
        # sliding points by at most their circle's radius tau along the tangent
        flat = not tct > 0.0
        a = _flat_step(t, slide, tau) if flat else rt / tct   # = rr / tct for conjugate t
        a_f, hit, n_hit = face.feasible_step(q, t, free, tau, a)
        if not np.isfinite(a_f):
            break
        whole = False
        if n_hit and EXPAND and not flat:           # try the whole step, projected
            qa, ua, dq, hita, moved = face.advance(q, u, t, ct, a, free, slide, tau)
            if moved:
                ua += apply(dq)
                k += 1
            if face.energy(qa, ua, b) <= f_q:
                q, u, hit, n_hit, whole = qa, ua, hita, int(np.count_nonzero(hita)), True
        if not whole:
            q, u, dq, _, moved = face.advance(q, u, t, ct, a_f, hit, slide | hit, tau)
            if moved:
                u += apply(dq)
                k += 1
        new_face = n_hit > 0
        if new_face:
            if RESTART_ON_HIT:
                return k, u, q, hit, False
            free &= ~hit
            slide |= hit
            joined |= hit
        r_new, rr_new, curv_new, f_q = face.face_terms(q, u, b, free, slide, on, tau)
        if new_face:                                # its curvature terms
            curv = curv_new
        t, rt_new = face.direction(r_new, rr_new / rr, t, q, free, slide)
        if new_face and not rt_new > DESCENT * rr_new:
            t = r_new                               # carried direction not downhill: restart
        r, rr = r_new, rr_new
    return k, u, q, joined, rr <= atol * atol


def _flat_step(t, slide, tau):
    """The step along a direction of no curvature: ``tau / max |t_i|`` over the sliding
    points (a turn of at most 45 degrees once retracted onto the circle), ``inf`` without
    sliding points moving (the free points' discs then bound it)."""
    if not slide.any():
        return np.inf
    tn = float(np.sqrt(np.max(t[0][slide] ** 2 + t[1][slide] ** 2)))
    return tau / tn if tn > 0.0 else np.inf
