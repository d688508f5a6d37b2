"""The NFT's validity record (nft.h5 ``validity``): where the model's assumptions hold.

:mod:`meso_macro.stages.nft` (module docstring) states what ``validity`` records: ``sr_max``
and ``sr_limit_fn`` (GW's independent asperities), ``delta_over_beta_max``, and
``full_sliding_min`` (whether the monotone tests reach full sliding).
"""

from __future__ import annotations

import numpy as np

from ._nft_time import time_material


def validity(fn, sr, delta_over_beta) -> tuple[dict, list[str]]:
    """The model's validity record over a campaign (see the module docstring).

    Parameters
    ----------
    fn : (L,) MPa.   sr : (L, K, M) -.   delta_over_beta : (L, K) -, the largest
    ``delta_i / beta_i`` of each test.

    Returns
    -------
    record : dict
        ``sr_max`` (-), ``sr_limit_fn`` (MPa: the first level at which some realization has
        ``Sr > 1``; -1 when none) and ``delta_over_beta_max`` (-).
    warnings : list of str
        One line if ``Sr > 1`` somewhere, else empty.
    """
    sr_l = np.asarray(sr).reshape(len(fn), -1).max(axis=1)
    bad = np.flatnonzero(sr_l > 1.0)
    rec = {"sr_max": float(sr_l.max()),
           "sr_limit_fn": float(fn[bad[0]]) if bad.size else -1.0,
           "delta_over_beta_max": float(np.max(delta_over_beta))}
    warnings = []
    if bad.size:
        warnings.append(f"Sr = {sr_l.max():.3g} > 1 from fn = {fn[bad[0]]:g} MPa: the asperity "
                        "contacts overlap, outside the Greenwood-Williamson model")
    return rec, warnings


#: A level's monotone test is in full sliding when ``ft(u_max) ≥ FULL_SLIDING τ Sr(u_max)``.
FULL_SLIDING = 0.99


def full_sliding(fn, ft, sr, tau: float, u_max: float) -> tuple[float, list[str]]:
    """How close the monotone tests come to full sliding (see the module docstring).

    Parameters
    ----------
    fn : (L,) MPa.   ft, sr : (L, K, M) MPa, -: every test's curve and contact fraction.
    tau : float
        ``material.tau`` (MPa).
    u_max : float
        ``nft.u_max`` (mm), for the message.

    Returns
    -------
    ratio_min : float
        ``min_l mean_k ft_lk(u_max) / (τ mean_k Sr_lk(u_max))``.
    warnings : list of str
        One line naming the levels below :data:`FULL_SLIDING`, else empty.
    """
    L = len(fn)
    f = np.asarray(ft, np.float64).reshape(L, -1, np.shape(ft)[-1])[:, :, -1].mean(axis=1)
    a = np.asarray(sr, np.float64).reshape(L, -1, np.shape(sr)[-1])[:, :, -1].mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(a > 0, f / (float(tau) * a), 1.0)
    low = np.flatnonzero(ratio < FULL_SLIDING)
    if not low.size:
        return float(ratio.min()), []
    lv = ", ".join(f"{fn[i]:g}" for i in low)
    rs = ", ".join(f"{ratio[i]:.3f}" for i in low)
    return float(ratio.min()), [
        f"the monotone tests at fn = {lv} MPa reach ft/(tau Sr) = {rs} by nft.u_max = "
        f"{u_max:g} mm, short of full sliding (< {FULL_SLIDING:g}): their steady stress is "
        "still rising; raise nft.u_max"]


def validity_record(cfg: dict, r) -> tuple[dict, list[str]]:
    """:func:`validity` of the campaign ``r`` with ``full_sliding_min`` (-1 with rate
    effects) and :func:`full_sliding`'s warning added."""
    rec, warnings = validity(r.fn, r.sr, r.delta_over_beta)
    rec["full_sliding_min"] = -1.0
    if time_material(cfg) is None:
        rec["full_sliding_min"], more = full_sliding(r.fn, r.ft, r.sr, r.params.tau,
                                                     float(cfg["nft"]["u_max"]))
        warnings += more
    return rec, warnings


#: The ``doc`` attribute of nft.h5 ``validity``.
DOC = ("Sr <= 1: independent asperities (sr_limit_fn: first level crossing it, -1: none); "
       "delta_over_beta_max: largest compression / tip radius; full_sliding_min: smallest "
       "ft(u_max)/(tau Sr(u_max)) over the levels (1: every level in full sliding; -1: rate "
       "effects, not evaluated)")


def write_validity(group, rec: dict, warnings: list) -> None:
    """``rec`` (:func:`validity_record`), the ``warnings`` (one per line) and :data:`DOC` as
    the attributes of ``group`` (nft.h5 ``validity``)."""
    for k, v in rec.items():
        group.attrs[k] = v
    group.attrs["warnings"] = "\n".join(warnings)
    group.attrs["doc"] = DOC
