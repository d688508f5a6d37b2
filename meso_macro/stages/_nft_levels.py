"""Reading an nft artifact into the fit's level data (the ``fit`` stage's input).

:func:`read_nft` checks that the artifact holds the datasets the fit needs and a frictional
recorded ``material.tau``, and returns the level means as :class:`~meso_macro.fit.LevelData`
with the NFT's own steady-friction statistics beside them (:class:`NftLevels`), and the
estimated errors of the NFT's sliding stress ``T`` and steady ``mu_ss`` at the levels from the
artifact's relative errors ``error/sr``, ``error/ft_ss`` (:func:`level_errors`; NaN for an
artifact without ``error/``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..artifacts import artifact_config
from ..errors import ArtifactError, InputError
from ..fit import FitOptions, LevelData, check_levels, steady_mu_std
from ..fit.result import steady_mask

#: Datasets of the nft artifact the fit reads.
NFT_NEEDED = ("fn", "u", "ft_mean", "kn", "kt", "mu_ss")


@dataclass
class NftLevels:
    """The fit's input read from an nft artifact.

    Attributes
    ----------
    levels : LevelData
        Level means: ``fn`` (L,), ``u`` (M,), ``ft_meso`` (L, M), ``kn``, ``kt`` (L,), ``tau``,
        ``ft_std`` (L, M) or None, ``K``, ``T_full = τ Sr_l`` at full sliding (L,) or None.
    mu_ss_nft : (L,) the realization mean of the NFT's ``mu_ss``.
    mu_ss_meso_std : (L,) realization std of the steady-window mean ``ft/fn`` (zeros, K < 2).
    path : str or None, the artifact's file name (error messages).
    errors : dict of str to Estimated
        ``"T"``: absolute estimated error (MPa) of the sliding stress the fit takes at each
        level (``T_full``, or the steady ``ft_ss`` without ``sr``); ``"mu_ss"``: of
        ``mu_ss_nft`` (:func:`level_errors`).  Empty when not computed.
    """

    levels: LevelData
    mu_ss_nft: np.ndarray
    mu_ss_meso_std: np.ndarray
    path: str | None
    errors: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Estimated:
    """An estimated error per level and how it was estimated.

    Attributes
    ----------
    error : (L,) ndarray, absolute error in the units of its value; NaN: not estimated.
    relative : (L,) ndarray, the relative error it was made from (``error / value``).
    method : str, the ``method`` attribute of the nft.h5 ``error/`` dataset it comes from.
    """

    error: np.ndarray
    relative: np.ndarray
    method: str


#: The method of an error the nft artifact does not hold (an artifact without ``error/``).
NOT_ESTIMATED = "not estimated (the nft artifact has no error/)"


def _level_means(nft, name):
    a = np.asarray(nft[name][()], dtype=np.float64)
    return a.mean(axis=1) if a.ndim == 2 else a


def _tau(nft, path) -> float:
    try:
        tau = float(artifact_config(nft)["material"]["tau"])
    except (KeyError, TypeError, ValueError):
        raise ArtifactError("no material.tau in the recorded config", path=path,
                            key="config") from None
    if not tau > 0.0:
        # ft = 0 at every level for any b, alpha_t, r: none of them is identifiable, so the
        # stage refuses rather than write arbitrary numbers as "fitted" parameters.
        raise InputError(f"{tau!r} MPa in the NFT's recorded config: the test is frictionless "
                         "(ft = 0 at every level), which determines none of b, alpha_t, r; "
                         "for a frictionless FE use mmc fem --law coulomb --set fem.law.mu=0",
                         path=path, key="material.tau")
    return tau


def _light(nft, tau) -> dict | None:
    """The light levels of ``light/`` (docs/model.md §7) as :class:`LevelData` reads them."""
    if "light/fn" not in nft or nft["light/fn"].size == 0:
        return None
    g = nft["light"]
    return {"fn": g["fn"][()], "T": tau * _level_means(g, "sr"), "kt": _level_means(g, "kt"),
            "ft": g["ft_mean"][()], "d": _level_means(g, "d")}


def _relative(nft, name: str, L: int, path) -> tuple[np.ndarray, str]:
    """The relative error ``error/<name>`` (L,) of an nft artifact and its ``method``; NaN and
    :data:`NOT_ESTIMATED` (naming the dataset when ``error/`` holds others) without it.

    Raises
    ------
    ArtifactError
        A dataset not of shape (L,) or holding a negative or infinite value.
    """
    key = f"error/{name}"
    if "error" not in nft:
        return np.full(L, np.nan), NOT_ESTIMATED
    if key not in nft:
        return np.full(L, np.nan), f"not estimated (the nft artifact has no {key})"
    ds = nft[key]
    rel = np.asarray(ds[()], dtype=np.float64)
    if rel.shape != (L,):
        raise ArtifactError(f"has shape {rel.shape}, expected ({L},): one relative error per "
                            "level (docs/outputs.md)", path=path, key=key)
    bad = ~np.isnan(rel) & ~(np.isfinite(rel) & (rel >= 0.0))
    if bad.any():
        raise ArtifactError(f"holds {int(bad.sum())} negative or infinite relative error(s) "
                            "(NaN is allowed: not estimated); rerun mmc nft", path=path, key=key)
    method = ds.attrs.get("method", "")
    method = method.decode() if isinstance(method, bytes) else str(method)
    return rel, method or "not stated (no method attribute)"


def level_errors(nft, levels: LevelData, mu_ss_nft, steady_window: float,
                 path=None) -> dict:
    """Absolute estimated errors of the NFT's ``T`` and ``mu_ss`` at the levels.

    Parameters
    ----------
    nft : h5py.File
        Open nft artifact; its ``error/sr`` and ``error/ft_ss`` (relative, (L,)) are read
        when present.
    levels : LevelData
        The fit's level data (:func:`read_nft`).
    mu_ss_nft : (L,) array_like
        Realization mean of the NFT's ``mu_ss``.
    steady_window : float
        ``fit.steady_window``: the steady ``ft_ss`` the fit's ``T`` is without ``sr``.
    path : path-like, optional
        For error messages.

    Returns
    -------
    dict
        ``{"T": Estimated, "mu_ss": Estimated}``.

    Notes
    -----
    With ``sr`` the fit's sliding stress at level ``l`` is ``T_l = τ Sr_l`` (docs/model.md
    §3.2) and its error ``error/sr_l · T_l``; without ``sr`` it is the steady
    ``ft_ss_l`` (§3.1) and the error ``error/ft_ss_l · ft_ss_l``.  ``mu_ss = ft(u_max)/fn``
    at an exact ``fn``, so its error is ``error/ft_ss_l · mu_ss_l``.  A NaN relative error
    stays NaN.
    """
    L = levels.fn.size
    if levels.T_full is not None:
        rel_T, method_T = _relative(nft, "sr", L, path)
        T = levels.T_full
    else:
        rel_T, method_T = _relative(nft, "ft_ss", L, path)
        T = levels.ft_meso[:, steady_mask(levels.u, steady_window)].mean(axis=1)
    rel_ft, method_ft = _relative(nft, "ft_ss", L, path)
    return {"T": Estimated(rel_T * T, rel_T, method_T),
            "mu_ss": Estimated(rel_ft * np.asarray(mu_ss_nft, dtype=np.float64), rel_ft,
                               method_ft)}


def read_nft(nft, opts: FitOptions) -> NftLevels:
    """The fit's input from an open nft artifact (``τ`` from its recorded config).

    Parameters
    ----------
    nft : h5py.File
        Open nft artifact (:func:`meso_macro.artifacts.open_artifact`).
    opts : FitOptions
        ``fn_ref`` (checked against the levels) and ``steady_window``.

    Returns
    -------
    NftLevels
        With :attr:`NftLevels.errors` from :func:`level_errors`.

    Raises
    ------
    ArtifactError
        Missing datasets or recorded config; an ``error/`` dataset of another shape than
        (L,) or holding a negative or infinite value.
    InputError
        Too few levels, ``fn_ref`` outside them, or a frictionless NFT
        (``material.tau = 0``: ft = 0 identifies none of ``b, αt, r``).
    """
    path = getattr(nft, "filename", None)
    for k in NFT_NEEDED:
        if k not in nft:
            raise ArtifactError(f"missing dataset '{k}' (not a complete nft artifact)",
                                path=path, key=k)
    tau = _tau(nft, path)
    fn = nft["fn"][()]
    check_levels(fn, opts.fn_ref, path)
    u = nft["u"][()]
    ft_std = nft["ft_std"][()] if "ft_std" in nft else None
    K = int(nft["ft"].shape[1]) if "ft" in nft and nft["ft"].ndim == 3 else 1
    T_full = None
    if "sr" in nft and nft["sr"].ndim == 3:
        T_full = tau * np.asarray(nft["sr"][:, :, -1], dtype=np.float64).mean(axis=1)
    levels = LevelData(fn, u, nft["ft_mean"][()], _level_means(nft, "kn"),
                       _level_means(nft, "kt"), tau, ft_std=ft_std, K=K, T_full=T_full,
                       light=_light(nft, tau) if T_full is not None else None)
    std = (steady_mu_std(nft["ft"][()], u, fn, opts.steady_window) if "ft" in nft
           else np.zeros(fn.size))
    mu_ss = _level_means(nft, "mu_ss")
    return NftLevels(levels, mu_ss, std, path,
                     level_errors(nft, levels, mu_ss, opts.steady_window, path))
