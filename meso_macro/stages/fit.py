"""Stage ``fit``: identify the subloading-friction law from an NFT artifact, written as ``fit.h5``.

Contents (interface.md; L levels, M sliding points; every dataset has ``units``)::

    /params attrs   alpha_n (MPa/mm) alpha_t (MPa/mm) r (1/mm) b (1/MPa) tau (MPa)
                    fn_ref (MPa) evolution (cot|log)  + substeps, steady_window, units (JSON)
    fn (L)            MPa   the NFT's normal-stress levels
    ft_ss_meso (L)    MPa   mean steady friction stress of the NFT (steady-window mean)
    ft_ss_macro (L)   MPa   the macro law's sliding stress T(fn) = tau (1 - exp(-b fn))
    u (M)             mm    the NFT's sliding path
    ft_meso_ref (M)   MPa   mean NFT curve at fn_ref (interpolated in fn if not a level)
    ft_macro_ref (M)  MPa   the macro law driven at fn_ref along u
    rms (L)           MPa   RMS of macro - meso along u, the macro law driven at each level

Extras: ``ft_meso``, ``ft_macro``, ``ft_meso_std`` (L, M) MPa; ``R_macro`` (L, M);
``mu_ss_meso``, ``mu_ss_meso_std``, ``mu_ss_macro``, ``mu_ss_nft`` (L); ``rms_rel`` (L);
``kn``, ``kt`` (L) MPa/mm; group ``residuals`` (attrs: ``rms_ref``, ``rms_ref_rel``,
``rms_ss``, ``rms_ss_rel``, ``rms_rel_max``) and ``optimizer`` (attrs: starts, costs, status).
"""

from __future__ import annotations

import json

import numpy as np

from ..artifacts import artifact_config, put
from ..errors import ArtifactError
from ..fit.identify import identify_nft, macro_curves

#: Units of the /params attributes.
PARAM_UNITS = {"alpha_n": "MPa/mm", "alpha_t": "MPa/mm", "r": "1/mm", "b": "1/MPa",
               "tau": "MPa", "fn_ref": "MPa", "evolution": "-", "substeps": "-",
               "steady_window": "-"}


def run(cfg: dict, out, upstream: dict, progress: bool) -> dict:
    """Identify the macro law from ``upstream["nft"]`` and write ``fit.h5`` into ``out``.

    Parameters
    ----------
    cfg : dict
        Resolved config; uses ``fit.fn_ref``, ``fit.evolution``, ``fit.substeps``,
        ``fit.steady_window``.  ``τ`` comes from the NFT's recorded config (``material.tau``).
    out : h5py.File
        The open temporary artifact.
    upstream : dict
        ``{"nft": h5py.File}``, the open nft artifact.
    progress : bool
        Unused (the fit takes about a second).

    Returns
    -------
    dict
        ``params`` (the identified law), ``residuals`` (RMS per level and summaries, MPa and
        relative), ``levels``, ``tau_source``.

    Raises
    ------
    ArtifactError
        No nft artifact, or one missing datasets.
    InputError
        Fewer than 3 levels (``nft.fn``) or ``fit.fn_ref`` outside the levels.
    """
    nft = upstream.get("nft") if upstream else None
    if nft is None:
        raise ArtifactError("fit needs the nft artifact (--nft nft.h5)", key="nft")
    c = cfg["fit"]
    res = identify_nft(nft, fn_ref=float(c["fn_ref"]), evolution=c["evolution"],
                       substeps=int(c.get("substeps", 20)),
                       steady_window=float(c.get("steady_window", 0.1)))
    g = out.require_group("params")
    for k, v in res.params.items():
        g.attrs[k] = v
    g.attrs["fn_ref"] = res.fn_ref
    g.attrs["substeps"] = res.substeps
    g.attrs["steady_window"] = float(c.get("steady_window", 0.1))
    g.attrs["units"] = json.dumps(PARAM_UNITS)
    g.attrs["doc"] = ("subloading-friction law (spec 2): T = tau (1 - exp(-b fn)), "
                      "U(R) = r cot(pi R/2) or -r ln R; fitted as spec 3")

    put(out, "fn", res.fn, "MPa", doc="normal-stress levels of the NFT")
    put(out, "u", res.u, "mm", doc="sliding path of the NFT")
    put(out, "ft_ss_meso", res.ft_ss_meso, "MPa",
        doc="mean steady friction stress of the NFT (mean over the steady window)")
    put(out, "ft_ss_macro", res.ft_ss_macro, "MPa",
        doc="sliding stress of the macro law T(fn) = tau (1 - exp(-b fn))")
    put(out, "ft_meso_ref", res.ft_meso_ref, "MPa", doc="mean NFT curve at fn_ref")
    put(out, "ft_macro_ref", res.ft_macro_ref, "MPa", doc="macro law driven at fn_ref along u")
    put(out, "rms", res.rms, "MPa", doc="RMS of macro - meso curve along u, per level")
    put(out, "ft_meso", res.ft_meso, "MPa", doc="mean NFT curve per level")
    put(out, "ft_macro", res.ft_macro, "MPa", doc="macro law driven at each level along u")
    _, R = macro_curves(res.params, res.fn, res.u, res.substeps)
    put(out, "R_macro", R, "-", doc="normal-sliding ratio of the macro law per level")
    std = res.info.get("ft_meso_std")
    if std is not None:
        put(out, "ft_meso_std", std, "MPa", doc="realization std of the NFT curves")
    put(out, "mu_ss_meso", res.ft_ss_meso / res.fn, "-", doc="ft_ss_meso / fn")
    put(out, "mu_ss_meso_std", res.info["mu_ss_meso_std"], "-",
        doc="realization std of the steady-window mean ft / fn")
    put(out, "mu_ss_macro", res.ft_ss_macro / res.fn, "-", doc="T(fn) / fn")
    put(out, "mu_ss_nft", res.info["mu_ss_nft"], "-", doc="realization mean of the NFT's mu_ss")
    rr = res.residuals()
    put(out, "rms_rel", np.asarray(rr["rms_rel"]), "-", doc="rms / ft_ss_meso")
    put(out, "kn", res.info["kn_mean"], "MPa/mm", doc="realization mean NFT normal stiffness")
    put(out, "kt", res.info["kt_mean"], "MPa/mm",
        doc="realization mean NFT tangential stiffness")
    gr = out.require_group("residuals")
    gr.attrs["rms_ref"] = rr["rms_ref_MPa"]
    gr.attrs["rms_ref_rel"] = rr["rms_ref_rel"]
    gr.attrs["rms_ss"] = rr["rms_ss_MPa"]
    gr.attrs["rms_ss_rel"] = rr["rms_ss_rel"]
    gr.attrs["rms_rel_max"] = rr["rms_rel_max"]
    gr.attrs["units"] = "rms_ref, rms_ss: MPa; *_rel: -"
    go = out.require_group("optimizer")
    for part in ("b", "alpha_t_r"):
        for k, v in res.info[part].items():
            go.attrs[f"{part}.{k}"] = v
    tau_cfg = cfg.get("material", {}).get("tau")
    tau_nft = artifact_config(nft)["material"]["tau"]
    summary = {"params": {k: (float(v) if k != "evolution" else v)
                          for k, v in res.params.items()},
               "fn_ref": res.fn_ref, "levels": int(res.fn.size),
               "residuals": {k: (round(v, 8) if isinstance(v, float) else
                                 [round(x, 8) for x in v]) for k, v in rr.items()},
               "tau_source": "nft artifact config material.tau"}
    if tau_cfg is not None and float(tau_cfg) != float(tau_nft):
        summary["note"] = (f"material.tau of this config ({tau_cfg}) differs from the NFT's "
                           f"({tau_nft}); the NFT's value is used")
    return summary
