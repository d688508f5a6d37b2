"""The ``mmc fit`` hook of the law's rate and state terms: fit them on top of the rate-off
fit and write fit.h5 (docs/model.md §8.6; the fit itself is :mod:`meso_macro.fit.rate_fit`)."""

from __future__ import annotations

import numpy as np

from ..artifacts import write
from ..errors import InputError
from ..fit.rate_fit import RateData, fit_rate, rate_lines, wanted
from .law import MEMORY_KEYS


def write_rate(out, nft, res, mode: str, substeps: int = 4) -> list[str]:
    """The hook of ``mmc fit``: when :func:`wanted`, fit the rate terms on top of the rate-off
    fit ``res`` and write fit.h5 ``params`` attributes (:data:`~meso_macro.friction.params
    .RATE_KEYS`), ``rate/`` and ``errors/rate_*``; returns the summary lines.

    The rate law carries the single surface: the fit's memory form (``params/memory``) is
    not used by the FE when the rate terms are present (:func:`meso_macro.stages.law
    .law_from_fit`).
    """
    if not wanted(mode, nft):
        return []
    data = RateData.from_nft(nft, res.fn)
    if data is None:
        raise InputError("fit.rate=on needs an nft.h5 with protocols/velocity_step, "
                         "protocols/slide_hold_slide or rate/ (rate effects on in the NFT)",
                         key="fit.rate")
    base = {k: v for k, v in res.params.items() if k not in MEMORY_KEYS}
    fit = fit_rate(base, data, substeps)
    g = out.require_group("params")
    for k, v in fit.params.items():
        g.attrs[k] = np.asarray(v, dtype=np.float64) if k == "rate_modes" else float(v)
    gr = out.require_group("rate")
    gr.attrs["doc"] = ("the law's rate and state terms against the NFT's time protocols "
                       "(meso_macro.fit.rate_fit): meso = nft.h5, macro = the fitted law")
    gr.attrs["cost"] = fit.cost
    for k, v in fit.curves.items():
        write(gr, "fit", k, np.asarray(v, dtype=np.float64))
    ge = out.require_group("errors")
    for k, v in fit.errors.items():
        write(ge, "fit", k, np.asarray(v, dtype=np.float64))
    return rate_lines(fit, res.fn)
