"""Stage ``fit``: identify the subloading-friction law from an NFT artifact, written as ``fit.h5``.

Datasets and the ``/params`` attributes fem reads: ``docs/outputs.md`` (generated from the
table in :mod:`meso_macro.outputs`, the one list of them).  Besides them, ``/params`` holds
``form``, ``substeps``, ``steady_window`` and ``units`` (JSON); the group ``residuals``
(attrs ``rms_ref``, ``rms_ref_rel``, ``rms_ss``, ``rms_ss_rel``, ``rms_rel_max``,
``steady_err_max``) and ``optimizer`` (starts, costs, status); ``forms/<sliding>-<stiffness>``
holds every form fitted on the same data, with its parameters as attributes, or an attribute
``refused`` with the reason.
``errors/T`` and ``errors/mu_ss`` are the absolute estimated errors of the NFT's sliding
stress and steady friction coefficient at the levels, from nft.h5 ``error/`` (attribute
``method``; NaN for an nft artifact without it).
``protocols/{name}/`` (when the NFT ran its history protocols): ``rms_rel`` (L), ``ft_meso``
and ``ft_macro`` (L, T, 2) MPa (:mod:`meso_macro.fit.protocols`), and one line per protocol.
"""

from __future__ import annotations

import json
from dataclasses import asdict

import numpy as np

from ..artifacts import artifact_config, write
from ..errors import ArtifactError
from ..fit import FitOptions, form_lines, identify_forms, macro_curves
from ._nft_levels import read_nft
from ..fit.memory import apply_memory
from ..progress import Bars
from ._fit_rate import write_rate
from .contract import Stage

#: Steps of the fit's progress bar: the forms identified, the memory applied, the rest written.
PHASES = 3

#: Units of the /params attributes.
PARAM_UNITS = {"alpha_n": "MPa/mm", "alpha_t": "MPa/mm", "r": "1/mm", "b": "1/MPa",
               "tau": "MPa", "fn_ref": "MPa", "evolution": "-", "substeps": "-",
               "steady_window": "-", "sliding": "-", "stiffness": "-", "form": "-",
               "fn_levels": "MPa", "T_levels": "MPa", "alpha_t_levels": "MPa/mm",
               "alpha_t_scale": "-", "memory": "-", "fit_memory": "-", "w_levels": "-",
               "f_levels": "-", "turn_levels": "-",
               "e_levels": "mm", "kt_levels": "MPa/mm", "h_elements": "mm", "c_elements": "MPa/mm",
               "gamma": "mm^0.5"}


def run(cfg: dict, out, upstream: dict, bars: Bars) -> dict:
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
    bars : meso_macro.progress.Bars
        Progress-bar factory: one bar ``"fit"`` of :data:`PHASES` steps (every form
        identified; the memory applied; the curves, forms, protocols and errors written).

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
    opts = FitOptions.from_section(cfg["fit"] | {"k_max": k_max_of(cfg)})
    src = read_nft(nft, opts)
    with bars(PHASES, "fit", "phase") as bar:
        res, forms = identify_forms(src.levels, opts, src.path)
        bar.update(1)
        memory = resolve_memory(cfg["fit"]["memory"], nft)
        apply_memory(res, memory,
                     meso=_meso_heights(nft, src.path) if memory == "asperity" else None,
                     protocols=nft["protocols"] if "protocols" in nft else None)
        bar.update(1)
        _write_params(out, res, opts.steady_window)
        kernel = res.params.get("memory", memory)     # curve: the iwan kernel
        out["params"].attrs["memory"] = kernel
        if kernel != memory:
            out["params"].attrs["fit_memory"] = memory
        out["params"].attrs["k_max"] = res.k_max
        rr = _write_curves(out, res, src)
        _write_forms(out, forms)
        plines = _write_protocols(out, nft, res)
        plines += write_rate(out, nft, res, cfg["fit"]["rate"], min(res.substeps, 4))
        elines = _write_errors(out, src)
        bar.update(1)
    go = out.require_group("optimizer")
    for part, solve in (("b", res.b_solve), ("alpha_t_r", res.alpha_t_r_solve)):
        for k, v in asdict(solve).items():
            go.attrs[f"{part}.{k}"] = v
    tau_cfg = cfg.get("material", {}).get("tau")
    tau_nft = artifact_config(nft)["material"]["tau"]
    summary = {"params": {k: float(getattr(res, k)) for k in
                          ("alpha_n", "alpha_t", "r", "b", "tau")},
               "form": res.name, "fn_ref": res.fn_ref, "levels": int(res.fn.size),
               "residuals": {k: (round(v, 8) if isinstance(v, float) else
                                 [round(x, 8) for x in v]) for k, v in rr.items()},
               "tau_source": "nft artifact config material.tau",
               "lines": res.lines() + elines + form_lines(forms, res.name) + plines}
    if tau_cfg is not None and float(tau_cfg) != float(tau_nft):
        summary["note"] = (f"material.tau of this config ({tau_cfg}) differs from the NFT's "
                           f"({tau_nft}); the NFT's value is used")
    return summary


#: ``fit.k_max: null`` is ``K_RIGID E / h_contact``: the interface compliance 1/k_max is then
#: 1/K_RIGID of a contact element's h/E (docs/model.md §3.6).
K_RIGID = 1000.0


def k_max_of(cfg: dict) -> float:
    """The rigid-interface stiffness of a resolved config (in series with the NFT's,
    docs/model.md §3.6), MPa/mm: ``fit.k_max`` or
    ``K_RIGID material.E / fem.mesh.h_contact``."""
    k = cfg["fit"].get("k_max")
    if k is not None:
        return float(k)
    return K_RIGID * float(cfg["material"]["E"]) / float(cfg["fem"]["mesh"]["h_contact"])


def _model(nft) -> str:
    model = nft.attrs.get("model", "gw")
    return model.decode() if isinstance(model, bytes) else str(model)


def resolve_memory(memory: str, nft) -> str:
    """``fit.memory`` for this NFT: ``auto`` is ``asperity`` for a GW NFT holding ``d``,
    ``delta_max`` and ``surface/beta`` (what the height groups read), ``curve`` for a BEM NFT
    (no asperity heights to group: the Masing elements on the BEM's own curves, the memory
    with the smallest protocol errors on the BEM, docs/accuracy.md "History protocols on the
    BEM"), ``none`` for a GW NFT without the heights; any other value as given."""
    if memory != "auto":
        return memory
    if _model(nft) == "bem":
        return "curve"
    gw = all(k in nft for k in ("d", "delta_max", "surface/beta"))
    return "asperity" if gw else "none"


def _meso_heights(nft, path) -> dict:
    """What ``fit.memory: asperity`` reads from a GW NFT: ``d`` (L,) the realization-mean flat
    position, ``z_top`` the highest asperity over the realizations (``max d + delta_max``) and
    ``gamma = πτ sqrt(β)/(8G*)`` (β the median tip radius of ``surface/beta``, the material of
    the recorded config); ``fit_gamma`` when the tip radii differ."""
    import math

    from ..errors import InputError
    from ..meso.asperities import effective_moduli

    model = _model(nft)
    need = [k for k in ("d", "delta_max", "surface/beta") if k not in nft]
    if model != "gw" or need:
        raise InputError(f"fit.memory asperity needs a GW NFT with d, delta_max and "
                         f"surface/beta (this one: model {model}, missing {need or 'none'})",
                         path=path, key="fit.memory")
    m = artifact_config(nft)["material"]
    _, _, g_star = effective_moduli(float(m["E"]), float(m["nu"]))
    betas = np.asarray(nft["surface/beta"][()], dtype=np.float64)
    beta = float(np.median(betas))
    d = np.asarray(nft["d"][()], dtype=np.float64)
    return {"d": d.mean(axis=1), "z_top": float(np.max(d + nft["delta_max"][()])),
            "gamma": math.pi * float(m["tau"]) * math.sqrt(beta) / (8.0 * g_star),
            "fit_gamma": bool(np.ptp(betas) > 0.0)}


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
    lines = protocol_lines(errs, res.fn)
    phi = res.params.get("turn_levels")
    if phi is not None:
        lines.append(f"memory curve: release as T falls; turning factors phi {min(phi):.3f} to "
                     f"{max(phi):.3f} from turn_90 (params/turn_levels)")
    return lines


def _write_errors(out, src) -> list[str]:
    """``errors/T`` and ``errors/mu_ss`` of fit.h5 (attribute ``method``); the summary line:
    the largest relative error of ``T`` over the levels."""
    g = out.require_group("errors")
    g.attrs["doc"] = ("absolute estimated errors (1 estimated error) of the NFT's values at "
                      "the levels, from nft.h5 error/ (NaN: not estimated)")
    for name, e in src.errors.items():
        write(g, "fit", name, e.error, method=e.method)
    return [error_line(src.errors["T"])]


def error_line(err_T) -> str:
    """``mmc fit``'s line on the estimated error of the NFT's sliding stress ``T``: its largest
    relative value over the levels and how it was estimated (or that it was not)."""
    rel = err_T.relative[np.isfinite(err_T.relative)]
    if rel.size == 0:
        return f"error of T (NFT sliding stress): {err_T.method}"
    return (f"error of T (NFT sliding stress): at most {100 * rel.max():.3g} % over the levels "
            f"({err_T.method})")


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
    g.attrs["doc"] = ("subloading-friction law (docs/model.md §2): T(fn) = tau (1 - exp(-b fn)) (exp) or "
                      "PCHIP of T_levels, log-log tangent beyond (table); alpha_t constant or "
                      "PCHIP of alpha_t_levels = alpha_t_scale * kt (table); U(R) = r cot(pi R/2) or "
                      "-r ln R; fitted over all levels (meso_macro.fit.identify)")


def _write_curves(out, res, src) -> dict:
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
    if src.levels.ft_std is not None:
        write(out, "fit", "ft_meso_std", src.levels.ft_std)
    write(out, "fit", "mu_ss_meso", res.ft_ss_meso / res.fn)
    write(out, "fit", "mu_ss_meso_std", src.mu_ss_meso_std)
    write(out, "fit", "mu_ss_macro", res.ft_ss_macro / res.fn)
    write(out, "fit", "mu_ss_nft", src.mu_ss_nft)
    rr = res.residuals()
    _put_levels(out, res)
    write(out, "fit", "se", res.se)
    write(out, "fit", "kn", src.levels.kn)
    write(out, "fit", "kt", src.levels.kt)
    write(out, "fit", "fitted", np.ones(res.fn.size, np.int8) if res.fitted is None
          else res.fitted.astype(np.int8))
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


STAGE = Stage("fit", run, upstream=("nft",))
