"""Rows of the output table (:mod:`meso_macro.outputs`) for the history protocols and the
realization ensembles of ``localize.realization: all`` (docs/model.md §7).

Each row is ``(name, units, shape, doc, required_by, when, optional_for)``, the arguments of
``outputs._o``; ``outputs`` turns them into :class:`~meso_macro.outputs.Output` rows.
"""

from __future__ import annotations

#: The NFT's history protocols (:data:`meso_macro.meso.protocols.PROTOCOLS`, a test keeps
#: them equal), as named in ``nft.h5``/``fit.h5`` ``protocols/``.
PROTOCOLS = ("unload_reload", "fn_step_up", "fn_step_down", "turn_90", "fn_ramp_down_partial")
#: The protocols, run on GW's incremental kernel or on the BEM surface (whichever model the
#: campaign ran on).
_PROT = "nft.protocols"
ALL = "localize.realization=all"
_ALL_FIELD = "localize.all_nodes & localize.realization=all"


def _o(name, units, shape, doc, required_by=(), when="", optional_for=()):
    return (name, units, shape, doc, tuple(required_by), when, tuple(optional_for))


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
        _o(f"protocols/{n}/ft_mean", "MPa", f"(L, T_{n}, 2)", f"{n}: realization mean of ft, carried "
           "to all realizations by the monotone tests' steady-stress ratio when it ran on "
           "fewer",
           when=_PROT, optional_for=["fit"]),
        _o(f"protocols/{n}/sr_mean", "-", f"(L, T_{n})", f"{n}: realization mean of Sr",
           when=_PROT))),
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
