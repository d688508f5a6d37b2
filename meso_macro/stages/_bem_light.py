"""Light levels of a BEM campaign: the FE's contact edge below ``min(nft.fn)`` (docs/model.md §7).

The levels are GW's (:mod:`meso_macro.meso.light`): geometric from the median load at which
``nft.light_contacts`` asperities of each realization touch up to the lowest configured
level.  The BEM surface is the same realization's map, so the summits that set those loads
are its highest points; each light level is then a BEM level like the configured ones — the
campaign grid, its companion and, with ``nft.bem.extrapolate``, the zero-pixel values
(:func:`meso_macro.stages._bem.campaign`).  At the lightest levels the contact spots are the
smallest of the campaign, and their grid error the largest: the campaign's ``error/`` does
not cover them.  nft.h5 ``light/`` holds their values and, under ``light/grid/``, the campaign
grid's raw ones (what a localization's carry to the zero-pixel values reads below the lowest
configured level, :mod:`meso_macro.localization.bem_carry`).
"""

from __future__ import annotations

import copy

import numpy as np


def light_fn(cfg: dict) -> np.ndarray:
    """The light levels (Ll,) MPa of ``cfg`` (empty: none, or ``nft.light_contacts`` 0)."""
    from ..meso.asperities import AsperityParams
    from ..meso.light import contact_load, light_levels
    from ._bem import realization

    c = cfg["nft"]
    n = int(c.get("light_contacts", 0))
    if n <= 0:
        return np.zeros(0)
    loads = []
    for k in range(int(c["realizations"])):
        surf = realization(cfg, k)
        loads.append(contact_load(surf.z, AsperityParams.for_surface(cfg, surf), n))
    return np.asarray(light_levels(min(c["fn"]), loads, float(c["light_ratio"])),
                      dtype=np.float64)


def light_campaign(cfg: dict, grid=None, progress=None, fn=None):
    """The BEM campaign at the light levels of ``cfg``, or None when there are none.

    Returns
    -------
    meso_macro.meso.nft.NFTResult or None
        As :func:`meso_macro.stages._bem.campaign` (its ``fn`` the light levels ``fn``,
        default :func:`light_fn`), which :func:`meso_macro.stages.nft.write_light` writes
        into ``light/``; ``info["grid"]`` the campaign grid's raw ``sr, ft_ss, kn, kt``
        (Ll, K).
    """
    from ._bem import campaign

    fn = light_fn(cfg) if fn is None else np.asarray(fn, dtype=np.float64)
    if fn.size == 0:
        return None
    sub = copy.deepcopy(cfg)
    sub["nft"]["fn"] = [float(f) for f in fn]
    r, extra = campaign(sub, progress=progress, grid=grid)
    r.info["grid"] = {q: np.asarray(v, dtype=np.float64)
                      for q, v in extra["convergence"]["grid"].items()}
    return r
