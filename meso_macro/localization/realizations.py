"""Localization over every surface realization: the mean, the band and the closure split.

The law is fitted to the realization mean of the NFT; one realization's response carries
its own sampling offset.  Driving every realization ``k = 0..K-1`` by the same node history
and comparing their mean with the FE separates the loop's two error sources (docs/model.md §5,
§7):

* the law's error: the closure of the realization mean ``ft̄ = mean_k ft_k`` against the FE;
* the sampling spread: the standard deviation over ``k`` of the signed closure
  ``s_k = (mean_w |ft_k| − mean_w |ft_FE|) / mean_w |ft_FE|`` over the same window.

Pure functions of arrays; :mod:`meso_macro.stages.localize` reads and writes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .history import closure, drive_node


@dataclass
class Ensemble:
    """One node driven on K realizations; T kept steps.

    Attributes
    ----------
    ft : (K, T, 2) MPa     every realization's friction stress
    sr : (K, T) -          every realization's real contact ratio
    d : (K, T) mm          every realization's flat position
    """

    ft: np.ndarray
    sr: np.ndarray
    d: np.ndarray

    @staticmethod
    def _std(a):
        return a.std(axis=0, ddof=1) if a.shape[0] > 1 else np.zeros(a.shape[1:])

    @property
    def ft_mean(self):
        """(T, 2) realization mean of ``ft``, MPa."""
        return self.ft.mean(axis=0)

    @property
    def ft_std(self):
        """(T, 2) realization standard deviation (ddof 1; 0 for K = 1), MPa."""
        return self._std(self.ft)

    @property
    def sr_mean(self):
        """(T,) realization mean of ``Sr``."""
        return self.sr.mean(axis=0)

    @property
    def sr_std(self):
        """(T,) realization standard deviation of ``Sr``."""
        return self._std(self.sr)


def drive_all(surfaces, fn_full, u_full, idx) -> Ensemble:
    """Drive every realization by one node's history (:func:`history.drive_node` each).

    Parameters
    ----------
    surfaces : sequence of (Surface, AsperityParams)
        The K realizations.
    fn_full : (T_full,) MPa.   u_full : (T_full, 2) mm.   idx : (T,) kept steps.

    Returns
    -------
    Ensemble
    """
    runs = [drive_node(s, p, fn_full, u_full, idx) for s, p in surfaces]
    return Ensemble(np.stack([r[0] for r in runs]), np.stack([r[1] for r in runs]),
                    np.stack([r[2] for r in runs]))


def signed_closure(ft_meso, ft_macro, i_from) -> float:
    """``(mean_w |ft_meso| − mean_w |ft_macro|) / mean_w |ft_macro|`` over steps ``i_from..``
    (0 when both vanish, ``±inf`` when only the macro does)."""
    a = np.linalg.norm(ft_meso[i_from:], axis=1).mean()
    b = np.linalg.norm(ft_macro[i_from:], axis=1).mean()
    if b > 0:
        return float((a - b) / b)
    return 0.0 if a == 0 else float(np.copysign(np.inf, a))


@dataclass
class ClosureSplit:
    """The two parts of a node's closure over one window.

    Attributes
    ----------
    law : float       closure of the realization mean against the FE (the law's error)
    spread : float    std over k of the signed closures (the sampling spread; 0 for K = 1)
    signed : float    signed closure of the mean
    per_realization : (K,) the unsigned closure of every realization
    """

    law: float
    spread: float
    signed: float
    per_realization: np.ndarray


def closure_split(ens: Ensemble, ft_macro, i_from) -> ClosureSplit:
    """:class:`ClosureSplit` of ``ens`` against the FE's ``ft_macro`` (T, 2) from ``i_from``.

    Notes
    -----
    ``law = mean_w |ft̄ − ft_FE| / mean_w |ft_FE|`` (:func:`history.closure` of the mean);
    ``spread = std_k s_k`` (ddof 1) with ``s_k`` of :func:`signed_closure`.
    """
    law = closure(ens.ft_mean, ft_macro, i_from)[0]
    s = np.array([signed_closure(f, ft_macro, i_from) for f in ens.ft])
    per = np.array([closure(f, ft_macro, i_from)[0] for f in ens.ft])
    spread = float(s.std(ddof=1)) if s.size > 1 else 0.0
    return ClosureSplit(law, spread, signed_closure(ens.ft_mean, ft_macro, i_from), per)
