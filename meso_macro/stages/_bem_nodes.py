"""``localize.all_nodes`` on a BEM NFT: one BEM drive per contact node, in node groups.

GW's field (``field/`` of docs/outputs.md) drives the whole surface by every contact node's FE
history; on a BEM NFT every node is a drive of the whole BEM surface
(:func:`meso_macro.localization.bem_point.drive_bem`), a few seconds to minutes each, so the
touching nodes can be split into ``localize.node_groups`` contiguous groups, one process each
(``localize.node_group`` picks the group; ``mmc sweep`` runs one job per group, docs/sweeps.md)
and assembled by ``mmc localize --merge PART...`` into the very ``field/`` one process writes
(docs/bem.md, "All nodes on the BEM").  This module reads the FE histories it is handed and
writes ``field/``; the drive is the point localization's.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from ..artifacts import artifact_config, write
from ..errors import InputError
from ..localization.history import closure, window_start

#: ``map_at`` of the nodes' drives: the field keeps no maps, so one snapshot (the first kept
#: step) is taken instead of three.
_NO_MAPS = (0, 0, 0)


def touching(fn, idx) -> np.ndarray:
    """Candidate indices of the contact nodes with ``fn > 0`` at some kept step (GW's c')."""
    return np.flatnonzero(np.any(np.asarray(fn)[idx] > 0.0, axis=0))


def group_bounds(n: int, groups: int, group: int) -> tuple[int, int]:
    """``(start, stop)`` of group ``group`` of ``groups`` contiguous groups of ``n`` nodes.

    Notes
    -----
    ``start = n g // G``, ``stop = n (g + 1) // G``: the groups cover ``0 .. n`` once, in order,
    and their sizes differ by at most one.
    """
    return n * group // groups, n * (group + 1) // groups


def kept_steps(n_steps: int, subsample: int) -> np.ndarray:
    """The kept FE steps of ``localize.subsample`` (every k-th and the last)."""
    return np.unique(np.r_[np.arange(0, n_steps, subsample), n_steps - 1])


def check_nodes(loc: dict, upstream: dict) -> None:
    """Refuse a node group outside ``localize.node_groups`` or more nodes than one process
    may drive (``localize.bem_max_nodes``): one line, exit 2, before anything runs.

    Raises
    ------
    InputError
        ``localize.node_group >= localize.node_groups``; or the group's node count above
        ``localize.bem_max_nodes`` (naming the count, both keys and ``mmc sweep``).
    """
    where = upstream["nft"].filename if "nft" in upstream else None
    G, g = int(loc["node_groups"]), int(loc["node_group"])
    if g >= G:
        raise InputError(f"{g} is not a group of localize.node_groups {G} (0 .. {G - 1})",
                         path=where, key="localize.node_group")
    fn = upstream["fem"]["contact/fn"][()]
    C = touching(fn, kept_steps(fn.shape[0], int(loc["subsample"]))).size
    a, b = group_bounds(C, G, g)
    if b - a > int(loc["bem_max_nodes"]):
        raise InputError(f"{b - a} contact nodes (group {g} of {G}, {C} in all) would each "
                         "drive the BEM surface in this one process, more than "
                         f"localize.bem_max_nodes {loc['bem_max_nodes']}: raise it, or split "
                         "them with localize.node_groups (one mmc sweep job per group, "
                         "docs/bem.md)", path=where, key="localize.bem_max_nodes")


@dataclass(frozen=True)
class Histories:
    """The FE contact histories the nodes are driven by.

    Attributes
    ----------
    fn : ndarray, shape (T_full, c)
        FE normal stress of every candidate at every FE step, MPa.
    u : ndarray, shape (T_full, c, 2)
        FE tangential displacement, mm.
    ftm : ndarray, shape (T, c, 2)
        FE friction stress at the kept steps, MPa.
    idx : ndarray of int, shape (T,)
        The kept steps.
    plate_x : ndarray, shape (T,)
        Plate position at the kept steps, mm (the closure window).
    ft : ndarray, shape (T_full, c, 2), optional
        FE friction stress at every FE step, MPa: the target of the ``rigid`` steps.
    rigid : ndarray of bool, shape (T_full, c), optional
        The steps at which the interface is rigid for the FE
        (:func:`meso_macro.stages._rigid.rigid_steps`); None: every step displacement-driven.
    """

    fn: np.ndarray
    u: np.ndarray
    ftm: np.ndarray
    idx: np.ndarray
    plate_x: np.ndarray
    ft: np.ndarray | None = None
    rigid: np.ndarray | None = None


def drive_nodes(bs, tol, h: Histories, cand, i_c, progress=None, carry=None) -> dict:
    """Drive the BEM surface ``bs`` by each candidate of ``cand``; the field's arrays.

    Parameters
    ----------
    bs : meso_macro.meso.bem.BemSurface
    tol : float
        Solver tolerance (``nft.bem.tol``).
    h : Histories
    cand : ndarray of int, shape (n,)
        The candidates to drive.
    i_c : int
        Position of C among the kept steps (recorded, as GW's ``closure_history`` takes it).
    progress : callable, optional
        ``progress(k, seconds)`` after the k-th node (1-based) with its drive's wall time.
    carry : meso_macro.localization.bem_carry.Carry, optional
        The carry to the NFT's zero-pixel values (None: the grid's, ``carry_*`` ones).

    Returns
    -------
    dict
        ``sr`` (T, n), ``ft_meso`` (T, n, 2), ``closure_history`` (n,), ``closure`` (n,):
        GW's ``field/`` arrays of one realization (:func:`meso_macro.stages.localize._all_nodes`);
        ``carry_ft``, ``carry_sr``, ``carry_u`` (T, n) the factors the drives were carried by.

    Notes
    -----
    Each node is an independent drive from the unloaded surface
    (:func:`~meso_macro.localization.bem_point.drive_bem`, snapshots at one step only), so a
    node's columns do not depend on which other nodes the process drives: groups assemble
    bit for bit.  As the point's drive, the steps in ``h.rigid`` are driven by the node's
    FE ``ft`` and the drive is carried by ``carry`` (docs/model.md §6.8).  ``closure`` is
    ``mean |ft_meso - ft_FE| / mean |ft_FE|`` over the last
    :data:`~meso_macro.localization.history.CLOSURE_WINDOW` of the slide
    (:func:`~meso_macro.localization.history.window_start`) for nodes in contact over all of
    it, NaN elsewhere; ``closure_history`` the L2 ratio over the whole history.
    """
    from ..localization.bem_point import NodeHistory, drive_bem

    T, n = h.idx.size, len(cand)
    sr, ft = np.zeros((T, n)), np.zeros((T, n, 2))
    r_ft, r_sr, r_u = np.ones((T, n)), np.ones((T, n)), np.ones((T, n))
    clo_h, clo = np.zeros(n), np.full(n, np.nan)
    i_w = window_start(h.plate_x)
    held = np.all(h.fn[h.idx][i_w:] > 0.0, axis=0)
    for k, j in enumerate(cand):
        t0 = _time.perf_counter()
        node = NodeHistory(h.fn[:, j], h.u[:, j], h.idx,
                           None if h.ft is None else h.ft[:, j],
                           None if h.rigid is None else h.rigid[:, j])
        run, _ = drive_bem(bs, node, tol, map_at=_NO_MAPS, carry=carry)
        sr[:, k], ft[:, k] = run.sr, run.ft
        if run.carry_ft is not None:
            r_ft[:, k], r_sr[:, k], r_u[:, k] = run.carry_ft, run.carry_sr, run.carry_u
        clo_h[k] = closure(run.ft, h.ftm[:, j], i_c)[1]
        if held[j]:
            clo[k] = closure(run.ft, h.ftm[:, j], i_w)[0]
        if progress is not None:
            progress(k + 1, _time.perf_counter() - t0)
    return {"sr": sr, "ft_meso": ft, "closure_history": clo_h, "closure": clo,
            "carry_ft": r_ft, "carry_sr": r_sr, "carry_u": r_u}


def _write_field(out, hist, cand, arrays, map_idx, carried) -> None:
    """``field/`` in GW's layout and order, then the carry (docs/outputs.md)."""
    from ._rigid import write_carry

    g = out.create_group("field")
    write(g, "localize", "candidates", cand)
    write(g, "localize", "nodes", hist["contact_nodes"][cand])
    write(g, "localize", "xy", hist["nodes"][hist["contact_nodes"][cand], :2])
    write(g, "localize", "sr", arrays["sr"])
    write(g, "localize", "ft_meso", arrays["ft_meso"])
    write(g, "localize", "closure_history", arrays["closure_history"])
    write(g, "localize", "closure", arrays["closure"])
    write(g, "localize", "map_steps", np.asarray(map_idx))
    shape = arrays["sr"].shape
    write_carry(g, *(arrays[k] if carried else None for k in ("carry_ft", "carry_sr",
                                                               "carry_u")), shape)


def _note(text: str) -> None:
    from .nft import note

    note(f"localize.all_nodes on the BEM: {text}")


def _duration(seconds: float) -> str:
    from ._resolution import _duration as d

    return d(seconds)


def bem_field(out, ctx, loc: dict, map_idx, merge=None, bars=None, model="bem") -> dict:
    """Write ``field/`` of a BEM localization: this process's node group, or the merge.

    Parameters
    ----------
    out : h5py.File
        The open localize artifact.
    ctx : dict
        The localize stage's context (``hist``, ``idx``, ``plate_x``, ``ftm``, ``bem``).
    loc : dict
        The ``localize`` section.
    map_idx : sequence of 3 int
        The first point's map steps (``field/map_steps``, as GW's).
    merge : list of path, optional
        Part artifacts of every node group (``mmc localize --merge``): assembled, not driven.
    bars : meso_macro.progress.Bars, optional
        The stage's progress-bar factory (one update per node); none drawn without it.
    model : str
        The NFT's model: ``merge`` is refused unless it is ``"bem"`` with
        ``localize.all_nodes``.

    Returns
    -------
    dict
        The summary's ``field`` entry: nodes, group, p95 and worst closure of its nodes.

    Raises
    ------
    InputError
        ``merge`` on a GW NFT or without ``localize.all_nodes``, or parts that do not make
        this run's field (:func:`merge_groups`).

    Notes
    -----
    With ``localize.node_groups`` G > 1 and no ``merge`` the artifact is a part: ``field/``
    over group ``localize.node_group`` of the touching nodes (:func:`group_bounds`) and the
    root attributes ``node_group``, ``node_groups``.  Before the drives one line on stderr
    gives the count, the driving steps and the surface's memory; after the first node one
    more gives the expected time of the group (its count times the first node's time).
    """
    if model != "bem" or not loc["all_nodes"]:
        raise InputError("--merge assembles the node groups of localize.all_nodes on a BEM "
                         "NFT (localize.node_groups); this run has none to assemble",
                         key="--merge")
    hist, idx = ctx.hist, ctx.idx
    touch = touching(hist["fn"], idx)
    G, g = int(loc["node_groups"]), int(loc["node_group"])
    if merge:
        arrays, cand = merge_groups(out, merge, G, touch, map_idx)
    else:
        a, b = group_bounds(touch.size, G, g)
        cand = touch[a:b]
        arrays = _drive_group(ctx, cand, touch.size, G, g, int(map_idx[2]), bars)
        if G > 1:
            out.attrs["node_group"], out.attrs["node_groups"] = g, G
    _write_field(out, hist, cand, arrays, map_idx, ctx.bem.get("carry") is not None)
    c = arrays["closure"][np.isfinite(arrays["closure"])]
    res = {"nodes": int(cand.size), "groups": G}
    if c.size:
        res.update(closure_p95=float(np.percentile(c, 95)), closure_worst=float(c.max()))
    return res


def _drive_group(ctx, cand, total, G, g, i_c, bars) -> dict:
    from ..localization.history import node_steps
    from ..meso.bem import grid_bytes
    from ..resources import require_memory
    from ._rigid import rigid_steps

    hist, idx, b = ctx.hist, ctx.idx, ctx.bem
    bs = b["surface"]
    ny, nx = bs.heights.shape
    require_memory(8 * 3 * idx.size * cand.size, f"the Sr and ft fields of {cand.size} nodes "
                   f"over {idx.size} steps", "the steps used (raise localize.subsample)")
    steps = sum(node_steps(hist["fn"][:, j], idx)[0].size for j in cand)
    group = f" (group {g} of {G}, {total} in all)" if G > 1 else ""
    eta = "; the expected time follows the first node" if cand.size > 1 else ""
    _note(f"{cand.size} contact node{'s' * (cand.size != 1)}{group}, {steps} driving steps, "
          f"one {ny} x {nx} surface (memory {grid_bytes(ny, nx) / 1e9:.2g} GB){eta}")
    with _bar(bars, cand.size) as bar:
        def advance(k, seconds):
            if k == 1 and cand.size > 1:
                _note(f"the first node took {seconds:.3g} s: expected ~"
                      f"{_duration(seconds * cand.size)} for the {cand.size}")
            bar.update(1)

        h = Histories(hist["fn"], hist["u"], ctx.ftm, idx, ctx.plate_x, hist["ft"],
                      rigid_steps(hist["fn"], b["stiffer"]))
        return drive_nodes(bs, b["tol"], h, cand, i_c, advance, b.get("carry"))


def _bar(bars, total):
    """The bar over the nodes from the stage's factory ``bars`` (a hidden one without)."""
    if bars is not None:
        return bars(total, "all nodes on the BEM", "node")
    from ..progress import TqdmBars

    return TqdmBars(shown=False)(total, "all nodes on the BEM", "node")


def _same_config(part_cfg: dict, cfg_text: str) -> bool:
    """The part's config equals this one's but for ``localize.node_group``."""
    import yaml

    mine = yaml.safe_load(cfg_text)
    part_cfg = dict(part_cfg, localize=dict(part_cfg.get("localize", {})))
    part_cfg["localize"]["node_group"] = mine["localize"]["node_group"]
    return part_cfg == mine


def _inputs(f) -> list:
    import json

    return sorted(r["sha256"] for r in json.loads(f.attrs["inputs"]))


def merge_groups(out, paths, G, touch, map_idx):
    """The field arrays of every node group, read from the part artifacts ``paths``.

    Returns
    -------
    (arrays, candidates)
        As :func:`drive_nodes` returns them, over all of ``touch``, and ``touch``.

    Raises
    ------
    InputError
        Naming ``--merge``: a path that is not a node-group part, a part of another config
        (but for ``localize.node_group``) or other fem/nft artifacts, of another
        ``localize.node_groups``, a group given twice or missing, or nodes that are not the
        group's.
    """
    from ..artifacts import open_artifact

    mine, want = str(out.attrs["config"]), _inputs(out)
    got = {}
    for p in paths:
        with open_artifact(p, "localize") as f:
            if "node_group" not in f.attrs or "field" not in f:
                raise InputError("is not a node group of a BEM all-nodes localization (mmc "
                                 "localize with localize.node_groups > 1)", path=p,
                                 key="--merge")
            if not _same_config(artifact_config(f), mine):
                raise InputError("was made with another config (it may differ in "
                                 "localize.node_group only)", path=p, key="--merge")
            if _inputs(f) != want:
                raise InputError("was localized on other --fem/--nft artifacts (their sha256 "
                                 "differ)", path=p, key="--merge")
            g = int(f.attrs["node_group"])
            if int(f.attrs["node_groups"]) != G or g in got:
                raise InputError(f"group {g} of {int(f.attrs['node_groups'])}: "
                                 + ("given twice" if g in got else
                                    f"localize.node_groups is {G} here"), path=p, key="--merge")
            fg = f["field"]
            got[g] = {k: fg[k][()] for k in ("candidates", "sr", "ft_meso", "closure_history",
                                             "closure", "map_steps", "carry_ft", "carry_sr",
                                             "carry_u")}
            a, b = group_bounds(touch.size, G, g)
            if not np.array_equal(got[g]["map_steps"], np.asarray(map_idx)):
                raise InputError(f"group {g} has other map steps than this localization's "
                                 "first point (localize.points or localize.times differ)",
                                 path=p, key="--merge")
            if not np.array_equal(got[g]["candidates"], touch[a:b]):
                raise InputError(f"group {g} holds other nodes than this FE history's group",
                                 path=p, key="--merge")
    missing = [g for g in range(G) if g not in got]
    if missing:
        raise InputError(f"the parts do not cover the node groups: missing {missing[:4]}"
                         f"{' ...' if len(missing) > 4 else ''} of {G}", key="--merge")
    parts = [got[g] for g in range(G)]
    arrays = {"sr": np.concatenate([p["sr"] for p in parts], axis=1),
              "ft_meso": np.concatenate([p["ft_meso"] for p in parts], axis=1),
              "closure_history": np.concatenate([p["closure_history"] for p in parts]),
              "closure": np.concatenate([p["closure"] for p in parts]),
              **{k: np.concatenate([p[k] for p in parts], axis=1) for k in ("carry_ft",
                                                                             "carry_sr",
                                                                             "carry_u")}}
    return arrays, touch
