r"""The subloading-friction law with its rate and state terms: return mapping and tangent.

The law of :mod:`meso_macro.friction.subloading` with the sliding-yield strength ``F``
(MPa, in place of the constant ``τ``) a state variable (docs/model.md §8.3)::

    T    = F φ(fn),   φ = T_0(fn)/τ            the pressure dependence of the rate-off law
    dF/dt = −κ (F/F_k − 1) |dup/dt| + ξ (1 − F/F_s)
    dft  = αt(fn) (du − dup),  dup = dλ ft/|ft|,  |ft| = R T,  dR = U(R) dλ

``F_s`` the static and ``F_k`` the kinetic strength (MPa), ``κ`` the softening per unit
plastic slip (MPa/mm), ``ξ`` the recovery rate at rest (MPa/s).  With ``κ = ξ = 0`` and
``F = τ`` this is the rate-off law; the caller then uses its kernel, bit for bit.

The direct rate term (docs/model.md §8.4) scales the yield strength by the plastic sliding
speed ``V = Δλ/Δt``: ``T = g(V) F φ(fn)``, ``g(V) = 1 + c ln((V + V_r)/V_0)``, ``c ≥ 0``;
``V_r > 0`` regularizes ``V → 0`` (``g(0) = 1 + c ln(V_r/V_0) > 0``).  With ``c = 0`` the
kernel takes the branch without it, bit for bit.  Steady sliding gives
``g(V) F_ss(V)`` (:func:`steady_yield`).

State per point: ``[ft_x, ft_y, R, F]`` (n, 4).  Inputs per step: ``p`` (end of step), ``Δu``
and the time step ``Δt`` (s).  Units: mm, MPa, s.

Notes
-----
**Strength over a step.**  Backward Euler, linear in the new ``F`` (see
:func:`meso_macro.friction.rate_state.strength_update`):

    F(Δλ) = (F_n + ξΔt + κΔλ) / (1 + ξΔt/F_s + κΔλ/F_k),
    F'(Δλ) = κ (1 − F/F_k) / (1 + ξΔt/F_s + κΔλ/F_k).

**Trial.**  ``fn = αn max(p, 0)``, ``a, a' = αt(fn), dαt/dfn``, ``φ, φ'``;
``ft* = ft_n + a Δu``, ``s = |ft*|``; the elastic strength ``F_e = F(0)`` (recovery only) and
``T_e = F_e φ``.

**Check.**  ``s ≤ R_n T_e``: elastic, ``ft = ft*``, ``R = s/T_e``, ``F = F_e``.

**Correct.**  The unknown is the plastic slip ``Δλ``; radial return gives
``|ft| = s − a Δλ = R T(Δλ)``, so ``R(Δλ) = (s − aΔλ)/(F(Δλ) φ)`` and

    h(Δλ) = R(Δλ) − R_n − U(R(Δλ)) Δλ = 0.

``R(Δλ)`` decreases when ``a > R φ κ (F/F_k − 1)/den`` (elastic stiffness above the softening
modulus: the local problem has one solution; :func:`check_softening` refuses parameters that
break it).  The root lies between ``Δλ_1``, where ``R = min(1, s/T_e)`` (``0`` if
``s/T_e ≤ 1``; else the root of a quadratic), with ``h ≥ 0``, and ``Δλ_0``, where
``R = R_n``, with ``h ≤ 0``.  Newton on ``h`` safeguarded by bisection.

**Direct rate term.**  Everywhere below ``F`` stands for the yield strength
``G(Δλ) = g(Δλ/Δt) F(Δλ)`` and ``F'`` for ``G' = g' F + g F'``, ``g' = c/(Δλ + V_r Δt)``
(``Δt`` is fixed over the step, so ``G`` depends on the displacements through ``Δλ`` only);
the stored state stays ``F``.  The bracket ends are then not quadratic roots: each is found
by safeguarded Newton on ``s − aΔλ − c_R φ G(Δλ)``, decreasing since ``G' > 0`` near
``Δλ = 0`` for ``c > 0``.

**Tangent.**  With ``m = s − aΔλ = |ft|``, ``n = ft*/s``, ``v = a'Δu``, implicit
differentiation of ``h(Δλ; s, fn) = 0``:

    h_λ  = R_λ (1 − U'Δλ) − U,  R_λ = −(a T + m φ F')/T²
    h_s  = (1 − U'Δλ)/T
    h_fn = (1 − U'Δλ)(−a'Δλ/T − m F φ'/T²)
    q    = ∂m/∂s = 1 + a h_s/h_λ,   ∂m/∂fn|_s = −a'Δλ + a h_fn/h_λ

    ∂ft/∂Δu = a [ q n nᵀ + (m/s)(I − n nᵀ) ]
    ∂ft/∂p  = αn [ (∂m/∂fn|_s + q n·v) n + (m/s)(I − n nᵀ) v ]
    ∂fn/∂p  = αn.

Elastic: ``∂ft/∂Δu = a I``, ``∂ft/∂p = αn a' Δu``.  Open (``p ≤ 0``): ``fn = ft = 0``,
``R = 0``, and ``F`` recovers at rest (the point's surfaces age while apart).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import InputError
from .subloading import _forms

_HALF_PI = 0.5 * math.pi
_MAX_ITER = 200


@njit(cache=True, inline="always")
def _U(R, r, evo):
    """``(U(R), U'(R))``: cot ``r cot(πR/2)``, log ``−r ln R``."""
    if evo == 0:
        S = math.sin(_HALF_PI * R)
        if R > 0.5:
            C = math.sin(_HALF_PI * (1.0 - R))
        else:
            C = math.cos(_HALF_PI * R)
        return r * C / S, -r * _HALF_PI / (S * S)
    return -r * math.log(R), -r / R


@njit(cache=True, inline="always")
def _strength(Fn, dlam, dt, Fs, Fk, kap, xi):
    """``(F(Δλ), F'(Δλ))`` of the backward-Euler strength update."""
    den = 1.0 + xi * dt / Fs + kap * dlam / Fk
    F = (Fn + xi * dt + kap * dlam) / den
    return F, kap * (1.0 - F / Fk) / den


@njit(cache=True, inline="always")
def _gain(dlam, dt, c, v0, vr):
    """``(g, dg/dΔλ)`` of the direct rate factor ``g(V) = 1 + c ln((V + V_r)/V_0)``,
    ``V = Δλ/Δt``; ``(1, 0)`` without the term (``c = 0``) or without time (``Δt ≤ 0``)."""
    if c == 0.0 or not (dt > 0.0):
        return 1.0, 0.0
    return 1.0 + c * math.log((dlam / dt + vr) / v0), c / (dlam + vr * dt)


@njit(cache=True, inline="always")
def _yield(Fn, Fx, dlam, dt, rp):
    """``(G, G', F_1)``: the rate-scaled strength ``G = g(Δλ/Δt) Σ_j F_j(Δλ)``, its slope in
    ``Δλ`` and the first mode's ``F_1(Δλ)`` (``rp = [F_s, F_k, κ, ξ, c, V_0, V_r]`` then
    ``[F_s, F_k, κ, ξ]`` of each further mode, whose states are ``Fx``)."""
    F, Fp = _strength(Fn, dlam, dt, rp[0], rp[1], rp[2], rp[3])
    F1 = F
    for j in range(Fx.shape[0]):
        b = 7 + 4 * j
        Fj, Fjp = _strength(Fx[j], dlam, dt, rp[b], rp[b + 1], rp[b + 2], rp[b + 3])
        F += Fj
        Fp += Fjp
    if rp[4] == 0.0:
        return F, Fp, F1
    g, gp = _gain(dlam, dt, rp[4], rp[5], rp[6])
    return g * F, gp * F + g * Fp, F1


@njit(cache=True, inline="always")
def _modes_at(Fx, dlam, dt, rp, out, kap_on):
    """The further modes' states after a step of plastic slip ``dlam`` into ``out``
    (``kap_on = False``: at rest, no softening)."""
    for j in range(Fx.shape[0]):
        b = 7 + 4 * j
        out[j], _ = _strength(Fx[j], dlam, dt, rp[b], rp[b + 1],
                              rp[b + 2] if kap_on else 0.0, rp[b + 3])


@njit(cache=True, inline="always")
def _bracketed_step(x, f, df, lo, hi):
    """One Newton step on a decreasing residual ``f(x)`` (slope ``df``) safeguarded by
    bisection of the bracket ``[lo, hi]``: ``(x_next, lo, hi, done)``."""
    if f > 0.0:
        lo = x
    else:
        hi = x
    if f == 0.0 or hi - lo <= 4e-16 * (hi + 1e-300):
        return x, lo, hi, True
    xn = x - f / df if df < 0.0 else 0.5 * (lo + hi)
    if not (xn > lo and xn < hi):
        xn = 0.5 * (lo + hi)
    return xn, lo, hi, abs(xn - x) <= 1e-15 * (x + 1e-300)


@njit(cache=True)
def _at_ratio_rate(cr, s, a, phi, Fn, Fx, dt, rp):
    """The slip ``Δλ ∈ [0, s/a]`` at which ``(s − aΔλ) = cr φ G(Δλ)`` with the direct rate
    term (no closed form): Newton safeguarded by bisection on the decreasing residual."""
    lo, hi = 0.0, s / a
    G, Gp, _ = _yield(Fn, Fx, 0.0, dt, rp)
    if s - cr * phi * G <= 0.0:
        return 0.0
    x = 0.0
    for _ in range(_MAX_ITER):
        G, Gp, _ = _yield(Fn, Fx, x, dt, rp)
        f = s - a * x - cr * phi * G
        x, lo, hi, done = _bracketed_step(x, f, -a - cr * phi * Gp, lo, hi)
        if done:
            break
    return x


@njit(cache=True, inline="always")
def _at_ratio(c, s, a, phi, Fn, dt, Fs, Fk, kap, xi):
    """The slip ``Δλ >= 0`` at which ``R(Δλ) = c``: the smaller root of
    ``(s − aΔλ)(B + κΔλ/F_k) = c φ (A + κΔλ)``, ``A = F_n + ξΔt``, ``B = 1 + ξΔt/F_s``."""
    A = Fn + xi * dt
    B = 1.0 + xi * dt / Fs
    # (s - a x)(B + k x) - c phi (A + kap x) = 0,  k = kap/Fk
    k = kap / Fk
    qa = -a * k
    qb = s * k - a * B - c * phi * kap
    qc = s * B - c * phi * A
    if qa == 0.0:
        return qc / -qb if qb != 0.0 else 0.0
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        disc = 0.0
    sq = math.sqrt(disc)
    # qa < 0: the product of the roots is qc/qa; take the root in [0, s/a]
    x1 = (-qb + sq) / (2.0 * qa)
    x2 = (-qb - sq) / (2.0 * qa)
    lo, hi = (x1, x2) if x1 < x2 else (x2, x1)
    if lo >= 0.0:
        return lo
    return hi


@njit(cache=True)
def point(p, dux, duy, ftx, fty, Rn, Fn, dt, prm, codes, tab, rprm, Ci, tangent, Fx, Fxo):
    """One contact point's step: ``(fn, ft_x, ft_y, R, F)``; the tangent into ``Ci`` (3, 3).

    ``prm, codes, tab`` are the rate-off law's kernel arguments
    (:meth:`~meso_macro.friction.params.SubloadingParams.kernel_args`);
    ``rprm = [F_s, F_k, κ, ξ, c, V_0, V_r, (F_s, F_k, κ, ξ) of each further mode]``;
    ``Fx`` the further modes' states, their new values into ``Fxo``.  ``Ci`` must be zeros
    on entry.
    """
    Fs, Fk, kap, xi = rprm[0], rprm[1], rprm[2], rprm[3]
    direct = rprm[4] != 0.0 or Fx.shape[0] > 0
    tau = prm[2]
    if not (p > 0.0):
        F, _ = _strength(Fn, 0.0, dt, Fs, Fk, 0.0, xi)
        _modes_at(Fx, 0.0, dt, rprm, Fxo, False)
        return 0.0, 0.0, 0.0, 0.0, F
    an = prm[0]
    fn = an * p
    T0, T0p, a, ap = _forms(fn, prm, codes, tab)
    phi, phip = T0 / tau, T0p / tau
    if Rn < 0.0:
        Rn = 0.0
    elif Rn > 1.0:
        Rn = 1.0
    sx = ftx + a * dux
    sy = fty + a * duy
    s = math.hypot(sx, sy)
    Ge, _, Fe = _yield(Fn, Fx, 0.0, dt, rprm)
    Te = Ge * phi
    if tangent:
        Ci[2, 2] = an
    if not (Te > 0.0 and a > 0.0):
        _modes_at(Fx, 0.0, dt, rprm, Fxo, True)
        return fn, 0.0, 0.0, (1.0 if s > 0.0 else 0.0), Fe
    if s <= Rn * Te:
        _modes_at(Fx, 0.0, dt, rprm, Fxo, True)
        if tangent:
            Ci[0, 0] = a
            Ci[1, 1] = a
            Ci[0, 2] = an * ap * dux
            Ci[1, 2] = an * ap * duy
        return fn, sx, sy, s / Te, Fe
    nx, ny = sx / s, sy / s
    r, evo = prm[4], codes[0]
    R1 = s / Te
    if direct:
        x_hi = _at_ratio_rate(Rn, s, a, phi, Fn, Fx, dt, rprm)
        x_lo = 0.0 if R1 <= 1.0 else _at_ratio_rate(1.0, s, a, phi, Fn, Fx, dt, rprm)
    else:
        x_hi = _at_ratio(Rn, s, a, phi, Fn, dt, Fs, Fk, kap, xi)      # h <= 0 there
        x_lo = 0.0 if R1 <= 1.0 else _at_ratio(1.0, s, a, phi, Fn, dt, Fs, Fk, kap, xi)
    if x_hi < x_lo:
        x_hi = x_lo
    lo, hi = x_lo, x_hi
    x = x_lo
    R = 1.0 if R1 > 1.0 else R1
    for _ in range(_MAX_ITER):
        F, Fp, _ = _yield(Fn, Fx, x, dt, rprm)
        T = F * phi
        m = s - a * x
        R = m / T
        if R >= 1.0:
            R = 1.0
        if R <= 0.0:
            hv = -1.0
            dh = -1.0
            U = 0.0
        else:
            U, Up = _U(R, r, evo)
            hv = R - Rn - U * x
            Rl = -(a * T + m * phi * Fp) / (T * T)
            dh = Rl * (1.0 - Up * x) - U
        x, lo, hi, done = _bracketed_step(x, hv, dh, lo, hi)
        if done:
            break
    F, Fp, Fst = _yield(Fn, Fx, x, dt, rprm)      # F, Fp: the yield G, G'; Fst the state F_1
    _modes_at(Fx, x, dt, rprm, Fxo, True)
    T = F * phi
    m = s - a * x
    R = m / T
    if R > 1.0:
        R = 1.0
    if tangent:
        cm = m / s
        if R <= 0.0 or R >= 1.0:
            # on the sliding surface (U = 0) or at the singular end: h reduces to R = const
            Rc = R if R > 0.0 else 0.0
            # m = Rc F(x) phi with x from s: dm/ds = Rc phi Fp dx/ds, m = s - a x
            # => dx/ds = 1/(a + Rc phi Fp), q = 1 - a dx/ds
            g = a + Rc * phi * Fp
            q = 1.0 - a / g
            dmdfn = -ap * x + a * (ap * x + Rc * F * phip) / g
        else:
            U, Up = _U(R, r, evo)
            w = 1.0 - Up * x
            Rl = -(a * T + m * phi * Fp) / (T * T)
            hl = Rl * w - U
            hs = w / T
            hf = w * (-ap * x / T - m * F * phip / (T * T))
            q = 1.0 + a * hs / hl
            dmdfn = -ap * x + a * hf / hl
        Ci[0, 0] = a * (q * nx * nx + cm * (1.0 - nx * nx))
        Ci[1, 1] = a * (q * ny * ny + cm * (1.0 - ny * ny))
        off = a * (q - cm) * nx * ny
        Ci[0, 1] = off
        Ci[1, 0] = off
        vx, vy = ap * dux, ap * duy
        nv = nx * vx + ny * vy
        dm = dmdfn + q * nv
        Ci[0, 2] = an * (dm * nx + cm * (vx - nv * nx))
        Ci[1, 2] = an * (dm * ny + cm * (vy - nv * ny))
    return fn, m * nx, m * ny, R, Fst


@njit(cache=True)
def _update(p, du, dt, state, prm, codes, tab, rprm, tangent):
    n = p.shape[0]
    fn = np.empty(n)
    ft = np.empty((n, 2))
    C = np.zeros((n if tangent else 0, 3, 3))
    ncol = state.shape[1]
    ns = np.empty((n, ncol))
    Cd = np.zeros((3, 3))
    Fxo = np.empty(ncol - 4)
    for i in range(n):
        f, fx, fy, R, F = point(p[i], du[i, 0], du[i, 1], state[i, 0], state[i, 1],
                                state[i, 2], state[i, 3], dt, prm, codes, tab, rprm,
                                C[i] if tangent else Cd, tangent, state[i, 4:], Fxo)
        fn[i] = f
        ft[i, 0], ft[i, 1] = fx, fy
        ns[i, 0], ns[i, 1], ns[i, 2], ns[i, 3] = fx, fy, R, F
        for j in range(ncol - 4):
            ns[i, 4 + j] = Fxo[j]
    return fn, ft, C, ns


def check_softening(params, rate, fn_max: float, path=None) -> np.ndarray:
    """Validate the rate and state terms ``rate``
    (:class:`~meso_macro.friction.params.RateParams`) of the law ``params`` up to ``fn_max``
    (MPa); return ``rprm = [F_s, F_k, κ, ξ]``, or
    ``[F_s, F_k, κ, ξ, c, V_0, V_r]`` with the direct rate term (``c ≠ 0``), followed by
    ``[F_s, F_k, κ, ξ]`` of each further mode of ``modes`` (docs/model.md §8.6; the
    softening modulus is then the modes' sum ``Σ_j κ_j (F_sj/F_kj − 1) φ``).

    Raises
    ------
    InputError
        A non-positive strength, a negative rate, or a softening modulus
        ``κ (F_s/F_k − 1) φ(fn)`` at or above ``αt(fn)`` at some ``fn`` up to ``fn_max``
        (the local problem would snap back: several or no solutions); with the direct term a
        negative ``c`` (its slope ``c F/(Δλ + V_r Δt)`` is unbounded as ``Δt → 0``: the
        return mapping would lose its unique root), non-positive ``V_0``, ``V_r`` or a factor
        at rest ``g(0) = 1 + c ln(V_r/V_0) ≤ 0``.
    """
    F_s, F_k, kappa, xi = rate.F_s, rate.F_k, rate.kappa, rate.xi
    c, v0, v_reg = rate.rate_c, rate.rate_v0, rate.rate_vreg
    modes = [tuple(float(x) for x in m) for m in rate.rate_modes]
    checks = [("F_s", F_s, True), ("F_k", F_k, True), ("kappa", kappa, False),
              ("xi", xi, False), ("rate_c", c, False), ("rate_v0", v0, True),
              ("rate_vreg", v_reg, True)]
    for m in modes:
        if len(m) != 4:
            raise InputError("each mode must be [F_s, F_k, kappa, xi]", path=path,
                             key="fit.rate.rate_modes")
        checks += [("rate_modes", v, pos) for v, pos in zip(m, (True, True, False, False))]
    for name, v, pos in checks:
        if not (math.isfinite(v) and (v > 0.0 if pos else v >= 0.0)):
            raise InputError(f"{v!r} must be finite and {'> 0' if pos else '>= 0'}",
                             path=path, key=f"fit.rate.{name}")
    if c > 0.0 and not (1.0 + c * math.log(v_reg / v0) > 0.0):
        raise InputError(f"the direct rate factor at rest 1 + c ln(V_r/V_0) = "
                         f"{1.0 + c * math.log(v_reg / v0):.4g} must be > 0; raise rate_vreg "
                         "or lower rate_c", path=path, key="fit.rate.rate_c")
    fn = np.linspace(0.0, fn_max, 65)[1:]
    phi = params.strength(fn) / params.tau
    soft = (kappa * max(F_s / F_k - 1.0, 0.0)
            + sum(m[2] * max(m[0] / m[1] - 1.0, 0.0) for m in modes)) * phi
    at = params.stiffness_at(fn)
    if np.any(soft >= at):
        i = int(np.argmax(soft / at))
        raise InputError(f"the softening modulus kappa (F_s/F_k - 1) Sr = {soft[i]:.4g} MPa/mm "
                         f"reaches alpha_t = {at[i]:.4g} MPa/mm at fn = {fn[i]:.4g} MPa: the "
                         "return mapping would have no unique solution; lower kappa",
                         path=path, key="fit.rate.kappa")
    if c == 0.0 and not modes:
        return np.array([F_s, F_k, kappa, xi], dtype=np.float64)
    return np.array([F_s, F_k, kappa, xi, c, v0, v_reg] + [x for m in modes for x in m],
                    dtype=np.float64)


def rate_array(rprm) -> np.ndarray:
    """``rprm`` as the kernels' ``[F_s, F_k, κ, ξ, c, V_0, V_r]`` followed by 4 entries per
    further mode (a 4-entry ``[F_s, F_k, κ, ξ]`` has no direct rate term: ``c = 0``)."""
    r = np.asarray(rprm, dtype=np.float64).reshape(-1)
    if r.size == 4:
        r = np.r_[r, 0.0, 1.0, 1.0]
    if r.size < 7 or (r.size - 7) % 4:
        raise ValueError("rprm must hold [F_s, F_k, kappa, xi] or [F_s, F_k, kappa, xi, c, "
                         "V_0, V_r] and 4 entries per further mode")
    return np.ascontiguousarray(r)


def n_modes(rprm) -> int:
    """Modes ``J`` of the strength ``F = Σ_j F_j`` (the state has ``3 + J`` columns)."""
    return 1 + (rate_array(rprm).size - 7) // 4


def steady_yield(rprm, V) -> np.ndarray:
    """Steady sliding strength with the direct rate term, ``g(V) F_ss(V)``, MPa.

    ``F_ss(V) = (κV + ξ)/(κV/F_k + ξ/F_s)`` and ``g(V) = 1 + c ln((V + V_r)/V_0)``: the
    fixed point of the backward-Euler update at ``Δλ = VΔt`` times the direct factor.
    """
    r = rate_array(rprm)
    c, v0, vr = r[4], r[5], r[6]
    V = np.asarray(V, float)
    g = 1.0 + c * np.log((V + vr) / v0) if c != 0.0 else np.ones_like(V)
    F = 0.0
    for Fs, Fk, kap, xi in [r[:4]] + [r[b:b + 4] for b in range(7, r.size, 4)]:
        F = F + (kap * V + xi) / (kap * V / Fk + xi / Fs)
    return g * F


def update(p, du, dt: float, state, params, rprm, tangent: bool = True):
    """The rate-and-state return mapping over ``n`` points (pure).

    Parameters
    ----------
    p : (n,) array_like
        Penetration at the end of the step, mm.
    du : (n, 2) array_like
        Increment of ``u``, mm.
    dt : float
        The time step, s (>= 0).
    state : (n, 3 + J) array_like
        ``[ft_x, ft_y, R, F_1, …, F_J]`` at the start (not modified).
    params : SubloadingParams
        The rate-off law (its ``T(fn)`` and ``αt(fn)`` forms, ``r``, evolution).
    rprm : (4,) or (7 + 4(J − 1),) array_like
        ``[F_s, F_k, κ, ξ]`` or ``[F_s, F_k, κ, ξ, c, V_0, V_r]`` and 4 entries per further
        mode (:func:`check_softening`).
    tangent : bool

    Returns
    -------
    fn (n,), ft (n, 2), C (n, 3, 3) or None, new_state (n, 4)
    """
    p = np.ascontiguousarray(np.atleast_1d(p), dtype=np.float64)
    n = p.shape[0]
    du = np.ascontiguousarray(du, dtype=np.float64).reshape(n, 2)
    r = rate_array(rprm)
    st = np.ascontiguousarray(state, dtype=np.float64).reshape(n, 3 + n_modes(r))
    prm, codes, tab, _ = params.kernel_args()
    if codes[3] != 0:
        raise ValueError("the rate and state terms carry the single surface (memory none)")
    fn, ft, C, ns = _update(p, du, float(dt), st, prm, codes, tab, r, bool(tangent))
    return fn, ft, (C if tangent else None), ns
