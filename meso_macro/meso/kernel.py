"""The incremental 2-D stick/slip kernel of the multi-asperity model (docs/model.md §1.5).

State: the tangential force ``q`` (N, 2) of every asperity, N.  One increment takes the new
flat position ``d`` (hence new compressions ``delta_i = z_i - d``) and a displacement increment
``du`` (2,) of the flat relative to the rubber, mm, and updates ``q`` in place by an elastic
trial, a check against the sliding limit and a radial return.  ``localize`` drives it with a
time-varying ``fn(t)`` (a normal solve per step) and a 2-D ``u(t)``; the NFT's incremental
method drives it at constant ``fn``.

Two numba variants of the driver exist, defined as *separate* Python functions so that their
``cache=True`` entries do not collide (docs/performance.md): ``_path_serial`` and
``_path_parallel`` (``prange`` over asperity blocks).  :func:`use_parallel` picks one from N
and the thread count.  Both give bit-identical results.

The tip radius ``beta`` (and ``tpb = tau pi beta``) reaches the compiled code either as one
float (every asperity alike: the paper's lattice) or as (N,) arrays ``beta_i`` (a measured
surface); :mod:`.broadcast` compiles both from the same source, the float one with exactly the
scalar arithmetic.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from ..errors import InputError
from .asperities import AsperityParams
from .broadcast import at, gather, kernel_arg, take, unit_or, weighted
from .normal import solve_d, solve_d_path

#: Below this many asperities the serial sweep is used (a prange region costs ~10 us and
#: much more on a busy machine).
PARALLEL_MIN_N = 20_000


#: Asperities per cache block of a path (z 8 KB + q 16 KB: L1-resident over a segment).
BLOCK = 1024
#: Steps per segment of a path (bounds the partial-sum buffer to nb x SEG x 3).
SEG = 256
#: Segments at least this long run on height-sorted blocks (touching prefix only).
SORT_MIN_STEPS = 8
_FM = {"reassoc", "nsz", "contract"}   # vectorised reductions and FMA: round-off only


@njit(cache=True, error_model="numpy", fastmath=_FM)
def _steps(qx, qy, zb, d, du, t0, t1, beta, g8, tpb, acc):
    """Steps ``t0 <= t < t1`` of the stick/slip law for one block, structure of arrays.

    ``qx, qy, zb`` (B,) are the block's state and heights, ``beta, tpb`` its tip radii and
    ``tau pi beta`` (floats, or (B,) arrays); ``acc[t - t0]`` receives
    ``(sum q_x, sum q_y, sum beta_i delta_+)`` (the ``beta`` of a float is applied by the
    caller).  Branch-free (selects) so that LLVM vectorises it.
    """
    n = zb.shape[0]
    for t in range(t0, t1):
        dt = d[t]
        dux = du[t, 0]
        duy = du[t, 1]
        sx = 0.0
        sy = 0.0
        sd = 0.0
        for i in range(n):
            dl = zb[i] - dt
            on = dl > 0.0
            dp = max(dl, 0.0)                      # delta_+
            k = g8 * math.sqrt(at(beta, i) * dp)   # k = 8 G* a,  a = sqrt(beta delta)
            c = at(tpb, i) * dp                    # c = tau A = tau pi beta delta
            ax = qx[i] + k * dux                   # trial  q* = q + k du
            ay = qy[i] + k * duy
            ax = ax if on else 0.0                 # out of contact: released
            ay = ay if on else 0.0
            n2 = ax * ax + ay * ay
            s = c / math.sqrt(n2) if n2 > c * c else 1.0   # slide: radial return
            ax *= s
            ay *= s
            qx[i] = ax
            qy[i] = ay
            sx += ax
            sy += ay
            sd += weighted(beta, i, dp)
        acc[t - t0, 0] = sx
        acc[t - t0, 1] = sy
        acc[t - t0, 2] = sd


@njit(cache=True, error_model="numpy", fastmath=_FM)
def _steps_sorted(qx, qy, zb, d, du, t0, t1, beta, g8, tpb, acc):
    """As :func:`_steps` for a block sorted by decreasing height: only the contact prefix.

    With ``zb`` (B,) decreasing, the touching asperities at step ``t`` are the prefix
    ``i < m_t``, ``m_t = #{zb > d_t}`` (binary search).  Asperities in ``[m_t, h)``, where
    ``h`` bounds the possibly non-zero state, are released (``q = 0``) and ``h = m_t``; the
    law runs on the prefix only, every element of which is in contact (no select needed).
    """
    n = zb.shape[0]
    h = n
    for t in range(t0, t1):
        dt = d[t]
        dux = du[t, 0]
        duy = du[t, 1]
        lo = 0
        hi = n
        while lo < hi:
            mid = (lo + hi) // 2
            if zb[mid] > dt:
                lo = mid + 1
            else:
                hi = mid
        m = lo
        for i in range(m, h):
            qx[i] = 0.0
            qy[i] = 0.0
        h = m
        sx = 0.0
        sy = 0.0
        sd = 0.0
        for i in range(m):
            dl = zb[i] - dt                        # delta > 0 on the prefix
            k = g8 * math.sqrt(at(beta, i) * dl)
            c = at(tpb, i) * dl
            ax = qx[i] + k * dux
            ay = qy[i] + k * duy
            n2 = ax * ax + ay * ay
            s = c / math.sqrt(n2) if n2 > c * c else 1.0
            ax *= s
            ay *= s
            qx[i] = ax
            qy[i] = ay
            sx += ax
            sy += ay
            sd += weighted(beta, i, dl)
        acc[t - t0, 0] = sx
        acc[t - t0, 1] = sy
        acc[t - t0, 2] = sd


@njit(cache=True, error_model="numpy")
def _block(q, z, d, du, t0, t1, i0, i1, beta, g8, tpb, acc):
    """Copy block ``i0:i1`` of ``q`` (N, 2) to local SoA buffers, run the steps, copy back.

    For segments of at least ``SORT_MIN_STEPS`` steps the block is first permuted to
    decreasing height (an O(B log B) sort amortised over the steps) so that each step visits
    only the touching prefix (:func:`_steps_sorted`); per-asperity ``beta, tpb`` follow.
    """
    m = i1 - i0
    qx = np.empty(m)
    qy = np.empty(m)
    if t1 - t0 >= SORT_MIN_STEPS:
        perm = np.argsort(-z[i0:i1])
        zb = np.empty(m)
        for j in range(m):
            i = i0 + perm[j]
            zb[j] = z[i]
            qx[j] = q[i, 0]
            qy[j] = q[i, 1]
        _steps_sorted(qx, qy, zb, d, du, t0, t1, gather(beta, i0, perm), g8,
                      gather(tpb, i0, perm), acc)
        for j in range(m):
            i = i0 + perm[j]
            q[i, 0] = qx[j]
            q[i, 1] = qy[j]
    else:
        for i in range(m):
            qx[i] = q[i0 + i, 0]
            qy[i] = q[i0 + i, 1]
        _steps(qx, qy, z[i0:i1], d, du, t0, t1, take(beta, i0, i1), g8, take(tpb, i0, i1),
               acc)
        for i in range(m):
            q[i0 + i, 0] = qx[i]
            q[i0 + i, 1] = qy[i]


@njit(cache=True, error_model="numpy")
def _reduce_blocks(acc, t0, t1, area, pib, ft, sr):
    """Sum the per-block partial sums in block order (deterministic) into ft, sr."""
    for t in range(t0, t1):
        sx = 0.0
        sy = 0.0
        sd = 0.0
        for b in range(acc.shape[0]):
            sx += acc[b, t - t0, 0]
            sy += acc[b, t - t0, 1]
            sd += acc[b, t - t0, 2]
        ft[t, 0] = sx / area
        ft[t, 1] = sy / area
        sr[t] = pib * sd


# Deliberate twin of _path_parallel (range vs prange): cache=True would merge one function's.
@njit(cache=True, error_model="numpy")
def _path_serial(q, z, d, du, beta, g8, tpb, area, ft, sr):
    n = z.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    T = d.shape[0]
    acc = np.empty((nb, min(SEG, T), 3))
    pib = math.pi * unit_or(beta) / area
    for t0 in range(0, T, SEG):
        t1 = min(t0 + SEG, T)
        for b in range(nb):
            _block(q, z, d, du, t0, t1, b * BLOCK, min((b + 1) * BLOCK, n), beta, g8, tpb,
                   acc[b])
        _reduce_blocks(acc, t0, t1, area, pib, ft, sr)


@njit(cache=True, error_model="numpy", parallel=True)
def _path_parallel(q, z, d, du, beta, g8, tpb, area, ft, sr):
    n = z.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    T = d.shape[0]
    acc = np.empty((nb, min(SEG, T), 3))
    pib = math.pi * unit_or(beta) / area
    for t0 in range(0, T, SEG):
        t1 = min(t0 + SEG, T)
        for b in prange(nb):
            _block(q, z, d, du, t0, t1, b * BLOCK, min((b + 1) * BLOCK, n), beta, g8, tpb,
                   acc[b])
        _reduce_blocks(acc, t0, t1, area, pib, ft, sr)


def use_parallel(n: int) -> bool:
    """Whether the ``prange`` sweep pays for ``n`` asperities on the current thread count."""
    return n >= PARALLEL_MIN_N and numba.get_num_threads() > 1


def _coeffs(p: AsperityParams, n: int):
    """``(beta, 8 G*, tau pi beta)``: the per-asperity constants of the sweep (``beta`` and
    ``tau pi beta`` floats for a uniform tip radius, (n,) arrays for ``p.betas``)."""
    if p.betas is None:
        return p.beta, 8.0 * p.G_star, p.tau * math.pi * p.beta
    if p.betas.size != n:
        raise InputError(f"{p.betas.size} tip radii for {n} asperities", key="surface.beta")
    b = kernel_arg(p.betas)
    return b, 8.0 * p.G_star, p.tau * math.pi * b


def _check_state(q, z):
    if not (isinstance(z, np.ndarray) and z.dtype == np.float64 and z.ndim == 1
            and z.flags.c_contiguous):
        z = np.ascontiguousarray(z, dtype=np.float64)
        if z.ndim != 1:
            raise InputError(f"heights must be 1-D (N,), got shape {z.shape}", key="z")
    if not (isinstance(q, np.ndarray) and q.dtype == np.float64 and q.shape == (z.size, 2)
            and q.flags.c_contiguous and q.flags.writeable):
        raise InputError(f"state q must be a writable C-contiguous float64 array of shape "
                         f"({z.size}, 2), got {getattr(q, 'shape', None)}", key="q")
    return z


def new_state(n: int) -> np.ndarray:
    """A state at rest: ``q = 0``, shape (n, 2)."""
    return np.zeros((int(n), 2))


def update(q, z, d: float, du, p: AsperityParams, parallel: bool | None = None):
    """One increment of the stick/slip law for every asperity, in place.

    Parameters
    ----------
    q : ndarray, shape (N, 2), float64, C-contiguous
        Tangential forces of the asperities, N.  Updated in place.
    z : ndarray, shape (N,)
        Heights, mm.
    d : float
        The flat position for this increment, mm (new compressions ``delta = z - d``).
    du : array_like, shape (2,)
        Increment of the flat's tangential displacement relative to the rubber, mm.
    p : AsperityParams
    parallel : bool or None
        ``prange`` sweep; None: :func:`use_parallel`.

    Returns
    -------
    ft : ndarray, shape (2,)
        Friction stress on the rubber ``sum q / Aa``, MPa.
    sr : float
        Real contact ratio ``pi beta sum delta_+ / Aa``.

    Notes
    -----
    For each asperity ``i`` (docs/model.md §1.5), with ``delta_i = z_i - d``:

    1. out of contact, ``delta_i <= 0``: ``q_i = 0`` (the force is released; no memory);
    2. trial: ``k_i = 8 G* sqrt(beta_i delta_i)`` at the *new* ``delta_i``,
       ``q_i* = q_i + k_i du``;
    3. check: ``c_i = tau A_i = tau pi beta_i delta_i``; stick iff ``|q_i*| <= c_i``;
    4. correct (slide): ``q_i = c_i q_i* / |q_i*|`` (radial return to the circle).

    Then ``ft = sum_i q_i / Aa`` (2,), ``Sr = sum_i A_i / Aa`` (``beta_i = beta`` or the
    per-asperity radii of ``p.betas``).  The force on the rubber points
    along the elastic part of ``u`` (the flat drags the rubber).  The check compares
    ``|q*|^2`` with ``c^2``.  Cost: one pass over ``z`` (8 B)
    and ``q`` (16 B read, 16 B written) per asperity.  This is :func:`path` with T = 1.
    """
    du = np.asarray(du, dtype=float)
    if du.shape != (2,):
        raise InputError(f"du must have shape (2,), got {du.shape}", key="du")
    ft, sr = path(q, z, np.array([float(d)]), du.reshape(1, 2), p, parallel)
    return ft[0], float(sr[0])


def step_fn(q, z, fn_target: float, du, p: AsperityParams, parallel: bool | None = None,
            d0: float | None = None):
    """Solve ``d`` for the normal stress ``fn_target``, then apply :func:`update`.

    Parameters
    ----------
    q, z, du, p, parallel
        As in :func:`update`.
    fn_target : float
        Normal stress of this step, MPa; ``<= 0`` releases every asperity.
    d0 : float, optional
        Warm start of the normal solve (e.g. the previous step's ``d``).

    Returns
    -------
    ft : ndarray, shape (2,)
        MPa.
    sr : float
    d : float
        The flat position solved for ``fn_target``, mm.

    Notes
    -----
    ``d`` from :func:`meso_macro.meso.normal.solve_d` (``fn(d) = fn_target`` to ~1e-13), then
    the trial/check/correct steps of :func:`update` at ``delta = z - d``.
    """
    z = _check_state(q, z)
    d = solve_d(z, fn_target, p, d0=d0)
    ft, sr = update(q, z, d, du, p, parallel)
    return ft, sr, d


def path(q, z, d, du, p: AsperityParams, parallel: bool | None = None):
    """Apply T increments at prescribed flat positions ``d`` (T,) and increments ``du`` (T, 2).

    Parameters
    ----------
    q : ndarray, shape (N, 2), float64, C-contiguous
        Asperity forces, N; updated in place.
    z : ndarray, shape (N,)
        Heights, mm.
    d : array_like, shape (T,)
        Flat position at each increment, mm (e.g. :func:`meso_macro.meso.normal.solve_d_path`).
    du : array_like, shape (T, 2)
        Displacement increments of the flat relative to the rubber, mm.
    p : AsperityParams
    parallel : bool or None
        ``prange`` over asperity blocks; None: :func:`use_parallel`.

    Returns
    -------
    ft : ndarray, shape (T, 2)
        Friction stress after each increment, MPa.
    sr : ndarray, shape (T,)
        Real contact ratio after each increment.

    Notes
    -----
    The law of :func:`update` for ``t = 0 .. T-1``; ``q`` (N, 2) is updated in place and
    holds the final state.  Asperities are independent once ``d(t)`` is known, so the loop is
    blocked for the caches: each block of ``BLOCK`` asperities is copied to local
    structure-of-arrays buffers ``qx, qy`` (B,), runs a segment of ``SEG`` steps while
    L1-resident (vectorised; the slide is a select), and writes per-block partial sums
    ``acc[b, t] = (sum q_x, sum q_y, sum delta_+)`` (nb, SEG, 3), reduced afterwards in
    block order.  For segments of ``SORT_MIN_STEPS`` steps or more a block is permuted to
    decreasing height once, so that each step only visits its touching prefix
    ``z > d_t`` (found by bisection) and zeroes the asperities that just left contact; shorter
    segments (e.g. :func:`update`) run on all asperities with out-of-contact as a select.
    The parallel variant runs the blocks in ``prange`` (one parallel region per segment, not
    per step) and is bit-identical to the serial one.
    """
    z = _check_state(q, z)
    d = np.ascontiguousarray(d, dtype=np.float64).reshape(-1)
    du = np.ascontiguousarray(du, dtype=np.float64)
    if du.shape != (d.size, 2):
        raise InputError(f"du must have shape ({d.size}, 2), got {du.shape}", key="du")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(du))):
        raise InputError("d and du must be finite", key="du")
    ft = np.empty((d.size, 2))
    sr = np.empty(d.size)
    par = use_parallel(z.size) if parallel is None else bool(parallel)
    run = _path_parallel if par else _path_serial
    beta, g8, tpb = _coeffs(p, z.size)
    run(q, z, d, du, beta, g8, tpb, p.area, ft, sr)
    return ft, sr


def drive(q, z, fn, u, p: AsperityParams, u0=None, parallel: bool | None = None):
    """Drive the surface by a normal-stress history and a 2-D displacement history.

    Parameters
    ----------
    q : ndarray, shape (N, 2)
        Initial state (e.g. :func:`new_state`), updated in place.
    z : ndarray, shape (N,)
        Heights, mm.
    fn : array_like, shape (T,)
        Normal stress at each step, MPa (``<= 0``: out of contact).
    u : array_like, shape (T, 2)
        Tangential displacement of the flat relative to the rubber at each step, mm.
    p : AsperityParams
    u0 : array_like, shape (2,), optional
        Displacement at which ``q`` was last updated (default 0): ``du_0 = u_0 - u0``.
    parallel : bool or None

    Returns
    -------
    ft : ndarray, shape (T, 2)
        Mesoscale friction stress, MPa.
    sr : ndarray, shape (T,)
        Real contact ratio.
    d : ndarray, shape (T,)
        Flat position of each step, mm.

    Notes
    -----
    ``d_t`` solves ``fn(d_t) = fn_t`` (:func:`meso_macro.meso.normal.solve_d_path`, warm
    started from ``d_{t-1}``); ``du_t = u_t - u_{t-1}``; then :func:`path`.
    """
    z = _check_state(q, z)
    u = np.asarray(u, dtype=float)
    fn = np.asarray(fn, dtype=float).reshape(-1)
    if u.shape != (fn.size, 2):
        raise InputError(f"u must have shape ({fn.size}, 2), got {u.shape}", key="u")
    u0 = np.zeros(2) if u0 is None else np.asarray(u0, dtype=float).reshape(2)
    du = np.diff(np.vstack([u0[None, :], u]), axis=0)
    d = solve_d_path(z, fn, p)
    ft, sr = path(q, z, d, du, p, parallel)
    return ft, sr, d
