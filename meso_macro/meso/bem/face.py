"""Pointwise kernels of the Tresca face CG (docs/model.md §6.3), one pass over the grid each.

The tangential solve (:mod:`.tresca`) spends one influence application (4 real FFTs) per CG
iteration; everything else is pointwise over the ``(2, ny, nx)`` traction fields: the
reduction of a vector to the face's admissible directions, the largest feasible step, the
retraction onto the Tresca circles, the energy and the dot products.  As numpy expressions
these are some thirty passes with temporaries per iteration, more than the FFTs on a large
grid; here each is one numba loop.

Arrays: ``q, u, b, t, r`` (2, ny, nx) float64 (traction MPa, displacement mm); ``free``,
``slide``, ``on`` (ny, nx) bool (the free points, the sliding points on their circle
``|q| = tau``, the contact set).  ``e = q / |q|`` is the sliding point's unit traction.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def reduce_to_face(v, q, free, slide):
    """``v`` restricted to the admissible directions: both components on ``free``, the
    circle's tangent ``(-e_y, e_x) (v . (-e_y, e_x))`` on ``slide``, zero elsewhere; returns
    ``(reduced v, |reduced v|^2)``."""
    out = np.zeros_like(v)
    ss = 0.0
    ny, nx = free.shape
    for i in range(ny):
        for j in range(nx):
            if free[i, j]:
                out[0, i, j] = v[0, i, j]
                out[1, i, j] = v[1, i, j]
            elif slide[i, j]:
                n = np.sqrt(q[0, i, j] ** 2 + q[1, i, j] ** 2)
                if n > 0.0:
                    ex, ey = q[0, i, j] / n, q[1, i, j] / n
                    tg = v[1, i, j] * ex - v[0, i, j] * ey
                    out[0, i, j] = -ey * tg
                    out[1, i, j] = ex * tg
            else:
                continue
            ss += out[0, i, j] ** 2 + out[1, i, j] ** 2
    return out, ss


@njit(cache=True, nogil=True)
def face_terms(q, u, b, free, slide, on, tau):
    """At ``q`` (``u = K_t q``): the residual ``b - u`` on ``on`` reduced to the face, its
    squared norm, and the curvature terms ``max(lambda_i, 0) / tau`` of the sliding points
    (``lambda_i = (b - u)_i . e_i``); returns ``(r, rr, curv)``."""
    ny, nx = free.shape
    r = np.zeros_like(q)
    curv = np.zeros(free.shape)
    rr = 0.0
    for i in range(ny):
        for j in range(nx):
            if not on[i, j]:
                continue
            rx, ry = b[0, i, j] - u[0, i, j], b[1, i, j] - u[1, i, j]
            if free[i, j]:
                r[0, i, j], r[1, i, j] = rx, ry
            elif slide[i, j]:
                n = np.sqrt(q[0, i, j] ** 2 + q[1, i, j] ** 2)
                if n > 0.0:
                    ex, ey = q[0, i, j] / n, q[1, i, j] / n
                    lam = rx * ex + ry * ey
                    curv[i, j] = max(lam, 0.0) / tau
                    tg = ry * ex - rx * ey
                    r[0, i, j], r[1, i, j] = -ey * tg, ex * tg
            rr += r[0, i, j] ** 2 + r[1, i, j] ** 2
    return r, rr, curv


@njit(cache=True, nogil=True)
def step_terms(t, ct, curv, r):
    """``(t . K_t t + sum curv |t|^2, r . t)``: the face Hessian's curvature along ``t`` and
    the descent along it (``ct = K_t t``)."""
    tct = 0.0
    rt = 0.0
    ny, nx = curv.shape
    for i in range(ny):
        for j in range(nx):
            t0, t1 = t[0, i, j], t[1, i, j]
            if t0 == 0.0 and t1 == 0.0:
                continue
            tct += t0 * ct[0, i, j] + t1 * ct[1, i, j] + curv[i, j] * (t0 * t0 + t1 * t1)
            rt += r[0, i, j] * t0 + r[1, i, j] * t1
    return tct, rt


@njit(cache=True, nogil=True)
def feasible_step(q, t, free, tau, a):
    """The largest step ``a_f <= a`` along ``t`` keeping the free points in their discs, and
    the free points that reach their circle at ``a_f``; returns ``(a_f, hit)``."""
    ny, nx = free.shape
    reach = np.full(free.shape, np.inf)             # step at which a point meets its circle
    a_f = a
    out = False
    for i in range(ny):
        for j in range(nx):
            if not free[i, j]:
                continue
            t0, t1 = t[0, i, j], t[1, i, j]
            tt = t0 * t0 + t1 * t1
            q0, q1 = q[0, i, j], q[1, i, j]
            if tt == 0.0 or (q0 + a * t0) ** 2 + (q1 + a * t1) ** 2 <= tau * tau:
                continue
            qt = q0 * t0 + q1 * t1
            qq = q0 * q0 + q1 * q1
            reach[i, j] = (-qt + np.sqrt(max(qt * qt - tt * (qq - tau * tau), 0.0))) / tt
            a_f = min(a_f, reach[i, j])
            out = True
    if not out:
        return a, np.zeros(free.shape, np.bool_)
    a_f = max(a_f, 0.0)
    return a_f, reach <= a_f * (1.0 + 1e-9) + 1e-300


@njit(cache=True, nogil=True)
def retract(q, free, slide, tau):
    """Put ``slide`` back on its circle and the ``free`` points outside their disc onto it
    (``q`` in place); returns ``(dq, hit, moved)``: the change, the free points moved and
    whether anything moved."""
    ny, nx = free.shape
    dq = np.zeros_like(q)
    hit = np.zeros(free.shape, np.bool_)
    moved = False
    for i in range(ny):
        for j in range(nx):
            s = slide[i, j]
            f = free[i, j]
            if not (s or f):
                continue
            n = np.sqrt(q[0, i, j] ** 2 + q[1, i, j] ** 2)
            out = f and n > tau
            if out:
                hit[i, j] = True
            if (s or out) and n > 0.0:
                c = tau / n
                d0, d1 = q[0, i, j] * (c - 1.0), q[1, i, j] * (c - 1.0)
                if d0 != 0.0 or d1 != 0.0:
                    dq[0, i, j], dq[1, i, j] = d0, d1
                    q[0, i, j] += d0
                    q[1, i, j] += d1
                    moved = True
    return dq, hit, moved


@njit(cache=True, nogil=True)
def energy(q, u, b):
    """``f(q) = 1/2 q . K_t q - b . q`` (``u = K_t q``; ``q`` zero off the contact)."""
    f = 0.0
    ny, nx = q.shape[1], q.shape[2]
    for c in range(2):
        for i in range(ny):
            for j in range(nx):
                if q[c, i, j] != 0.0:
                    f += q[c, i, j] * (0.5 * u[c, i, j] - b[c, i, j])
    return f


@njit(cache=True, nogil=True)
def axpy(x, a, y):
    """``x + a y`` (a new array)."""
    return x + a * y
