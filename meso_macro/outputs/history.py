"""Rows of the output table (:mod:`meso_macro.outputs`) for the history protocols and the
realization ensembles of ``localize.realization: all`` (docs/model.md §7).

The protocols are those of :data:`meso_macro.meso.protocols.PROTOCOLS`, as named in
``nft.h5``/``fit.h5`` ``protocols/``, and the time protocols of
:data:`meso_macro.meso.protocols_time.TIME_PROTOCOLS` with the steady speeds ``rate/``
(nft.h5, rate effects on; docs/model.md §8.8).
"""

from __future__ import annotations

from ..meso.protocols import PROTOCOLS
from ..meso.protocols_time import TIME_PROTOCOLS
from .rows import Attribute, _o

#: The protocols, run on GW's incremental kernel or on the BEM surface (whichever model the
#: campaign ran on).
_PROT = "nft.protocols"
#: ``localize.realization: all``: the ensemble of every realization.
ALL = "localize.realization=all"
_ALL_FIELD = "localize.all_nodes & localize.realization=all"

#: Each protocol has its own history length: the shape symbol ``T_<name>``.
NFT = (
    *(r for n in PROTOCOLS for r in (
        _o(f"protocols/{n}/fn", "MPa", f"(L, T_{n})", f"{n}: normal-stress history at each level",
           when=_PROT, optional_for=["fit"]),
        _o(f"protocols/{n}/u", "mm", f"(T_{n}, 2)", f"{n}: displacement history of the flat",
           when=_PROT, optional_for=["fit"]),
        _o(f"protocols/{n}/ft", "MPa", f"(L, Kp, T_{n}, 2)", f"{n}: friction stress of each "
           "realization it ran on (the first nft.protocol_realizations; GW's incremental "
           "kernel or the BEM's incremental Tresca solver)",
           when=_PROT),
        _o(f"protocols/{n}/ft_mean", "MPa", f"(L, T_{n}, 2)", f"{n}: realization mean of ft, "
           "carried to all realizations by the monotone tests' steady-stress ratio when it ran "
           "on fewer",
           when=_PROT, optional_for=["fit"]),
        _o(f"protocols/{n}/sr_mean", "-", f"(L, T_{n})", f"{n}: realization mean of Sr",
           when=_PROT))),
)

#: Rate effects: the time protocols and the steady speeds of a GW or a BEM campaign with a
#: viscoelastic rubber or rate-and-state junctions (docs/model.md §8.7, §8.8, §8.10,
#: docs/protocols.md).
_TIME = "material.viscoelastic | material.junction=rate_state"

#: The time protocols (:mod:`meso_macro.meso.protocols_time`): the layout of the protocols
#: above plus their clock; ``H`` the holds, ``V`` the steady speeds.
NFT_TIME = (
    *(r for n in TIME_PROTOCOLS for r in (
        _o(f"protocols/{n}/fn", "MPa", f"(L, T_{n})", f"{n}: normal-stress history at each "
           "level (held from t = 0)", when=_TIME),
        _o(f"protocols/{n}/u", "mm", f"(T_{n}, 2)", f"{n}: displacement history of the flat",
           when=_TIME),
        _o(f"protocols/{n}/time", "s", f"(T_{n},)", f"{n}: time of each point (0: the level "
           "applied at once)", when=_TIME),
        _o(f"protocols/{n}/ft", "MPa", f"(L, Kp, T_{n}, 2)", f"{n}: friction stress of each "
           "realization it ran on (GW's asperities or the BEM surface in time)", when=_TIME),
        _o(f"protocols/{n}/ft_mean", "MPa", f"(L, T_{n}, 2)", f"{n}: realization mean of ft, "
           "carried to all realizations by the monotone tests' steady-stress ratio when it ran "
           "on fewer", when=_TIME),
        _o(f"protocols/{n}/sr_mean", "-", f"(L, T_{n})", f"{n}: realization mean of Sr",
           when=_TIME))),
    _o("protocols/velocity_step/v", "mm/s", "(T_velocity_step,)", "velocity_step: imposed "
       "sliding speed of the increment ending at each point (v, 10 v, v; 0 at t = 0)",
       when=_TIME),
    _o("protocols/slide_hold_slide/t_hold", "s", "(H,)", "slide_hold_slide: the holds "
       "(1, 10, 100, 1000 s)", when=_TIME),
    _o("protocols/slide_hold_slide/peak", "MPa", "(L, H)", "slide_hold_slide: static peak, "
       "max |ft_mean| over the sliding at v after each hold", when=_TIME),
    _o("rate/v", "mm/s", "(V,)", "steady sliding speeds: 7 log-spaced over 3 decades centred "
       "on the root attribute velocity", when=_TIME),
    _o("rate/ft_ss", "MPa", "(L, V)", "steady friction stress |ft| of the realization mean at "
       "each speed (carried to all realizations as ft_mean)", when=_TIME),
    _o("rate/mu_ss", "-", "(L, V)", "rate/ft_ss / fn at each level and speed", when=_TIME),
)

#: Root attributes of the time protocols.
NFT_TIME_ATTRIBUTES = (
    Attribute("/", "velocity", "mm/s", "sliding speed v of the time protocols (nft.velocity, "
              "null: fem.velocity)", when=_TIME),
)

FIT = (
    *(r for n in PROTOCOLS for r in (
        _o(f"protocols/{n}/rms_rel", "-", "(L,)", f"{n}: RMS over the history of |ft_macro - "
           "ft_meso| / ft_ss_meso per level", when=_PROT),
        _o(f"protocols/{n}/ft_meso", "MPa", f"(L, T_{n}, 2)", f"{n}: realization mean of the NFT",
           when=_PROT),
        _o(f"protocols/{n}/ft_macro", "MPa", f"(L, T_{n}, 2)", f"{n}: the fitted law along the "
           "same history", when=_PROT))),
)

LOCALIZE = (
    _o("points/{point}/ft_meso_std", "MPa", "(T, 2)", "realization std of ft_meso (ft_meso "
       "is their mean)", when=ALL),
    _o("points/{point}/sr_std", "-", "(T,)", "realization std of sr (sr is their mean)",
       when=ALL),
    _o("points/{point}/closure_realizations", "-", "(K,)", "closure of every realization "
       "(the attribute closure is the mean's)", when=ALL),
    _o("field/ft_meso_std", "MPa", "(T, c', 2)", "realization std of ft_meso (field/ft_meso "
       "is their mean)", when=_ALL_FIELD),
    _o("field/sr_std", "-", "(T, c')", "realization std of sr", when=_ALL_FIELD),
    _o("field/closure_spread", "-", "(c',)", "the closure's sampling part: std over the "
       "realizations of their signed closure (field/closure, the mean's, is the law's part)",
       when=_ALL_FIELD),
    _o("field/closure_signed", "-", "(c',)", "signed closure of the mean (mean |ft_meso| - "
       "mean |ft_macro|) / mean |ft_macro| over the window", when=_ALL_FIELD),
    _o("field/closure_realizations", "-", "(K, c')", "closure of every realization over the "
       "window", when=_ALL_FIELD),
)
