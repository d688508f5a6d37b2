"""The NFT stage's time protocols: their material, speed and nft.h5 datasets (docs/model.md
§8.8, docs/protocols.md "Time protocols").

With rate effects on (``material.viscoelastic`` non-empty or ``material.junction:
rate_state``) a GW campaign runs :func:`meso_macro.meso.protocols_time.run_time_protocols`;
without them nothing here runs.
"""

from __future__ import annotations

import numpy as np

from ..artifacts import write


def velocity(cfg: dict) -> float:
    """The time protocols' sliding speed: ``nft.velocity``, or ``fem.velocity`` if null, mm/s."""
    v = cfg["nft"].get("velocity")
    return float(cfg["fem"]["velocity"] if v is None else v)


def time_material(cfg: dict):
    """The :class:`~meso_macro.meso.kernel_time.TimeMaterial` of a config with rate effects
    (``material.viscoelastic`` non-empty or ``material.junction: rate_state``), validated; None
    without them (the rate-free campaign, untouched)."""
    from ..meso.kernel_time import TimeMaterial, rate_on

    return TimeMaterial.from_config(cfg) if rate_on(cfg) else None


#: Runs of the time protocols per (realization, level): velocity_step, slide_hold_slide and
#: the steady speeds.
TIME_RUNS = 3


def write_time_protocols(out, protocols: dict, rates, v: float, scale) -> list[str]:
    """``protocols/{velocity_step, slide_hold_slide}/`` and ``rate/`` of nft.h5 (docs/model.md
    §8.8, docs/protocols.md) and the root attribute ``velocity``; returns the names written.

    ``scale`` (L,): the factors carrying a realization mean over the protocols' realizations
    to the mean over all (:func:`meso_macro.stages.nft.protocol_scale`, as for the rate-free
    protocols); ``rate/ft_ss`` and every ``ft_mean`` (hence ``peak``) carry them.
    """
    top = out.require_group("protocols")
    top.attrs.setdefault("doc", "history protocols (meso_macro.meso.protocols, "
                         "meso_macro.meso.protocols_time)")
    out.attrs["velocity"] = float(v)
    f = np.asarray(scale, dtype=np.float64)
    for name, r in protocols.items():
        top.attrs["realizations"] = int(r.ft.shape[1])
        g = top.require_group(name)
        mean = r.ft_mean * f[:, None, None]
        for key, data in (("fn", r.fn), ("u", r.u), ("time", r.time), ("ft", r.ft),
                          ("ft_mean", mean), ("sr_mean", r.sr.mean(axis=1))):
            write(g, "nft", key, data)
        if name == "velocity_step":
            write(g, "nft", "v", r.v)
        if name == "slide_hold_slide":
            write(g, "nft", "t_hold", r.t_hold)
            write(g, "nft", "peak", r.peak(mean))
    g = out.require_group("rate")
    g.attrs["doc"] = ("steady sliding of GW's asperities in time at speeds over 3 decades "
                      "centred on the root attribute velocity (meso_macro.meso.protocols_time)")
    ft_ss = rates.ft_ss(f)
    fn = next(iter(protocols.values())).fn[:, 0]
    write(g, "nft", "v", rates.v)
    write(g, "nft", "ft_ss", ft_ss)
    write(g, "nft", "mu_ss", ft_ss / fn[:, None])
    return list(protocols)
