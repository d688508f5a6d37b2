"""The point localization in time, the stage's side (:mod:`meso_macro.stages.localize`): the
point drive for the surface's material, and the time drive's extra datasets (docs/model.md
§8.9; the numerics: :mod:`meso_macro.localization.time_point`)."""

from __future__ import annotations

import numpy as np

from ..artifacts import write
from ..errors import InputError
from ..localization.history import drive_node


def time_drive(scfg, loc, model, upstream, point):
    """The localize context's ``drive`` (the point drive, :func:`.history.drive_node`'s
    signature), ``point`` (the stage's point localization ``point``, with the time extras
    after it) and ``clock`` (None: the elastic kernel, unchanged).

    With rate effects on a GW NFT (:func:`time_material`) ``drive`` is
    :func:`meso_macro.localization.time_point.drive_node_time` on the FE's ``time`` and
    ``point`` writes :func:`time_maps` after ``point``.  On a BEM NFT the point's BEM drive
    reads ``clock`` (:func:`meso_macro.localization.bem_point.drive_bem` in time) and
    ``point`` writes the hold peaks (:func:`hold_record`) after it.
    """
    mat = time_material(scfg, loc, model, upstream)
    if mat is None:
        return {"drive": drive_node, "point": point, "clock": None}
    from ..localization.time_point import drive_node_time

    fem = upstream["fem"]
    clock = {"mat": mat, "time": fem["time"][()],
             "phase": fem["phase"][()] if "phase" in fem else None}
    if model == "bem":
        def bem_point(points, ctx, name, xy):
            res = point(points, ctx, name, xy)
            hold_record(points[name], ctx)
            return res

        return {"drive": drive_node, "point": bem_point, "clock": clock}

    def drive(surface, params, fn, u, idx):
        run = drive_node_time(surface, params, mat, fn, u, clock["time"], idx)
        return run.ft, run.sr, run.d

    def timed_point(points, ctx, name, xy):
        res = point(points, ctx, name, xy)
        time_maps(points[name], ctx)
        return res

    return {"drive": drive, "point": timed_point, "clock": clock}


def time_material(scfg, loc, model, upstream):
    """The :class:`~meso_macro.meso.kernel_time.TimeMaterial` to drive points in time with
    (GW's asperities or the BEM surface, ``model``) when the surface's material has rate
    effects, else None (the elastic drive).

    Raises
    ------
    InputError
        Rate effects with a mode or option the time drive does not cover (``patch``,
        ``zone``, ``all_nodes``, ``realization: all``): they drive the elastic kernel.
    """
    from ..meso.kernel_time import TimeMaterial, rate_on

    if not rate_on(scfg):
        return None
    where = upstream["nft"].filename if "nft" in upstream else None
    for key, bad in (("localize.mode", loc["mode"] != "point"),
                     ("localize.all_nodes", bool(loc["all_nodes"])),
                     ("localize.realization", loc["realization"] == "all")):
        if bad:
            raise InputError("the surface has rate effects (material.viscoelastic or "
                             "junction rate_state): only point mode on one realization is "
                             "driven in time; use localize.mode point, all_nodes false and an "
                             "integer realization", path=where, key=key)
    return TimeMaterial.from_config(scfg, where)


def hold_record(g, ctx):
    """The static peaks after each hold of point group ``g`` (meso and FE): ``hold_steps``,
    ``hold_times``, ``peak_meso``, ``peak_macro``; returns the steps."""
    from ..localization.time_point import hold_peaks

    clock = ctx.clock
    mag = np.linalg.norm(g["ft_meso"][()], axis=1)
    peaks = (np.zeros(0, np.int64) if clock["phase"] is None else
             hold_peaks(clock["phase"][ctx.idx], mag))
    write(g, "localize", "hold_steps", peaks)
    write(g, "localize", "hold_times", ctx.time[peaks])
    write(g, "localize", "peak_meso", mag[peaks])
    write(g, "localize", "peak_macro", np.linalg.norm(g["ft_macro"][()], axis=1)[peaks])
    return peaks


def time_maps(g, ctx):
    """The time drive's extras of point group ``g`` (written by the point localization): the
    static peaks after each hold (meso and FE), and the stick/slip state and indentation maps
    at A, B, C and those peaks."""
    from ..localization.time_point import map_states

    hist, surface, clock = ctx.hist, ctx.surface, ctx.clock
    j = int(g.attrs["candidate"])
    peaks = hold_record(g, ctx)
    at = np.r_[g["map_steps"][()], peaks].astype(np.int64)
    states, delta = map_states(surface, ctx.params, clock["mat"], hist["fn"][:, j],
                               hist["u"][:, j], clock["time"], ctx.idx, at)
    tail = (surface.n, surface.n) if surface.is_lattice else (surface.z.size,)
    write(g, "localize", "map_state", states.reshape((at.size,) + tail))
    write(g, "localize", "hold_maps", (delta[3:] / ctx.beta).reshape((peaks.size,) + tail))
