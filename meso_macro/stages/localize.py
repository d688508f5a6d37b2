"""``mmc localize``: the mesoscale surface driven by FE contact-node histories (docs/model.md §5).

For every evaluation point (``localize.points``, mapped to the nearest contact-candidate node of
the undeformed surface by its ``(x, y)``), the node's normal stress ``fn(t)`` and tangential
relative displacement ``u(t)`` from the FE artifact drive the incremental stick/slip kernel of the
NFT's surface: at each FE step ``d`` is solved for ``fn(t)`` and the increment ``Δu`` applied to
every asperity (:func:`meso_macro.meso.kernel.drive`).  The surface and material come from the
nft artifact's recorded config when ``--nft`` is given (so the two scales cannot drift), else from
this config.

Outputs per point (``points/<name>/``), per placement (``patch/``, ``zone/``) and per node
(``field/``): ``docs/outputs.md`` (generated from the table in :mod:`meso_macro.outputs`, the
one list of them).

``localize.mode`` (:mod:`meso_macro.localization`): ``point`` is the above alone.  ``patch``
adds ``patch/<name>/``: the surface's L x L asperities placed around the point's node, each
driven by the FE stress interpolated at its position and the slip of its tributary node
(:mod:`meso_macro.localization.zone`), one separation per cell.  ``zone`` adds
``zone/``: the surface tiled over the whole contact zone, with the full-body forces, the
per-asperity state and the cell maps and profiles at the map times.  This module reads and
writes; the numerics live in :mod:`meso_macro.localization`.
"""

from __future__ import annotations

import numpy as np

from ..artifacts import artifact_config, write
from ..errors import InputError
from ..localization.history import (CLOSURE_WINDOW, STEADY_TOL,  # noqa: F401
                                    characteristic_times, closure, drive_node, nearest_node,
                                    node_steps, window_start)
from ..progress import Bars
from ..resources import require_memory
from ._localize_time import time_drive
from ._rigid import carry_of, rigid_steps, stiffness_ratio, write_carry
from ..localization.realizations import closure_split, drive_all
from ._gw_nodes import gw_field
from ._localize_context import LocalizeContext
from .contract import Stage


def _fem_history(fem):
    """Read the FE contact histories and the mesh arrays needed here (arrays, not datasets)."""
    g = {k: fem[k][()] for k in ("time", "plate_x", "force")}
    c = fem["contact"]
    g.update(fn=c["fn"][()], u=c["u"][()], ft=c["ft"][()])
    for k in ("nodes", "cells", "contact_nodes"):
        g[k] = fem[f"mesh/{k}"][()]
    g["half"] = bool(artifact_config(fem).get("fem", {}).get("half", True))
    return g


def _n_realizations(cfg, upstream) -> int:
    """K of ``localize.realization: all``: the nft artifact's ``nft.realizations`` (else this
    config's)."""
    if "nft" in upstream:
        return int(artifact_config(upstream["nft"])["nft"]["realizations"])
    return int(cfg["nft"]["realizations"])


def _surface_config(cfg, upstream):
    """Surface + material config: the nft artifact's (if given) else this config's."""
    if "nft" in upstream:
        ncfg = artifact_config(upstream["nft"])
        return {"surface": ncfg["surface"], "material": ncfg["material"]}, "nft artifact"
    return {"surface": cfg["surface"], "material": cfg["material"]}, "config"


def run(cfg, out, upstream, bars: Bars, merge=None):
    """Localize the FE solution at the evaluation points (and every contact node on request).

    See the module docstring; writes ``points/<name>/*`` and, with ``localize.all_nodes``,
    ``field/*`` (``nodes`` (c'), ``sr`` (T, c'), ``ft_meso`` (T, c', 2), ``closure`` (c'))
    over the contact nodes ``c'`` that touch at some step.  ``bars``
    (:class:`meso_macro.progress.Bars`) makes the bar ``"localize"``, one update per point.
    On a BEM NFT ``field/`` is :func:`._bem_nodes.bem_field`'s: one BEM drive per node, of
    node group ``localize.node_group``, or with ``merge`` (part artifacts, ``mmc localize
    --merge``) every group assembled.
    """
    from ..meso.asperities import AsperityParams
    from ..meso.surface import surface_from_config

    loc = cfg["localize"]
    hist = _fem_history(upstream["fem"])
    sub = int(loc["subsample"])
    idx = np.unique(np.r_[np.arange(0, hist["time"].size, sub), hist["time"].size - 1])
    time, plate_x = hist["time"][idx], hist["plate_x"][idx]
    fn_all, u_all, ftm_all = hist["fn"][idx], hist["u"][idx], hist["ft"][idx]

    scfg, source = _surface_config(cfg, upstream)
    model = nft_model(cfg, upstream)
    if model == "bem":
        refuse_bem(loc, upstream)
    every = loc["realization"] == "all"
    ks = range(_n_realizations(cfg, upstream)) if every else [int(loc["realization"])]
    ens = []
    for k in ks:
        surf = surface_from_config(scfg, k)
        ens.append((surf, AsperityParams.for_surface(scfg, surf)))
    surface, params = ens[0]
    beta = surface.tip_radii(scfg["surface"]["beta"])
    out.attrs["surface_source"] = source
    out.attrs["realization"] = "all" if every else int(loc["realization"])
    out.attrs["realizations"] = np.asarray(list(ks), dtype=np.int64)
    write(out, "localize", "time", time)
    if not surface.is_lattice:
        write(out, "localize", "asperity_xy", np.column_stack(surface.xy()))

    extra = [] if loc["map_time"] is None else [loc["map_time"]]
    bem = _bem_surface(scfg, cfg, upstream, int(loc["realization"])) if model == "bem" else None
    ctx = LocalizeContext(hist=hist, idx=idx, time=time, plate_x=plate_x, fn=fn_all, u=u_all,
                          ftm=ftm_all, surface=surface, params=params, members=ens,
                          every=every, beta=beta, beta0=float(scfg["surface"]["beta"]),
                          cell=loc["cell"], extra=extra, times=loc["times"],
                          progress=bars.shown, bem=bem,
                          **time_drive(scfg, loc, model, upstream, _point))
    out.attrs["model"] = model
    summary, point_steps = {}, {}
    points = out.create_group("points")
    with bars(len(loc["points"]), "localize", "point") as bar:
        for name, xy in loc["points"].items():
            summary[name], point_steps[name] = ctx.point(points, ctx, name, xy)
            bar.update(1)
    common_idx = next(iter(point_steps.values()))
    result = {"points": summary}
    if merge or (loc["all_nodes"] and model == "bem"):
        from ._bem_nodes import bem_field
        result["field"] = bem_field(out, ctx, loc, common_idx, merge, bars, model)
    elif loc["all_nodes"]:
        gw_field(out, ctx, common_idx)
    if loc["mode"] == "patch":
        grp, tile = out.create_group("patch"), _tile(ctx)
        for name in loc["points"]:
            centre = hist["nodes"][summary[name]["node"], :2]     # the point's own node
            summary[name]["patch"] = _patch(grp, ctx, tile, name, centre, point_steps[name])
    elif loc["mode"] == "zone":
        result["zone"] = _zone(out, ctx, _tile(ctx))
    return result


def nft_model(cfg, upstream) -> str:
    """The mesoscale model to localize on: the nft artifact's root attribute ``model`` (an
    artifact without it is GW's), else this config's ``nft.model``.

    Raises
    ------
    InputError
        ``nft.model: auto`` without ``--nft``: only the NFT knows what auto chose.
    """
    if "nft" in upstream:
        return str(upstream["nft"].attrs.get("model", "gw"))
    model = cfg["nft"]["model"]
    if model == "auto":
        raise InputError("auto decides in mmc nft: give localize that NFT with --nft so it "
                         "localizes on the model the NFT ran", key="nft.model")
    return model


def refuse_bem(loc, upstream):
    """Refuse what the BEM localization does not do (one line, exit 2).

    ``patch`` and ``zone`` place GW asperities at their own positions, each with its own
    separation cell; the BEM surface is one elastic body with no asperities to place.
    ``all_nodes`` runs one BEM drive per contact node: refused beyond
    ``localize.bem_max_nodes`` nodes in one process (:func:`._bem_nodes.check_nodes`).
    """
    where = upstream["nft"].filename if "nft" in upstream else None
    if loc["mode"] != "point":
        raise InputError(f"localize.mode {loc['mode']} places independent GW asperities at "
                         "their own positions; this NFT ran on the BEM (nft.model bem), one "
                         "elastic surface with none to place: use localize.mode point",
                         path=where, key="localize.mode")
    if loc["realization"] == "all":
        raise InputError("localize.realization: all drives every GW realization of the NFT; "
                         "a BEM NFT is localized on one map (nft.h5 surface/heights): give "
                         "an integer", path=where, key="localize.realization")
    if loc["all_nodes"]:
        from ._bem_nodes import check_nodes
        check_nodes(loc, upstream)


def _bem_surface(scfg, cfg, upstream, k):
    """The BEM surface of realization ``k`` of the NFT's surface (nft.bem pixels/tol), carry."""
    from ..artifacts import artifact_config
    from ._bem import bem_surface, grid_in

    full, grid, carry = {**cfg, **scfg}, None, None
    if "nft" in upstream:
        full["nft"] = artifact_config(upstream["nft"])["nft"]
        grid, carry = grid_in(upstream["nft"], full), carry_of(upstream["nft"], k)
    bs, _ = bem_surface(full, k, grid)
    return {"surface": bs, "tol": float(full["nft"]["bem"]["tol"]),
            "stiffer": stiffness_ratio(upstream), "carry": carry}


def _times(ctx, ft):
    """Map steps (iA, iB, iC), steady flag and how they were chosen."""
    time = ctx.time
    if ctx.times == "auto":
        abc, steady = characteristic_times(time, ctx.plate_x, np.linalg.norm(ft, axis=1))
        return abc, steady, "auto"
    return tuple(int(np.argmin(np.abs(time - t))) for t in ctx.times), True, "config"


def _point(points, ctx, name, xy):
    """The paper's point localization at ``xy``: writes ``points/<name>/``; returns its summary
    and the map steps (iA, iB, iC)."""
    hist, time, surface, beta = ctx.hist, ctx.time, ctx.surface, ctx.beta
    j, dist = nearest_node(hist, xy, name)
    ens = bem_run = None
    if ctx.bem is not None:
        bem_run, (iA, iB, iC), steady, how = _drive_bem(ctx, j)
        ft, sr, d = bem_run.ft, bem_run.sr, bem_run.gap
    else:
        if ctx.ensemble is not None:
            ens = drive_all(ctx.ensemble, hist["fn"][:, j], hist["u"][:, j], ctx.idx)
            ft, sr, d = ens.ft_mean, ens.sr_mean, ens.d[0]
        else:
            ft, sr, d = ctx.drive(surface, ctx.params, hist["fn"][:, j], hist["u"][:, j],
                                     ctx.idx)
        (iA, iB, iC), steady, how = _times(ctx, ft)
    ftm = ctx.ftm[:, j]
    c_ss, c_hist = closure(ft, ftm, iC)
    g = points.create_group(name)
    node = int(hist["contact_nodes"][j])
    g.attrs.update(node=node, candidate=j, xy=np.asarray(xy, float),
                   xy_node=hist["nodes"][node, :2], distance=dist, closure=c_ss,
                   closure_history=c_hist, steady_reached=bool(steady), times_method=how,
                   map_labels=np.array(["A", "B", "C"], dtype="S1"))
    write(g, "localize", "time", time)
    write(g, "localize", "fn", ctx.fn[:, j])
    write(g, "localize", "u", ctx.u[:, j])
    write(g, "localize", "ft_meso", ft)
    write(g, "localize", "ft_macro", ftm)
    write(g, "localize", "sr", sr)
    write(g, "localize", "d", d)
    if ens is not None:
        sp = closure_split(ens, ftm, iC)
        g.attrs.update(closure_spread=sp.spread, closure_signed=sp.signed)
        write(g, "localize", "ft_meso_std", ens.ft_std)
        write(g, "localize", "sr_std", ens.sr_std)
        write(g, "localize", "closure_realizations", sp.per_realization)
    mi = np.array([iA, iB, iC])
    write(g, "localize", "map_times", time[mi])
    write(g, "localize", "map_steps", mi)
    if bem_run is not None:
        _write_bem_maps(g, ctx.bem["surface"], bem_run)
        n_trac = int(bem_run.traction.sum())
        res = {"closure": c_ss, "node": node, "distance_mm": dist,
               "traction_steps": f"{n_trac} of {bem_run.traction.size}"}
        if bem_run.capped.any():
            res["traction_capped"] = int(bem_run.capped.sum())
        return res, (iA, iB, iC)
    delta = np.maximum(surface.z[None, :] - d[mi, None], 0.0)
    if surface.is_lattice:
        write(g, "localize", "maps", (delta / beta).reshape(3, surface.n, surface.n))
    else:
        write(g, "localize", "maps", delta / beta)
    return {"closure": c_ss, "node": node, "distance_mm": dist}, (iA, iB, iC)


def _drive_bem(ctx, j):
    """Drive the BEM surface by candidate ``j``'s history; (drive, abc, steady, how).

    The steps at which the interface is rigid for the FE (:func:`._rigid.rigid_steps`) are
    driven by the node's ``ft``, the others by its ``u``, carried (docs/model.md §6.8)."""
    from ..localization.bem_point import NodeHistory, drive_bem

    b, hist = ctx.bem, ctx.hist
    info = {}

    phase = None if ctx.clock is None else ctx.clock["phase"]

    def pick(ft):
        abc, info["steady"], info["how"] = _times(ctx, ft)
        if phase is None:
            return abc
        from ..localization.time_point import hold_peaks
        return tuple(abc) + tuple(int(i) for i in hold_peaks(phase[ctx.idx],
                                                             np.linalg.norm(ft, axis=1)))

    # in time the static peaks after the holds are mapped too: known from the drive's ft
    fixed = None if ctx.times == "auto" or phase is not None else _times(ctx, None)[0]
    from tqdm.auto import tqdm

    with tqdm(desc="localize on the BEM", unit="step", leave=False,
              disable=not ctx.progress) as bar:
        def advance(done, total):
            bar.total, bar.n = total, done
            bar.refresh()

        node = NodeHistory(hist["fn"][:, j], hist["u"][:, j], ctx.idx, hist["ft"][:, j],
                           rigid_steps(hist["fn"][:, j], b["stiffer"]))
        clock = None if ctx.clock is None else (ctx.clock["time"], ctx.clock["mat"])
        run, abc = drive_bem(b["surface"], node, b["tol"], map_at=fixed, pick=pick,
                             progress=advance, carry=b.get("carry"), clock=clock)
    if fixed is not None:
        info.update(steady=True, how="config")
    if ctx.clock is not None and run.hold_pressure is None:          # in time, no holds
        ny, nx = b["surface"].shape
        run.hold_pressure = np.zeros((0, ny, nx), np.float32)
        run.hold_state = np.zeros((0, ny, nx), np.int8)
    return run, abc, info["steady"], info["how"]


def _write_bem_maps(g, bs, run):
    """``maps`` (3, ny, nx): 1 on the BEM pressure support, 0 elsewhere; ``pressure``,
    ``state`` at A, B, C (in time also ``hold_pressure``, ``hold_state`` at the static
    peaks after the holds); per kept step the ``drive`` (``displacement`` | ``traction``)
    and the flat's position ``u_meso``; the carry (:func:`._rigid.write_carry`)."""
    px = dict(dx=float(bs.dx), dy=float(bs.dy))
    write(g, "localize", "maps", (run.pressure > 0).astype(np.float64), **px)
    write(g, "localize", "pressure", run.pressure, **px)
    write(g, "localize", "state", run.state)
    write(g, "localize", "drive", np.where(run.traction, b"traction", b"displacement"))
    write(g, "localize", "u_meso", run.u_meso)
    if run.hold_pressure is not None:
        write(g, "localize", "hold_pressure", run.hold_pressure, **px)
        write(g, "localize", "hold_state", run.hold_state)
    g.attrs["traction_capped"] = int(run.capped.sum())
    write_carry(g, run.carry_ft, run.carry_sr, run.carry_u, run.sr.shape)


def _map_steps(ctx, abc):
    """Map steps: A, B, C then ``localize.map_time`` (nearest kept step); their labels."""
    time = ctx.time
    extra = [int(np.argmin(np.abs(time - t))) for t in ctx.extra]
    labels = ["A", "B", "C"] + [f"t={time[i]:.4g}s" for i in extra]
    return np.array(list(abc) + extra, dtype=np.int64), labels


def _tile(ctx):
    """The surface's tile relation (:func:`~meso_macro.localization.zone.tile_relation`)
    over the FE's range of fn, for the placements of patch and zone."""
    from ..localization.zone import tile_relation

    return tile_relation(ctx.surface, ctx.beta0, ctx.params, ctx.hist["fn"].max())


def _drive(ctx, tile, pl, map_idx, exact):
    """Drive a placement over the kept steps plus every contact change of its nodes.

    Returns the :class:`~meso_macro.localization.zone.CellRun` and the positions of the kept
    steps among the driving steps.
    """
    from ..localization.zone import drive_cells

    hist, idx = ctx.hist, ctx.idx
    q = len(map_idx)
    require_memory(pl.n * (160 + 9 * q) + pl.n_cells * q * 48, f"localizing {pl.n} asperities "
                   f"in {pl.n_cells} cells at {q} map times", "surface.n (fewer asperities per "
                   "tile) or use localize.mode: patch")
    used = np.unique(pl.interp.nodes)
    touching = hist["fn"][:, used] > 0.0
    change = np.flatnonzero(np.any(touching[1:] != touching[:-1], axis=1))
    steps = np.unique(np.r_[idx, change, change + 1])
    pos = np.searchsorted(steps, idx)
    res = drive_cells(pl, tile, hist["fn"][steps], hist["u"][steps], ctx.params,
                      pos[map_idx], exact=exact)
    return res, pos


def _write_placement(g, ctx, pl, res, pos, map_idx, labels):
    """Datasets shared by patch and zone: asperities, map states, cell maps, profiles."""
    from ..localization.maps import cell_grids, radial_profiles

    time = ctx.time
    g.attrs.update(n_asperities=pl.n, n_cells=pl.n_cells, cell=pl.h,
                   asperities_per_cell=pl.n / max(pl.n_cells, 1), area_per_asperity=pl.aper,
                   map_labels=np.array(labels, dtype="S16"))
    write(g, "localize", "map_times", time[map_idx])
    write(g, "localize", "map_steps", map_idx)
    write(g, "localize", "x", pl.x)
    write(g, "localize", "y", pl.y)
    write(g, "localize", "beta", pl.beta.astype(np.float32))
    write(g, "localize", "delta_beta", res.delta_beta)
    write(g, "localize", "state", res.state)
    grids = cell_grids(pl, res.cells)
    write(g, "localize", "cell_x", grids["x"])
    write(g, "localize", "cell_y", grids["y"])
    write(g, "localize", "sr_map", grids["sr"])
    write(g, "localize", "ft_map", grids["ft"])
    write(g, "localize", "fn_map", grids["fn"])
    prof = radial_profiles(pl, res.cells)
    write(g, "localize", "profile_r", prof["r"])
    for k in ("sr", "ft", "fn"):
        write(g, "localize", f"{k}_profile", prof[k])
    tot = res.totals[pos]
    write(g, "localize", "real_area", tot[:, 3])
    write(g, "localize", "n_contact", tot[:, 4].astype(np.int64))
    return tot


def _patch(grp, ctx, tile, name, xy, abc):
    """``patch/<name>/``: the L x L patch centred on ``xy`` (the node that drives the point
    localization, so that patch and point differ by the resolved gradient only)."""
    from ..localization.cells import place_patch

    hist, surface = ctx.hist, ctx.surface
    pl = place_patch(hist, surface, ctx.beta0, xy, ctx.cell, hist["half"])
    map_idx, labels = _map_steps(ctx, abc)
    res, pos = _drive(ctx, tile, pl, map_idx, exact=True)
    g = grp.create_group(name)
    g.attrs["centre"] = np.asarray(xy, float)
    tot = _write_placement(g, ctx, pl, res, pos, map_idx, labels)
    area = surface.area
    write(g, "localize", "time", ctx.time)
    write(g, "localize", "sr", tot[:, 3] / area)
    write(g, "localize", "ft_meso", tot[:, :2] / area)
    write(g, "localize", "fn_meso", tot[:, 2] / area)
    write(g, "localize", "force_meso", tot[:, [0, 1, 2]])
    w, ws = pl.interp.nodal_weights(hist["fn"].shape[1], pl.aper)
    ffe = np.c_[ctx.ftm[..., 0] @ w, ctx.ftm[..., 1] @ ws, ctx.fn @ w]
    write(g, "localize", "force_fem", ffe)
    iC = int(map_idx[2])
    return {"sr_C": float(tot[iC, 3] / area), "n_asperities": pl.n, "n_cells": pl.n_cells}


def _zone(out, ctx, tile):
    """``zone/``: the surface tiled over the whole contact zone, one real-contact image."""
    from ..localization.cells import place_zone

    hist, surface, time = ctx.hist, ctx.surface, ctx.time
    pl = place_zone(hist, surface, ctx.beta0, ctx.cell, hist["half"])
    F = hist["force"][ctx.idx]
    if ctx.times == "auto":
        abc, _ = characteristic_times(time, ctx.plate_x, np.hypot(F[:, 0], F[:, 1]))
    else:
        abc = [int(np.argmin(np.abs(time - t))) for t in ctx.times]
    map_idx, labels = _map_steps(ctx, abc)
    res, pos = _drive(ctx, tile, pl, map_idx, exact=False)
    g = out.create_group("zone")
    g.attrs["half_mirrored"] = bool(hist["half"])
    tot = _write_placement(g, ctx, pl, res, pos, map_idx, labels)
    fm = tot[:, [0, 1, 2]]
    write(g, "localize", "force_meso", fm[map_idx])
    write(g, "localize", "force_fem", F[map_idx])
    write(g, "localize", "force_meso_history", fm)
    write(g, "localize", "force_fem_history", F)
    touch = np.flatnonzero(np.any(ctx.fn > 0.0, axis=0))
    write(g, "localize", "fem_xy", hist["nodes"][hist["contact_nodes"][touch], :2])
    write(g, "localize", "fem_fn", ctx.fn[map_idx][:, touch])
    err = np.abs(fm[map_idx] - F[map_idx])
    scale = np.maximum(np.abs(F[map_idx]).max(axis=0), 1e-300)
    return {"n_asperities": pl.n, "n_cells": pl.n_cells, "cell_mm": pl.h,
            "normal_force_error": float(err[:, 2].max() / scale[2]),
            "friction_force_error": float(err[:, 0].max() / scale[0])}


def finalize(out_path, cfg):
    """With ``localize.all_nodes``: the Sr field as an XDMF point-field time series."""
    if not cfg["localize"]["all_nodes"]:
        return []
    import h5py

    from ..artifacts import open_artifact
    from ..fem.output import write_xdmf

    with open_artifact(out_path, "localize") as f:
        import json
        fem_path = json.loads(f.attrs["inputs"])[0]["path"]
        time = f["time"][()]
        nodes_idx = f["field/nodes"][()]
        sr = f["field/sr"][()]
    with h5py.File(fem_path, "r") as fem:
        nodes = fem["mesh/nodes"][()]
        cells = fem["mesh/cells"][()]
    field = np.zeros((time.size, nodes.shape[0]))
    field[:, nodes_idx] = sr
    from pathlib import Path
    # NAME_sr.xdmf + NAME_sr.h5: never the artifact's own NAME.h5
    target = Path(out_path).with_name(Path(out_path).stem + "_sr.xdmf")
    return write_xdmf(target, nodes, cells, time, {"Sr": field})


STAGE = Stage("localize", run, upstream=("fem", "nft"), finalize=finalize)
