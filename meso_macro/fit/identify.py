r"""Identification of the subloading-friction parameters from a numerical friction test (spec §3).

From the NFT of one surface (levels ``fn_l``, ``l = 1..L``; mean curves ``ft_meso_l(u)``; mean
stiffnesses ``kn_l``, ``kt_l``):

* ``τ``: the mesoscale shear strength (the NFT's recorded ``material.tau``).
* ``b``: least squares over the levels of the mean steady friction stress ``ft_ss_l`` against
  ``T(fn) = τ (1 − exp(−b fn))``; the unknown is ``ln b``.  ``ft_ss_l`` is the mean of the
  level's mean curve over the last ``steady_window · u_max`` of sliding (config
  ``fit.steady_window``, default 0.1; 0 takes ``ft_meso_l(u_max)``), the paper's "average
  values during the steady state" (Fig. 4).  (At steady sliding the mesoscale stress is ``τ Sr``, so this fits the real-contact
  ratio ``Sr(fn) = 1 − exp(−b fn)``.)
* ``αn``: ``kn`` at ``fn_ref`` (linear interpolation in ``fn`` between the two bracketing
  levels when ``fn_ref`` is not a level; ``fn_ref`` outside the levels is refused).
* ``αt, r``: least squares of the macro law driven at the constant ``fn_ref`` along the NFT's
  ``u`` path (point driver, backward Euler with ``substeps`` sub-increments per NFT interval)
  against the mean mesoscale curve at ``fn_ref`` (interpolated like ``kn`` when needed).  The
  unknowns are ``ln(αt/αt0)`` and ``ln(r/r0)`` with ``αt0 = kt(fn_ref)`` and ``r0`` from the
  closed form ``u(R)`` at the mesoscale curve's half-rise point (see :func:`start_r`), refined by
  a coarse log grid; bounds ``αt0·[1e-3, 1e3]``, ``r0·[1e-4, 1e4]``.  Residuals are scaled by
  ``T(fn_ref)``.

``scipy.optimize.least_squares`` (trust-region reflective, bounds) does both fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..friction.driver import drive
from ..friction.laws import make_law
from ..friction.subloading import plastic_slip

#: Minimum number of normal-stress levels the identification accepts.
MIN_LEVELS = 3


@dataclass
class FitResult:
    """Identified parameters, residuals and the curves to redraw the paper's Figs 3 and 4.

    Attributes
    ----------
    alpha_n, alpha_t, r, b, tau, fn_ref : float
        Parameters (MPa/mm, MPa/mm, 1/mm, 1/MPa, MPa, MPa).
    evolution : str
    fn : (L,) levels (MPa).
    u : (M,) sliding path (mm).
    ft_meso, ft_macro : (L, M) mean mesoscale and macro curves at every level (MPa).
    ft_ss_meso, ft_ss_macro : (L,) steady friction stress: mesoscale ``ft_meso(u_max)`` and
        the macro law's sliding-yield stress ``T(fn)`` (MPa).
    ft_meso_ref, ft_macro_ref : (M,) the curves at ``fn_ref`` (MPa).
    rms : (L,) root-mean-square of ``ft_macro − ft_meso`` along ``u`` per level (MPa).
    info : dict
        Starting values, costs, optimiser status.
    """

    alpha_n: float
    alpha_t: float
    r: float
    b: float
    tau: float
    fn_ref: float
    evolution: str
    fn: np.ndarray
    u: np.ndarray
    ft_meso: np.ndarray
    ft_macro: np.ndarray
    ft_ss_meso: np.ndarray
    ft_ss_macro: np.ndarray
    ft_meso_ref: np.ndarray
    ft_macro_ref: np.ndarray
    rms: np.ndarray
    substeps: int = 1
    info: dict = field(default_factory=dict)

    @property
    def params(self) -> dict:
        """The law's parameters (``make_law("subloading", **params)`` rebuilds it)."""
        return {"alpha_n": self.alpha_n, "alpha_t": self.alpha_t, "tau": self.tau,
                "b": self.b, "r": self.r, "evolution": self.evolution}

    @property
    def rms_ref(self) -> float:
        """RMS of the macro-vs-meso curve at ``fn_ref`` (MPa)."""
        return float(np.sqrt(np.mean((self.ft_macro_ref - self.ft_meso_ref) ** 2)))

    @property
    def rms_ss(self) -> float:
        """RMS over the levels of ``T(fn) − ft_ss_meso`` (MPa)."""
        return float(np.sqrt(np.mean((self.ft_ss_macro - self.ft_ss_meso) ** 2)))

    def residuals(self) -> dict:
        """JSON-able residual summary (absolute in MPa and relative to the steady stress)."""
        ref_ss = float(np.interp(self.fn_ref, self.fn, self.ft_ss_meso))
        pos = np.where(self.ft_ss_meso > 0, self.ft_ss_meso, np.nan)
        rel = self.rms / pos
        return {"rms_ref_MPa": self.rms_ref,
                "rms_ref_rel": self.rms_ref / ref_ss if ref_ss > 0 else math.nan,
                "rms_ss_MPa": self.rms_ss,
                "rms_ss_rel": float(np.sqrt(np.nanmean(
                    ((self.ft_ss_macro - self.ft_ss_meso) / pos) ** 2))),
                "rms_MPa": [float(x) for x in self.rms],
                "rms_rel": [float(x) for x in rel],
                "rms_rel_max": float(np.nanmax(rel))}


# ----------------------------------------------------------------------------- pieces
#: Sliding points the rise of the reference curve must hold for alpha_t, r to be identifiable.
MIN_RISE_POINTS = 4


def check_levels(fn, fn_ref, path=None) -> tuple[int, int, float]:
    """Check the levels can constrain the fit and locate ``fn_ref`` among them.

    Parameters
    ----------
    fn : (L,) array_like
        Normal-stress levels (MPa), strictly increasing.
    fn_ref : float
        Reference level (MPa).
    path : path-like, optional
        File named in error messages.

    Returns
    -------
    (i, j, w) : (int, int, float)
        ``fn_ref = (1 − w) fn[i] + w fn[j]`` with ``j = i + 1`` or ``i = j`` (a level).

    Raises
    ------
    InputError
        Fewer than :data:`MIN_LEVELS` levels (key ``nft.fn``), levels not increasing, or
        ``fn_ref`` outside ``[fn[0], fn[-1]]`` (key ``fit.fn_ref``).
    """
    fn = np.asarray(fn, dtype=np.float64).reshape(-1)
    if fn.size < MIN_LEVELS:
        raise InputError(f"has {fn.size} normal-stress level(s); fit needs at least "
                         f"{MIN_LEVELS} to constrain b (rerun nft with more nft.fn levels)",
                         path=path, key="nft.fn")
    if not (np.all(np.isfinite(fn)) and np.all(np.diff(fn) > 0) and fn[0] > 0):
        raise InputError("levels must be finite, > 0 and strictly increasing", path=path,
                         key="nft.fn")
    fr = float(fn_ref)
    tol = 1e-9 * fn[-1]
    if not (fn[0] - tol <= fr <= fn[-1] + tol):
        raise InputError(f"{fr:g} MPa is outside the NFT's levels [{fn[0]:g}, {fn[-1]:g}] MPa"
                         + (f" of {path}" if path else ""), key="fit.fn_ref")
    hit = np.nonzero(np.abs(fn - fr) <= tol)[0]
    if hit.size:
        i = int(hit[0])
        return i, i, 0.0
    j = int(np.searchsorted(fn, fr))
    i = j - 1
    return i, j, (fr - fn[i]) / (fn[j] - fn[i])


def at_ref(values, ij_w):
    """Linear interpolation in ``fn`` of per-level ``values`` (L, ...) at ``fn_ref``."""
    i, j, w = ij_w
    v = np.asarray(values, dtype=np.float64)
    return (1.0 - w) * v[i] + w * v[j]


def fit_b(fn, ft_ss, tau) -> tuple[float, dict]:
    """Least-squares ``b`` of ``ft_ss ≈ τ (1 − exp(−b fn))`` over the levels.

    Parameters
    ----------
    fn, ft_ss : (L,) array_like
        Levels (MPa) and mean steady friction stress (MPa).
    tau : float
        Shear strength (MPa), > 0.

    Returns
    -------
    b : float
        1/MPa.
    info : dict
        ``b0`` (start), ``cost``, ``status``, ``nfev``.

    Notes
    -----
    The unknown is ``x = ln b`` (bounds ``b0·[1e-6, 1e6]``); the start ``b0`` is the median of
    the per-level inversions ``−ln(1 − ft_ss/τ)/fn`` (``ft_ss/τ`` clipped to [1e-12, 0.999]).
    """
    from scipy.optimize import least_squares

    fn = np.asarray(fn, dtype=np.float64)
    y = np.asarray(ft_ss, dtype=np.float64)
    if not tau > 0:
        raise InputError(f"{tau!r} must be > 0 to fit b", key="material.tau")
    ratio = np.clip(y / tau, 1e-12, 0.999)
    b0 = float(np.median(-np.log1p(-ratio) / fn))
    scale = max(float(np.max(np.abs(y))), 1e-300)

    def res(x):
        return (-tau * np.expm1(-math.exp(x[0]) * fn) - y) / scale

    x0 = math.log(b0)
    sol = least_squares(res, [x0], bounds=([x0 - 6 * math.log(10)], [x0 + 6 * math.log(10)]),
                        x_scale=1.0, xtol=1e-14, ftol=1e-14, gtol=1e-14, method="trf")
    return math.exp(sol.x[0]), {"b0": b0, "cost": float(sol.cost), "status": int(sol.status),
                                "nfev": int(sol.nfev)}


def start_r(u, ft, T, alpha_t, evolution) -> float:
    """A starting ``r`` from the closed-form ``u(R)`` where the curve reaches 90 % of its end.

    With ``R₉ = ft(u₉)/T`` where ``ft`` first reaches 0.9 of its final value,
    ``r0 = P(R₉)/(u₉ − T R₉/αt)`` with ``P = −(2/π) ln cos(πR/2)`` (cot) or ``−Ei(ln R)`` (log)
    (:func:`meso_macro.friction.subloading.plastic_slip`); if ``u₉ ≤ T R₉/αt`` (the curve rises
    faster than the elastic line) ``r0 = 10/u₉``.

    Parameters
    ----------
    u, ft : (M,) array_like
        Path (mm) and friction stress (MPa).
    T : float
        The macro law's sliding stress at the level (MPa).
    alpha_t : float
        Starting αt (MPa/mm).
    evolution : {"cot", "log"}

    Returns
    -------
    float
        1/mm.
    """
    u = np.asarray(u, dtype=np.float64)
    ft = np.asarray(ft, dtype=np.float64)
    half = 0.9 * ft[-1]
    k = int(np.argmax(ft >= half))
    if k == 0:
        u_half = max(float(u[-1]) * 1e-3, 1e-12)
    else:
        f0, f1 = ft[k - 1], ft[k]
        w = 0.0 if f1 == f0 else (half - f0) / (f1 - f0)
        u_half = float(u[k - 1] + w * (u[k] - u[k - 1]))
    R = min(max(half / T, 1e-6), 0.99) if T > 0 else 0.5
    plastic = float(plastic_slip(R, evolution))
    denom = u_half - T * R / alpha_t
    if denom <= 0 or not math.isfinite(plastic) or plastic <= 0:
        return 10.0 / max(u_half, 1e-12)
    return plastic / denom


def macro_curves(params: dict, fn, u, substeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The macro law driven at each constant level along the sliding path ``u`` (x).

    Parameters
    ----------
    params : dict
        Subloading parameters (``make_law`` keywords).
    fn : (L,) array_like
        Levels (MPa).
    u : (M,) array_like
        Path (mm), starting from the virgin state.
    substeps : int
        Backward-Euler sub-increments per interval.

    Returns
    -------
    ft : (L, M) ndarray
        x component of the friction stress (MPa).
    R : (L, M) ndarray
    """
    law = make_law("subloading", **params)
    fn = np.asarray(fn, dtype=np.float64).reshape(-1)
    u = np.asarray(u, dtype=np.float64)
    U = np.zeros((u.size, fn.size, 2))
    U[:, :, 0] = u[:, None]
    res = drive(law, U, fn=fn[None, :], substeps=substeps)
    return res.ft[:, :, 0].T.copy(), res.R.T.copy()


def fit_alpha_t_r(u, ft_ref, fn_ref, alpha_n, tau, b, evolution="cot", alpha_t0=None,
                  substeps: int = 1) -> tuple[float, float, dict]:
    """Least-squares ``αt, r`` of the macro law driven at ``fn_ref`` against a curve ``ft(u)``.

    Parameters
    ----------
    u, ft_ref : (M,) array_like
        Sliding path (mm, from 0) and the target friction stress (MPa).
    fn_ref : float
        Constant normal stress of the drive (MPa).
    alpha_n, tau, b : float
        The other parameters (MPa/mm, MPa, 1/MPa).
    evolution : {"cot", "log"}
    alpha_t0 : float, optional
        Start for αt, e.g. ``kt(fn_ref)``; default the initial slope of ``ft_ref``.
    substeps : int
        Backward-Euler sub-increments per interval of ``u``.

    Returns
    -------
    alpha_t, r : float
    info : dict
        Starts, final cost, status, function evaluations.
    """
    from scipy.optimize import least_squares

    u = np.asarray(u, dtype=np.float64)
    y = np.asarray(ft_ref, dtype=np.float64)
    T = float(-tau * math.expm1(-b * fn_ref))
    if not T > 0:
        raise InputError("the sliding stress T(fn_ref) is 0: cannot fit alpha_t, r",
                         key="fit.fn_ref")
    if alpha_t0 is None:
        k = max(1, min(3, u.size - 1))
        alpha_t0 = float((y[k] - y[0]) / (u[k] - u[0]))
    alpha_t0 = float(alpha_t0)
    if not alpha_t0 > 0:
        raise InputError(f"starting alpha_t {alpha_t0!r} must be > 0 (kt at fn_ref)",
                         key="fit.fn_ref")
    r0 = float(start_r(u, y, T, alpha_t0, evolution))
    scale = T
    U = np.zeros((u.size, 2))
    U[:, 0] = u

    def curve(at, r):
        law = make_law("subloading", alpha_n=alpha_n, alpha_t=at, tau=tau, b=b, r=r,
                       evolution=evolution)
        return drive(law, U, fn=fn_ref, substeps=substeps).ft[:, 0]

    def res(x):
        return (curve(alpha_t0 * math.exp(x[0]), r0 * math.exp(x[1])) - y) / scale

    # coarse log grid of starts, then trust-region reflective from the best one
    best = None
    for ga in (-0.7, 0.0, 0.7):
        for gr in np.linspace(-3 * math.log(10), 3 * math.log(10), 13):
            c = float(np.sum(res([ga, gr]) ** 2))
            if best is None or c < best[0]:
                best = (c, ga, gr)
    lo = [-3 * math.log(10), -4 * math.log(10)]
    hi = [3 * math.log(10), 4 * math.log(10)]
    x0 = [min(max(best[1], lo[0] + 1e-9), hi[0] - 1e-9), min(max(best[2], lo[1] + 1e-9),
                                                              hi[1] - 1e-9)]
    sol = least_squares(res, x0, bounds=(lo, hi), method="trf", x_scale=1.0,
                        xtol=1e-12, ftol=1e-12, gtol=1e-12, diff_step=1e-7)
    at = float(alpha_t0 * math.exp(sol.x[0]))
    r = float(r0 * math.exp(sol.x[1]))
    at_bound = bool(np.any(np.isclose(sol.x, lo, atol=1e-6) | np.isclose(sol.x, hi, atol=1e-6)))
    return at, r, {"alpha_t0": alpha_t0, "r0": r0, "grid_cost": best[0],
                   "cost": float(sol.cost), "status": int(sol.status), "nfev": int(sol.nfev),
                   "at_bound": at_bound}


# ----------------------------------------------------------------------------- the whole fit
def steady_mask(u, steady_window: float) -> np.ndarray:
    """Points of the path in the steady window ``u ≥ (1 − steady_window) u_max`` (≥ 1 point)."""
    u = np.asarray(u, dtype=np.float64)
    m = u >= (1.0 - float(steady_window)) * u[-1]
    m[-1] = True
    return m


def identify(fn, u, ft_meso, kn, kt, tau, fn_ref=0.25, evolution="cot", substeps: int = 20,
             steady_window: float = 0.1, path=None) -> FitResult:
    """Identify ``αn, αt, r, b`` (spec §3) from level-mean NFT data.

    Parameters
    ----------
    fn : (L,) array_like
        Normal-stress levels (MPa), L >= 3, strictly increasing.
    u : (M,) array_like
        Sliding path (mm), from 0.
    ft_meso : (L, M) array_like
        Mean mesoscale friction stress per level (MPa).
    kn, kt : (L,) array_like
        Mean mesoscale normal and tangential stiffness per level (MPa/mm).
    tau : float
        Shear strength (MPa).
    fn_ref : float
        Reference level (MPa), inside the levels.
    evolution : {"cot", "log"}
    substeps : int
        Backward-Euler sub-increments per NFT interval when driving the macro law.
    steady_window : float
        Fraction of ``u_max`` at the end of the path averaged for the steady stress, in [0, 1).
    path : path-like, optional
        Source file named in error messages.

    Returns
    -------
    FitResult

    Raises
    ------
    InputError
        Too few levels, ``fn_ref`` outside them, inconsistent shapes.
    """
    fn = np.asarray(fn, dtype=np.float64).reshape(-1)
    u = np.asarray(u, dtype=np.float64).reshape(-1)
    ft_meso = np.asarray(ft_meso, dtype=np.float64)
    kn = np.asarray(kn, dtype=np.float64).reshape(-1)
    kt = np.asarray(kt, dtype=np.float64).reshape(-1)
    loc = check_levels(fn, fn_ref, path)
    L, M = fn.size, u.size
    if ft_meso.shape != (L, M) or kn.shape != (L,) or kt.shape != (L,):
        raise InputError(f"inconsistent shapes: fn {fn.shape}, u {u.shape}, ft_mean "
                         f"{ft_meso.shape}, kn {kn.shape}, kt {kt.shape}", path=path,
                         key="ft_mean")
    if M < 3 or not np.all(np.diff(u) > 0):
        raise InputError("u must hold >= 3 strictly increasing sliding points", path=path,
                         key="u")
    ft_ss = ft_meso[:, steady_mask(u, steady_window)].mean(axis=1)
    b, info_b = fit_b(fn, ft_ss, tau)
    alpha_n = float(at_ref(kn, loc))
    at0 = float(at_ref(kt, loc))
    y_ref = at_ref(ft_meso, loc)
    fr = float(fn_ref)
    # alpha_t and r live in the stick-to-slip rise of the curve: refuse to fit them from a
    # curve whose rise is resolved by fewer than MIN_RISE_POINTS sliding points (a coarse n_u
    # otherwise gives a wrong r with a deceptively small residual)
    n_rise = int(np.count_nonzero((u > 0) & (y_ref < 0.95 * y_ref[-1])))
    if n_rise < MIN_RISE_POINTS:
        raise InputError(f"the stick-to-slip rise of the curve at fn_ref is resolved by only "
                         f"{n_rise} sliding point(s) (needs >= {MIN_RISE_POINTS} below 95 % of "
                         f"steady sliding): rerun nft with a larger nft.n_u or a smaller "
                         f"nft.u_max", path=path, key="nft.n_u")
    at, r, info_t = fit_alpha_t_r(u, y_ref, fr, alpha_n, tau, b, evolution, at0, substeps)
    params = {"alpha_n": alpha_n, "alpha_t": at, "tau": float(tau), "b": b, "r": r,
              "evolution": evolution}
    ft_macro, R_macro = macro_curves(params, fn, u, substeps)
    ref_macro, _ = macro_curves(params, [fr], u, substeps)
    rms = np.sqrt(np.mean((ft_macro - ft_meso) ** 2, axis=1))
    T = -float(tau) * np.expm1(-b * fn)
    return FitResult(alpha_n=alpha_n, alpha_t=at, r=r, b=b, tau=float(tau), fn_ref=fr,
                     evolution=evolution, fn=fn, u=u, ft_meso=ft_meso, ft_macro=ft_macro,
                     ft_ss_meso=ft_ss, ft_ss_macro=T, ft_meso_ref=y_ref,
                     ft_macro_ref=ref_macro[0], rms=rms, substeps=int(substeps),
                     info={"b": info_b, "alpha_t_r": info_t, "R_end": R_macro[:, -1].tolist()})


_NFT_NEEDED = ("fn", "u", "ft_mean", "kn", "kt", "mu_ss")


def identify_nft(nft, fn_ref=0.25, evolution="cot", substeps: int = 20,
                 steady_window: float = 0.1) -> FitResult:
    """:func:`identify` on an open nft artifact (``τ`` from its recorded config).

    Parameters
    ----------
    nft : h5py.File
        Open nft artifact (:func:`meso_macro.artifacts.open_artifact`).
    fn_ref, evolution, substeps, steady_window
        As in :func:`identify`.

    Returns
    -------
    FitResult

    Raises
    ------
    ArtifactError
        Missing datasets or recorded config.
    InputError
        Too few levels, ``fn_ref`` outside them, or a frictionless NFT (``material.tau = 0``:
        ft = 0 identifies none of ``b, αt, r``).
    """
    from ..artifacts import artifact_config
    from ..errors import ArtifactError

    path = getattr(nft, "filename", None)
    for k in _NFT_NEEDED:
        if k not in nft:
            raise ArtifactError(f"missing dataset '{k}' (not a complete nft artifact)",
                                path=path, key=k)
    try:
        tau = float(artifact_config(nft)["material"]["tau"])
    except (KeyError, TypeError, ValueError):
        raise ArtifactError("no material.tau in the recorded config", path=path,
                            key="config") from None
    if not tau > 0.0:
        # Frictionless NFT: ft = 0 at every level for any b, alpha_t, r, so none of them is
        # identifiable; refuse rather than write arbitrary numbers as "fitted" parameters.
        raise InputError(f"{tau!r} MPa in the NFT's recorded config: the test is frictionless "
                         "(ft = 0 at every level), which determines none of b, alpha_t, r; "
                         "for a frictionless FE use mmc fem --law coulomb --set fem.law.mu=0",
                         path=path, key="material.tau")
    fn = nft["fn"][()]
    check_levels(fn, fn_ref, path)
    kn = np.asarray(nft["kn"][()], dtype=np.float64)
    kt = np.asarray(nft["kt"][()], dtype=np.float64)
    kn = kn.mean(axis=1) if kn.ndim == 2 else kn
    kt = kt.mean(axis=1) if kt.ndim == 2 else kt
    u = nft["u"][()]
    res = identify(fn, u, nft["ft_mean"][()], kn, kt, tau, fn_ref, evolution, substeps,
                   steady_window, path=path)
    mu = np.asarray(nft["mu_ss"][()], dtype=np.float64)
    res.info["mu_ss_nft"] = mu.mean(axis=1) if mu.ndim == 2 else mu
    std = np.zeros(fn.size)
    if "ft" in nft:
        ft = np.asarray(nft["ft"][()], dtype=np.float64)
        if ft.ndim == 3 and ft.shape[1] > 1:
            per = ft[:, :, steady_mask(u, steady_window)].mean(axis=2) / fn[:, None]
            std = per.std(axis=1, ddof=1)
    res.info["mu_ss_meso_std"] = std
    if "ft_std" in nft:
        res.info["ft_meso_std"] = nft["ft_std"][()]
    res.info["kn_mean"] = kn
    res.info["kt_mean"] = kt
    return res
