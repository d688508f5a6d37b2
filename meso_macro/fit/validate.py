"""Validation of the identification's input: the levels, shapes, the resolved rise and the
forms the data can identify (docs/model.md §3).

Every refusal is an :class:`~meso_macro.errors.InputError` naming the config key to change
(``nft.fn``, ``nft.n_u``, ``fit.fn_ref``, ``fit.sliding``, ``fit.stiffness``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: Minimum number of normal-stress levels the identification accepts (b; a table).
MIN_LEVELS = 3
#: Sliding points the rise of the reference curve must hold for alpha_t, r to be identifiable.
MIN_RISE_POINTS = 4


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
    light : dict or None, the NFT's light levels below ``fn_1`` (docs/model.md §7): ``fn``
        (Ll,) MPa, ``T`` (Ll,) ``τ Sr`` MPa, ``kt`` (Ll,) MPa/mm, ``ft`` (Ll, M) MPa the mean
        curves, ``d`` (Ll,) mm the mean flat position.  They extend the law's tables below
        ``fn_1`` and take no part in the fit of ``αt, r``.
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
    light: dict | None = None

    def __post_init__(self):
        for k in ("fn", "u", "kn", "kt"):
            setattr(self, k, np.asarray(getattr(self, k), dtype=np.float64).reshape(-1))
        self.ft_meso = np.asarray(self.ft_meso, dtype=np.float64)
        self.tau = float(self.tau)
        if self.T_full is not None:
            self.T_full = np.asarray(self.T_full, dtype=np.float64).reshape(-1)
        if self.light is not None:
            self.light = {k: np.asarray(v, dtype=np.float64) for k, v in self.light.items()}
            lf = self.light["fn"]
            if lf.size == 0:
                self.light = None
            elif not (np.all(lf > 0) and np.all(np.diff(lf) > 0) and lf[-1] < self.fn[0]
                      and np.all(self.light["T"] > 0) and np.all(self.light["kt"] > 0)):
                raise ValueError("light levels must be > 0, increasing, below the lowest "
                                 "level, with T > 0 and kt > 0")

    def light_part(self, name: str) -> np.ndarray:
        """The light levels' ``name`` (Ll,) (empty without light levels)."""
        return np.zeros(0) if self.light is None else self.light[name]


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


def check_inputs(fn, u, ft_meso, kn, kt, path):
    """Refuse inconsistent shapes of the level data, or fewer than 3 increasing points of u."""
    L, M = fn.size, u.size
    if ft_meso.shape != (L, M) or kn.shape != (L,) or kt.shape != (L,):
        raise InputError(f"inconsistent shapes: fn {fn.shape}, u {u.shape}, ft_mean "
                         f"{ft_meso.shape}, kn {kn.shape}, kt {kt.shape}", path=path,
                         key="ft_mean")
    if M < 3 or not np.all(np.diff(u) > 0):
        raise InputError("u must hold >= 3 strictly increasing sliding points", path=path,
                         key="u")


def rise_points(u, ft) -> np.ndarray:
    """Sliding points of each curve below 95 % of its end value (its stick-to-slip rise).

    Parameters
    ----------
    u : (M,) mm; ft : (L, M) MPa.

    Returns
    -------
    (L,) int
    """
    ft = np.atleast_2d(np.asarray(ft, dtype=np.float64))
    return np.count_nonzero((np.asarray(u) > 0) & (ft < 0.95 * ft[:, -1:]), axis=1)


def check_rise(u, y_ref, path):
    """Refuse a curve at fn_ref whose rise holds fewer than :data:`MIN_RISE_POINTS` points."""
    # alpha_t and r live in the stick-to-slip rise of the curve: refuse to fit them from a
    # curve whose rise is resolved by fewer than MIN_RISE_POINTS sliding points (a coarse n_u
    # otherwise gives a wrong r with a deceptively small residual)
    n_rise = int(rise_points(u, y_ref)[0])
    if n_rise < MIN_RISE_POINTS:
        raise InputError(f"the stick-to-slip rise of the curve at fn_ref is resolved by only "
                         f"{n_rise} sliding point(s) (needs >= {MIN_RISE_POINTS} below 95 % of "
                         f"steady sliding): rerun nft with a larger nft.n_u or a smaller "
                         f"nft.u_max", path=path, key="nft.n_u")


def check_form(sliding, stiffness, fn, kt, T_full, path):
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
