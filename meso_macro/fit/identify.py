r"""Identification of the subloading-friction law from a numerical friction test (spec §3).

From the NFT of one surface (levels ``fn_l``, ``l = 1..L``; mean curves ``ft_meso_l(u)`` with
their realization standard deviations; mean stiffnesses ``kn_l``, ``kt_l``; full-sliding
stresses ``τ Sr_l``) for a choice of pressure-dependence forms (:data:`FORMS`):

* ``τ``: the mesoscale shear strength (the NFT's recorded ``material.tau``).
* steady stress ``ft_ss_l``: the mean of the level's mean curve over the last
  ``steady_window · u_max`` of sliding (``fit.steady_window``; 0 takes ``ft_meso_l(u_max)``).
* sliding ``exp``: ``b`` by least squares over the levels of ``ft_ss_l`` against
  ``τ (1 − exp(−b fn))`` (unknown ``ln b``; :func:`fit_b`).  ``table``: ``T_l = τ Sr_l``, the
  NFT's own full-sliding stress (at full sliding every asperity carries ``τ A_i``), PCHIP in
  ``fn`` with log–log tangent extrapolation (:mod:`meso_macro.friction.tables`); ``b`` is
  still fitted and recorded for comparison.
* ``αn``: ``kn`` at ``fn_ref`` (linear interpolation in ``fn`` between the two bracketing
  levels when ``fn_ref`` is not a level; ``fn_ref`` outside the levels is refused).
* stiffness ``constant``: one ``αt``; ``kt``: ``αt(fn) = c kt(fn)`` (PCHIP of ``c kt_l``),
  one scale ``c`` (Mindlin per asperity: ``kt/kn = 2(1 − ν)/(2 − ν)``, the tangential
  stiffness follows the normal one).
* ``αt`` (or ``c``) and ``r``: least squares over **all** levels of the macro law driven at
  each constant ``fn_l`` along the NFT's ``u`` path (point driver, backward Euler with
  ``substeps`` sub-increments per NFT interval) against the mean curves, level ``l`` weighted
  by ``1/se_l``, ``se_l = rms_u(ft_std_l)/√K`` (the standard error of the level's mean
  curve), floored at ``1e-3 ft_ss_l`` (and used alone without realizations).  Unknowns
  ``ln(αt/αt0)`` or ``ln c`` and ``ln(r/r0)``, ``αt0 = kt(fn_ref)``, ``c0 = 1``, ``r0`` from
  the closed form ``u(R)`` at ``fn_ref`` (:func:`start_r`), refined by a coarse log grid;
  bounds ``·[1e-3, 1e3]`` and ``r0·[1e-4, 1e4]``.

Per level the fit reports the steady error (window mean of the macro curve against
``ft_ss_l``, relative), the curve RMS relative to ``ft_ss_l`` and the initial slope ``αt(fn_l)``
against the NFT's ``kt_l``.  :func:`identify_forms` fits every form for the side-by-side
comparison.  ``scipy.optimize.least_squares`` (trust-region reflective, bounds) does the fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..friction.driver import drive
from ..friction.laws import make_law
from ..friction.subloading import plastic_slip

#: Minimum number of normal-stress levels the identification accepts (b; a table).
MIN_LEVELS = 3
#: The fittable forms ``(sliding, stiffness)``; the first is the default of the schema.
FORMS = (("table", "kt"), ("table", "constant"), ("exp", "kt"), ("exp", "constant"))
#: Floor of the level weights' standard error, relative to the level's steady stress.
SE_FLOOR = 1e-3


def form_name(sliding: str, stiffness: str) -> str:
    """``"<sliding>-<stiffness>"``, the name of a form in fit.h5 and in ``mmc fit``'s lines."""
    return f"{sliding}-{stiffness}"


@dataclass
class FitResult:
    """Identified parameters, residuals and the curves to redraw the paper's Figs 3 and 4.

    Attributes
    ----------
    alpha_n, alpha_t, r, b, tau, fn_ref : float
        Parameters (MPa/mm, MPa/mm, 1/mm, 1/MPa, MPa, MPa); ``alpha_t`` is ``αt(fn_ref)``
        for the kt stiffness, ``b`` the exp form's fit also for the table sliding.
    evolution, sliding, stiffness : str
        The evolution law and the forms of ``T(fn)`` and ``αt(fn)`` (fit's names).
    fn : (L,) levels (MPa).
    u : (M,) sliding path (mm).
    ft_meso, ft_macro : (L, M) mean mesoscale and macro curves at every level (MPa).
    ft_ss_meso, ft_ss_macro : (L,) steady friction stress: mesoscale (steady-window mean)
        and the macro law's sliding-yield stress ``T(fn)`` (MPa).
    ft_meso_ref, ft_macro_ref : (M,) the curves at ``fn_ref`` (MPa).
    rms : (L,) root-mean-square of ``ft_macro − ft_meso`` along ``u`` per level (MPa).
    kt : (L,) the NFT's tangential stiffness per level (MPa/mm).
    alpha_t_levels : (L,) the macro law's ``αt(fn_l)`` (MPa/mm).
    T_levels : (L,) or None, the table of ``T`` (MPa).
    se : (L,) standard errors weighting the levels (MPa).
    steady_mask : (M,) bool, the steady window.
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
    sliding: str = "exp"
    stiffness: str = "constant"
    kt: np.ndarray | None = None
    alpha_t_levels: np.ndarray | None = None
    T_levels: np.ndarray | None = None
    alpha_t_scale: float = math.nan
    se: np.ndarray | None = None
    steady_mask: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The form's name ``"<sliding>-<stiffness>"``."""
        return form_name(self.sliding, self.stiffness)

    @property
    def params(self) -> dict:
        """The law's parameters (``make_law("subloading", **params)`` rebuilds it)."""
        d = {"alpha_n": self.alpha_n, "alpha_t": self.alpha_t, "tau": self.tau,
             "b": self.b, "r": self.r, "evolution": self.evolution}
        return d | law_forms(self.sliding, self.stiffness, self.fn, self.T_levels,
                             self.alpha_t_levels) | self.info.get("memory_params", {})

    @property
    def rms_ref(self) -> float:
        """RMS of the macro-vs-meso curve at ``fn_ref`` (MPa)."""
        return float(np.sqrt(np.mean((self.ft_macro_ref - self.ft_meso_ref) ** 2)))

    @property
    def rms_ss(self) -> float:
        """RMS over the levels of ``T(fn) − ft_ss_meso`` (MPa)."""
        return float(np.sqrt(np.mean((self.ft_ss_macro - self.ft_ss_meso) ** 2)))

    def per_level(self) -> dict:
        """Per-level residuals, (L,) arrays: ``steady_err`` (window mean of the macro curve
        over ``ft_ss_meso``, minus 1), ``rms_rel`` (``rms/ft_ss_meso``), ``slope_ratio``
        (the macro initial slope ``αt(fn_l)`` over the NFT's ``kt_l``)."""
        pos = np.where(self.ft_ss_meso > 0, self.ft_ss_meso, np.nan)
        m = self.steady_mask if self.steady_mask is not None else steady_mask(self.u, 0.1)
        ss_macro = self.ft_macro[:, m].mean(axis=1)
        kt = self.kt if self.kt is not None else np.full(self.fn.size, np.nan)
        at = (self.alpha_t_levels if self.alpha_t_levels is not None
              else np.full(self.fn.size, self.alpha_t))
        return {"steady_err": ss_macro / pos - 1.0, "rms_rel": self.rms / pos,
                "slope_ratio": at / np.where(kt > 0, kt, np.nan)}

    def residuals(self) -> dict:
        """JSON-able residual summary (absolute in MPa and relative to the steady stress)."""
        ref_ss = float(np.interp(self.fn_ref, self.fn, self.ft_ss_meso))
        pos = np.where(self.ft_ss_meso > 0, self.ft_ss_meso, np.nan)
        lv = self.per_level()
        rel = lv["rms_rel"]
        return {"rms_ref_MPa": self.rms_ref,
                "rms_ref_rel": self.rms_ref / ref_ss if ref_ss > 0 else math.nan,
                "rms_ss_MPa": self.rms_ss,
                "rms_ss_rel": float(np.sqrt(np.nanmean(
                    ((self.ft_ss_macro - self.ft_ss_meso) / pos) ** 2))),
                "rms_MPa": [float(x) for x in self.rms],
                "rms_rel": [float(x) for x in rel],
                "rms_rel_max": float(np.nanmax(rel)),
                "steady_err_max": float(np.nanmax(np.abs(lv["steady_err"])))}

    def lines(self) -> list[str]:
        """One short line per level: steady error, curve RMS, initial slope vs the NFT's kt."""
        lv = self.per_level()
        return [f"{self.name} fn={f:<6.4g} MPa  steady {100 * e:+6.2f} %  curve rms "
                f"{100 * c:5.2f} %  slope alpha_t/kt {s:6.3f}"
                for f, e, c, s in zip(self.fn, lv["steady_err"], lv["rms_rel"],
                                      lv["slope_ratio"])]


def law_forms(sliding, stiffness, fn, T_levels, alpha_t_levels) -> dict:
    """The ``make_law`` keywords of the forms: the law's ``sliding``/``stiffness`` names
    (``kt`` is the law's ``table``) and the tables it needs (as lists)."""
    d = {"sliding": sliding, "stiffness": "table" if stiffness == "kt" else "constant"}
    if sliding == "table" or stiffness == "kt":
        d["fn_levels"] = [float(x) for x in fn]
    if sliding == "table":
        d["T_levels"] = [float(x) for x in T_levels]
    if stiffness == "kt":
        d["alpha_t_levels"] = [float(x) for x in alpha_t_levels]
    return d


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


def level_weights(ft_ss, ft_std=None, K: int = 1) -> np.ndarray:
    """Standard error ``se_l`` of each level's mean curve, the fit's weight ``1/se_l``.

    Parameters
    ----------
    ft_ss : (L,) array_like
        Steady stresses (MPa), the scale of the floor.
    ft_std : (L, M) array_like, optional
        Realization standard deviation of the curves (MPa).
    K : int
        Number of realizations.

    Returns
    -------
    numpy.ndarray
        (L,) ``max(rms_u(ft_std_l)/√K, SE_FLOOR ft_ss_l)`` (MPa); the floor alone without
        ``ft_std`` or with ``K < 2``.
    """
    ft_ss = np.abs(np.asarray(ft_ss, dtype=np.float64))
    floor = SE_FLOOR * np.maximum(ft_ss, 1e-300)
    if ft_std is None or K < 2:
        return floor
    sd = np.asarray(ft_std, dtype=np.float64)
    se = np.sqrt(np.nanmean(sd ** 2, axis=1)) / math.sqrt(K)
    return np.maximum(np.nan_to_num(se), floor)


def fit_stiffness_r(data: "LevelData", se, base: dict, stiffness: str, start: float,
                    r_ref: tuple, substeps: int = 1) -> tuple[dict, dict]:
    """Least squares of ``αt`` (or ``c``) and ``r`` over all levels, weighted by ``1/se_l``.

    Parameters
    ----------
    data : LevelData
        Levels ``fn`` (L,), path ``u`` (M,), target curves ``ft_meso`` (L, M) and the NFT's
        ``kt`` (L,).
    se : (L,) array_like
        Level standard errors (MPa), :func:`level_weights`.
    base : dict
        The other ``make_law`` keywords (``alpha_n, tau, b, evolution`` and the forms).
    stiffness : {"constant", "kt"}
        ``αt`` constant, or ``αt(fn_l) = c kt_l``.
    start : float
        Start of the stiffness unknown: ``αt0`` (MPa/mm) or ``c0``.
    r_ref : (ft_ref (M,), T_ref, at_ref)
        The curve, sliding stress and stiffness at fn_ref that :func:`start_r` starts from.
    substeps : int
        Backward-Euler sub-increments per interval of ``u``.

    Returns
    -------
    params : dict
        ``make_law`` keywords with ``r`` and ``alpha_t`` (constant: ``αt``; kt:
        ``c kt(fn_ref)``, the linear interpolation) plus ``alpha_t_levels`` (kt), and
        ``_alpha_t_levels`` (L,), the stiffness at each level.
    info : dict
        Starts, costs, status, function evaluations, ``scale`` (the fitted stiffness unknown).

    Notes
    -----
    Residual vector ``((ft_macro_l(u_j) − ft_meso_l(u_j))/se_l)`` over levels and points;
    unknowns ``x = (ln(s/s0), ln(r/r0))``; a 3 × 13 log grid picks the start of the
    trust-region reflective solve.
    """
    from scipy.optimize import least_squares

    u, fn, y, kt = data.u, data.fn, data.ft_meso, data.kt
    w = 1.0 / np.asarray(se, dtype=np.float64)[:, None]
    y_ref, T_ref, at_fr = r_ref
    r0 = float(start_r(u, y_ref, T_ref, at_fr, base["evolution"]))

    def law_kw(x):
        s = start * math.exp(x[0])
        if stiffness == "kt":
            at_l = s * kt
            return base | {"alpha_t": s * at_fr / start, "alpha_t_levels": list(at_l),
                           "r": r0 * math.exp(x[1])}, at_l
        return base | {"alpha_t": s, "r": r0 * math.exp(x[1])}, np.full(fn.size, s)

    def res(x):
        return ((macro_curves(law_kw(x)[0], fn, u, substeps)[0] - y) * w).ravel()

    best = None
    for ga in (-0.7, 0.0, 0.7):
        for gr in np.linspace(-3 * math.log(10), 3 * math.log(10), 13):
            c = float(np.sum(res([ga, gr]) ** 2))
            if best is None or c < best[0]:
                best = (c, ga, gr)
    lo = [-3 * math.log(10), -4 * math.log(10)]
    hi = [3 * math.log(10), 4 * math.log(10)]
    x0 = [min(max(best[1], lo[0] + 1e-9), hi[0] - 1e-9),
          min(max(best[2], lo[1] + 1e-9), hi[1] - 1e-9)]
    sol = least_squares(res, x0, bounds=(lo, hi), method="trf", x_scale=1.0,
                        xtol=1e-12, ftol=1e-12, gtol=1e-12, diff_step=1e-7)
    kw, at_l = law_kw(sol.x)
    at_bound = bool(np.any(np.isclose(sol.x, lo, atol=1e-6) | np.isclose(sol.x, hi, atol=1e-6)))
    return kw | {"_alpha_t_levels": at_l}, {
        "start": float(start), "r0": r0, "grid_cost": best[0], "cost": float(sol.cost),
        "status": int(sol.status), "nfev": int(sol.nfev), "at_bound": at_bound,
        "scale": float(start * math.exp(sol.x[0]))}


# ----------------------------------------------------------------------------- the whole fit
def steady_mask(u, steady_window: float) -> np.ndarray:
    """Points of the path in the steady window ``u ≥ (1 − steady_window) u_max`` (≥ 1 point)."""
    u = np.asarray(u, dtype=np.float64)
    m = u >= (1.0 - float(steady_window)) * u[-1]
    m[-1] = True
    return m


def _check_inputs(fn, u, ft_meso, kn, kt, path):
    L, M = fn.size, u.size
    if ft_meso.shape != (L, M) or kn.shape != (L,) or kt.shape != (L,):
        raise InputError(f"inconsistent shapes: fn {fn.shape}, u {u.shape}, ft_mean "
                         f"{ft_meso.shape}, kn {kn.shape}, kt {kt.shape}", path=path,
                         key="ft_mean")
    if M < 3 or not np.all(np.diff(u) > 0):
        raise InputError("u must hold >= 3 strictly increasing sliding points", path=path,
                         key="u")


def _check_rise(u, y_ref, path):
    # alpha_t and r live in the stick-to-slip rise of the curve: refuse to fit them from a
    # curve whose rise is resolved by fewer than MIN_RISE_POINTS sliding points (a coarse n_u
    # otherwise gives a wrong r with a deceptively small residual)
    n_rise = int(np.count_nonzero((u > 0) & (y_ref < 0.95 * y_ref[-1])))
    if n_rise < MIN_RISE_POINTS:
        raise InputError(f"the stick-to-slip rise of the curve at fn_ref is resolved by only "
                         f"{n_rise} sliding point(s) (needs >= {MIN_RISE_POINTS} below 95 % of "
                         f"steady sliding): rerun nft with a larger nft.n_u or a smaller "
                         f"nft.u_max", path=path, key="nft.n_u")


def _check_form(sliding, stiffness, fn, kt, T_full, path):
    """Refuse a form the data cannot identify (InputError naming fit.sliding/fit.stiffness)."""
    if sliding not in ("exp", "table") or stiffness not in ("constant", "kt"):
        raise InputError(f"unknown form {sliding!r}/{stiffness!r}: fit.sliding is exp | table, "
                         "fit.stiffness is constant | kt", key="fit.sliding")
    if sliding == "table":
        if fn.size < MIN_LEVELS:
            raise InputError(f"a table of T(fn) needs >= {MIN_LEVELS} NFT levels, got {fn.size}",
                             path=path, key="fit.sliding")
        if not np.all(np.asarray(T_full) > 0):
            raise InputError("a table of T(fn) needs a full-sliding stress > 0 at every level",
                             path=path, key="fit.sliding")
    if stiffness == "kt":
        if fn.size < MIN_LEVELS:
            raise InputError(f"alpha_t(fn) following kt needs >= {MIN_LEVELS} NFT levels, got "
                             f"{fn.size}", path=path, key="fit.stiffness")
        if not np.all(kt > 0):
            raise InputError("alpha_t(fn) following kt needs the NFT's kt > 0 at every level",
                             path=path, key="fit.stiffness")


@dataclass
class LevelData:
    """Level-mean NFT data the identification works on (converted to float arrays).

    Attributes
    ----------
    fn : (L,) normal-stress levels (MPa), L >= 3, strictly increasing.
    u : (M,) sliding path (mm), from 0.
    ft_meso : (L, M) mean mesoscale friction stress per level (MPa).
    kn, kt : (L,) mean mesoscale normal and tangential stiffness per level (MPa/mm).
    tau : float, shear strength (MPa).
    ft_std : (L, M) or None, realization standard deviation of the curves (MPa).
    K : int, number of realizations behind the means.
    T_full : (L,) or None, full-sliding stress ``τ Sr_l`` (MPa) for the table (default: the
        steady stresses).
    """

    fn: np.ndarray
    u: np.ndarray
    ft_meso: np.ndarray
    kn: np.ndarray
    kt: np.ndarray
    tau: float
    ft_std: np.ndarray | None = None
    K: int = 1
    T_full: np.ndarray | None = None

    def __post_init__(self):
        for k in ("fn", "u", "kn", "kt"):
            setattr(self, k, np.asarray(getattr(self, k), dtype=np.float64).reshape(-1))
        self.ft_meso = np.asarray(self.ft_meso, dtype=np.float64)
        self.tau = float(self.tau)
        if self.T_full is not None:
            self.T_full = np.asarray(self.T_full, dtype=np.float64).reshape(-1)


@dataclass(frozen=True)
class FitOptions:
    """Choices of the identification (the ``fit`` config section).

    Attributes
    ----------
    fn_ref : float, reference level (MPa) inside the levels: ``αn = kn(fn_ref)``.
    evolution : {"cot", "log"}
    substeps : int, backward-Euler sub-increments per NFT interval.
    steady_window : float, fraction of ``u_max`` averaged for the steady stress, in [0, 1).
    sliding : {"table", "exp"}
    stiffness : {"kt", "constant"}
    """

    fn_ref: float = 0.25
    evolution: str = "cot"
    substeps: int = 20
    steady_window: float = 0.1
    sliding: str = "table"
    stiffness: str = "kt"


def identify(data: LevelData, opts: FitOptions = FitOptions(), path=None) -> FitResult:
    """Identify the macro law of one form (spec §3, module docstring) from level-mean NFT data.

    Parameters
    ----------
    data : LevelData
    opts : FitOptions
    path : path-like, optional
        Source file named in error messages.

    Returns
    -------
    FitResult

    Raises
    ------
    InputError
        Too few levels, ``fn_ref`` outside them, inconsistent shapes, or a form the data
        cannot identify.

    Notes
    -----
    1. ``ft_ss_l`` = steady-window mean of ``ft_meso_l``; ``b`` from :func:`fit_b`;
       ``T_l = T_full_l`` (``τ Sr_l``) for the table.
    2. ``αn = kn(fn_ref)``; the start ``αt0 = kt(fn_ref)`` (constant) or ``c0 = 1`` (kt).
    3. ``se_l`` by :func:`level_weights`; ``(αt or c, r)`` by :func:`fit_stiffness_r` over all
       levels.
    4. The macro curves of the result at every level and at ``fn_ref`` (``substeps``
       sub-increments); ``alpha_t`` reported as ``αt(fn_ref)`` of the fitted law.
    """
    d, o = data, opts
    loc = check_levels(d.fn, o.fn_ref, path)
    _check_inputs(d.fn, d.u, d.ft_meso, d.kn, d.kt, path)
    mask = steady_mask(d.u, o.steady_window)
    ft_ss = d.ft_meso[:, mask].mean(axis=1)
    T_tab = ft_ss if d.T_full is None else d.T_full
    _check_form(o.sliding, o.stiffness, d.fn, d.kt, T_tab, path)
    b, info_b = fit_b(d.fn, ft_ss, d.tau)
    y_ref = at_ref(d.ft_meso, loc)
    fr = float(o.fn_ref)
    _check_rise(d.u, y_ref, path)
    base = {"alpha_n": float(at_ref(d.kn, loc)), "tau": d.tau, "b": b,
            "evolution": o.evolution} | law_forms(o.sliding, o.stiffness, d.fn, T_tab, d.kt)
    T_ref = float(make_law("subloading", **base, alpha_t=1.0, r=1.0).strength(fr))
    if not T_ref > 0:
        raise InputError("the sliding stress T(fn_ref) is 0: cannot fit alpha_t, r",
                         key="fit.fn_ref")
    at0 = float(at_ref(d.kt, loc))
    if not at0 > 0:
        raise InputError(f"starting alpha_t {at0!r} must be > 0 (kt at fn_ref)",
                         key="fit.fn_ref")
    se = level_weights(ft_ss, d.ft_std, d.K)
    kw, info_t = fit_stiffness_r(d, se, base, o.stiffness, 1.0 if o.stiffness == "kt" else at0,
                                 (y_ref, T_ref, at0), o.substeps)
    at_l = kw.pop("_alpha_t_levels")
    ft_macro, R_macro = macro_curves(kw, d.fn, d.u, o.substeps)
    ref_macro, _ = macro_curves(kw, [fr], d.u, o.substeps)
    law = make_law("subloading", **kw)
    return FitResult(
        alpha_n=base["alpha_n"], alpha_t=float(law.parameters.stiffness_at(fr)), r=kw["r"],
        b=b, tau=d.tau, fn_ref=fr, evolution=o.evolution, fn=d.fn, u=d.u, ft_meso=d.ft_meso,
        ft_macro=ft_macro, ft_ss_meso=ft_ss, ft_ss_macro=law.strength(d.fn), ft_meso_ref=y_ref,
        ft_macro_ref=ref_macro[0], rms=np.sqrt(np.mean((ft_macro - d.ft_meso) ** 2, axis=1)),
        substeps=int(o.substeps), sliding=o.sliding, stiffness=o.stiffness, kt=d.kt,
        alpha_t_levels=np.asarray(at_l, dtype=np.float64),
        T_levels=T_tab.copy() if o.sliding == "table" else None,
        alpha_t_scale=info_t["scale"] if o.stiffness == "kt" else math.nan, se=se,
        steady_mask=mask,
        info={"b": info_b, "alpha_t_r": info_t, "R_end": R_macro[:, -1].tolist()})


def identify_forms(data: LevelData, opts: FitOptions = FitOptions(),
                   path=None) -> tuple[FitResult, dict]:
    """Fit every form of :data:`FORMS` on the same data for the side-by-side comparison.

    Parameters
    ----------
    data : LevelData
    opts : FitOptions
        ``opts.sliding``/``opts.stiffness`` is the chosen form, whose refusal propagates.
    path : path-like, optional

    Returns
    -------
    chosen : FitResult
    forms : dict
        ``name -> FitResult`` for the forms that could be identified, ``name -> str`` (the
        reason) for the others; the chosen form included.
    """
    from dataclasses import replace

    chosen = identify(data, opts, path)
    forms = {}
    for sl, st in FORMS:
        if (sl, st) == (opts.sliding, opts.stiffness):
            forms[chosen.name] = chosen
            continue
        try:
            forms[form_name(sl, st)] = identify(data, replace(opts, sliding=sl, stiffness=st),
                                                path)
        except InputError as e:
            forms[form_name(sl, st)] = str(e)
    return chosen, forms


_NFT_NEEDED = ("fn", "u", "ft_mean", "kn", "kt", "mu_ss")


def _level_means(nft, name):
    a = np.asarray(nft[name][()], dtype=np.float64)
    return a.mean(axis=1) if a.ndim == 2 else a


def identify_nft(nft, opts: FitOptions = FitOptions()) -> FitResult:
    """:func:`identify_forms` on an open nft artifact (``τ`` from its recorded config).

    Parameters
    ----------
    nft : h5py.File
        Open nft artifact (:func:`meso_macro.artifacts.open_artifact`).
    opts : FitOptions

    Returns
    -------
    FitResult
        The chosen form; ``info["forms"]`` holds every form (:func:`identify_forms`).

    Raises
    ------
    ArtifactError
        Missing datasets or recorded config.
    InputError
        Too few levels, ``fn_ref`` outside them, a frictionless NFT (``material.tau = 0``:
        ft = 0 identifies none of ``b, αt, r``) or a form the data cannot identify.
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
    check_levels(fn, opts.fn_ref, path)
    kn, kt = _level_means(nft, "kn"), _level_means(nft, "kt")
    u = nft["u"][()]
    ft_std = nft["ft_std"][()] if "ft_std" in nft else None
    K = int(nft["ft"].shape[1]) if "ft" in nft and nft["ft"].ndim == 3 else 1
    T_full = None
    if "sr" in nft and nft["sr"].ndim == 3:
        T_full = tau * np.asarray(nft["sr"][:, :, -1], dtype=np.float64).mean(axis=1)
    data = LevelData(fn, u, nft["ft_mean"][()], kn, kt, tau, ft_std=ft_std, K=K, T_full=T_full)
    res, forms = identify_forms(data, opts, path)
    res.info["forms"] = forms
    res.info["mu_ss_nft"] = _level_means(nft, "mu_ss")
    std = np.zeros(fn.size)
    if "ft" in nft:
        ft = np.asarray(nft["ft"][()], dtype=np.float64)
        if ft.ndim == 3 and ft.shape[1] > 1:
            per = ft[:, :, steady_mask(u, opts.steady_window)].mean(axis=2) / fn[:, None]
            std = per.std(axis=1, ddof=1)
    res.info["mu_ss_meso_std"] = std
    if ft_std is not None:
        res.info["ft_meso_std"] = ft_std
    res.info["kn_mean"] = kn
    res.info["kt_mean"] = kt
    return res
