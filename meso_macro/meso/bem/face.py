"""Pointwise kernels of the Tresca face CG (docs/model.md §6.3), one parallel pass each.

The tangential solve (:mod:`.tresca`) spends one influence application (4 real FFTs) per CG
iteration; everything else is pointwise over the ``(2, ny, nx)`` traction fields: the
reduction of a vector to the face's admissible directions, the largest feasible step, the
step and the retraction onto the Tresca circles, the energy and the dot products.  Each
kernel here is one numba loop over the grid's rows in parallel (``prange``, the numba
threads, ``NUMBA_NUM_THREADS``), fusing what one CG iteration does to the same points; the
sums are parallel reductions (their order, hence their last bits, depends on the thread
count).

Arrays: ``q, u, b, t, r`` (2, ny, nx) float64 (traction MPa, displacement mm; ``ct = K_t t``
may be float32, the single-precision transforms' output); ``free``, ``slide``, ``on``,
``hit`` (ny, nx) bool (the free points, the sliding points on their circle ``|q| = tau``,
the contact set, the points put on their circle by a step).  ``e = q / |q|`` is the sliding
point's unit traction.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, nogil=True, parallel=True)
def face_terms(q, u, b, free, slide, on, tau):
    """At ``q`` (``u = K_t q``): the residual ``b - u`` on ``on`` reduced to the face, its
    squared norm, the curvature terms ``max(lambda_i, 0) / tau`` of the sliding points
    (``lambda_i = (b - u)_i . e_i``) and the energy ``f = 1/2 q . K_t q - b . q`` (``q``
    zero off ``on``); returns ``(r, rr, curv, f)``."""
    ny, nx = free.shape
    r = np.empty_like(q)
    curv = np.empty(free.shape)
    rr = 0.0
    f = 0.0
    for i in prange(ny):
        for j in range(nx):
            curv[i, j] = 0.0
            if not on[i, j]:
                r[0, i, j], r[1, i, j] = 0.0, 0.0
                continue
            q0, q1 = q[0, i, j], q[1, i, j]
            f += q0 * (0.5 * u[0, i, j] - b[0, i, j]) + q1 * (0.5 * u[1, i, j] - b[1, i, j])
            rx, ry = b[0, i, j] - u[0, i, j], b[1, i, j] - u[1, i, j]
            r0, r1 = 0.0, 0.0
            if free[i, j]:
                r0, r1 = rx, ry
            elif slide[i, j]:
                n = np.sqrt(q0 * q0 + q1 * q1)
                if n > 0.0:
                    ex, ey = q0 / n, q1 / n
                    lam = rx * ex + ry * ey
                    curv[i, j] = max(lam, 0.0) / tau
                    tg = ry * ex - rx * ey
                    r0, r1 = -ey * tg, ex * tg
            r[0, i, j], r[1, i, j] = r0, r1
            rr += r0 * r0 + r1 * r1
    return r, rr, curv, f


@njit(cache=True, nogil=True, parallel=True)
def step_terms(t, ct, curv, r, slide):
    """``(t . K_t t + sum curv |t|^2, r . t, max |t_i|^2 over slide)``: the face Hessian's
    curvature along ``t``, the descent along it (``ct = K_t t``) and the largest tangent step
    of a sliding point per unit step."""
    tct = 0.0
    rt = 0.0
    tmax = 0.0
    ny, nx = curv.shape
    for i in prange(ny):
        for j in range(nx):
            t0, t1 = t[0, i, j], t[1, i, j]
            if t0 == 0.0 and t1 == 0.0:
                continue
            tt = t0 * t0 + t1 * t1
            tct += (t0 * np.float64(ct[0, i, j]) + t1 * np.float64(ct[1, i, j])
                    + curv[i, j] * tt)
            rt += r[0, i, j] * t0 + r[1, i, j] * t1
            if slide[i, j]:
                tmax = max(tmax, tt)
    return tct, rt, tmax


@njit(cache=True, nogil=True)
def _reach(q0, q1, t0, t1, tau):
    """The step along ``t`` at which ``q`` (inside its disc) meets its circle."""
    tt = t0 * t0 + t1 * t1
    qt = q0 * t0 + q1 * t1
    qq = q0 * q0 + q1 * q1
    return (-qt + np.sqrt(max(qt * qt - tt * (qq - tau * tau), 0.0))) / tt


@njit(cache=True, nogil=True)
def _leaves(q, t, i, j, a, tau):
    """The step to ``a`` along ``t`` (nonzero at ``(i, j)``) leaves the point's disc; then its
    meeting step with the circle, else ``inf``."""
    t0, t1 = t[0, i, j], t[1, i, j]
    q0, q1 = q[0, i, j], q[1, i, j]
    if (t0 == 0.0 and t1 == 0.0) or (q0 + a * t0) ** 2 + (q1 + a * t1) ** 2 <= tau * tau:
        return np.inf
    return _reach(q0, q1, t0, t1, tau)


@njit(cache=True, nogil=True, parallel=True)
def feasible_step(q, t, free, tau, a):
    """The largest step ``a_f <= a`` along ``t`` keeping the free points in their discs, and
    the free points that reach their circle at ``a_f``; returns ``(a_f, hit, n_hit)``."""
    ny, nx = free.shape
    a_f = a
    n_out = 0
    for i in prange(ny):
        for j in range(nx):
            if free[i, j]:
                r = _leaves(q, t, i, j, a, tau)
                if r < np.inf:
                    a_f = min(a_f, r)
                    n_out += 1
    hit = np.zeros(free.shape, np.bool_)
    if n_out == 0:
        return a, hit, 0
    a_f = max(a_f, 0.0)
    lim = a_f * (1.0 + 1e-9) + 1e-300
    n_hit = 0
    for i in prange(ny):
        for j in range(nx):
            if free[i, j] and _leaves(q, t, i, j, a, tau) <= lim:
                hit[i, j] = True
                n_hit += 1
    return a_f, hit, n_hit


@njit(cache=True, nogil=True, parallel=True)
def advance(q, u, t, ct, a, free, slide, tau):
    """The step ``q + a t``, ``u + a ct`` (new arrays), then the sliding points and the free
    points left outside their disc put on their circle; returns ``(q, u, dq, hit,
    n_moved)``: ``dq`` the retraction's change of ``q`` (``u`` does not include its
    ``K_t dq``), ``hit`` the free points moved."""
    ny, nx = free.shape
    qn = np.empty_like(q)
    un = np.empty_like(u)
    dq = np.empty_like(q)
    hit = np.empty(free.shape, np.bool_)
    n_moved = 0
    for i in prange(ny):
        for j in range(nx):
            dq[0, i, j], dq[1, i, j] = 0.0, 0.0
            hit[i, j] = False
            un[0, i, j] = u[0, i, j] + a * ct[0, i, j]
            un[1, i, j] = u[1, i, j] + a * ct[1, i, j]
            q0 = q[0, i, j] + a * t[0, i, j]
            q1 = q[1, i, j] + a * t[1, i, j]
            s = slide[i, j]
            f = free[i, j]
            if s or f:
                n = np.sqrt(q0 * q0 + q1 * q1)
                out = f and n > tau
                if out:
                    hit[i, j] = True
                if (s or out) and n > 0.0:
                    c = tau / n
                    d0, d1 = q0 * (c - 1.0), q1 * (c - 1.0)
                    if d0 != 0.0 or d1 != 0.0:
                        dq[0, i, j], dq[1, i, j] = d0, d1
                        q0 += d0
                        q1 += d1
                        n_moved += 1
            qn[0, i, j], qn[1, i, j] = q0, q1
    return qn, un, dq, hit, n_moved


@njit(cache=True, nogil=True, parallel=True)
def energy(q, u, b):
    """``f(q) = 1/2 q . K_t q - b . q`` (``u = K_t q``; ``q`` zero off the contact)."""
    f = 0.0
    ny, nx = q.shape[1], q.shape[2]
    for i in prange(ny):
        for j in range(nx):
            for c in range(2):
                if q[c, i, j] != 0.0:
                    f += q[c, i, j] * (0.5 * u[c, i, j] - b[c, i, j])
    return f


@njit(cache=True, nogil=True, parallel=True)
def direction(z, beta, t, q, free, slide, r):
    """The next conjugate direction ``z + beta t`` restricted to the admissible directions:
    both components on ``free``, the circle's tangent ``(-e_y, e_x) (v . (-e_y, e_x))`` on
    ``slide``, zero elsewhere; returns ``(t_new, r . t_new)``.  ``z`` is the (preconditioned)
    residual, ``r`` the residual; ``beta = 0`` with ``t = z`` projects ``z`` onto the face."""
    out = np.empty_like(t)
    rt = 0.0
    ny, nx = free.shape
    for i in prange(ny):
        for j in range(nx):
            out[0, i, j], out[1, i, j] = 0.0, 0.0
            v0 = z[0, i, j] + beta * t[0, i, j]
            v1 = z[1, i, j] + beta * t[1, i, j]
            if free[i, j]:
                out[0, i, j], out[1, i, j] = v0, v1
            elif slide[i, j]:
                n = np.sqrt(q[0, i, j] ** 2 + q[1, i, j] ** 2)
                if n > 0.0:
                    ex, ey = q[0, i, j] / n, q[1, i, j] / n
                    tg = v1 * ex - v0 * ey
                    out[0, i, j], out[1, i, j] = -ey * tg, ex * tg
            else:
                continue
            rt += r[0, i, j] * out[0, i, j] + r[1, i, j] * out[1, i, j]
    return out, rt


@njit(cache=True, nogil=True, parallel=True)
def kkt_residual(q, u, b, on, c, tau):
    """The residual ``r = b - u`` on ``on`` (zero off it) and ``|q - P(q + c r)|^2``
    (``P``: the projection onto the discs ``|y| <= tau`` on ``on``, zero off it)."""
    ny, nx = on.shape
    r = np.empty_like(q)
    e2 = 0.0
    for i in prange(ny):
        for j in range(nx):
            r[0, i, j], r[1, i, j] = 0.0, 0.0
            if not on[i, j]:
                e2 += q[0, i, j] ** 2 + q[1, i, j] ** 2
                continue
            r0, r1 = b[0, i, j] - u[0, i, j], b[1, i, j] - u[1, i, j]
            r[0, i, j], r[1, i, j] = r0, r1
            y0, y1 = q[0, i, j] + c * r0, q[1, i, j] + c * r1
            n = np.sqrt(y0 * y0 + y1 * y1)
            f = min(1.0, tau / max(n, 1e-300))
            e2 += (q[0, i, j] - y0 * f) ** 2 + (q[1, i, j] - y1 * f) ** 2
    return r, e2
