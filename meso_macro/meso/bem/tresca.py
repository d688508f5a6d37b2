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
from typing import Callable, NamedTuple

import numpy as np

from ...errors import NumericalError
from . import face
from .options import TrescaOptions


class Precond:
    """The face CG's preconditioner ``z = P C^-1 r`` (docs/model.md §6.3).

    ``C^-1`` is the inverse of the whole grid's tangential compliance (one FFT pair,
    :meth:`~.influence.Influence.tangential_inverse`), ``P`` the projection onto the face's
    admissible directions.  The mean-free compliance has no inverse at ``k = 0``; there the
    mean of each component is multiplied by ``m0_i = |F| / (1_F . K_ii 1_F)``, the inverse
    of the Rayleigh quotient of a uniform traction on the free points ``F`` (a row-sum
    modification).  That uniform mode is the stiff one near full contact, where its energy
    ``1_F . K 1_F = 1_F' . K 1_F'`` (``F'`` the rest of the grid) vanishes with the holes;
    unpreconditioned CG then needs hundreds of iterations where this one needs tens.
    A round in which a step goes uphill gives it up (:func:`solve_tresca`).
    ``m0`` is refreshed when ``|F|`` has changed by more than ``refresh`` of its points
    (:attr:`~.options.TrescaOptions.precond_refresh`).  Its transforms run in single
    precision (``single``; the solver always does: it only shapes the directions, the
    residual and the error are computed from ``K_t q``).
    """

    def __init__(self, ops, on, refresh: float = TrescaOptions.precond_refresh,
                 single: bool = True):
        self.ops, self.on, self.refresh, self.single = ops, on, refresh, single
        self.n_free, self.m0 = -1, (0.0, 0.0)
        self.calls = 0                              # FFT pairs of the size of one K_t q

    def __call__(self, r, q, free, slide):
        """``(z, r . z)``: ``z`` (2, ny, nx) the preconditioned face residual of ``r``."""
        self.calls += 1
        nf = int(np.count_nonzero(free))
        if abs(nf - self.n_free) > self.refresh * max(self.n_free, 1):
            mask = free if nf else self.on
            n = float(np.count_nonzero(mask))
            e = self.ops.mean_compliance(mask)
            self.m0 = tuple(n / ei if ei > 0.0 else 0.0 for ei in e)
            self.n_free = nf
        y = self.ops.tangential_inverse(r, self.m0, self.single)
        return face.direction(y, 0.0, r, q, free, slide, r)


class TrescaSolution(NamedTuple):
    """``q`` (2, ny, nx) MPa, ``u = K_t q`` (2, ny, nx) mm, iterations, error, the number of
    tangential applications of the influence and of the preconditioner (each 2 forward + 2
    inverse real FFTs)."""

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
                 options: TrescaOptions | None = None) -> TrescaSolution:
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
    options : TrescaOptions, optional
        The solver's tuning (None: the defaults); ``options.max_iter`` limits the inner CG
        iterations summed over the outer ones.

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
       their circle join ``S`` and the conjugate directions carry on, reduced to the new
       face; after a face change or a step with sliding points they restart from the
       (preconditioned) residual ``z`` when no longer downhill, ``r . t <= descent r . z``
       (``options.descent``);
    3. at the face's minimum, points of ``S`` with ``lambda_i <= -release |r_i|`` (a slip
       increment clearly against the traction; ``options.release``) are released to ``F``.

    Error ``eps = |q - P(q + c r)| / (c |b_I|)`` (``P`` the projection onto the discs,
    ``c = 1 / K_t,ii`` the inverse self-compliance of a pixel): zero exactly at the
    solution, in units of displacement relative to ``b``.  The inner CG runs to
    ``max(tol/2, inner eps) |b_I|`` (``inner`` = ``options.inner``).  The CG is
    preconditioned (:class:`Precond`, not on full contact; ``options.precondition``); a
    preconditioned step that raises ``f`` (the retraction onto the circles
    outgrowing its first-order model, seen where all points slide and turn) ends the round,
    and the solve goes on with plain CG.  A step turns a sliding point by at most 45
    degrees.  Cost: one application of ``K_t`` and one of the preconditioner per CG
    iteration, plus one per step whose retraction onto the circles is not deferred
    (:func:`_retracted`).
    """
    opt = TrescaOptions() if options is None else options
    max_iter = opt.max_iter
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
    single = tol >= opt.single_tol
    prec = (Precond(ops, on, opt.precond_refresh) if opt.precondition and not bool(on.all())
            else None)
    counted = prec                                  # its applications, after any fallback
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
            slide = slide & (lam > -opt.release * nr)
        free = on & ~slide
        lin = _Linear(partial(_apply, ops, single=single), prec,
                      ops.tangential_norm if opt.defer > 0.0 else None, opt)
        k, u, q, hit, face_done = _cg(lin, b, (free, slide, on), q, u, tau,
                                      max(0.5 * tol, opt.inner * err) * bn, max_iter - inner)
        if face_done is None:                       # uphill under the preconditioner:
            prec, face_done = None, False           # plain CG for the rest of the solve
        slide = slide | hit
        inner += max(k, 1)
        applies += k
    applies += counted.calls if counted is not None else 0
    return TrescaSolution(q, u, inner, err, applies)


class _Linear(NamedTuple):
    """The face CG's linear algebra: ``apply(t) = K_t t`` (2, ny, nx), the preconditioner
    ``prec(r, q, free, slide) -> (z, r . z)`` (:class:`Precond`; None: ``z = r``),
    ``sigma = |K_t|_2`` for the deferred retractions (None: none deferred) and the tuning
    (``descent``, ``defer``)."""

    apply: Callable
    prec: Callable | None
    sigma: float | None
    opts: TrescaOptions


def _cg(lin: _Linear, b, sets, q, u, tau, atol: float, max_iter: int):
    """Conjugate gradients on the face: ``(K_t q) = b`` on ``free``, its tangential part on
    the sliding points ``slide`` (``|q| = tau``, turning only; their Hessian carries the
    circle's curvature term ``lambda_i / tau``, ``lambda_i = r_i . e_i`` the slip increment
    along the traction, so the step lengths account for the retraction onto the circle).
    After each step the sliding points are put back on their circle.  A step that would take
    free points out of their discs is taken whole and projected when that lowers ``f``, else
    cut at the first disc; the points put on their circle join the sliding set and the
    directions carry on, reduced to the new face, restarting from ``z`` when the carried
    direction is no longer downhill (``r . t <= descent r . z``).
    Stops at ``|r| <= atol`` (reduced residual) or after ``max_iter`` applications.
    Returns ``(applications, u, q, joined, solved)`` with ``u = K_t q`` (new arrays once a
    step is taken; the inputs are not modified),
    ``joined`` the free points put on their circle and ``solved`` whether the face's
    residual reached ``atol`` (None: a preconditioned step raised ``f``; the round stops).
    ``lin``: :class:`_Linear`; ``sets = (free, slide, on)`` (ny, nx) bool."""
    apply, prec, sigma, opts = lin
    lim = opts.defer * atol                     # the deferred retractions' bound
    free, slide, on = sets
    free, slide = free.copy(), slide.copy()
    joined = np.zeros(free.shape, bool)
    r, rr, curv, f_q = face.face_terms(q, u, b, free, slide, on, tau)
    z, rz = prec(r, q, free, slide) if prec is not None else (r, rr)
    t = z.copy()
    k = 0
    pend = None                                 # deferred retractions (_retracted)
    while rr > atol * atol and k < max_iter:
        ct = apply(t)
        k += 1
        tct, rt, tmax = face.step_terms(t, ct, curv, r, slide)
        # a sliding point turns by at most 45 degrees in one step (a tangent step of at most
        # tau before the retraction onto its circle): the curvature term is the circle's
        # only to first order.  No curvature along t: on full contact a uniform traction
        # costs no elastic energy (K_t q = 0), so f falls linearly along t: go to the first
        # disc or the largest turn
        turn = tau / np.sqrt(tmax) if tmax > 0.0 else np.inf
        flat = not tct > 0.0
        a = turn if flat else min(rt / tct, turn)   # rt / tct = rz / tct for conjugate t
        a_f, hit, n_hit = face.feasible_step(q, t, free, tau, a)
        if not np.isfinite(a_f):
            break
        whole = False
        if n_hit and not flat:                      # try the whole step, projected
            qa, ua, dq, hita, moved = face.advance(q, u, t, ct, a, free, slide, tau)
            pend_a = pend
            if moved:
                ua, pend_a, k = _retracted(apply, ua, dq, pend, sigma, lim, k)
            if face.energy(qa, ua, b) <= f_q:
                q, u, hit, n_hit, whole = qa, ua, hita, int(np.count_nonzero(hita)), True
                pend = pend_a
        if not whole:
            q, u, dq, _, moved = face.advance(q, u, t, ct, a_f, hit, slide | hit, tau)
            if moved:
                u, pend, k = _retracted(apply, u, dq, pend, sigma, lim, k)
        new_face = n_hit > 0
        if new_face:
            free &= ~hit
            slide |= hit
            joined |= hit
        f_old = f_q
        r_new, rr_new, curv_new, f_q = face.face_terms(q, u, b, free, slide, on, tau)
        if prec is not None and pend is None and f_q > f_old + 1e-12 * abs(f_old):
            return k, u, q, joined, None            # uphill: the round stalls (Precond)
        if new_face:                                # its curvature terms
            curv = curv_new
        z_new, rz_new = (prec(r_new, q, free, slide) if prec is not None
                         else (r_new, rr_new))
        t, rt_new = face.direction(z_new, rz_new / rz if rz > 0.0 else 0.0, t, q, free,
                                   slide, r_new)
        if (new_face or slide.any()) and not rt_new > opts.descent * rz_new:
            t = z_new                               # carried direction not downhill: restart
        r, rr, rz = r_new, rr_new, rz_new
    u, k = _settle(apply, u, pend, k)
    return k, u, q, joined, rr <= atol * atol


def _retracted(apply, u, dq, pend, sigma, lim, k):
    """``(u, pend, k)`` after a retraction ``dq`` of ``q`` onto the circles: ``u += K_t
    (pend + dq)`` (one application), or, while ``sigma |pend + dq| <= lim`` (``sigma`` the
    norm of ``K_t``, ``lim = defer atol``, so the residual it leaves out is below ``defer`` of
    the CG's target ``atol``), ``pend + dq`` carried to a later application; ``sigma`` None:
    always at once."""
    acc = dq if pend is None else pend + dq
    if sigma is not None and sigma * float(np.sqrt(np.sum(acc * acc))) <= lim:
        return u, acc, k
    u += apply(acc)
    return u, None, k + 1


def _settle(apply, u, pend, k):
    """``(u + K_t pend, k + 1)``: the deferred retractions made exact; ``(u, k)`` without."""
    if pend is None:
        return u, k
    return u + apply(pend), k + 1

