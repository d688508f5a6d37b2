"""``field/`` of ``localize.all_nodes`` on a GW NFT: every contact node that ever touches
driven by its own history (docs/model.md §5.3; the BEM's is :mod:`._bem_nodes`)."""

from __future__ import annotations

import numpy as np

from ..artifacts import write
from ..localization.history import closure, window_start
from ..localization.realizations import closure_split, drive_all
from ..resources import require_memory


def gw_field(out, ctx, map_idx):
    """Every contact node that ever touches: Sr(t), ft_meso(t) and closure per node.

    ``ctx.members`` holds the realizations ``(surface, params)`` to drive (one, or all of
    them with ``localize.realization: all``: the fields are then their means, with the std and
    the closure split beside them).
    """
    from tqdm.auto import tqdm

    hist, idx, time, ftm_all, ens = ctx.hist, ctx.idx, ctx.time, ctx.ftm, ctx.members
    touch = np.flatnonzero(np.any(hist["fn"][idx] > 0.0, axis=0))
    T, K, C = time.size, len(ens), touch.size
    require_memory(4 * 8 * 3 * T * C, f"the Sr and ft fields (mean and std) of {C} nodes "
                   f"over {T} steps", "the steps used (raise localize.subsample)")
    sr, sr_s = np.zeros((T, C)), np.zeros((T, C))
    ftm, ftm_s = np.zeros((T, C, 2)), np.zeros((T, C, 2))
    clo = np.zeros(C)
    i_w = window_start(hist["plate_x"][idx])
    held = np.all(hist["fn"][idx][i_w:] > 0.0, axis=0)
    clo_w, spread, signed = np.full(C, np.nan), np.full(C, np.nan), np.full(C, np.nan)
    per = np.full((K, C), np.nan)
    for k, j in enumerate(tqdm(touch, desc="all nodes", unit="node",
                               disable=not ctx.progress)):
        e = drive_all(ens, hist["fn"][:, j], hist["u"][:, j], idx)
        sr[:, k], ftm[:, k], sr_s[:, k], ftm_s[:, k] = e.sr_mean, e.ft_mean, e.sr_std, e.ft_std
        clo[k] = closure(e.ft_mean, ftm_all[:, j], map_idx[2])[1]
        if held[j]:
            sp = closure_split(e, ftm_all[:, j], i_w)
            clo_w[k], spread[k], signed[k], per[:, k] = (sp.law, sp.spread, sp.signed,
                                                         sp.per_realization)
    g = out.create_group("field")
    write(g, "localize", "candidates", touch)
    write(g, "localize", "nodes", hist["contact_nodes"][touch])
    write(g, "localize", "xy", hist["nodes"][hist["contact_nodes"][touch], :2])
    write(g, "localize", "sr", sr)
    write(g, "localize", "ft_meso", ftm)
    write(g, "localize", "closure_history", clo)
    write(g, "localize", "closure", clo_w)
    write(g, "localize", "map_steps", np.asarray(map_idx))
    if ctx.every:
        write(g, "localize", "sr_std", sr_s)
        write(g, "localize", "ft_meso_std", ftm_s)
        write(g, "localize", "closure_spread", spread)
        write(g, "localize", "closure_signed", signed)
        write(g, "localize", "closure_realizations", per)
