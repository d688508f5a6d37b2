"""The plan of a sweep: every job of every stage, with its ``--set`` lines and upstream files.

The plan is the one thing the Snakefile reads (``DIR/plan.json``).  A job is identified by its
stage and the name of the subset of the variant's overrides that the stage depends on
(:func:`meso_macro.sweep.spec.stage_values`): the NFT of ``rz-0.02_press-0.25`` and of
``rz-0.02_press-0.35`` is one job ``nft/rz-0.02``, computed once and read by both fits.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from ..diskio import atomic_path
from .spec import STAGE_DIRS, STAGES, Sweep, key_labels, stage_values, subset_name

#: The plan file's name inside the sweep directory.
PLAN_FILE = "plan.json"
#: Upstream artifacts of each stage (by stage).
UPSTREAM = {"nft": (), "fit": ("nft",), "fem": ("fit",), "localize": ("fem", "nft")}


def set_line(key: str, value) -> str:
    """``section.key=<JSON>``: JSON is YAML, so ``--set`` reads back exactly ``value``."""
    return f"{key}={json.dumps(value)}"


def artifact(stage: str, name: str) -> str:
    """Path of a stage's artifact relative to the sweep directory, e.g. ``fem/rz-0.02.h5``."""
    return f"{STAGE_DIRS[stage]}/{name}.h5"


def build_plan(sweep: Sweep, mmc: str, directory) -> dict:
    """The plan of ``sweep``: variants with their artifacts, and the jobs per stage.

    Returns
    -------
    dict
        ``{"sweep", "scene", "mmc", "keys", "variants": [{"name", "values", "artifacts":
        {stage: path}}], "jobs": {stage: {name: {"sets": [...], "upstream": {stage: path}}}}}``
        with paths relative to the sweep directory ``directory``, the scene's too (so that a
        sweep folder copied or moved together with its scene stays up to date).

    Notes
    -----
    For a variant with overrides ``o`` and a stage ``s``, the job name is
    ``subset_name(stage_values(o, s))``; its ``--set`` lines are those overrides (cumulative
    over the upstream stages, so the surface and material sections agree along the loop).
    """
    labels = key_labels(sweep.keys)
    jobs = {s: {} for s in STAGES}
    variants = []
    for v in sweep.variants:
        names = {s: subset_name(stage_values(v.values, s), labels) for s in STAGES}
        for s in STAGES:
            vals = stage_values(v.values, s)
            if names[s] in jobs[s]:
                continue
            jobs[s][names[s]] = {
                "sets": [set_line(k, vals[k]) for k in sweep.keys if k in vals],
                "upstream": {u: artifact(u, names[u]) for u in UPSTREAM[s]}}
            if s == "nft":
                jobs[s][names[s]].update(nft_parts(sweep.scene, jobs[s][names[s]]["sets"],
                                                   names[s]))
            if s == "localize":
                jobs[s][names[s]].update(node_parts(sweep.scene, jobs[s][names[s]]["sets"],
                                                    names[s]))
        variants.append({"name": v.name, "values": v.values,
                         "artifacts": {s: artifact(s, names[s]) for s in STAGES}})
    scene = os.path.relpath(sweep.scene, Path(directory).resolve())
    return {"sweep": str(sweep.path), "scene": scene, "mmc": mmc,
            "keys": list(sweep.keys), "variants": variants, "jobs": jobs}


#: Threads of one BEM part job (its FFT workers, ``MMC_BEM_WORKERS``) and the memory of the
#: process besides the grid (Python, NumPy, numba, h5py), MB.
PART_THREADS = 2
PART_BASE_MB = 500


def nft_parts(scene, sets, name) -> dict:
    """A BEM campaign's jobs, one per (level, realization) (docs/bem.md); ``{}`` otherwise.

    Returns
    -------
    dict
        ``parts`` (list of ``{"path", "level", "realization"}``, paths relative to the sweep
        directory), ``part_threads``, ``part_mem_mb`` (:data:`PART_BASE_MB` plus
        :func:`meso_macro.meso.bem.grid_bytes` of the grid) and ``part_runtime`` (minutes)
        when the job's resolved config has ``nft.model: bem``; ``auto`` decides while it runs,
        so it stays one job.
    """
    from ..stages._parts import part_names

    cfg = _job_config(scene, sets)
    if cfg is None or cfg["nft"]["model"] != "bem":
        return {}
    from ..meso.bem import grid_bytes

    ny, nx = grid_shape(cfg)
    mem = PART_BASE_MB + -(-grid_bytes(ny, nx) // 2 ** 20)
    parts = [{"path": f"nft/{name}.parts/l{l}-k{k}.h5", "level": l, "realization": k}
             for l, k in part_names(cfg)]
    return {"parts": parts, "part_threads": PART_THREADS, "part_mem_mb": int(mem),
            "part_runtime": 60, "grid": [ny, nx]}


#: Runtime (minutes) declared by a job that drives BEM contact nodes (a node group, or every
#: node in one job); change it with the profile's ``set-resources``.
NODE_RUNTIME = 240


def node_parts(scene, sets, name) -> dict:
    """A BEM localization's resources and, for ``localize.all_nodes`` split into
    ``localize.node_groups`` > 1, its node-group jobs (docs/sweeps.md); ``{}`` for GW.

    Returns
    -------
    dict
        With ``nft.model: bem`` in the job's resolved config: ``threads``
        (:data:`PART_THREADS`, the FFT workers) and ``mem_mb`` (:data:`PART_BASE_MB` plus
        :func:`meso_macro.meso.bem.grid_bytes` of the grid: one BEM surface per process),
        ``runtime`` (:data:`NODE_RUNTIME` with ``localize.all_nodes``, else 30); with
        ``localize.all_nodes`` and ``localize.node_groups`` G > 1 also ``node_parts`` (list
        of ``{"path", "group"}``, ``loc/<name>.nodes/g<i>.h5``, one job each with the same
        resources) that the localize job merges.  ``auto`` decides in the NFT, so its
        localization stays one job with the default resources.
    """
    cfg = _job_config(scene, sets)
    if cfg is None or cfg["nft"]["model"] != "bem":
        return {}
    from ..meso.bem import grid_bytes

    loc = cfg["localize"]
    ny, nx = grid_shape(cfg)
    out = {"threads": PART_THREADS,
           "mem_mb": int(PART_BASE_MB + -(-grid_bytes(ny, nx) // 2 ** 20)),
           "runtime": NODE_RUNTIME if loc["all_nodes"] else 30, "grid": [ny, nx]}
    G = int(loc["node_groups"])
    if loc["all_nodes"] and G > 1:
        out["node_parts"] = [{"path": f"loc/{name}.nodes/g{g}.h5", "group": g}
                             for g in range(G)]
    return out


def _job_config(scene, sets) -> dict | None:
    """The job's resolved config, or None when a swept value is invalid: that job then fails
    with its own one-line message while the others run (``--keep-going``)."""
    from ..config import load_config
    from ..errors import InputError

    try:
        return load_config(scene, list(sets))
    except InputError:
        return None


def grid_shape(cfg) -> tuple[int, int]:
    """``(ny, nx)`` of the map the BEM of ``cfg`` solves (a scan: read to know it)."""
    s = cfg["surface"]
    if s["source"] == "gaussian":
        from ..stages._bem import grid_of

        px = int(grid_of(cfg).pixels)
        return px, px
    if s["source"] == "self_affine":
        return int(s["n"]), int(s["n"])
    from ..meso.topography import read_scan

    return tuple(int(v) for v in read_scan(s).h.shape)


def write_plan(plan: dict, directory) -> Path:
    """Write ``directory/plan.json`` atomically (only when its content changed)."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = d / PLAN_FILE
    text = json.dumps(plan, indent=1, sort_keys=False) + "\n"
    if out.is_file() and out.read_text() == text:
        return out
    with atomic_path(out) as tmp:
        tmp.write_text(text)
    return out


def read_plan(directory) -> dict:
    """The plan a sweep wrote into ``directory``.

    Raises
    ------
    InputError
        No ``plan.json`` there (not a sweep directory).
    """
    from ..errors import InputError

    p = Path(directory) / PLAN_FILE
    if not p.is_file():
        raise InputError(f"not a sweep directory (no {PLAN_FILE}; run mmc sweep first)",
                         path=directory)
    return json.loads(p.read_text())
