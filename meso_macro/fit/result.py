"""The result of an identification (:class:`FitResult`) and its reporting (docs/model.md §3).

:class:`FitResult` holds the identified parameters of one form, the curves to redraw the
paper's Figs 3 and 4, and the optimisers' records (:class:`BSolve`, :class:`StiffnessSolve`);
its methods give the per-level residuals, the JSON-able summary and ``mmc fit``'s lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def form_name(sliding: str, stiffness: str) -> str:
    """``"<sliding>-<stiffness>"``, the name of a form in fit.h5 and in ``mmc fit``'s lines."""
    return f"{sliding}-{stiffness}"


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


def steady_mask(u, steady_window: float) -> np.ndarray:
    """Points of the path in the steady window ``u ≥ (1 − steady_window) u_max`` (≥ 1 point)."""
    u = np.asarray(u, dtype=np.float64)
    m = u >= (1.0 - float(steady_window)) * u[-1]
    m[-1] = True
    return m


@dataclass(frozen=True)
class BSolve:
    """The least-squares solve of ``b`` (:func:`~.identify.fit_b`).

    Attributes
    ----------
    b0 : float, the start (1/MPa); cost : float, final half sum of squared residuals;
    status, nfev : int, ``scipy.optimize.least_squares``'s status and function evaluations.
    """

    b0: float
    cost: float
    status: int
    nfev: int


@dataclass(frozen=True)
class StiffnessSolve:
    """The least-squares solve of ``(αt or c, r)`` (:func:`~.identify.fit_stiffness_r`).

    Attributes
    ----------
    start : float, start of the stiffness unknown (``αt0`` MPa/mm or ``c0``).
    r0 : float, start of ``r`` (1/mm) from the closed form.
    grid_cost, cost : float, best cost of the start grid and the final cost.
    status, nfev : int, the optimiser's status and function evaluations.
    at_bound : bool, an unknown ended on its bound.
    scale : float, the fitted stiffness unknown (``αt`` or ``c``).
    """

    start: float
    r0: float
    grid_cost: float
    cost: float
    status: int
    nfev: int
    at_bound: bool
    scale: float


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
    substeps : int, backward-Euler sub-increments per NFT interval.
    kt : (L,) the NFT's tangential stiffness per level (MPa/mm).
    alpha_t_levels : (L,) the macro law's ``αt(fn_l)`` (MPa/mm).
    T_levels : (L,) or None, the table of ``T`` (MPa), None for the exp sliding.
    alpha_t_scale : float, ``c`` of the kt stiffness (NaN for constant).
    se : (L,) standard errors weighting the levels (MPa).
    steady_mask : (M,) bool, the steady window.
    b_solve : BSolve
    alpha_t_r_solve : StiffnessSolve
    memory_params : dict
        The ``make_law`` keywords of the law's memory form (``fit.memory``,
        :func:`meso_macro.fit.memory.apply_memory`); empty for the single surface.
    light : dict or None
        The tables' knots below the levels (the NFT's light levels, docs/model.md §7):
        ``fn`` (Ll,) MPa, ``T`` (Ll,) MPa (table sliding), ``alpha_t`` (Ll,) MPa/mm (kt
        stiffness); :attr:`params` prepends them to ``fn_levels``, ``T_levels``,
        ``alpha_t_levels``.  Also the NFT's ``kt`` (Ll,), ``ft`` (Ll, M) and ``d`` (Ll,)
        there (the asperity memory's identification).
    fitted : (L,) bool or None
        The levels in the least squares of ``αt, r`` (their rise resolved by the path;
        None: all).
    k_max : float
        The rigid-interface stiffness in series with ``kn`` and ``kt`` (MPa/mm,
        docs/model.md §3.6).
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
    substeps: int
    sliding: str
    stiffness: str
    kt: np.ndarray
    alpha_t_levels: np.ndarray
    T_levels: np.ndarray | None
    alpha_t_scale: float
    se: np.ndarray
    steady_mask: np.ndarray
    b_solve: BSolve
    alpha_t_r_solve: StiffnessSolve
    memory_params: dict = field(default_factory=dict)
    light: dict | None = None
    fitted: np.ndarray | None = None
    k_max: float = math.inf

    @property
    def name(self) -> str:
        """The form's name ``"<sliding>-<stiffness>"``."""
        return form_name(self.sliding, self.stiffness)

    @property
    def params(self) -> dict:
        """The law's parameters (``make_law("subloading", **params)`` rebuilds it)."""
        d = {"alpha_n": self.alpha_n, "alpha_t": self.alpha_t, "tau": self.tau,
             "b": self.b, "r": self.r, "evolution": self.evolution}
        fn, T, at = self.fn, self.T_levels, self.alpha_t_levels
        if self.light is not None:
            fn = np.r_[self.light["fn"], fn]
            T = None if T is None else np.r_[self.light["T"], T]
            at = np.r_[self.light["alpha_t"], at]
        return d | law_forms(self.sliding, self.stiffness, fn, T, at) | self.memory_params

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
        ss_macro = self.ft_macro[:, self.steady_mask].mean(axis=1)
        return {"steady_err": ss_macro / pos - 1.0, "rms_rel": self.rms / pos,
                "slope_ratio": self.alpha_t_levels / np.where(self.kt > 0, self.kt, np.nan)}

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
        fitted = np.ones(self.fn.size, bool) if self.fitted is None else self.fitted
        return [f"{self.name} fn={f:<6.4g} MPa  steady {100 * e:+6.2f} %  curve rms "
                f"{100 * c:5.2f} %  slope alpha_t/kt {s:6.3f}"
                + ("" if ok else "  (rise not resolved by nft.u: not in the alpha_t, r fit)")
                for f, e, c, s, ok in zip(self.fn, lv["steady_err"], lv["rms_rel"],
                                          lv["slope_ratio"], fitted)]


def form_lines(forms: dict, chosen: str) -> list[str]:
    """One line per fitted form: worst |steady error|, worst curve RMS, αt/kt range.

    ``forms`` maps a form's name to its :class:`FitResult` or to the reason it was refused.
    """
    lines = []
    for name, r in forms.items():
        tag = " (chosen)" if name == chosen else ""
        if isinstance(r, str):
            lines.append(f"form {name}{tag}: refused: {r}")
            continue
        lv = r.per_level()
        worst = 100 * np.nanmax(np.abs(lv["steady_err"]))
        lines.append(f"form {name}{tag}: worst steady {worst:.2f} %"
                     f", worst curve rms {100 * np.nanmax(lv['rms_rel']):.2f} %, alpha_t/kt "
                     f"{np.nanmin(lv['slope_ratio']):.3g}-{np.nanmax(lv['slope_ratio']):.3g}")
    return lines
