r"""The law's rate and state terms identified from the NFT's time protocols (docs/model.md §8.6).

The rate-off fit gives the law's pressure dependence ``φ(fn) = T_0(fn)/τ``, ``αt(fn)`` and
``r``; here its rate and state terms (:mod:`meso_macro.friction.rate_subloading`)
``F_s, F_k, κ, ξ`` and the direct rate coefficient ``c`` are fitted to three targets of
nft.h5, every level at once (one set of scalars: the static and kinetic stresses are
``F_s φ(fn)`` and ``F_k φ(fn)``, proportional to ``T_0(fn)`` like the rate-off law's):

* ``rate/v``, ``rate/ft_ss`` (L, V): the steady stress, against the closed form
  ``g(V) F_ss(V) φ(fn)`` (:func:`~meso_macro.friction.rate_subloading.steady_yield`);
* ``protocols/velocity_step``: the peak of ``|ft|`` after the step up and its decay length
  (the slip from the peak over which ``|ft| − ft_ss(10v)`` falls to ``1/e`` of its peak
  value), the law driven along the same ``fn(t), u(t), time(t)``;
* ``protocols/slide_hold_slide``: ``peak`` (L, H) against the law's peak on resliding after
  each hold, along the same history.

``V_0`` is the NFT's velocity (nft.h5 root attribute ``velocity``) and ``V_r = 10⁻³ V_0``.

Notes
-----
Least squares (:func:`scipy.optimize.least_squares`) on ``(ln F_s, ln F_k, ln κ, ln ξ, c)``
of the residuals divided by their targets (2 % steady, 3 % peak after a hold, 5 % step peak
and decay length), from starts read off the data: ``c`` from the jump of the step,
``F_k`` from the fastest steady stress, ``F_s`` from the largest peak after a hold, ``κ``
from ``F_k`` over the decay length, ``ξ`` from ``F_s`` over the middle hold.  The law is
driven with ``substeps`` backward-Euler sub-increments per NFT interval and
``REST_SUBSTEPS`` per interval at rest (a hold: the recovery within 1e-4 of the
exponential).  With ``modes`` (:func:`fit_rate`) one ageing mode per hold time is added,
its amplitude fitted, when a single recovery exponential misses the 3 % target of
``peak(t_hold)`` (docs/model.md §8.6).  Parameters the return mapping refuses
(:func:`~meso_macro.friction.rate_subloading.check_softening`) get residuals of 1e3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import InputError
from ..friction import rate_subloading as _rs
from ..friction.laws import make_law

#: Targets of the per-level errors: steady stress over v, peak after a hold, step peak and
#: decay length (relative).
TARGETS = {"mu_ss": 0.02, "peak": 0.03, "step": 0.05}
#: Sub-increments of an NFT interval at rest (a hold).
REST_SUBSTEPS = 200
#: ``V_r / V_0``.
VREG_RATIO = 1e-3
#: Kinetic over amplitude of an ageing mode (:func:`ageing_modes`).
AGEING_EPS = 0.01


@njit(cache=True)
def _drive(p, du, dt, st, prm, codes, tab, rprm, sub, sub_rest):
    """The rate law along a path: ``p`` (T, L) mm, ``du`` (T, 2) and ``dt`` (T,) the
    increments ending at each point (row 0 unused); returns ``|ft|`` (T, L) and ``ft_x``."""
    T, L = p.shape
    mag = np.zeros((T, L))
    fx = np.zeros((T, L))
    s = st.copy()
    dus = np.empty((L, 2))
    for t in range(1, T):
        rest = du[t, 0] == 0.0 and du[t, 1] == 0.0
        k = sub_rest if rest else sub
        for j in range(k):
            w = (j + 1.0) / k
            pp = p[t - 1] + w * (p[t] - p[t - 1])
            for i in range(L):
                dus[i, 0] = du[t, 0] / k
                dus[i, 1] = du[t, 1] / k
            _, ft, _, s = _rs._update(pp, dus, dt[t] / k, s, prm, codes, tab, rprm, False)
        for i in range(L):
            mag[t, i] = math.hypot(s[i, 0], s[i, 1])
            fx[t, i] = s[i, 0]
    return mag, fx


def drive(law, fn, u, time, substeps: int = 4) -> np.ndarray:
    """``|ft|`` (L, T) of a rate law along ``fn`` (L, T) MPa, ``u`` (T, 2) mm, ``time`` (T,)
    s, every level from the virgin state (``F = F_s``) at the first point."""
    fn = np.asarray(fn, np.float64)
    u = np.asarray(u, np.float64)
    time = np.asarray(time, np.float64)
    prm, codes, tab, _ = law.parameters.kernel_args()
    p = np.ascontiguousarray((fn / law.parameters.alpha_n).T)
    du = np.zeros_like(u)
    du[1:] = np.diff(u, axis=0)
    dt = np.zeros_like(time)
    dt[1:] = np.diff(time)
    st = np.ascontiguousarray(law.initial_state(fn.shape[0]))
    mag, _ = _drive(p, np.ascontiguousarray(du), dt, st, prm, codes, tab, law.rprm,
                    int(substeps), REST_SUBSTEPS)
    return mag.T


# ------------------------------------------------------------------ measures of a history
def step_measures(ft, u, v) -> tuple[np.ndarray, np.ndarray]:
    """Peak of ``|ft|`` after the step up and its decay length, per level.

    Parameters
    ----------
    ft : (L, T) MPa
        ``|ft|`` along the velocity-step history.
    u : (T, 2) mm
    v : (T,) mm/s
        Imposed speed of the interval ending at each point.

    Returns
    -------
    peak : (L,) MPa
        ``max |ft|`` from the step up to the step down.
    length : (L,) mm
        Slip from the peak to where ``|ft| − ft_2`` first falls to ``(peak − ft_2)/e``,
        ``ft_2`` the stress before the step down (linear interpolation; NaN without a peak).
        The peak's slip is the vertex of the parabola through the largest point and its two
        neighbours (:func:`_vertex`): the top after a step is flat, and its largest sample
        jumps by a whole sample spacing between nearly equal neighbours.
    """
    v = np.asarray(v, float)
    up = int(np.flatnonzero(v > 3.0 * v[1])[0])
    later = np.flatnonzero(v[up:] < v[up] / 3.0)
    down = up + int(later[0]) if later.size else v.size
    s = np.asarray(u, float)[:, 0]
    win = np.asarray(ft, float)[:, up - 1:down]
    sw = s[up - 1:down]
    peak = win.max(axis=1)
    length = np.full(win.shape[0], np.nan)
    for i, row in enumerate(win):
        j = int(np.argmax(row))
        ss = row[-1]
        target = ss + (row[j] - ss) / math.e
        if row[j] <= ss:
            continue
        k = j + int(np.argmax(row[j:] <= target))
        if row[k] > target or k == j:
            continue
        x0, x1, y0, y1 = sw[k - 1], sw[k], row[k - 1], row[k]
        length[i] = x0 + (target - y0) * (x1 - x0) / (y1 - y0) - _vertex(sw, row, j)
    return peak, length


def _vertex(x, y, j: int) -> float:
    """Abscissa of the vertex of the parabola through points ``j − 1, j, j + 1`` of ``(x, y)``
    (``y[j]`` the largest), kept within ``[x[j−1], x[j+1]]``; ``x[j]`` at an end of the
    window."""
    if j == 0 or j == len(x) - 1:
        return float(x[j])
    a, b = x[j] - x[j - 1], x[j] - x[j + 1]
    fa, fb = y[j] - y[j - 1], y[j] - y[j + 1]
    den = a * fb - b * fa
    if den == 0.0:
        return float(x[j])
    xv = x[j] - 0.5 * (a * a * fb - b * b * fa) / den
    return float(min(max(xv, x[j - 1]), x[j + 1]))


def hold_peaks(ft, u, time) -> np.ndarray:
    """``max |ft|`` of the reslide after each hold, (L, H).

    A hold is a run of intervals with ``Δu = 0`` and ``Δt > 0``; its reslide lasts to the
    next hold or the end."""
    du = np.abs(np.diff(np.asarray(u, float), axis=0)).sum(axis=1)
    rest = (du == 0.0) & (np.diff(np.asarray(time, float)) > 0.0)
    idx = np.flatnonzero(rest) + 1                      # points reached by a rest interval
    if idx.size == 0:
        return np.zeros((np.shape(ft)[0], 0))
    ends = idx[np.r_[np.diff(idx) > 1, True]]           # last point of each hold
    starts = idx[np.r_[True, np.diff(idx) > 1]]
    nxt = list(starts[1:] - 1) + [np.shape(ft)[1] - 1]
    ft = np.asarray(ft, float)
    return np.stack([ft[:, e:n + 1].max(axis=1) for e, n in zip(ends, nxt)], axis=1)


# ------------------------------------------------------------------ the data and the fit
@dataclass
class RateData:
    """The NFT's rate targets (any may be None).

    Attributes
    ----------
    fn : (L,) MPa                       the levels
    v0 : float mm/s                     the NFT's velocity
    v, ft_ss : (V,) mm/s, (L, V) MPa    rate/
    step : dict                         velocity_step fn (L, T), u (T, 2), v (T,), time (T,),
                                        ft (L, T) ``|ft_mean|``
    shs : dict                          slide_hold_slide fn, u, time, t_hold (H,), peak (L, H)
    """

    fn: np.ndarray
    v0: float
    v: np.ndarray | None = None
    ft_ss: np.ndarray | None = None
    step: dict | None = None
    shs: dict | None = None

    @classmethod
    def from_nft(cls, nft, fn) -> "RateData | None":
        """From an open nft.h5; None when it holds none of the rate targets."""
        prot = nft["protocols"] if "protocols" in nft else {}
        have = [k in prot for k in ("velocity_step", "slide_hold_slide")]
        if not any(have) and "rate" not in nft:
            return None
        v0 = float(nft.attrs.get("velocity", np.nan))
        out = cls(fn=np.asarray(fn, float), v0=v0)
        if "rate" in nft:
            out.v = np.asarray(nft["rate/v"][()], float)
            out.ft_ss = np.asarray(nft["rate/ft_ss"][()], float)
        for name, attr in (("velocity_step", "step"), ("slide_hold_slide", "shs")):
            if name in prot:
                g = prot[name]
                d = {k: np.asarray(g[k][()], float) for k in
                     ("fn", "u", "v", "time", "t_hold", "peak") if k in g}
                d["ft"] = np.linalg.norm(np.asarray(g["ft_mean"][()], float), axis=2)
                setattr(out, attr, d)
        if not math.isfinite(out.v0) or out.v0 <= 0.0:
            src = out.step["v"][1] if out.step is not None else np.nan
            out.v0 = float(src)
        return out


@dataclass
class RateFit:
    """The fitted rate terms and the per-level errors (fit.h5 ``params`` and ``rate/``)."""

    params: dict                  #: make_law keywords kappa, xi, F_s, F_k, rate_c, rate_v0, rate_vreg
    curves: dict = field(default_factory=dict)   #: rate/ datasets (name -> array)
    errors: dict = field(default_factory=dict)   #: rate_mu_ss (L,), rate_peak (L,), rate_step (L, 2)
    cost: float = math.nan
    status: int = 0


def law_measures(base: dict, rate: dict, data: RateData, substeps: int = 4) -> dict:
    """The law's values of every target present in ``data``."""
    law = make_law("subloading", **base, **rate)
    phi = law.parameters.strength(data.fn) / law.parameters.tau
    out = {}
    if data.ft_ss is not None:
        out["ft_ss"] = phi[:, None] * _rs.steady_yield(law.rprm, data.v)[None, :]
    if data.step is not None:
        s = data.step
        ft = drive(law, s["fn"], s["u"], s["time"], substeps)
        out["step_peak"], out["step_length"] = step_measures(ft, s["u"], s["v"])
    if data.shs is not None:
        s = data.shs
        out["peak"] = hold_peaks(drive(law, s["fn"], s["u"], s["time"], substeps),
                                 s["u"], s["time"])
    return out


def meso_measures(data: RateData) -> dict:
    """The NFT's values of the same targets."""
    out = {}
    if data.ft_ss is not None:
        out["ft_ss"] = data.ft_ss
    if data.step is not None:
        out["step_peak"], out["step_length"] = step_measures(data.step["ft"], data.step["u"],
                                                             data.step["v"])
    if data.shs is not None:
        out["peak"] = data.shs["peak"]
    return out


def _unpack(x, v0, t_modes=()):
    d = dict(F_s=math.exp(x[0]), F_k=math.exp(x[1]), kappa=math.exp(x[2]),
             xi=math.exp(x[3]), rate_c=max(float(x[4]), 0.0), rate_v0=v0,
             rate_vreg=VREG_RATIO * v0)
    if len(x) > 5:
        d["rate_modes"] = ageing_modes(np.exp(x[5:]), t_modes, d["F_k"], d["kappa"])
    return d


def ageing_modes(amplitudes, times, F_k, kappa) -> list:
    """The further modes of the fit (docs/model.md §8.6): mode ``j`` of amplitude ``A_j``
    (MPa) heals with the time ``t_j`` (s) and is wiped by slip over the first mode's length
    ``F_k/κ``: ``F_kj = ε A_j``, ``F_sj = (1 + ε) A_j``, ``κ_j = κ F_kj/F_k``,
    ``ξ_j = F_sj/t_j``, ``ε = AGEING_EPS``."""
    out = []
    for a, t in zip(amplitudes, times):
        Fk = AGEING_EPS * a
        Fs = (1.0 + AGEING_EPS) * a
        out.append([Fs, Fk, kappa * Fk / F_k, Fs / t])
    return out


def _residuals(meso, macro) -> np.ndarray:
    """Each target's ``macro/meso − 1`` over its tolerance; 0 where the mesoscale shows no
    such feature (a decay length without a peak after the step: NaN), 1 where only the law
    lacks it."""
    r = []
    for k, tgt in (("ft_ss", TARGETS["mu_ss"]), ("peak", TARGETS["peak"]),
                   ("step_peak", TARGETS["step"]), ("step_length", TARGETS["step"])):
        if k in meso:
            a, b = np.asarray(macro[k], float), np.asarray(meso[k], float)
            with np.errstate(invalid="ignore", divide="ignore"):
                e = np.where(~np.isfinite(b), 0.0, np.where(np.isfinite(a), a / b - 1.0, 1.0))
            r.append(np.ravel(e) / tgt)
    return np.concatenate(r)


def _start(base, data, meso, tau) -> np.ndarray:
    """Starting values read off the data (module Notes)."""
    law = make_law("subloading", **base)
    phi = law.strength(data.fn) / tau
    v0 = data.v0
    g = lambda V, c: 1.0 + c * math.log((V + VREG_RATIO * v0) / v0)   # noqa: E731
    c = 0.0
    if data.step is not None:
        s = data.step
        up = int(np.flatnonzero(s["v"] > 3.0 * s["v"][1])[0])
        jump = np.median(meso["step_peak"] / s["ft"][:, up - 1])
        c = max((jump - 1.0) / math.log(s["v"][up] / s["v"][1]), 1e-4)
    if data.ft_ss is not None:
        Fk = float(np.median(data.ft_ss[:, -1] / phi)) / g(data.v[-1], c)
    else:
        Fk = tau
    Fs = 1.3 * Fk
    if data.shs is not None:
        Fs = float(np.median(data.shs["peak"][:, -1] / phi)) / g(v0, c)
    Fs = max(Fs, 1.05 * Fk)
    kap = Fk / 0.01
    if data.step is not None and np.any(np.isfinite(meso["step_length"])):
        kap = Fk / float(np.nanmedian(meso["step_length"]))
    xi = Fs / 30.0
    if data.shs is not None:
        xi = Fs / float(np.sqrt(data.shs["t_hold"][0] * data.shs["t_hold"][-1]))
    return np.array([math.log(Fs), math.log(Fk), math.log(kap), math.log(xi), c])


def fit_rate(base: dict, data: RateData, substeps: int = 4, x0=None,
             modes: str = "auto") -> RateFit:
    """Identify ``F_s, F_k, κ, ξ, c`` of the law ``base`` from ``data`` (module Notes).

    ``modes``: ``"one"`` the single mode; ``"ageing"`` also one ageing mode per hold time
    of ``data.shs`` (:func:`ageing_modes`, their amplitudes fitted, docs/model.md §8.6),
    from two starts, the single mode's fit and the single mode's start, each with the
    amplitudes' start (the lower cost wins);
    ``"auto"`` the ageing modes only when the single mode misses the 3 % target of
    ``peak(t_hold)`` and they lower the cost.

    Parameters
    ----------
    base : dict
        The rate-off law's ``make_law`` keywords (memory none).
    data : RateData
    substeps : int
        Backward-Euler sub-increments per NFT interval in motion.
    x0 : (5,) array_like, optional
        Start ``(ln F_s, ln F_k, ln κ, ln ξ, c)`` (default: read off the data).

    Returns
    -------
    RateFit
    """
    from scipy.optimize import least_squares

    base = {k: v for k, v in base.items() if k != "memory"}
    tau = float(base["tau"])
    meso = meso_measures(data)
    n_res = _residuals(meso, meso).size

    def fun(x):
        try:
            macro = law_measures(base, _unpack(x, data.v0, _ageing_times(data)), data,
                                 substeps)
        except (InputError, ValueError, IndexError):
            return np.full(n_res, 1e3)
        return _residuals(meso, macro)

    x = _start(base, data, meso, tau) if x0 is None else np.asarray(x0, float)
    if modes == "ageing" and len(x) == 5:
        amp = _ageing_start(base, data, meso, tau)
        sols = [_lsq(fun, np.r_[y, amp], least_squares)
                for y in (_lsq(fun, x, least_squares).x, x)]
        sol = min(sols, key=lambda r: r.cost)
    else:
        sol = _lsq(fun, x, least_squares)
    if modes == "auto" and data.shs is not None and len(x) == 5:
        err = np.abs(law_measures(base, _unpack(sol.x, data.v0), data, substeps)["peak"]
                     / meso["peak"] - 1.0).max()
        if err > TARGETS["peak"]:
            sol2 = _lsq(fun, np.r_[sol.x, _ageing_start(base, data, meso, tau)],
                        least_squares)
            if sol2.cost < sol.cost:
                sol = sol2
    rate = _unpack(sol.x, data.v0, _ageing_times(data))
    macro = law_measures(base, rate, data, substeps)
    out = RateFit(params=rate, cost=float(sol.cost), status=int(sol.status))
    if "ft_ss" in meso:
        out.curves.update(v=data.v, ft_ss_meso=meso["ft_ss"], ft_ss_macro=macro["ft_ss"])
        out.errors["rate_mu_ss"] = np.abs(macro["ft_ss"] / meso["ft_ss"] - 1.0).max(axis=1)
    if "peak" in meso:
        out.curves.update(t_hold=data.shs["t_hold"], peak_meso=meso["peak"],
                          peak_macro=macro["peak"])
        out.errors["rate_peak"] = np.abs(macro["peak"] / meso["peak"] - 1.0).max(axis=1)
    if "step_peak" in meso:
        out.curves.update(step_peak_meso=meso["step_peak"], step_peak_macro=macro["step_peak"],
                          step_length_meso=meso["step_length"],
                          step_length_macro=macro["step_length"])
        out.errors["rate_step"] = np.abs(np.c_[macro["step_peak"] / meso["step_peak"],
                                               macro["step_length"] / meso["step_length"]]
                                         - 1.0)
    return out


def _lsq(fun, x, least_squares):
    scale = np.r_[1.0, 1.0, 1.0, 1.0, 0.01, np.ones(len(x) - 5)]
    return least_squares(fun, x, x_scale=scale, xtol=1e-12, ftol=1e-12, gtol=1e-12,
                         max_nfev=400 + 100 * (len(x) - 5))


def _ageing_times(data) -> tuple:
    return () if data.shs is None else tuple(float(t) for t in data.shs["t_hold"])


def _ageing_start(base, data, meso, tau) -> np.ndarray:
    """``ln A_j``: the growth of the peak between consecutive holds, in ``F`` units."""
    law = make_law("subloading", **base)
    phi = law.strength(data.fn) / tau
    pk = np.median(meso["peak"] / phi[:, None], axis=0)
    grow = np.maximum(np.diff(np.r_[pk[0] * 0.98, pk]), 1e-3 * pk.mean())
    return np.log(grow)


def rate_lines(fit: RateFit, fn) -> list[str]:
    """One line per target: the worst level's error against its target, per level."""
    lines = []
    names = {"rate_mu_ss": ("steady mu(v)", "mu_ss"), "rate_peak": ("peak(t_hold)", "peak"),
             "rate_step": ("velocity step", "step")}
    for k, (label, tgt) in names.items():
        if k not in fit.errors:
            continue
        e = np.asarray(fit.errors[k])
        worst = np.nanmax(e, axis=1) if e.ndim == 2 else e
        i = int(np.nanargmax(worst))
        per = " ".join(f"{100 * x:.2f}" for x in worst)
        lines.append(f"rate {label:<14} worst {100 * worst[i]:5.2f} % at fn={fn[i]:.4g} MPa "
                     f"(target {100 * TARGETS[tgt]:.0f} %; per level %: {per})")
    p = fit.params
    lines.append(f"rate terms: F_s={p['F_s']:.4g} F_k={p['F_k']:.4g} MPa kappa={p['kappa']:.4g} "
                 f"MPa/mm xi={p['xi']:.4g} MPa/s c={p['rate_c']:.4g} (V0={p['rate_v0']:.4g} "
                 f"mm/s), {1 + len(p.get('rate_modes', []))} mode(s)")
    return lines


def wanted(mode: str, nft) -> bool:
    """``fit.rate``: on, off, or auto = on when the nft.h5 has a rate protocol."""
    if mode == "off":
        return False
    has = "protocols" in nft and any(k in nft["protocols"] for k in
                                     ("velocity_step", "slide_hold_slide"))
    return mode == "on" or has


def exponential_ageing_misfit(b_rel: float, t_hold=(1.0, 10.0, 100.0, 1000.0),
                              v_over_dc: float = 10.0) -> float:
    """Worst relative error of the best single recovery exponential against log-time ageing.

    The rate-state peak after a hold grows as ``P(t) = P_0 (1 + β ln(1 + t v/D_c))``
    (docs/model.md §8.2, ``β = b/τ_ss``); the law's at rest as
    ``P_s − (P_s − P_0) exp(−t/t_r)`` (§8.3).  Returns ``min over (P_s, t_r)`` of
    ``max_t |law/P − 1|`` at the hold times (least squares from four starts of ``t_r``, the
    smallest worst error kept).
    """
    from scipy.optimize import least_squares

    th = np.asarray(t_hold, float)
    pk = 1.0 + b_rel * np.log1p(th * v_over_dc)

    def res(x):
        return (x[0] - (x[0] - 1.0) * np.exp(-th / np.exp(x[1]))) / pk - 1.0

    best = math.inf
    for t0 in th:
        sol = least_squares(res, [pk[-1], math.log(t0)])
        best = min(best, float(np.abs(sol.fun).max()))
    return best
