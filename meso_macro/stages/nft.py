"""Stage ``nft``: the mesoscale numerical friction test, written as ``nft.h5``.

Datasets and attributes: ``docs/outputs.md`` (generated from the table in
:mod:`meso_macro.outputs`, the one list of them), besides the attributes of the groups
``params`` (derived moduli, N, Aa, sigma, method) and ``validity`` (below).

Validity.  The model is evaluated as specified at any load, but its independent-asperity
assumption has a hard limit: ``Sr > 1`` means the asperity contact areas add up to more than the
apparent area, so they must overlap and Greenwood-Williamson no longer holds.  The group
``validity`` records ``sr_max`` and the first level crossing ``Sr = 1`` (``sr_limit_fn``, -1:
none), and a crossing adds a one-line ``warnings`` entry to the summary (the CLI prints it).
It also records ``delta_over_beta_max``, the largest asperity compression over the tip radius,
for information only: the paper's stand-in parameters already exceed 1 (Hertz wants
``delta << beta``), so it is not a warning.  Without rate effects every contact point's
strength is ``τ`` (GW's junctions, the BEM's Tresca), so the monotone test is in full sliding
exactly when ``ft = τ Sr``: ``full_sliding_min`` is the smallest ``ft(u_max)/(τ Sr(u_max))``
over the levels (realization means), and a level below
:data:`~meso_macro.stages._validity.FULL_SLIDING` adds a warning
naming it (its steady stress and the protocols' normalisation are then not steady sliding;
raise ``nft.u_max``).  With rate effects ``τ`` varies and ``full_sliding_min`` is -1.

Protocols.  With ``nft.protocols`` (default) the group ``protocols/{name}`` holds the history
protocols of :mod:`meso_macro.meso.protocols` (``unload_reload``, ``fn_step_up``,
``fn_step_down``, ``turn_90``, ``fn_ramp_down_partial``; docs/model.md §7): ``fn`` (L,T), ``u`` (T,2), ``ft`` (L,Kp,T,2)
on the first ``Kp = nft.protocol_realizations`` realizations (attribute ``realizations``),
``ft_mean`` (L,T,2), ``sr_mean`` (L,T), run on GW's incremental kernel whatever ``nft.method``
or, for a BEM campaign, on the BEM surface by the incremental Tresca solver
(:mod:`meso_macro.stages._bem_protocols`; a part of ``--part`` runs its own level and
realization, ``--merge`` assembles them).

Time protocols.  With rate effects on (``material.viscoelastic`` non-empty or
``material.junction: rate_state``) a GW campaign also runs ``velocity_step``,
``slide_hold_slide`` and steady sliding at 7 speeds on GW's asperities in time, on the same
``Kp`` realizations (:mod:`meso_macro.stages._nft_time`, docs/model.md §8.8): the groups
``protocols/velocity_step``, ``protocols/slide_hold_slide``, ``rate`` and the root attribute
``velocity``.  Without them nothing of it runs and every dataset is the rate-free one.

Light levels.  With ``nft.light_contacts = n > 0`` the group ``light`` holds the same
realizations tested at levels below ``min(nft.fn)`` down to the median load at which ``n``
asperities touch (:mod:`meso_macro.meso.light`, docs/model.md §1.7): ``fn`` (Ll,),
``ft_mean``, ``ft_std`` (Ll, M), ``sr``, ``kn``, ``kt``, ``d``, ``n_contact`` (Ll, K); Ll = 0
when the levels already reach that load.  The fit adds them to its tables' knots.

Surface.  The group ``surface`` describes realization 0 (:mod:`meso_macro.stages._surface`):
the asperities ``x, y, z, beta`` (N,) mm and, for a height-map source, ``heights`` (ny, nx) mm
(attributes ``dx, dy``), the repairs, the spectral moments and the summit statistics counted
and from the McCool/Nayak formulas.
"""

from __future__ import annotations

import sys

import numpy as np

from ..artifacts import write
from ..errors import InputError
from ..meso.nft import campaign, sliding_points
from ..meso.protocols import PROTOCOLS as PROTOCOL_NAMES
from ..meso.protocols import protocol_count
from ..progress import Bars
from ..resources import require_memory
from .contract import Stage
from ._nft_time import TIME_RUNS, time_material, velocity, write_time_protocols
from ._validity import validity_record, write_validity
from ._surface import write_surface

#: float64 (L, K, M) arrays alive at the NFT's peak: ft and sr, their reductions' temporaries
#: and the copies h5py makes writing them.
NFT_ARRAYS = 6


def campaign_from_config(cfg: dict, progress=None):
    """The NFT campaign of a resolved config (sections ``surface, material, nft``).

    Realization ``k`` is :func:`meso_macro.meso.surface.surface_from_config` ``(cfg, k)``
    (Gaussian lattice: ``z = (Rz/6) g``, ``g = default_rng([seed, k]).normal(N)``; a height
    map: its summits with their own ``beta_i`` and the map's area) with
    :meth:`~meso_macro.meso.asperities.AsperityParams.for_surface`; the levels ``nft.fn`` and
    the path ``sliding_points(nft.u_max, nft.n_u)`` go to :func:`meso_macro.meso.nft.campaign`.

    Raises
    ------
    InputError
        A file source with more than one realization (a scan is one realization).
    """
    from ..meso.asperities import AsperityParams
    from ..meso.surface import surface_from_config

    s, c = cfg["surface"], cfg["nft"]
    K = int(c["realizations"])
    if s["source"] == "file" and K != 1:
        raise InputError(f"{K} realizations of one scan would repeat it: a file source has one "
                         "realization, set nft.realizations: 1", key="nft.realizations")

    L, M = len(c["fn"]), int(c["n_u"])
    require_memory(NFT_ARRAYS * 8 * L * K * M, f"the NFT's {L} x {K} x {M} (levels x "
                   "realizations x points) arrays", "nft.realizations or nft.n_u")

    seen = []

    def realize(k):
        if k < len(seen):
            return seen[k]
        surf = surface_from_config(cfg, k)
        pair = surf, AsperityParams.for_surface(cfg, surf)
        if c.get("light_contacts", 0) > 0:
            seen.append(pair)
        return pair

    tmat = time_material(cfg)
    u = sliding_points(c["u_max"], c["n_u"])
    res = campaign(realize, K, c["fn"], u, c["method"], progress)
    if c.get("light_contacts", 0) > 0:
        res.info["light"] = _light(seen, K, c, u)
    if c.get("protocols"):
        from ..meso.protocols import run_protocols

        res.info["protocols"] = run_protocols(realize, protocol_count(c), res.fn, c["u_max"],
                                              c["n_u"], progress=progress)
    if tmat is not None:
        from ..meso.protocols_time import run_time_protocols

        res.info["time"] = run_time_protocols(realize, protocol_count(c), res.fn, c["u_max"],
                                              c["n_u"], velocity(cfg), tmat, progress)
    return res


def _light(seen, K, c, u):
    """The light levels' campaign (:mod:`meso_macro.meso.light`) on the same realizations, or
    None when the configured levels already reach the load of ``nft.light_contacts``."""
    from ..meso.light import contact_load, light_levels

    loads = [contact_load(s.z, p, int(c["light_contacts"])) for s, p in seen]
    fn = light_levels(min(c["fn"]), loads, float(c["light_ratio"]))
    if fn.size == 0:
        return None
    return campaign(lambda k: seen[k], K, fn, u, c["method"])


def write_light(out, r, K: int, M: int, method: str = "exact") -> int:
    """``light/`` of nft.h5 (docs/model.md §7): the light levels' ``fn`` (Ll,), ``ft_mean``,
    ``ft_std`` (Ll, M), ``sr``, ``kn``, ``kt``, ``d``, ``n_contact`` (Ll, K) (``sr`` at
    ``u_max``); ``r`` None: Ll = 0 (the configured levels reach that load).  A BEM campaign
    (``method`` "bem") also writes ``light/grid/`` (Ll, K), its grid's raw ``sr, ft_ss, kn, kt``
    (:func:`meso_macro.stages._bem_light.light_campaign`).  Returns Ll."""
    g = out.require_group("light")
    g.attrs["doc"] = ("light levels below min(nft.fn) down to the load at which "
                      "nft.light_contacts asperities touch (meso_macro.meso.light)")
    if r is None:
        rows = [("fn", np.zeros(0))] + [(n, np.zeros((0, M))) for n in ("ft_mean", "ft_std")] \
            + [(n, np.zeros((0, K))) for n in ("sr", "kn", "kt", "d")] \
            + [("n_contact", np.zeros((0, K), dtype=np.int64))]
    else:
        rows = (("fn", r.fn), ("ft_mean", r.ft_mean), ("ft_std", r.ft_std),
                ("sr", r.sr[:, :, -1]), ("kn", r.kn), ("kt", r.kt), ("d", r.d),
                ("n_contact", r.n_contact))
    for name, data in rows:
        write(g, "nft", name, data)
    if method == "bem":
        sub = g.require_group("grid")
        grid = {q: np.zeros((0, K)) for q in ("sr", "ft_ss", "kn", "kt")} if r is None \
            else r.info["grid"]
        for q, v in grid.items():
            write(sub, "nft", q, v)
    return 0 if r is None else int(r.fn.size)


#: nft.h5 ``error/`` datasets: name -> the campaign's (L, K) values it is the error of.
ERROR_OF = {"sr": lambda r: r.sr[:, :, -1], "ft_ss": lambda r: r.ft[:, :, -1],
            "kn": lambda r: r.kn, "kt": lambda r: r.kt}


def standard_error(a) -> np.ndarray:
    """Relative standard error of the realization mean, ``std_k(a) / sqrt(K) / |mean_k(a)|``
    (ddof 1), (L,) of ``a`` (L, K): 0 where every realization is equal (``inf`` included),
    NaN for one realization or a zero mean."""
    a = np.asarray(a, dtype=np.float64)
    K = a.shape[1]
    if K < 2:
        return np.full(a.shape[0], np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = a.mean(axis=1)
        se = a.std(axis=1, ddof=1) / np.sqrt(K) / np.abs(m)
    equal = np.all(a == a[:, :1], axis=1)
    se = np.where(equal, 0.0, se)
    return np.where(np.isfinite(se), se, np.nan)


def write_errors(out, r, conv=None) -> dict:
    """``error/{sr, ft_ss, kn, kt}`` (L,) of nft.h5: each level's estimated relative error of
    the value the fit uses, with its ``method`` attribute (docs/model.md §6.6).

    GW: the standard error of the realization mean (:func:`standard_error`).  BEM (``conv``,
    the :func:`meso_macro.stages._grid_error.extrapolated` record): the grid estimate, with the
    realization standard error added in quadrature when there are several realizations.
    Returns ``{name: (L,)}``.
    """
    g = out.require_group("error")
    g.attrs["doc"] = ("estimated relative error of each level's value (the one the fit uses); "
                      "NaN: not estimated")
    K = r.seeds.shape[0]
    errs = {}
    for name, of in ERROR_OF.items():
        se = standard_error(of(r))
        sampling = (f"standard error of the mean of K = {K} realizations, std / sqrt(K) / "
                    "|mean|" if K > 1 else "one realization: no sampling error estimated")
        if conv is None:
            e, method = se, sampling
        else:
            est = conv["estimates"][name]
            e = est.error if K < 2 else np.sqrt(est.error ** 2 + se ** 2)
            method = est.method + ("" if K < 2 else f"; and, in quadrature, the {sampling}")
        errs[name] = e
        write(g, "nft", name, e, method=method)
    return errs


def write_convergence(gb, conv: dict, grid) -> None:
    """``bem/grid/``, ``bem/companion/`` (L, K) and ``bem/grid_error/`` (L,): the campaign
    grid's raw ``sr, ft_ss, kn, kt``, the companion grid's, and the raw values' estimated
    relative error (docs/model.md §6.6); attributes of ``bem``: ``companion_ratio``,
    ``extrapolate``, ``refine``."""
    for group, key in (("grid", "grid"), ("companion", "companion")):
        sub = gb.require_group(group)
        for q, v in conv[key].items():
            write(sub, "nft", q, v)
    sub = gb.require_group("grid_error")
    for q, e in conv["estimates"].items():
        write(sub, "nft", q, e.grid_error)
    gb.attrs.update(companion_ratio=float(conv["ratio"]), extrapolate=bool(conv["extrapolate"]),
                    refine=int(grid.refine))


def protocol_scale(steady, kp: int) -> np.ndarray:
    """(L,) factors carrying a protocol's mean over its ``kp`` realizations to the mean over
    all ``K``: ``mean_K ft_ss / mean_kp ft_ss`` of the monotone test's steady stress
    ``steady`` (L, K), the first ``kp`` columns those the protocols ran on (a control variate:
    a realization's protocol curves deviate from the mean as its monotone curve does; exactly
    1 where ``kp = K``, and 1 where the sub-mean is 0)."""
    steady = np.asarray(steady, dtype=np.float64)
    sub = steady[:, :kp].mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = steady.mean(axis=1) / sub
    return np.where((sub != 0) & np.isfinite(f), f, 1.0)


def write_protocols(out, protocols: dict, steady=None) -> list[str]:
    """``protocols/{name}/`` of nft.h5 (docs/model.md §7); returns the protocol names written.

    ``steady`` (L, K): the monotone test's steady stress of every realization; with the
    protocols run on fewer (``Kp``), ``ft_mean`` is their mean times :func:`protocol_scale`.
    """
    top = out.require_group("protocols")
    top.attrs["doc"] = ("history protocols (meso_macro.meso.protocols) on GW's incremental kernel"
                        " or the BEM's incremental Tresca solver: first +x to U1 u_max, then "
                        "the protocol's leg")
    for name, r in protocols.items():
        kp = r.ft.shape[1]
        f = np.ones(r.ft.shape[0]) if steady is None else protocol_scale(steady, kp)
        top.attrs["realizations"] = int(kp)
        g = top.require_group(name)
        write(g, "nft", "fn", r.fn)
        write(g, "nft", "u", r.u)
        write(g, "nft", "ft", r.ft)
        write(g, "nft", "ft_mean", r.ft_mean * f[:, None, None])
        write(g, "nft", "sr_mean", r.sr.mean(axis=1))
    return list(protocols)


def note(text: str) -> None:
    """One line on stderr before long work starts (the grid ``nft.bem.pixels: auto`` chose)."""
    print(text, file=sys.stderr, flush=True)


def run(cfg: dict, out, upstream: dict, bars: Bars, part=None, merge=None) -> dict:
    """Run the NFT campaign of ``cfg`` and write its datasets into the open artifact ``out``.

    Parameters
    ----------
    cfg : dict
        Resolved config.
    out : h5py.File
        The open temporary artifact (root attributes already written).
    upstream : dict
        Unused (``nft`` has no upstream artifact).
    bars : meso_macro.progress.Bars
        Progress-bar factory.  The bar ``"nft"`` counts the campaign's tests: ``L K`` (GW;
        ``L K`` times the BEM's ticks per pair), plus ``P L Kp`` for the ``P`` protocols on
        ``Kp`` realizations (and ``3 L Kp`` for the time protocols with rate effects on);
        ``nft.model: auto`` first makes a bar over its judged levels' tests, and a BEM
        campaign with light levels one over theirs.  Each bar's updates add
        up to its total.
    part : (int, int), optional
        BEM only: run the one (level, realization) ``(l, k)`` (a sweep job; ``mmc nft
        --part``), an artifact with L = K = 1 and the root attributes ``part_level``,
        ``part_realization``.
    merge : list of path, optional
        BEM only: assemble the campaign from the part artifacts of every (level,
        realization) instead of running it (:mod:`meso_macro.stages._parts`).

    Returns
    -------
    dict
        Short JSON-able summary: N, L, K, M, method, model, the mean ``mu_ss`` and ``Sr`` per
        level (and the ``auto`` line).

    Notes
    -----
    ``nft.model`` chooses the mesoscale: ``gw`` :func:`campaign_from_config`
    (:func:`meso_macro.meso.nft.campaign`), ``bem`` :func:`meso_macro.stages._bem.campaign`,
    ``auto`` first :func:`meso_macro.stages._auto.choose`.  Either way this writes the same
    datasets: ``ft_mean = mean_k ft[:, k]``, ``ft_std = std_k ft[:, k]`` (ddof 1) and the
    extras; the root attribute ``model`` is the model the campaign ran on.
    """
    from . import _bem, _bem_time

    c = cfg["nft"]
    time_material(cfg)              # rate effects' keys validated before anything runs
    _bem_time.check(cfg, part or merge)
    model, extra, auto, choice = c["model"], {}, None, None
    if merge:
        from ._parts import merge_parts
        _bem_only(cfg, "--merge")
        r, extra = merge_parts(cfg, merge)
        model = "bem"
        _light_on_bem(cfg, r, None, bars)
    elif part is not None:
        _bem_only(cfg, "--part")
        r, extra = _bem.campaign(cfg, levels=[part[0]], realizations=[part[1]])
        _protocols_on_bem(cfg, r, extra, levels=[part[0]], realizations=[part[1]])
        out.attrs["part_level"], out.attrs["part_realization"] = int(part[0]), int(part[1])
        model = "bem"
    else:
        grid = None
        if model != "gw" and c["bem"]["pixels"] == "auto":
            from ._resolution import choose_grid
            choice = choose_grid(cfg)
            note(f"mmc nft: {choice.line}")
            grid = choice.grid
        if model == "auto":
            from ._auto import choose, judged_levels
            n_auto = len(judged_levels(cfg)) * _bem.TESTS_PER_PAIR
            with bars(n_auto, "nft auto (GW and BEM at the judged levels)") as bar:
                auto = choose(cfg, progress=bar.update, grid=grid)
            model = auto["choice"]
        L, K = len(c["fn"]), int(c["realizations"])
        total = L * K * (_bem.TESTS_PER_PAIR if model == "bem" else 1) + \
            (L * protocol_count(c) * len(PROTOCOL_NAMES) if c.get("protocols") else 0)
        if time_material(cfg) is not None:
            total += L * protocol_count(c) * TIME_RUNS
        with bars(total, "nft") as bar:
            if model == "bem":
                r, extra = _bem.campaign(cfg, progress=bar.update, grid=grid,
                                         judged=None if auto is None else auto["bem"])
                _protocols_on_bem(cfg, r, extra, progress=bar.update)
            else:
                r = campaign_from_config(cfg, progress=bar.update)
        if model == "bem":
            _light_on_bem(cfg, r, grid, bars)
    if auto is not None and model == "gw":
        extra = {"heights": auto["heights"], "dx": auto["dx"], "dy": auto["dy"], "warnings": []}
    out.attrs["model"] = model
    summary = _write(out, cfg, r, extra)
    summary["model"] = model
    if choice is not None:
        if "radius_px" in extra:
            out["bem"].attrs["pixels_auto"] = choice.line
        summary.setdefault("lines", []).append(choice.line)
    if auto is not None:
        from ._auto import write_auto
        summary.setdefault("lines", []).append(write_auto(out, auto))
    return summary


def _light_on_bem(cfg, r, grid, bars: Bars) -> None:
    """With ``nft.light_contacts``, the BEM campaign at the light levels into
    ``r.info["light"]`` (:mod:`meso_macro.stages._bem_light`; None: the configured levels
    reach that load), with its own progress bar."""
    from . import _bem
    from ._bem_light import light_campaign, light_fn

    if int(cfg["nft"].get("light_contacts", 0)) <= 0:
        return
    fn = light_fn(cfg)
    total = fn.size * int(cfg["nft"]["realizations"]) * _bem.TESTS_PER_PAIR
    with bars(total, "nft light levels (BEM)") as bar:
        r.info["light"] = light_campaign(cfg, grid, bar.update, fn)


def _protocols_on_bem(cfg, r, extra, levels=None, realizations=None, progress=None) -> None:
    """The protocols on the BEM campaign ``r``: with ``nft.protocols`` the history protocols
    into ``r.info["protocols"]``, with a viscoelastic rubber the time protocols into
    ``r.info["time"]`` (:func:`meso_macro.stages._bem_time.on_campaign`)."""
    from ._bem_time import on_campaign

    on_campaign(cfg, r, extra, levels, realizations, progress)


def _bem_only(cfg, option):
    if cfg["nft"]["model"] != "bem":
        raise InputError(f"{option} splits a BEM campaign into (level, realization) jobs: it "
                         f"needs nft.model: bem (this config has {cfg['nft']['model']})",
                         key="nft.model")


def _write(out, cfg, r, extra: dict) -> dict:
    """Write the campaign ``r`` (and the BEM's ``extra``) into ``out``; the stage summary."""
    s = cfg["surface"]
    L, K = r.fn.size, r.seeds.shape[0]
    srm, srs = r.mean_std("sr")
    mum, mus = r.mean_std("mu_ss")
    for name, data in (("fn", r.fn), ("u", r.u), ("ft", r.ft), ("sr", r.sr),
                       ("ft_mean", r.ft_mean), ("ft_std", r.ft_std), ("mu_ss", r.mu_ss),
                       ("kn", r.kn), ("kt", r.kt), ("d", r.d), ("sr_mean", srm),
                       ("sr_std", srs), ("mu_ss_mean", mum), ("mu_ss_std", mus),
                       ("kn_mean", r.kn.mean(axis=1)), ("kt_mean", r.kt.mean(axis=1)),
                       ("d_mean", r.d.mean(axis=1)), ("n_contact", r.n_contact),
                       ("delta_max", r.delta_max), ("seeds", r.seeds)):
        write(out, "nft", name, data)
    if "radius_px" in extra:
        gb = out.require_group("bem")
        write(gb, "nft", "radius_px", extra["radius_px"])
        write(gb, "nft", "iterations", extra["iterations"])
        write(gb, "nft", "full_contact", np.asarray(extra["full_contact"], np.int8))
        gb.attrs.update(pixels=np.asarray(extra["heights"]).shape[::-1], dx=extra["dx"],
                        dy=extra["dy"], tol=float(cfg["nft"]["bem"]["tol"]))
    conv = extra.get("convergence")
    if conv is not None:
        write_convergence(out.require_group("bem"), conv, extra["grid"])
    write_errors(out, r, conv)
    g = out.require_group("params")
    p = r.params
    n_asp = int(r.n_asperities[0])
    for k, v in {"E_star": p.E_star, "G_star": p.G_star, "beta": p.beta, "tau": p.tau,
                 "area": p.area, "N": n_asp, "n": r.n, "rz": float(s["rz"]),
                 "sigma": float(s["rz"]) / 6.0, "seed": int(s["seed"]),
                 "method": r.method}.items():
        g.attrs[k] = v
    g.attrs["units"] = ("E_star, G_star, tau: MPa; beta, rz, sigma: mm; area: mm^2")
    prot = (write_protocols(out, r.info["protocols"], r.ft[:, :, -1]) if "protocols" in r.info
            else [])
    if "time" in r.info:
        kp = protocol_count(cfg["nft"])
        prot += write_time_protocols(out, *r.info["time"], velocity(cfg),
                                     protocol_scale(r.ft[:, :, -1], kp))
    n_light = write_light(out, r.info["light"], K, r.u.size, r.method) if "light" in r.info else 0
    rec, warnings = validity_record(cfg, r)
    hmap = (extra["heights"], extra["dx"], extra["dy"]) if "heights" in extra else None
    sinfo = write_surface(out.require_group("surface"), r.surface, cfg, heights=hmap)
    warnings = sinfo.pop("warnings") + list(extra.get("warnings", [])) + warnings
    write_validity(out.require_group("validity"), rec, warnings)
    summary = {"N": n_asp, "levels": L, "realizations": K, "points": int(r.u.size),
               "method": r.method, "rz_mm": float(s["rz"]),
               "mu_ss_mean": [round(float(x), 6) for x in mum],
               "sr_mean": [round(float(x), 6) for x in srm[:, -1]], **sinfo}
    if prot:
        summary["protocols"] = prot
    if n_light:
        summary["light_fn"] = [float(f"{x:.4g}") for x in r.info["light"].fn]
    if warnings:
        summary["warnings"] = warnings
    return summary


STAGE = Stage("nft", run)
