"""Stage ``fit``: identify the subloading-friction law from an NFT artifact, written as ``fit.h5``.

Contents (interface.md; L levels, M sliding points; every dataset has ``units``)::

    /params attrs   alpha_n (MPa/mm) alpha_t (MPa/mm, at fn_ref) r (1/mm) b (1/MPa) tau (MPa)
                    fn_ref (MPa) evolution (cot|log) sliding (exp|table) stiffness
                    (constant|table) form (fit's name, e.g. table-kt) + the tables
                    fn_levels, T_levels, alpha_t_levels (L) when the form uses them,
                    alpha_t_scale (kt), substeps, steady_window, units (JSON)
    fn (L)            MPa   the NFT's normal-stress levels
    ft_ss_meso (L)    MPa   mean steady friction stress of the NFT (steady-window mean)
    ft_ss_macro (L)   MPa   the macro law's sliding stress T(fn) at the levels
    u (M)             mm    the NFT's sliding path
    ft_meso_ref (M)   MPa   mean NFT curve at fn_ref (interpolated in fn if not a level)
    ft_macro_ref (M)  MPa   the macro law driven at fn_ref along u
    rms (L)           MPa   RMS of macro - meso along u, the macro law driven at each level

Extras: ``ft_meso``, ``ft_macro``, ``ft_meso_std`` (L, M) MPa; ``R_macro`` (L, M);
``mu_ss_meso``, ``mu_ss_meso_std``, ``mu_ss_macro``, ``mu_ss_nft`` (L); ``rms_rel``,
``steady_err``, ``slope_ratio`` (L) -; ``se`` (L) MPa (the level weights' standard errors);
``alpha_t_levels`` (L) MPa/mm; ``kn``, ``kt`` (L) MPa/mm; group ``residuals`` (attrs:
``rms_ref``, ``rms_ref_rel``, ``rms_ss``, ``rms_ss_rel``, ``rms_rel_max``, ``steady_err_max``)
and ``optimizer`` (attrs: starts, costs, status).  ``forms/<sliding>-<stiffness>`` for every
form fitted on the same data (the chosen one included): datasets ``ft_macro`` (L, M),
``ft_ss_macro``, ``rms``, ``rms_rel``, ``steady_err``, ``slope_ratio``, ``alpha_t_levels``
(L) and the form's parameters as attributes, or an attribute ``refused`` with the reason.
``protocols/{name}/`` (when the NFT ran its history protocols): ``rms_rel`` (L) -, ``ft_meso``
and ``ft_macro`` (L, T, 2) MPa (:mod:`meso_macro.fit.protocols`), and one line per protocol.
"""

from __future__ import annotations

import json

import numpy as np

from ..artifacts import artifact_config, write
from ..errors import ArtifactError
from ..fit.identify import FitOptions, identify_nft, macro_curves
from ..fit.memory import apply_memory

#: Units of the /params attributes.
PARAM_UNITS = {"alpha_n": "MPa/mm", "alpha_t": "MPa/mm", "r": "1/mm", "b": "1/MPa",
               "tau": "MPa", "fn_ref": "MPa", "evolution": "-", "substeps": "-",
               "steady_window": "-", "sliding": "-", "stiffness": "-", "form": "-",
               "fn_levels": "MPa", "T_levels": "MPa", "alpha_t_levels": "MPa/mm",
               "alpha_t_scale": "-", "memory": "-", "w_levels": "-", "f_levels": "-"}


def run(cfg: dict, out, upstream: dict, progress: bool) -> dict:
    """Identify the macro law from ``upstream["nft"]`` and write ``fit.h5`` into ``out``.

    Parameters
    ----------
    cfg : dict
        Resolved config; uses ``fit.fn_ref``, ``fit.evolution``, ``fit.substeps``,
        ``fit.steady_window``, ``fit.sliding``, ``fit.stiffness``.  ``τ`` comes from the
        NFT's recorded config (``material.tau``).
    out : h5py.File
        The open temporary artifact.
    upstream : dict
        ``{"nft": h5py.File}``, the open nft artifact.
    progress : bool
        Unused (the fit takes a few seconds).

    Returns
    -------
    dict
        ``params`` (the identified law's scalars), ``form``, ``residuals``, ``levels``,
        ``tau_source`` and ``lines``: one line per level of the chosen form, then one per
        fitted form (worst steady error, worst curve RMS, slope range) for the comparison.

    Raises
    ------
    ArtifactError
        No nft artifact, or one missing datasets.
    InputError
        Fewer than 3 levels (``nft.fn``), ``fit.fn_ref`` outside the levels, or a chosen form
        the data cannot identify (``fit.sliding``/``fit.stiffness``).
    """
    nft = upstream.get("nft") if upstream else None
    if nft is None:
        raise ArtifactError("fit needs the nft artifact (--nft nft.h5)", key="nft")
    c = cfg["fit"]
    res = identify_nft(nft, FitOptions(
        fn_ref=float(c["fn_ref"]), evolution=c["evolution"], substeps=int(c["substeps"]),
        steady_window=float(c["steady_window"]), sliding=c["sliding"],
        stiffness=c["stiffness"]))
    apply_memory(res, c["memory"])
    _write_params(out, res, float(c["steady_window"]))
    rr = _write_curves(out, res)
    _write_forms(out, res.info["forms"])
    plines = _write_protocols(out, nft, res)
    go = out.require_group("optimizer")
    for part in ("b", "alpha_t_r"):
        for k, v in res.info[part].items():
            go.attrs[f"{part}.{k}"] = v
    tau_cfg = cfg.get("material", {}).get("tau")
    tau_nft = artifact_config(nft)["material"]["tau"]
    summary = {"params": {k: float(getattr(res, k)) for k in
                          ("alpha_n", "alpha_t", "r", "b", "tau")},
               "form": res.name, "fn_ref": res.fn_ref, "levels": int(res.fn.size),
               "residuals": {k: (round(v, 8) if isinstance(v, float) else
                                 [round(x, 8) for x in v]) for k, v in rr.items()},
               "tau_source": "nft artifact config material.tau",
               "lines": res.lines() + form_lines(res.info["forms"], res.name) + plines}
    if tau_cfg is not None and float(tau_cfg) != float(tau_nft):
        summary["note"] = (f"material.tau of this config ({tau_cfg}) differs from the NFT's "
                           f"({tau_nft}); the NFT's value is used")
    return summary


def form_lines(forms: dict, chosen: str) -> list[str]:
    """One line per fitted form: worst |steady error|, worst curve RMS, αt/kt range."""
    lines = []
    for name, r in forms.items():
        tag = " (chosen)" if name == chosen else ""
        if isinstance(r, str):
            lines.append(f"form {name}{tag}: refused: {r}")
            continue
        lv = r.per_level()
        worst = 100 * np.nanmax(np.abs(lv["steady_err"]))
        lines.append(f"form {name}{tag}: worst steady {worst:.2f} %"
                     f", worst curve rms {100 * np.nanmax(lv['rms_rel']):.2f} %, alpha_t/kt "
                     f"{np.nanmin(lv['slope_ratio']):.3g}-{np.nanmax(lv['slope_ratio']):.3g}")
    return lines


def _write_protocols(out, nft, res) -> list[str]:
    """``protocols/{name}/`` of fit.h5 when the NFT ran them; one line per protocol."""
    if "protocols" not in nft:
        return []
    from ..fit.protocols import protocol_errors, protocol_lines

    errs = protocol_errors(res.params, nft["protocols"], res.ft_ss_meso, res.substeps)
    top = out.require_group("protocols")
    top.attrs["doc"] = ("the fitted law along the NFT's history protocols (meso_macro.fit."
                        "protocols): rms_rel = RMS |ft_macro - ft_meso| / ft_ss_meso per level")
    for name, e in errs.items():
        g = top.require_group(name)
        write(g, "fit", "rms_rel", e.rms_rel)
        write(g, "fit", "ft_meso", e.ft_meso)
        write(g, "fit", "ft_macro", e.ft_macro)
    return protocol_lines(errs, res.fn)


def _write_params(out, res, steady_window):
    g = out.require_group("params")
    for k, v in res.params.items():
        g.attrs[k] = np.asarray(v, dtype=np.float64) if isinstance(v, list) else v
    g.attrs["form"] = res.name
    g.attrs["fn_ref"] = res.fn_ref
    g.attrs["substeps"] = res.substeps
    g.attrs["steady_window"] = steady_window
    if res.stiffness == "kt":
        g.attrs["alpha_t_scale"] = res.alpha_t_scale
    g.attrs["units"] = json.dumps(PARAM_UNITS)
    g.attrs["doc"] = ("subloading-friction law (spec 2): T(fn) = tau (1 - exp(-b fn)) (exp) or "
                      "PCHIP of T_levels, log-log tangent beyond (table); alpha_t constant or "
                      "PCHIP of alpha_t_levels = alpha_t_scale * kt (table); U(R) = r cot(pi R/2) or "
                      "-r ln R; fitted over all levels (meso_macro.fit.identify)")


def _write_curves(out, res) -> dict:
    write(out, "fit", "fn", res.fn)
    write(out, "fit", "u", res.u)
    write(out, "fit", "ft_ss_meso", res.ft_ss_meso)
    write(out, "fit", "ft_ss_macro", res.ft_ss_macro)
    write(out, "fit", "ft_meso_ref", res.ft_meso_ref)
    write(out, "fit", "ft_macro_ref", res.ft_macro_ref)
    write(out, "fit", "rms", res.rms)
    write(out, "fit", "ft_meso", res.ft_meso)
    write(out, "fit", "ft_macro", res.ft_macro)
    _, R = macro_curves(res.params, res.fn, res.u, res.substeps)
    write(out, "fit", "R_macro", R)
    std = res.info.get("ft_meso_std")
    if std is not None:
        write(out, "fit", "ft_meso_std", std)
    write(out, "fit", "mu_ss_meso", res.ft_ss_meso / res.fn)
    write(out, "fit", "mu_ss_meso_std", res.info["mu_ss_meso_std"])
    write(out, "fit", "mu_ss_macro", res.ft_ss_macro / res.fn)
    write(out, "fit", "mu_ss_nft", res.info["mu_ss_nft"])
    rr = res.residuals()
    _put_levels(out, res)
    write(out, "fit", "se", res.se)
    write(out, "fit", "kn", res.info["kn_mean"])
    write(out, "fit", "kt", res.info["kt_mean"])
    gr = out.require_group("residuals")
    for k, a in (("rms_ref", "rms_ref_MPa"), ("rms_ref_rel", "rms_ref_rel"),
                 ("rms_ss", "rms_ss_MPa"), ("rms_ss_rel", "rms_ss_rel"),
                 ("rms_rel_max", "rms_rel_max"), ("steady_err_max", "steady_err_max")):
        gr.attrs[k] = rr[a]
    gr.attrs["units"] = "rms_ref, rms_ss: MPa; *_rel, steady_err_max: -"
    return rr


def _put_levels(g, res):
    """The per-level residuals and stiffness of one form into group/file ``g``."""
    lv = res.per_level()
    write(g, "fit", "rms_rel", lv["rms_rel"])
    write(g, "fit", "steady_err", lv["steady_err"])
    write(g, "fit", "slope_ratio", lv["slope_ratio"])
    write(g, "fit", "alpha_t_levels", res.alpha_t_levels)


def _write_forms(out, forms):
    top = out.require_group("forms")
    top.attrs["doc"] = "every form fitted on the same NFT, for the side-by-side comparison"
    for name, r in forms.items():
        g = top.require_group(name)
        if isinstance(r, str):
            g.attrs["refused"] = r
            continue
        for k, v in r.params.items():
            g.attrs[k] = np.asarray(v, dtype=np.float64) if isinstance(v, list) else v
        write(g, "fit", "ft_macro", r.ft_macro)
        write(g, "fit", "ft_ss_macro", r.ft_ss_macro)
        write(g, "fit", "rms", r.rms)
        _put_levels(g, r)
