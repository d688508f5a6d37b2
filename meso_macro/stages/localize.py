"""``mmc localize``: drive the mesoscale surface with FE contact-node histories (model.md §5).

For every evaluation point (``localize.points``, mapped to the nearest contact-candidate node of
the undeformed surface by its ``(x, y)``), the node's normal stress ``fn(t)`` and tangential
relative displacement ``u(t)`` from the FE artifact drive the incremental stick/slip kernel of the
NFT's surface: at each FE step ``d`` is solved for ``fn(t)`` and the increment ``Δu`` applied to
every asperity (:func:`meso_macro.meso.kernel.drive`).  The surface and material come from the
nft artifact's recorded config when ``--nft`` is given (so the two scales cannot drift), else from
this config.

Outputs per point (``points/<name>/``): ``time fn u ft_meso sr ft_macro d`` (T), the contact-area
maps ``A_i / (π β²) = δ_i / β`` on the ``n × n`` lattice at the characteristic times, and the
loop-closure measure (attributes ``closure`` (steady sliding) and ``closure_history``).
"""

from __future__ import annotations

import numpy as np

from ..artifacts import artifact_config, put
from ..errors import InputError

#: Tolerance for "steady": |ft(t)| within this fraction of its final value from then on.
STEADY_TOL = 0.02


def _fem_history(fem):
    """Read the FE contact histories needed here (arrays, not datasets)."""
    g = {k: fem[k][()] for k in ("time", "plate_x")}
    c = fem["contact"]
    g.update(fn=c["fn"][()], u=c["u"][()], ft=c["ft"][()])
    g["nodes"] = fem["mesh/nodes"][()]
    g["contact_nodes"] = fem["mesh/contact_nodes"][()]
    return g


def nearest_node(hist, xy, name):
    """Index ``j`` into the contact candidates nearest to ``xy`` (mm) and its distance.

    Raises
    ------
    InputError
        If the node nearest to the point is never in contact (the point lies outside the
        contact zone of the whole history).
    """
    cn = hist["contact_nodes"]
    pos = hist["nodes"][cn, :2]
    dist = np.hypot(pos[:, 0] - xy[0], pos[:, 1] - xy[1])
    in_contact = np.any(hist["fn"] > 0.0, axis=0)
    j = int(np.argmin(dist))
    if not in_contact[j]:
        reach = float(np.max(np.hypot(pos[in_contact, 0], pos[in_contact, 1]))) \
            if in_contact.any() else 0.0
        raise InputError(
            f"point {name} = ({xy[0]:g}, {xy[1]:g}) mm is outside the contact zone (nearest "
            f"contact node never touches; contact reaches r = {reach:.3g} mm)",
            key=f"localize.points.{name}")
    return j, float(dist[j])


def characteristic_times(time, plate_x, ft_mag):
    """Indices of the characteristic times A, B, C from one node's history.

    Parameters
    ----------
    time, plate_x : ndarray, shape (T,)
    ft_mag : ndarray, shape (T,)
        Magnitude of the node's (mesoscale) friction stress, MPa.

    Returns
    -------
    (iA, iB, iC) : tuple of int
    steady : bool
        Whether steady sliding was reached before the end of the history.

    Notes
    -----
    A: end of pressing, the last step with the plate at rest (``plate_x = 0``).
    Steady sliding starts at ``i_ss``, the first step after which ``|ft|`` stays within
    ``STEADY_TOL`` of its final value.  B, the stick-slip transient: the first step after A at
    which ``|ft|`` reaches half its final value (the middle of the stick-to-slip rise).
    C: half-way between ``i_ss`` and the last step (well inside steady sliding; the last step
    if steady sliding is never reached).
    """
    T = time.size
    at_rest = np.flatnonzero(np.abs(plate_x) <= 1e-12 * max(1.0, np.abs(plate_x).max()))
    iA = int(at_rest[-1]) if at_rest.size else 0
    final = ft_mag[-1]
    off = np.abs(ft_mag - final) > STEADY_TOL * max(final, 1e-300)
    off[: iA + 1] = True
    bad = np.flatnonzero(off)
    i_ss = int(bad[-1]) + 1 if bad.size else iA + 1
    steady = i_ss < T - 1
    rise = np.flatnonzero(ft_mag[iA + 1:] >= 0.5 * final)
    iB = iA + 1 + int(rise[0]) if rise.size else min(iA + 1, T - 1)
    iC = (i_ss + T - 1) // 2 if steady else T - 1
    iB = min(max(iB, iA), iC)
    return (iA, iB, iC), steady


def closure(ft_meso, ft_macro, i_from):
    """Loop-closure errors between the meso and macro friction stresses at one node.

    Returns
    -------
    steady : float
        ``mean |ft_meso - ft_macro| / mean |ft_macro|`` over steps ``i_from ..`` (steady
        sliding).
    history : float
        ``||ft_meso - ft_macro||_2 / ||ft_macro||_2`` over the whole history.

    Notes
    -----
    Where the macro friction stress vanishes over the window (a frictionless scene, or a node
    that lost contact before steady sliding) the ratio is 0/0 if the meso stress vanishes too:
    the two agree exactly and the error is 0; if only the macro stress vanishes it is ``inf``.
    Never NaN.
    """
    def ratio(num, den):
        if den > 0:
            return float(num / den)
        return 0.0 if num == 0 else float("inf")

    diff = np.linalg.norm(ft_meso - ft_macro, axis=1)
    mag = np.linalg.norm(ft_macro, axis=1)
    s = ratio(diff[i_from:].mean(), mag[i_from:].mean())
    h = ratio(np.sqrt((diff ** 2).sum()), np.sqrt((mag ** 2).sum()))
    return s, h


def _surface_config(cfg, upstream):
    """Surface + material config: the nft artifact's (if given) else this config's."""
    if "nft" in upstream:
        ncfg = artifact_config(upstream["nft"])
        return {"surface": ncfg["surface"], "material": ncfg["material"]}, "nft artifact"
    return {"surface": cfg["surface"], "material": cfg["material"]}, "config"


def node_steps(fn_full, idx):
    """The FE steps to drive one node with: the kept steps ``idx`` plus its contact changes.

    Parameters
    ----------
    fn_full : ndarray, shape (T_full,)
        The node's normal stress at every FE step.
    idx : ndarray of int, shape (T,)
        The sub-sampled steps (``localize.subsample``), sorted.

    Returns
    -------
    steps : ndarray of int
        Sorted union of ``idx`` and, at every change of the node's contact status, the steps
        on both sides of it.
    pos : ndarray of int, shape (T,)
        Where each of ``idx`` sits in ``steps``.

    Notes
    -----
    Sub-sampling across contact onset would otherwise apply the displacement a node made
    while still out of contact as slip of the freshly touching asperities (a spurious friction
    stress near the contact edge).  Keeping both sides of each change makes the driven history
    see contact start (and end) where the FE saw it.
    """
    touching = fn_full > 0.0
    change = np.flatnonzero(touching[1:] != touching[:-1])
    steps = np.unique(np.r_[idx, change, change + 1])
    return steps, np.searchsorted(steps, idx)


def _drive_node(surface, params, fn_full, u_full, idx):
    """Drive one node's full FE history, sub-sampled at ``idx`` (see :func:`node_steps`);
    returns ``(ft (T, 2), sr (T,), d (T,))`` at the steps ``idx``."""
    from ..meso.kernel import drive, new_state

    steps, pos = node_steps(fn_full, idx)
    q = new_state(surface.z.size)
    ft, sr, d = drive(q, surface.z, fn_full[steps], u_full[steps], params)
    return ft[pos], sr[pos], d[pos]


def run(cfg, out, upstream, progress):
    """Localize the FE solution at the evaluation points (and every contact node on request).

    See the module docstring; writes ``points/<name>/*`` and, with ``localize.all_nodes``,
    ``field/*`` (``nodes`` (c'), ``sr`` (T, c'), ``ft_meso`` (T, c', 2), ``closure`` (c'))
    over the contact nodes ``c'`` that touch at some step.
    """
    from tqdm.auto import tqdm

    from ..meso.asperities import AsperityParams
    from ..meso.surface import surface_from_config

    loc = cfg["localize"]
    hist = _fem_history(upstream["fem"])
    sub = int(loc["subsample"])
    idx = np.unique(np.r_[np.arange(0, hist["time"].size, sub), hist["time"].size - 1])
    time, plate_x = hist["time"][idx], hist["plate_x"][idx]
    fn_all, u_all, ftm_all = hist["fn"][idx], hist["u"][idx], hist["ft"][idx]

    scfg, source = _surface_config(cfg, upstream)
    surface = surface_from_config(scfg, loc["realization"])
    params = AsperityParams.for_surface(scfg, surface)
    beta = surface.tip_radii(scfg["surface"]["beta"])
    out.attrs["surface_source"] = source
    out.attrs["realization"] = int(loc["realization"])
    put(out, "time", time, "s")
    if not surface.is_lattice:
        put(out, "asperity_xy", np.column_stack(surface.xy()), "mm",
            doc="summit positions (N, 2) of the measured/synthetic surface: the maps' points")

    summary = {}
    points = out.create_group("points")
    bar = tqdm(loc["points"].items(), desc="localize", unit="point", disable=not progress)
    times_cfg = loc["times"]
    common_idx = None
    for name, xy in bar:
        j, dist = nearest_node(hist, xy, name)
        fn, u, ftm = fn_all[:, j], u_all[:, j], ftm_all[:, j]
        ft, sr, d = _drive_node(surface, params, hist["fn"][:, j], hist["u"][:, j], idx)
        mag = np.linalg.norm(ft, axis=1)
        if times_cfg == "auto":
            (iA, iB, iC), steady = characteristic_times(time, plate_x, mag)
            how = "auto"
        else:
            iA, iB, iC = (int(np.argmin(np.abs(time - t))) for t in times_cfg)
            steady, how = True, "config"
        if common_idx is None:
            common_idx = (iA, iB, iC)
        c_ss, c_hist = closure(ft, ftm, iC)
        g = points.create_group(name)
        node = int(hist["contact_nodes"][j])
        g.attrs.update(node=node, candidate=j, xy=np.asarray(xy, float),
                       xy_node=hist["nodes"][node, :2], distance=dist, closure=c_ss,
                       closure_history=c_hist, steady_reached=bool(steady), times_method=how,
                       map_labels=np.array(["A", "B", "C"], dtype="S1"))
        put(g, "time", time, "s")
        put(g, "fn", fn, "MPa")
        put(g, "u", u, "mm")
        put(g, "ft_meso", ft, "MPa")
        put(g, "ft_macro", ftm, "MPa")
        put(g, "sr", sr, "-")
        put(g, "d", d, "mm")
        mi = np.array([iA, iB, iC])
        put(g, "map_times", time[mi], "s")
        put(g, "map_steps", mi, "-")
        delta = np.maximum(surface.z[None, :] - d[mi, None], 0.0)
        if surface.is_lattice:
            put(g, "maps", (delta / beta).reshape(3, surface.n, surface.n), "-",
                description="A_i / (pi beta^2) = delta_i / beta on the n x n lattice")
        else:
            put(g, "maps", delta / beta, "-", description="A_i / (pi beta_i^2) = delta_i / "
                "beta_i per summit (3, N); positions in the nft artifact's surface/x, y")
        summary[name] = {"closure": c_ss, "node": node, "distance_mm": dist}

    if loc["all_nodes"]:
        _all_nodes(out, surface, params, time, idx, ftm_all, hist, common_idx, progress)
    return {"points": summary}


def _all_nodes(out, surface, params, time, idx, ftm_all, hist, map_idx, progress):
    """Every contact node that ever touches: Sr(t), ft_meso(t) and closure per node."""
    from tqdm.auto import tqdm

    touch = np.flatnonzero(np.any(hist["fn"][idx] > 0.0, axis=0))
    T = time.size
    sr = np.zeros((T, touch.size))
    ftm = np.zeros((T, touch.size, 2))
    clo = np.zeros(touch.size)
    for k, j in enumerate(tqdm(touch, desc="all nodes", unit="node", disable=not progress)):
        ft, s, _ = _drive_node(surface, params, hist["fn"][:, j], hist["u"][:, j], idx)
        sr[:, k], ftm[:, k] = s, ft
        clo[k] = closure(ft, ftm_all[:, j], map_idx[2])[1]
    g = out.create_group("field")
    put(g, "candidates", touch, "-")
    put(g, "nodes", hist["contact_nodes"][touch], "-")
    put(g, "xy", hist["nodes"][hist["contact_nodes"][touch], :2], "mm")
    put(g, "sr", sr, "-")
    put(g, "ft_meso", ftm, "MPa")
    put(g, "closure_history", clo, "-")
    put(g, "map_steps", np.asarray(map_idx), "-")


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
