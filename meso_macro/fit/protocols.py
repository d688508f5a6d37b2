"""The fitted law under the NFT's history protocols: macro vs meso errors (docs/model.md §7).

The mesoscale runs each protocol of :mod:`meso_macro.meso.protocols` on every realization
(``nft.h5`` ``protocols/{name}/``); here the fitted macro law is driven by the same
``fn(t)``, ``u(t)`` (:func:`meso_macro.friction.driver.drive`, backward Euler with
``substeps`` sub-increments per interval) and compared with the realization mean.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..friction.driver import drive
from ..friction.laws import make_law
from ..meso.protocols import PROTOCOLS


@dataclass
class ProtocolError:
    """Macro vs meso along one protocol; L levels, T points.

    Attributes
    ----------
    name : str
    fn : (L, T) MPa          u : (T, 2) mm
    ft_meso : (L, T, 2) MPa  realization mean of the mesoscale
    ft_macro : (L, T, 2) MPa the fitted law along the same history
    rms_rel : (L,) -         ``sqrt(mean_t |ft_macro − ft_meso|²) / ft_ss_l``
    """

    name: str
    fn: np.ndarray
    u: np.ndarray
    ft_meso: np.ndarray
    ft_macro: np.ndarray
    rms_rel: np.ndarray


def macro_along(params: dict, fn, u, substeps: int = 1) -> np.ndarray:
    """The law of ``params`` along ``fn`` (L, T) and ``u`` (T, 2), every level at once.

    Returns
    -------
    ndarray, shape (L, T, 2)
        Friction stress, MPa, from the virgin state at ``u = 0``.
    """
    law = make_law("subloading", **params)
    fn = np.asarray(fn, dtype=np.float64)
    L, T = fn.shape
    U = np.ascontiguousarray(np.broadcast_to(np.asarray(u, float)[:, None, :], (T, L, 2)))
    res = drive(law, U, fn=np.ascontiguousarray(fn.T), substeps=substeps)
    return np.ascontiguousarray(res.ft.transpose(1, 0, 2))


def protocol_errors(params: dict, group, ft_ss, substeps: int = 1) -> dict:
    """:class:`ProtocolError` for every protocol present in ``group`` (nft.h5 ``protocols``).

    Parameters
    ----------
    params : dict
        The fitted law (``make_law("subloading", **params)``).
    group : h5py.Group or mapping
        ``{name}/fn`` (L, T), ``{name}/u`` (T, 2), ``{name}/ft_mean`` (L, T, 2).
    ft_ss : (L,) array_like
        Steady friction stress of the standard NFT per level, MPa (the scale of the error).
    substeps : int

    Returns
    -------
    dict
        ``name -> ProtocolError``, in the order of :data:`PROTOCOLS`.

    Notes
    -----
    ``rms_rel_l = sqrt(mean_t |ft_macro,l(t) − ft_meso,l(t)|²) / ft_ss_l`` over all T points
    of the history (the vector difference, both components).
    """
    ft_ss = np.asarray(ft_ss, dtype=np.float64)
    out = {}
    for name in PROTOCOLS:
        if name not in group:
            continue
        g = group[name]
        fn, u = np.asarray(g["fn"][()]), np.asarray(g["u"][()])
        meso = np.asarray(g["ft_mean"][()])
        macro = macro_along(params, fn, u, substeps)
        err = np.sqrt(np.mean(np.sum((macro - meso) ** 2, axis=2), axis=1))
        out[name] = ProtocolError(name, fn, u, meso, macro,
                                  err / np.where(ft_ss > 0, ft_ss, np.nan))
    return out


def protocol_lines(errors: dict, fn) -> list[str]:
    """One line per protocol: the worst level's relative RMS and the per-level values."""
    lines = []
    for name, e in errors.items():
        i = int(np.nanargmax(e.rms_rel))
        per = " ".join(f"{100 * x:.2f}" for x in e.rms_rel)
        lines.append(f"protocol {name:<13} worst rms {100 * e.rms_rel[i]:5.2f} % at "
                     f"fn={fn[i]:.4g} MPa  (per level %: {per})")
    return lines
