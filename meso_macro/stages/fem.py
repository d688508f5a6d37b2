"""Stage ``fem``: the rubber hemisphere pressed on and slid over a rigid plate, ``fem.h5``.

Datasets and the attributes downstream stages read: ``docs/outputs.md`` (generated from the
table in :mod:`meso_macro.outputs`, the one list of them).  Besides them, attributes of
``mesh`` (counts, scaled Jacobians, radii), ``law`` (kind and parameters),
``solver`` (mode, backend, factorisations, back-solves, dense LUs and GMRES iterations of the
condensed Newton, times, ``threads``) and ``checkpoint``
(``resumed_from_step`` −1 or the step a ``--resume`` continued from, ``resumed_from_time``,
``saves``, ``time_s`` spent writing checkpoints, ``every_s``).

Checkpoints: ``<output stem>.ckpt.h5`` beside the artifact (:mod:`meso_macro.fem.checkpoint`),
every ``fem.checkpoint_every`` s of wall time and on Ctrl-C / SIGTERM; :func:`finalize` removes
it once the artifact is published and writes ``<output>_fields.xdmf`` (+ ``.h5``, ``.vtu``) for
ParaView.
"""
from __future__ import annotations

import contextlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from ..artifacts import create, write
from ..errors import InputError, Interrupted
from ..outputs import OUTPUTS
from ..progress import Bars
from .contract import Stage

#: Datasets every fem artifact carries: the table's unconditional rows (docs/outputs.md).
REQUIRED = tuple(o.name for o in OUTPUTS["fem"] if not o.when)


def build_law(cfg, upstream):
    """The contact law of ``cfg`` (``fem.law``), subloading from ``upstream["fit"]``."""
    from .law import law_from_config

    fit = upstream.get("fit") if upstream else None
    return law_from_config(cfg, fit if cfg["fem"]["law"]["type"] == "subloading" else None)


def _range_honesty(out, hist, cfg, upstream, note):
    """Count the node-steps whose fn left the NFT's level range (the law extrapolates there),
    record it in the ``law`` group and warn once through ``note``; returns the count."""
    from .law import count_outside, nft_range

    fit = upstream.get("fit") if upstream else None
    rng = nft_range(fit) if cfg["fem"]["law"]["type"] == "subloading" else None
    n = count_outside(hist["fn"], rng)
    g = out.require_group("law")
    g.attrs["n_outside_nft_range"] = n
    g.attrs["nft_range"] = np.asarray(rng if rng is not None else (np.nan, np.nan), float)
    g.attrs["n_contact_node_steps"] = int(np.count_nonzero(np.asarray(hist["fn"]) > 0.0))
    if n:
        note(f"mmc fem: warning: {n} of {g.attrs['n_contact_node_steps']} contact "
             f"node-steps had fn outside the NFT's levels (light levels included) "
             f"[{rng[0]:g}, {rng[1]:g}] MPa; "
             "the law is extrapolated there (fem.h5 law/n_outside_nft_range)")
    return n


def fe_bytes(n_dofs: int, n_candidates: int) -> int:
    """Estimated peak bytes of the condensed FE: the Cholesky factor of ``K`` and the
    compliance ``S`` with the contact block's LU.

    Notes
    -----
    Factor: ``224 n_dofs^(4/3)`` bytes (the nested-dissection fill of a 3-D mesh, about
    ``28 n^(1/3)`` float64 nonzeros a row; the constant from the ``fine`` bench scene's
    factor, 2 GB at 164k DOFs).  ``S`` with all columns, ``(3c)^2`` float64, plus the float32
    LU of the contact block and its update when every candidate touches: ``20 (3c)^2`` bytes.
    An estimate of the peak, not a bound.
    """
    return int(224.0 * float(n_dofs) ** (4.0 / 3.0) + 20.0 * (3.0 * n_candidates) ** 2)


def require_fe_memory(mesh, contact_radius) -> None:
    """Refuse a mesh whose FE needs more memory than available (:func:`fe_bytes`)."""
    from ..fem.contact import candidate_set
    from ..resources import require_memory

    c = candidate_set(mesh, contact_radius).n
    n = 3 * int(np.asarray(mesh.nodes).shape[0])
    require_memory(fe_bytes(n, c), f"the FE's factor and compliance S ({n} DOFs, {c} contact "
                   "candidates)", "fem.contact_radius or the mesh (raise fem.mesh.h_contact)")


def build(cfg):
    """Mesh and model of ``cfg`` (see :func:`meso_macro.fem.analysis.build_model`).

    Returns
    -------
    mesh, model, contact_radius, mesh_time
    """
    from ..fem.analysis import build_model
    from ..fem.contact import auto_contact_radius
    from ..fem.mesh import hemisphere_mesh

    fem, m = cfg["fem"], cfg["fem"]["mesh"]
    t0 = time.perf_counter()
    try:
        mesh = hemisphere_mesh(fem["radius"], m["h_contact"], m["r_refine"], m["h_far"],
                               half=fem["half"])
    except ValueError as err:
        raise InputError(str(err), key="fem.mesh") from None
    mesh_time = time.perf_counter() - t0
    rc = fem["contact_radius"]
    if rc is None:
        rc = auto_contact_radius(fem["radius"], fem["press"], m["h_contact"])
    require_fe_memory(mesh, rc)
    try:
        model = build_model(mesh, cfg["material"]["E"], cfg["material"]["nu"], rc,
                            mode=fem["solver_mode"], backend=fem["solver"])
    except ImportError as err:
        raise InputError(str(err), key="fem.solver") from None
    except ValueError as err:
        raise InputError(str(err), key="fem.contact_radius") from None
    return mesh, model, rc, mesh_time


def _stderr_note(text):
    """Default note sink: one line on stderr."""
    print(text, file=sys.stderr)


def run(cfg: dict, out, upstream: dict, bars: Bars, output=None, resume=False,
        note=None) -> dict:
    """Run the FE analysis of ``cfg`` and write its datasets into the open artifact ``out``.

    Parameters
    ----------
    cfg : dict
        Resolved config (sections ``material``, ``fem``; ``fit.evolution`` for subloading).
    out : h5py.File
        The open temporary artifact.
    upstream : dict
        ``{"fit": h5py.File}`` for the subloading law; nothing for ``fem.law.type=coulomb``.
    bars : meso_macro.progress.Bars
        Progress-bar factory: one bar ``"fem"`` over the simulated time (unit ``"s"``),
        updated after each converged step by its time step.
    output : path-like, optional
        The artifact's final path; its checkpoint is ``<stem>.ckpt.h5`` beside it
        (:func:`meso_macro.fem.checkpoint.checkpoint_path`).  None: no checkpointing.
    resume : bool
        Continue from that checkpoint if it exists (after checking it belongs to this config
        and upstream artifact); start from step 0 (saying so) if it does not.
    note : callable, optional
        ``note(text)`` receives the stage's notes (a checkpoint ignored, missing or resumed
        from); default: one line on stderr.

    Returns
    -------
    dict
        Summary: node/cell/candidate counts, steps, Newton iterations, final force and
        friction coefficient, factorisations, wall times, checkpoints written, the step a
        resumed run continued from.

    Notes
    -----
    mesh → model → (checkpoint, if resuming) → :func:`meso_macro.fem.stepping.run` (the
    checkpointer observes every committed step) →
    datasets → displacement fields (:func:`meso_macro.fem.analysis.displacement_fields`,
    block back-solves, written step by step into the chunked dataset), all inside
    :func:`meso_macro.fem.threads.limit_threads` (``MMC_THREADS``, else the cores divided
    among the jobs of a ``make -jN``, else the process's cores).  A Ctrl-C / SIGTERM
    while stepping saves the last converged step and ends with
    :class:`~meso_macro.errors.Interrupted` saying how to continue.
    """
    from ..fem.threads import limit_threads, thread_count

    try:
        threads = thread_count()
    except ValueError as err:
        raise InputError(str(err), key="MMC_THREADS") from None
    with limit_threads(threads):
        hist, mesh, model, ckpt, snap, st, timings = _analyse(cfg, out, upstream, bars,
                                                              output, resume,
                                                              note or _stderr_note)
    out["solver"].attrs["threads"] = threads
    n_out = _range_honesty(out, hist, cfg, upstream, note or _stderr_note)
    n_fields = int(out["displacement"].shape[0]) if "displacement" in out else 0
    t_end = timings["total"]
    F = hist["force"][-1]
    return {"nodes": mesh.n_nodes, "cells": mesh.n_cells, "candidates": model.contact.n,
            "steps": int(hist["time"].size - 1),
            "newton_iterations": int(hist["iterations"].sum()),
            "force_N": [float(x) for x in F], "mu_final": float(F[0] / F[2]) if F[2] > 0 else 0.0,
            "factorizations": st["factorizations"], "fields": n_fields,
            "wall_s": round(t_end, 3), "outside_nft_range": n_out} \
        | _checkpoint_summary(ckpt, snap)


def _analyse(cfg, out, upstream, bars, output, resume, note):
    """Build, step and write the datasets (the body of :func:`run`, inside its thread
    limit); returns the history, mesh, model, checkpointer, resumed snapshot, solver
    statistics and timings."""
    from ..fem.stepping import Schedule
    from ..fem.stepping import run as run_analysis

    fem = cfg["fem"]
    law = build_law(cfg, upstream)
    t0 = time.perf_counter()
    mesh, model, rc, mesh_time = build(cfg)
    schedule = Schedule.from_config(fem)
    ckpt, snap = _checkpointing(cfg, out, output, resume, model, note)
    with _checkpoint_on_interrupt(ckpt):
        with bars(schedule.t_end, "fem", "s") as bar:
            if snap is not None:
                bar.update(snap.t)
            hist = run_analysis(model, law, schedule, tol=fem["newton"]["tol"],
                                max_iter=fem["newton"]["max_iter"], progress=bar.update,
                                observers=() if ckpt is None else (ckpt,),
                                resume=snap).arrays()
        t_run = time.perf_counter()
        _write_mesh(out, mesh, model, rc)
        _write_history(out, hist, model)
        if schedule.protocol != "slide":
            write(out, "fem", "phase", schedule.phase_codes(hist["time"]))
            write(out, "fem", "holds", np.asarray(schedule.holds, dtype=np.float64))
        _write_fields(out, model, hist, fem["field_every"])
        t_end = time.perf_counter()
        timings = dict(model.timings, mesh=mesh_time, steps=t_run - t0 - mesh_time
                       - sum(model.timings.values()), fields=t_end - t_run, total=t_end - t0)
        st = _write_attrs(out, law, model, timings, ckpt, snap, fem["checkpoint_every"])
    return hist, mesh, model, ckpt, snap, st, timings


def _write_attrs(out, law, model, timings, ckpt, snap, every_s):
    """Groups ``law``, ``solver`` and ``checkpoint`` (attributes only); returns the solver
    statistics."""
    g = out.require_group("law")
    g.attrs["kind"] = law.kind
    for k, v in law.params.items():
        g.attrs[k] = v
    st = model.solver.stats.as_dict()
    g = out.require_group("solver")
    g.attrs["mode"] = model.solver.mode
    for k, v in st.items():
        g.attrs[k] = v
    g.attrs["timings"] = json.dumps(timings)
    g = out.require_group("checkpoint")
    g.attrs["resumed_from_step"] = -1 if snap is None else snap.step
    g.attrs["resumed_from_time"] = np.nan if snap is None else snap.t
    g.attrs["saves"] = 0 if ckpt is None else ckpt.saves
    g.attrs["time_s"] = 0.0 if ckpt is None else ckpt.time_s
    g.attrs["every_s"] = every_s
    return st


def _checkpointing(cfg, out, output, resume, model, note):
    """The run's :class:`~meso_macro.fem.checkpoint.Checkpointer` and the snapshot to resume
    from (or None), with a ``note`` when a checkpoint is ignored, missing or resumed from.
    The upstream artifacts' SHA-256 are the ``lineage`` already recorded in ``out``."""
    from ..config import dump_config
    from ..fem import checkpoint as _ck

    if output is None:
        if resume:
            raise InputError("resuming needs the artifact path (output=)", key="--resume")
        return None, None
    path = _ck.checkpoint_path(output)
    ident = _ck.identity(cfg, json.loads(str(out.attrs.get("lineage", "{}"))))
    snap = None
    if not path.exists():
        if resume:
            note(f"mmc fem: no checkpoint at {path}; starting from step 0")
    elif not resume:
        note(f"mmc fem: ignoring the checkpoint {path} (pass --resume to continue from it); "
             "it is replaced by this run's")
    else:
        snap = _ck.load(path, ident, model.solver.initial().size, model.contact.n)
        note(f"mmc fem: resuming from step {snap.step} (t = {snap.t:.6g} s) of {path}")
    ckpt = _ck.Checkpointer(path, ident, cfg["fem"]["checkpoint_every"],
                            config_text=dump_config(cfg),
                            saved_step=None if snap is None else snap.step)
    return ckpt, snap


@contextlib.contextmanager
def _checkpoint_on_interrupt(ckpt):
    """On Ctrl-C / SIGTERM: make sure the checkpoint holds the last converged step (the
    checkpointer's latest snapshot: the finished stepping, if the signal came while writing
    the artifact) and raise :class:`~meso_macro.errors.Interrupted` saying how to continue."""
    try:
        yield
    except KeyboardInterrupt:
        if ckpt is None:
            raise
        ckpt.flush()
        if ckpt.last_step is None:
            raise
        raise Interrupted(f"no artifact written; step {ckpt.last_step} is checkpointed in "
                          f"{ckpt.path}; rerun with --resume to continue from it") from None


def _checkpoint_summary(ckpt, snap):
    out = {}
    if ckpt is not None and ckpt.saves:
        out["checkpoints"] = ckpt.saves
    if snap is not None:
        out["resumed_from_step"] = snap.step
    return out


def _write_mesh(out, mesh, model, rc):
    cs = model.contact
    for name, data in (("nodes", mesh.nodes), ("cells", mesh.cells),
                       ("contact_nodes", cs.nodes), ("contact_area", cs.area),
                       ("top", mesh.top), ("symmetry", mesh.symmetry)):
        write(out, "fem", f"mesh/{name}", data)
    g = out["mesh"]
    for k, v in mesh.quality.as_dict().items():
        g.attrs[k] = v
    g.attrs["radius"] = float(mesh.radius)
    g.attrs["half"] = bool(mesh.half)
    g.attrs["contact_radius"] = float(rc)
    g.attrs["n_candidates"] = int(cs.n)
    g.attrs["n_dofs_free"] = int(model.free.size)


def _write_history(out, hist, model):
    dt = np.diff(hist["time"])
    vel = np.zeros_like(hist["u"])
    if dt.size:
        vel[1:] = np.diff(hist["u"], axis=0) / dt[:, None, None]
    seqs = hist["residuals"]
    offsets = np.r_[0, np.cumsum([len(s) for s in seqs])].astype(np.int64)
    flat = np.concatenate([np.asarray(s, dtype=float) for s in seqs]) if seqs else np.zeros(0)
    for name, data in (("time", hist["time"]), ("press", hist["press"]),
                       ("plate_x", hist["plate_x"]), ("force", hist["force"]),
                       ("contact/fn", hist["fn"]), ("contact/ft", hist["ft"]),
                       ("contact/u", hist["u"]), ("contact/R", hist["R"]),
                       ("contact/p", hist["p"]), ("contact/velocity", vel),
                       ("contact/n_stick", hist["n_stick"]), ("contact/n_slip", hist["n_slip"]),
                       ("contact/n_contact", hist["n_contact"]),
                       ("contact/area", hist["contact_area"]),
                       ("newton/iterations", hist["iterations"]),
                       ("newton/residual", hist["residual"]), ("newton/history", flat),
                       ("newton/history_offsets", offsets),
                       ("newton/cutbacks", hist["cutbacks"]), ("newton/wall", hist["wall"])):
        write(out, "fem", name, data)


def _write_fields(out, model, hist, every):
    """Displacement fields every ``every``-th step into ``displacement``; returns the count."""
    from ..fem.analysis import displacement_fields, field_steps

    if every <= 0:
        return 0
    steps = field_steps(hist["time"].size, every)
    n = model.mesh.n_nodes
    ds = create(out, "fem", "displacement", shape=(steps.size, n, 3), dtype="f8",
                chunks=(1, n, 3))
    k = 0
    for idx, u in displacement_fields(model, hist, every=every):
        ds[k:k + idx.size] = u
        k += idx.size
    write(out, "fem", "displacement_steps", steps)
    return int(steps.size)


def finalize(out_path, cfg):
    """Remove the run's checkpoint; write ``<stem>_fields.xdmf`` (+ ``.h5``, ``.vtu``) next to
    the artifact.

    Point data per stored step (float64, the artifact's values): ``displacement`` (mm), and on
    the candidates (zero elsewhere) ``fn`` (MPa), ``ft`` (MPa, 3 components, z = 0) and ``R``.

    Returns
    -------
    list of Path
        The written files (empty when ``fem.xdmf`` is false or no field was stored).

    Notes
    -----
    The displacement is streamed from the artifact one stored step (one chunk) at a time and
    the contact fields are :class:`~meso_macro.fem.output.OnNodes`, expanded to all nodes one
    step at a time: no (k, n, ...) array of all stored steps is built.
    """
    import h5py

    from ..fem.output import OnNodes, write_xdmf

    from ..fem.checkpoint import checkpoint_path

    checkpoint_path(out_path).unlink(missing_ok=True)    # the artifact is published
    fem = cfg["fem"]
    if not fem["xdmf"] or fem["field_every"] <= 0:
        return []
    out_path = Path(out_path)
    target = out_path.with_name(out_path.stem + "_fields.xdmf")
    with h5py.File(out_path, "r") as f:
        if "displacement" not in f:
            return []
        steps = f["displacement_steps"][()]
        cn = f["mesh/contact_nodes"][()]
        fn, ft_c, R = (f[k][()][steps] for k in ("contact/fn", "contact/ft", "contact/R"))
        ft = np.zeros(ft_c.shape[:2] + (3,))
        ft[:, :, :2] = ft_c
        return write_xdmf(target, f["mesh/nodes"][()], f["mesh/cells"][()],
                          f["time"][()][steps],
                          {"displacement": f["displacement"], "fn": OnNodes(cn, fn),
                           "ft": OnNodes(cn, ft), "R": OnNodes(cn, R)})


STAGE = Stage("fem", run, upstream=("fit",), finalize=finalize)
