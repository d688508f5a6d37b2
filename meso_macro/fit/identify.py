r"""Identification of the subloading-friction law from a numerical friction test
(docs/model.md §3): the optimisation.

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
* table knots: the levels, preceded by the NFT's light levels below ``fn_1`` when it ran them
  (:attr:`LevelData.light`, docs/model.md §7); these only extend ``T(fn)`` and ``αt(fn)``
  below ``fn_1`` and take no part in the least squares below.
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
comparison.  ``scipy.optimize.least_squares`` (trust-region reflective, bounds) does the
fits.  The result type and its reporting are in :mod:`.result`, the checks of the input in
:mod:`.validate`; the functions take arrays (:class:`LevelData`) and options
(:class:`FitOptions`, built from the resolved config) and return a :class:`FitResult`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from ..errors import InputError
from ..friction.driver import drive
from ..friction.laws import make_law
from ..friction.subloading import plastic_slip
from ..outputs import FORMS as _FORM_NAMES
from .result import BSolve, FitResult, StiffnessSolve, form_name, law_forms, steady_mask
from .validate import (MIN_LEVELS, MIN_RISE_POINTS, LevelData, at_ref, check_form,
                       check_inputs, check_levels, check_rise, rise_points)

#: The fittable forms ``(sliding, stiffness)``; the first is the default of the schema.
FORMS = tuple(tuple(name.split("-")) for name in _FORM_NAMES)
#: Floor of the level weights' standard error, relative to the level's steady stress.
SE_FLOOR = 1e-3

__all__ = ["FORMS", "SE_FLOOR", "MIN_LEVELS", "FitOptions", "FitResult", "LevelData",
           "check_levels", "cap_stiffness", "series_stiffness", "fit_b", "start_r",
           "macro_curves", "level_weights", "fit_stiffness_r", "identify", "identify_forms",
           "steady_mu_std", "steady_mask", "form_name"]


@dataclass(frozen=True)
class FitOptions:
    """Choices of the identification: the resolved config's ``fit`` section (no defaults
    here: the schema holds them; :meth:`from_section` builds the options from the section).

    Attributes
    ----------
    fn_ref : float, reference level (MPa) inside the levels: ``αn = kn(fn_ref)``.
    evolution : {"cot", "log"}
    substeps : int, backward-Euler sub-increments per NFT interval.
    steady_window : float, fraction of ``u_max`` averaged for the steady stress, in [0, 1).
    sliding : {"table", "exp"}
    stiffness : {"kt", "constant"}
    k_max : float, the rigid-interface stiffness in series with ``kn`` and ``kt`` (MPa/mm;
        inf: none).
    """

    fn_ref: float
    evolution: str
    substeps: int
    steady_window: float
    sliding: str
    stiffness: str
    k_max: float = math.inf

    @classmethod
    def from_section(cls, section: dict) -> "FitOptions":
        """The options from a resolved ``fit`` section (a mapping holding every field;
        ``k_max`` None or absent: no cap)."""
        kw = {f.name: section[f.name] for f in fields(cls) if f.name in section}
        if kw.get("k_max") is None:
            kw["k_max"] = math.inf
        return cls(**kw)


def series_stiffness(k, k_max: float) -> np.ndarray:
    """The stiffness ``k`` in series with the rigid-interface stiffness ``k_max``,
    ``1 / (1/k + 1/k_max)`` (docs/model.md §3.6).

    Parameters
    ----------
    k : array_like
        The NFT's stiffnesses, MPa/mm (``inf``: full contact).
    k_max : float
        MPa/mm (``inf``: ``k`` unchanged).

    Returns
    -------
    ndarray
        Smooth in ``k`` and, for finite ``k``, below both ``k`` and ``k_max``:
        ``k (1 - k/k_max)`` to first order in ``k/k_max``; exactly ``k_max`` for
        ``k = inf`` and exactly ``k`` for ``k_max = inf``.
    """
    k = np.asarray(k, dtype=np.float64)
    k_max = float(k_max)
    with np.errstate(invalid="ignore"):
        return np.where(np.isinf(k), k_max, k / (1.0 + k / k_max))


def cap_stiffness(data: LevelData, k_max: float) -> LevelData:
    """The level data with ``kn``, ``kt`` (and the light levels' ``kt``) in series with
    ``k_max`` (:func:`series_stiffness`, docs/model.md §3.6): a copy, or ``data`` itself
    when ``k_max`` is ``inf``."""
    if math.isinf(k_max):
        return data
    light = data.light
    if light is not None:
        light = light | {"kt": series_stiffness(light["kt"], k_max)}
    return replace(data, kn=series_stiffness(data.kn, k_max),
                   kt=series_stiffness(data.kt, k_max), light=light)


def fit_b(fn, ft_ss, tau) -> tuple[float, BSolve]:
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
    solve : BSolve
        The start ``b0``, cost, status and function evaluations.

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
    return math.exp(sol.x[0]), BSolve(b0=b0, cost=float(sol.cost), status=int(sol.status),
                                      nfev=int(sol.nfev))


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


def fit_stiffness_r(data: LevelData, se, base: dict, stiffness: str, start: float,
                    r_ref: tuple, substeps: int = 1) -> tuple[dict, np.ndarray, StiffnessSolve]:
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
        ``c kt(fn_ref)``, the linear interpolation) plus ``alpha_t_levels`` (kt).
    alpha_t_levels : (L,) ndarray
        The stiffness ``αt(fn_l)`` at each level (MPa/mm).
    solve : StiffnessSolve
        Starts, costs, status, function evaluations, ``scale`` (the fitted stiffness unknown).

    Notes
    -----
    Residual vector ``((ft_macro_l(u_j) − ft_meso_l(u_j))/se_l)`` over levels and points;
    unknowns ``x = (ln(s/s0), ln(r/r0))``; a 3 × 13 log grid picks the start of the
    trust-region reflective solve.
    """
    from scipy.optimize import least_squares

    u, fn, y, kt = data.u, data.fn, data.ft_meso, data.kt
    kt_tab = np.r_[data.light_part("kt"), kt]
    w = 1.0 / np.asarray(se, dtype=np.float64)[:, None]
    y_ref, T_ref, at_fr = r_ref
    r0 = float(start_r(u, y_ref, T_ref, at_fr, base["evolution"]))

    def law_kw(x):
        s = start * math.exp(x[0])
        if stiffness == "kt":
            at_l = s * kt
            return base | {"alpha_t": s * at_fr / start, "alpha_t_levels": list(s * kt_tab),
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
    return kw, np.asarray(at_l, dtype=np.float64), StiffnessSolve(
        start=float(start), r0=r0, grid_cost=best[0], cost=float(sol.cost),
        status=int(sol.status), nfev=int(sol.nfev), at_bound=at_bound,
        scale=float(start * math.exp(sol.x[0])))


def identify(data: LevelData, opts: FitOptions, path=None) -> FitResult:
    """Identify the macro law of one form (docs/model.md §3, module docstring) from level-mean
    NFT data.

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
    0. ``kn``, ``kt`` in series with ``opts.k_max`` (:func:`cap_stiffness`, docs/model.md
       §3.6).
    1. ``ft_ss_l`` = steady-window mean of ``ft_meso_l``; ``b`` from :func:`fit_b`;
       ``T_l = T_full_l`` (``τ Sr_l``) for the table.
    2. ``αn = kn(fn_ref)``; the start ``αt0 = kt(fn_ref)`` (constant) or ``c0 = 1`` (kt).
    3. ``se_l`` by :func:`level_weights`; ``(αt or c, r)`` by :func:`fit_stiffness_r` over the
       levels whose rise holds at least ``MIN_RISE_POINTS`` points (the others weight 0:
       ``FitResult.fitted``).
    4. The macro curves of the result at every level and at ``fn_ref`` (``substeps``
       sub-increments); ``alpha_t`` reported as ``αt(fn_ref)`` of the fitted law.
    """
    o = opts
    d = cap_stiffness(data, o.k_max)
    loc = check_levels(d.fn, o.fn_ref, path)
    check_inputs(d.fn, d.u, d.ft_meso, d.kn, d.kt, path)
    mask = steady_mask(d.u, o.steady_window)
    ft_ss = d.ft_meso[:, mask].mean(axis=1)
    T_tab = ft_ss if d.T_full is None else d.T_full
    check_form(o.sliding, o.stiffness, d.fn, d.kt, T_tab, path)
    b, b_solve = fit_b(d.fn, ft_ss, d.tau)
    y_ref = at_ref(d.ft_meso, loc)
    fr = float(o.fn_ref)
    check_rise(d.u, y_ref, path)
    base = {"alpha_n": float(at_ref(d.kn, loc)), "tau": d.tau, "b": b,
            "evolution": o.evolution} | law_forms(o.sliding, o.stiffness,
                                                  np.r_[d.light_part("fn"), d.fn],
                                                  np.r_[d.light_part("T"), T_tab],
                                                  np.r_[d.light_part("kt"), d.kt])
    T_ref = float(make_law("subloading", **base, alpha_t=1.0, r=1.0).strength(fr))
    if not T_ref > 0:
        raise InputError("the sliding stress T(fn_ref) is 0: cannot fit alpha_t, r",
                         key="fit.fn_ref")
    at0 = float(at_ref(d.kt, loc))
    if not at0 > 0:
        raise InputError(f"starting alpha_t {at0!r} must be > 0 (kt at fn_ref)",
                         key="fit.fn_ref")
    se = level_weights(ft_ss, d.ft_std, d.K)
    fitted = rise_points(d.u, d.ft_meso) >= MIN_RISE_POINTS
    kw, at_l, solve = fit_stiffness_r(d, np.where(fitted, se, np.inf), base, o.stiffness,
                                      1.0 if o.stiffness == "kt" else at0, (y_ref, T_ref, at0),
                                      o.substeps)
    ft_macro, _ = macro_curves(kw, d.fn, d.u, o.substeps)
    ref_macro, _ = macro_curves(kw, [fr], d.u, o.substeps)
    law = make_law("subloading", **kw)
    return FitResult(
        alpha_n=base["alpha_n"], alpha_t=float(law.parameters.stiffness_at(fr)), r=kw["r"],
        b=b, tau=d.tau, fn_ref=fr, evolution=o.evolution, fn=d.fn, u=d.u, ft_meso=d.ft_meso,
        ft_macro=ft_macro, ft_ss_meso=ft_ss, ft_ss_macro=law.strength(d.fn), ft_meso_ref=y_ref,
        ft_macro_ref=ref_macro[0], rms=np.sqrt(np.mean((ft_macro - d.ft_meso) ** 2, axis=1)),
        substeps=int(o.substeps), sliding=o.sliding, stiffness=o.stiffness, kt=d.kt,
        alpha_t_levels=at_l, T_levels=T_tab.copy() if o.sliding == "table" else None,
        alpha_t_scale=solve.scale if o.stiffness == "kt" else math.nan, se=se,
        steady_mask=mask, b_solve=b_solve, alpha_t_r_solve=solve, k_max=float(o.k_max),
        fitted=None if fitted.all() else fitted,
        light=None if d.light is None else {
            "fn": d.light["fn"], "T": d.light["T"], "kt": d.light["kt"], "ft": d.light["ft"],
            "d": d.light["d"],
            "alpha_t": d.light["kt"] * (solve.scale if o.stiffness == "kt" else 1.0)})


def identify_forms(data: LevelData, opts: FitOptions, path=None) -> tuple[FitResult, dict]:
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


def steady_mu_std(ft, u, fn, steady_window: float) -> np.ndarray:
    """Realization standard deviation of the steady friction coefficient at each level.

    Parameters
    ----------
    ft : (L, K, M) array_like
        Every realization's friction stress curve (MPa).
    u : (M,) array_like
        Sliding path (mm).
    fn : (L,) array_like
        Levels (MPa).
    steady_window : float
        Fraction of ``u_max`` averaged (:func:`steady_mask`).

    Returns
    -------
    (L,) ndarray
        ``std_k(mean_{u in window} ft_lk(u) / fn_l)`` with ``ddof = 1``; zeros for
        ``K < 2``.
    """
    ft = np.asarray(ft, dtype=np.float64)
    fn = np.asarray(fn, dtype=np.float64)
    if ft.ndim != 3 or ft.shape[1] < 2:
        return np.zeros(fn.size)
    per = ft[:, :, steady_mask(u, steady_window)].mean(axis=2) / fn[:, None]
    return per.std(axis=1, ddof=1)
