"""The GW asperity in time: viscoelastic Hertz–Mindlin contacts with a Tresca or a
rate-and-state junction (docs/model.md §8.8).

State of every asperity ``i`` (a :class:`TimeState`):

- ``Q`` (N, K+1, 2): the tangential force split as ``q_i = Q_i0 + Σ_k Q_ik`` (N): the relaxed
  part and one Prony part per relaxation time;
- ``h`` (N, K) and ``m`` (N,): the normal hereditary variables ``h_ik = ∫ e^{-(t-s)/t_k} dm_i``
  of the running maximum ``m_i`` of ``g_i = δ_i^{3/2}`` since the asperity touched;
- ``theta`` (N,): the junction's age, s (``rate_state`` only).

One step takes the new flat position (solved for ``fn``), a displacement increment ``du`` (2,)
and a time step ``dt`` and updates the state by a trial, a check and a correction
(:func:`drive`).  Without Prony terms the normal solve is the elastic one
(:func:`meso_macro.meso.normal.solve_d_path`), and with ``junction: tresca`` as well the step is
:func:`meso_macro.meso.kernel.path` itself (the elastic kernel's ``q``, ``ft``, ``Sr``, bit for
bit; the clock then plays no part).

Units: mm, N, MPa, s, mm/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import InputError, NumericalError
from ..friction.rate_state import RateState
from .asperities import AsperityParams
from .junction import slip_step
from .kernel import path
from .normal import solve_d_path
from .viscoelastic import Prony

#: Relative residual of the viscoelastic normal solve (as :data:`meso_macro.meso.normal.RTOL`).
RTOL = 1e-13
RTOL_FAIL = 1e-9
MAX_ITER = 200


@dataclass(frozen=True)
class TimeMaterial:
    """The rubber and the junction in time.

    Attributes
    ----------
    prony : Prony or None
        Relaxation ``E(t) = E_inf + Σ E_k e^{-t/t_k}``, ``E_inf = material.E``; None: elastic.
    rate_state : RateState or None
        ``material.junction: rate_state`` parameters; None: Tresca (``q ≤ τ A``).
    """

    prony: Prony | None = None
    rate_state: RateState | None = None

    @property
    def K(self) -> int:
        """Number of Prony terms."""
        return 0 if self.prony is None else int(self.prony.E.size)

    @property
    def ratios(self) -> np.ndarray:
        """``r_k = E_k / E_inf`` (K,): each contact modulus relaxes as ``1 + Σ r_k e^{-t/t_k}``."""
        if self.prony is None:
            return np.zeros(0)
        return np.ascontiguousarray(self.prony.E / self.prony.E_inf)

    @property
    def times(self) -> np.ndarray:
        """``t_k`` (K,), s."""
        return np.zeros(0) if self.prony is None else np.ascontiguousarray(self.prony.t)

    def theta_fresh(self) -> float:
        """Age of a freshly formed contact, ``D_c / v0`` s: the age at which the evolution term
        ``b ln(v0 θ/D_c)`` vanishes (docs/model.md §8.8); 1 s (unused) with Tresca."""
        rs = self.rate_state
        return 1.0 if rs is None else rs.dc / rs.v0

    @classmethod
    def from_config(cls, cfg: dict, path=None) -> "TimeMaterial":
        """From ``material.{E, viscoelastic, junction, rate_state}`` of a resolved config."""
        m = cfg["material"]
        terms = m.get("viscoelastic") or []
        prony = Prony.from_config(m["E"], terms, path) if len(terms) else None
        rs = None
        if m.get("junction", "tresca") == "rate_state":
            sec = {k: v for k, v in (m.get("rate_state") or {}).items() if v is not None}
            rs = RateState.from_config(sec, path)
        return cls(prony, rs)


def rate_on(cfg: dict) -> bool:
    """Whether a config has rate effects: Prony terms or ``material.junction: rate_state``."""
    m = cfg["material"]
    return bool(m.get("viscoelastic")) or m.get("junction", "tresca") == "rate_state"


@dataclass
class TimeState:
    """Per-asperity state of the time kernel (see the module docstring), and the flat's
    displacement ``u`` (2,) mm and the time ``t`` s (None: not started) it was last updated
    at; updated in place by :func:`drive`."""

    Q: np.ndarray
    h: np.ndarray
    m: np.ndarray
    theta: np.ndarray
    u: np.ndarray = field(default_factory=lambda: np.zeros(2))
    t: float | None = None

    @property
    def q(self) -> np.ndarray:
        """(N, 2) tangential forces ``Σ_j Q_ij``, N."""
        return self.Q.sum(axis=1)


def new_state(n: int, mat: TimeMaterial) -> TimeState:
    """A state at rest: nothing touched yet (``q = 0, h = 0, m = 0``, fresh ages)."""
    K = mat.K
    return TimeState(np.zeros((int(n), K + 1, 2)), np.zeros((int(n), K)), np.zeros(int(n)),
                     np.full(int(n), mat.theta_fresh()))


@njit(cache=True, error_model="numpy")
def _weights(dt, tk, r):
    """``(e_k, w_k, r_k w_k, W = Σ r_k w_k)`` of one step
    (:func:`.viscoelastic.hereditary_step`)."""
    K = tk.shape[0]
    dec = np.empty(K)
    wk = np.empty(K)
    rw = np.empty(K)
    W = 0.0
    for k in range(K):
        x = dt / tk[k]
        dec[k] = math.exp(-x)
        wk[k] = -math.expm1(-x) / x if x > 1e-8 else 1.0 - 0.5 * x
        rw[k] = r[k] * wk[k]
        W += rw[k]
    return dec, wk, rw, W


@njit(cache=True, error_model="numpy")
def _normal_sums(z, rb, d, P, m, W):
    """``(S, kn)``: ``S(d) = Σ √β_i f_i(g_i)`` and ``kn = -dS/dd`` at flat position ``d``.

    ``f_i = (1 + W) g + P_i - W m_i`` while ``g = (z_i - d)_+^{3/2} >= m_i`` (loading: the
    hereditary integral, Lee–Radok), ``f_i = g (1 + P_i / m_i)`` below (receding).
    """
    S = 0.0
    kn = 0.0
    for i in range(z.shape[0]):
        dl = z[i] - d
        if dl <= 0.0:
            continue
        r = math.sqrt(dl)
        g = dl * r
        if g >= m[i]:
            f = (1.0 + W) * g + P[i] - W * m[i]
            fp = 1.0 + W
        else:
            fp = 1.0 + P[i] / m[i]
            f = g * fp
        S += rb[i] * f
        kn += rb[i] * fp * 1.5 * r
    return S, kn


@njit(cache=True, error_model="numpy")
def _solve_normal(z, rb, target, zmax, rb_min, d0, P, m, W):
    """Bracketed Newton on ``S(d)^{2/3}`` for ``S(d) = target > 0`` (as
    :func:`meso_macro.meso.normal.solve_d`).  Returns ``(d, relative residual)``."""
    lo = zmax - (target / rb_min) ** (2.0 / 3.0)   # S >= the elastic sum: S(lo) >= target
    hi = zmax
    t23 = target ** (2.0 / 3.0)
    d = d0 if lo < d0 < hi else lo
    best_d = lo
    best_r = np.inf
    for _ in range(MAX_ITER):
        S, kn = _normal_sums(z, rb, d, P, m, W)
        rel = abs(S - target) / target
        if rel < best_r:
            best_r = rel
            best_d = d
        if rel <= RTOL:
            break
        if S > target:
            lo = d
        else:
            hi = d
        if kn > 0.0 and S > 0.0:
            dn = d + 1.5 * S ** (1.0 / 3.0) * (S ** (2.0 / 3.0) - t23) / kn
        else:
            dn = 0.5 * (lo + hi)
        if not (lo < dn < hi):
            dn = 0.5 * (lo + hi)
        if dn == d or not (hi - lo > 4.0 * 2.220446049250313e-16 * max(abs(lo), abs(hi))):
            break
        d = dn
    return best_d, best_r


@njit(cache=True, error_model="numpy")
def _tangential(Q, h, m, theta, z, d, dux, duy, dt, beta, g8, tpb, r, dec, wk, rw, W,
                junction, rs, theta0):
    """One step's trial/check/correct for every asperity at flat position ``d``; returns
    ``(Σ q_x, Σ q_y, Σ β_i δ_+)``.  See :func:`drive`, Notes."""
    n = z.shape[0]
    K = r.shape[0]
    sx = 0.0
    sy = 0.0
    sd = 0.0
    for i in range(n):
        dl = z[i] - d
        if not dl > 0.0:                       # out of contact: the state is cleared
            for j in range(K + 1):
                Q[i, j, 0] = 0.0
                Q[i, j, 1] = 0.0
            for k in range(K):
                h[i, k] = 0.0
            m[i] = 0.0
            theta[i] = theta0
            continue
        # normal: the hereditary variables of the running maximum of g = delta^1.5
        if K > 0:
            g = dl * math.sqrt(dl)
            mn = max(m[i], g)
            for k in range(K):
                h[i, k] = dec[k] * h[i, k] + (mn - m[i]) * wk[k]
            m[i] = mn
        # trial: q* = Q_0 + sum_k e^{-dt/t_k} Q_k + k_eff du,  k_eff = 8 G* a (1 + W)
        kinf = g8 * math.sqrt(beta[i] * dl)
        ke = kinf * (1.0 + W)
        rx = Q[i, 0, 0]
        ry = Q[i, 0, 1]
        for k in range(K):
            rx += dec[k] * Q[i, k + 1, 0]
            ry += dec[k] * Q[i, k + 1, 1]
        ax = rx + ke * dux
        ay = ry + ke * duy
        n2 = ax * ax + ay * ay
        # check and correct
        if junction == 0:                      # Tresca: q <= tau A, radial return
            c = tpb[i] * dl
            s = c / math.sqrt(n2) if n2 > c * c else 1.0
        elif n2 > 0.0 and dt > 0.0:            # rate and state: the implicit slip of the step
            qn = math.sqrt(n2)
            A = math.pi * beta[i] * dl
            ds, tau, th = slip_step(qn, ke, A, dt, theta[i],
                                    math.sqrt(dux * dux + duy * duy), rs[0], rs[1], rs[2],
                                    rs[3], rs[4])
            theta[i] = th
            s = A * tau / qn
        else:                                  # unloaded or instantaneous: no slip, ageing
            theta[i] = theta[i] + dt
            s = 1.0
        ax *= s
        ay *= s
        # the elastic slip of the step, du - slip, feeds the Prony parts; Q_0 closes the sum
        if K > 0:
            ex = dux - (1.0 - s) * (rx + ke * dux) / ke
            ey = duy - (1.0 - s) * (ry + ke * duy) / ke
            px = 0.0
            py = 0.0
            for k in range(K):
                Q[i, k + 1, 0] = dec[k] * Q[i, k + 1, 0] + kinf * rw[k] * ex
                Q[i, k + 1, 1] = dec[k] * Q[i, k + 1, 1] + kinf * rw[k] * ey
                px += Q[i, k + 1, 0]
                py += Q[i, k + 1, 1]
            Q[i, 0, 0] = ax - px
            Q[i, 0, 1] = ay - py
        else:
            Q[i, 0, 0] = ax
            Q[i, 0, 1] = ay
        sx += ax
        sy += ay
        sd += beta[i] * dl
    return sx, sy, sd


@njit(cache=True, error_model="numpy")
def _drive(Q, h, m, theta, z, rb, rb_min, target, d_in, du, dt, beta, g8, tpb, r, tk,
           junction, rs, theta0, area, ft, sr, d_out, rel_out):
    n = z.shape[0]
    K = r.shape[0]
    zmax = z[0]
    for i in range(n):
        zmax = max(zmax, z[i])
    P = np.zeros(n)
    d_prev = np.nan
    for t in range(du.shape[0]):
        dec, wk, rw, W = _weights(dt[t], tk, r)
        if K > 0:
            if target[t] <= 0.0:
                d = zmax
                rel_out[t] = 0.0
            else:
                for i in range(n):
                    s = 0.0
                    for k in range(K):
                        s += r[k] * dec[k] * h[i, k]
                    P[i] = s
                d, rel = _solve_normal(z, rb, target[t], zmax, rb_min, d_prev, P, m, W)
                rel_out[t] = rel
                d_prev = d
        else:
            d = d_in[t]
            rel_out[t] = 0.0
        d_out[t] = d
        sx, sy, sd = _tangential(Q, h, m, theta, z, d, du[t, 0], du[t, 1], dt[t], beta, g8,
                                 tpb, r, dec, wk, rw, W, junction, rs, theta0)
        ft[t, 0] = sx / area
        ft[t, 1] = sy / area
        sr[t] = math.pi * sd / area


def drive(state: TimeState, z, fn, u, time, p: AsperityParams, mat: TimeMaterial):
    """Drive the surface in time by ``fn(t)``, ``u(t)`` and the clock ``time(t)``.

    Parameters
    ----------
    state : TimeState
        Initial state (:func:`new_state`), updated in place; its ``u`` and ``t`` are where the
        history continues from (``t`` None: the first step is instantaneous, ``dt = 0``), and
        become ``u[-1]``, ``time[-1]``.
    z : ndarray, shape (N,)
        Heights, mm.
    fn : array_like, shape (T,)
        Normal stress at each step, MPa (``<= 0``: out of contact).
    u : array_like, shape (T, 2)
        Displacement of the flat relative to the rubber, mm.
    time : array_like, shape (T,)
        Non-decreasing times, s (``dt = 0``: an instantaneous, glassy step).
    p : AsperityParams
        ``E*, G*`` the relaxed moduli (``material.E``), ``tau`` (Tresca), tip radii, ``Aa``.
    mat : TimeMaterial

    Returns
    -------
    ft : ndarray, shape (T, 2)
        Friction stress ``Σ q_i / Aa``, MPa.
    sr : ndarray, shape (T,)
        Real contact ratio ``π Σ β_i δ_+ / Aa``.
    d : ndarray, shape (T,)
        Flat position, mm.

    Notes
    -----
    Every contact modulus relaxes as ``φ(t) = 1 + Σ_k r_k e^{-t/t_k}``, ``r_k = E_k/E_inf``
    (constant ``ν``).  A step ``dt`` has the Prony weights ``e_k = e^{-dt/t_k}``,
    ``w_k = t_k (1 - e_k)/dt`` and ``W = Σ r_k w_k`` (the increment linear in the step,
    :func:`.viscoelastic.hereditary_step`).  Per step (docs/model.md §8.8):

    1. *Normal solve.*  The force of asperity ``i`` is
       ``F_i = (4/3) E* √β_i [g_i + (g_i/m_i) Σ_k r_k h_ik]``, ``g = δ^{3/2}``, with ``m_i``
       the running maximum of ``g_i`` and ``h_ik`` the hereditary variables of ``m_i``: while
       ``g_i = m_i`` (the radius grows) this is Lee–Radok exactly; when the radius recedes it
       is the hereditary integral truncated at the last time the radius had its present value
       (Ting) with the truncated history taken proportional, ``h_k(t1) ≈ (g/m) h_k``.  Given
       the step's start, ``F_i`` is continuous and increasing in ``g_i``, so ``Σ F_i(d) =
       fn Aa`` has one root, found by bracketed Newton on ``S^{2/3}`` (tolerance
       :data:`RTOL`).  Without Prony terms: :func:`meso_macro.meso.normal.solve_d_path`.
    2. *Trial.*  ``q_i = Q_i0 + Σ_k Q_ik`` with ``Q_ik = G*_k ∫ e^{-(t-s)/t_k} 8 a_i(s)
       ds_e(s)``, ``s_e`` the elastic slip (Mindlin: ``kt = 8 G*(t) a``, each increment with
       the contact radius of its step).  Trial (no slip):
       ``q* = Q_0 + Σ e_k Q_k + k_e Δu``, ``k_e = 8 G* a_i (1 + W)``.
    3. *Check and correct.*  ``tresca``: ``|q*| ≤ τ A_i``, else radial return to the circle.
       ``rate_state``: the slip ``Δs`` along ``q*`` solves ``|q*| - k_e Δs =
       A_i τ(Δs/dt, θ_new(Δs))`` (arcsinh form, :func:`meso_macro.friction.rate_state.
       junction_strength`; ``θ_new`` the ageing law at the constant rate ``Δs/dt`` over the
       step, :func:`~meso_macro.friction.rate_state.age`), one scalar equation per asperity
       solved by bracketed Newton in ``ln Δs`` (:func:`.junction.slip_step`).  A loaded
       contact always slips a little (the arcsinh strength vanishes at rest): creep.
    4. The elastic slip ``Δu - Δs`` feeds ``Q_k`` and ``Q_0 = q - Σ Q_k``.

    An asperity out of contact (``δ ≤ 0``) has ``q = h = m = 0`` and the age of a fresh
    contact, ``θ = D_c/v0`` (:meth:`TimeMaterial.theta_fresh`).  Without Prony terms and with
    Tresca the drive is :func:`meso_macro.meso.kernel.path` on ``Q_0`` (bit for bit the
    elastic kernel; ``time`` plays no part).

    Raises
    ------
    InputError
        Shapes that do not match, non-finite input, decreasing ``time``, a sliding step with
        ``dt = 0`` under a rate-and-state junction.
    NumericalError
        A viscoelastic normal solve whose residual stayed above ``RTOL_FAIL``.
    """
    z = np.ascontiguousarray(z, dtype=np.float64)
    n = z.size
    fn = np.ascontiguousarray(fn, dtype=np.float64).reshape(-1)
    T = fn.size
    u = np.asarray(u, dtype=float)
    time = np.asarray(time, dtype=float).reshape(-1)
    if u.shape != (T, 2) or time.shape != (T,):
        raise InputError(f"u must have shape ({T}, 2) and time ({T},), got {u.shape} and "
                         f"{time.shape}", key="u")
    if not (np.all(np.isfinite(fn)) and np.all(np.isfinite(u)) and np.all(np.isfinite(time))):
        raise InputError("fn, u and time must be finite", key="fn")
    u0 = np.asarray(state.u, dtype=float).reshape(2)
    t0 = float(time[0]) if state.t is None else float(state.t)
    du = np.ascontiguousarray(np.diff(np.vstack([u0[None, :], u]), axis=0))
    dt = np.diff(np.r_[t0, time])
    if np.any(dt < 0.0):
        raise InputError("time must be non-decreasing (s)", key="time")
    state.u, state.t = u[-1].copy(), float(time[-1])
    K = mat.K
    if state.Q.shape != (n, K + 1, 2) or state.h.shape != (n, K):
        raise InputError(f"state for {state.Q.shape[0]} asperities and "
                         f"{state.Q.shape[1] - 1} Prony terms, expected {n} and {K}",
                         key="state")
    beta = np.ascontiguousarray(np.full(n, p.beta) if p.betas is None else p.betas)
    if beta.size != n:
        raise InputError(f"{beta.size} tip radii for {n} asperities", key="surface.beta")
    tpb = p.tau * math.pi * beta
    rb = np.sqrt(beta)
    rs = mat.rate_state
    rsv = (np.zeros(5) if rs is None else
           np.array([rs.tau0, rs.a, rs.b, rs.v0, rs.dc], dtype=float))
    if rs is not None and np.any((dt == 0.0) & np.any(du != 0.0, axis=1)):
        raise InputError("a rate-and-state junction needs dt > 0 on every sliding step",
                         key="time")
    if K == 0 and rs is None:                  # elastic Tresca: meso/kernel.py itself
        q = np.ascontiguousarray(state.Q[:, 0, :])
        d = solve_d_path(z, fn, p)
        ft, sr = path(q, z, d, du, p)
        state.Q[:, 0, :] = q
        return ft, sr, d
    d_in = solve_d_path(z, fn, p) if K == 0 else np.zeros(T)
    target = fn * p.area / (4.0 / 3.0 * p.E_star)
    ft = np.empty((T, 2))
    sr = np.empty(T)
    d = np.empty(T)
    rel = np.empty(T)
    _drive(state.Q, state.h, state.m, state.theta, z, rb, float(rb.min()), target, d_in, du,
           dt, beta, 8.0 * p.G_star, tpb, mat.ratios, mat.times, 0 if rs is None else 1, rsv,
           mat.theta_fresh(), p.area, ft, sr, d, rel)
    bad = np.flatnonzero(~(rel <= RTOL_FAIL))
    if bad.size:
        t = int(bad[0])
        raise NumericalError(f"viscoelastic normal solve: step {t}, fn = {fn[t]:g} MPa reached "
                             f"only a relative residual {rel[t]:.3g}")
    return ft, sr, d
