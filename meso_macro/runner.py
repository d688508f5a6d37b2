"""Running one stage: config in, upstream artifacts checked, one artifact published.

:func:`run_stage` is the library entry point of every ``mmc`` stage command (the click
handlers in :mod:`meso_macro.cli` only translate options) and of the tests and benchmarks.
Heavy modules (h5py, the stage's numerics) are imported when a stage runs, not on import.
"""

from __future__ import annotations

import importlib
import json
import time
from pathlib import Path

from .errors import InputError, Interrupted


def check_output(out: Path) -> None:
    """Refuse an output path that is a directory or does not end in ``.h5``/``.hdf5``.

    Raises
    ------
    InputError
        Naming the path and ``-o``.
    """
    if out.exists() and out.is_dir():
        raise InputError("is a directory (expected a file path for the artifact)", path=out,
                         key="-o")
    if out.suffix.lower() not in (".h5", ".hdf5"):
        raise InputError("the artifact path must end in .h5 or .hdf5", path=out, key="-o")


def run_stage(stage: str, config, out, sets=(), preset=None, quiet=False, upstream=None,
              options=None) -> dict:
    """Resolve the config, open the upstream artifacts, run ``stage``, publish ``out``.

    Parameters
    ----------
    stage : {"nft", "fit", "fem", "localize"}
        The module ``meso_macro.stages.<stage>`` (its ``run`` and optional ``finalize``).
    config : path-like
        The scene's YAML config.
    out : path-like
        The artifact to write (atomically: nothing is left there on failure).
    sets : sequence of str
        ``section.key=value`` overrides.
    preset : {"fast", "default", "fine"}, optional
    quiet : bool
        No progress bars.
    upstream : dict of str to path-like, optional
        Upstream artifacts by stage name.
    options : dict, optional
        Keywords passed to the stage's ``run``.

    Returns
    -------
    dict
        The stage's summary (``side_files``: what ``finalize`` wrote).

    Notes
    -----
    Each upstream artifact is opened with its schema checked, refused if it lacks a dataset
    the stage reads (:func:`~meso_macro.artifacts.check_required`, from
    :mod:`meso_macro.outputs`) or belongs to another scene (:func:`~meso_macro.artifacts.check_upstream`) and the lineages combined
    (:func:`~meso_macro.artifacts.check_lineage`) before the stage runs; ``wall_time_s`` and
    ``lineage`` are recorded on the artifact's root.
    """
    from .artifacts import (atomic_artifact, check_lineage, check_required, check_upstream,
                            open_artifact)
    from .config import dump_config, load_config

    out = Path(out)
    check_output(out)
    cfg = load_config(config, sets, preset=preset)
    upstream = upstream or {}
    opened = {}
    try:
        for name, p in upstream.items():
            if Path(p).resolve() == out.resolve():
                raise InputError(f"is also the --{name} input; choose another -o", path=out,
                                 key="-o")
            opened[name] = open_artifact(p, name)
            check_required(opened[name], name, stage, p)
            check_upstream(cfg, opened[name], p)
        lin = check_lineage(opened, upstream)
        mod = importlib.import_module(f"meso_macro.stages.{stage}")
        with atomic_artifact(out, stage, dump_config(cfg), inputs=list(upstream.values())) as h5:
            h5.attrs["lineage"] = json.dumps(lin)
            t0 = time.perf_counter()
            summary = mod.run(cfg, h5, opened, progress=not quiet, **(options or {}))
            h5.attrs["wall_time_s"] = time.perf_counter() - t0
    finally:
        for f in opened.values():
            f.close()
    return _finalize(mod, out, cfg, summary)


def _finalize(mod, out: Path, cfg: dict, summary) -> dict:
    """Run the stage's optional ``finalize(out, cfg)`` (side files) after publication."""
    if hasattr(mod, "finalize"):
        try:
            extra = mod.finalize(out, cfg)
        except KeyboardInterrupt:
            raise Interrupted(f"{out} was written, its side files may be incomplete; rerun "
                              "to rewrite them") from None
        if extra:
            summary = dict(summary or {}, **{"side_files": [str(x) for x in extra]})
    return summary or {}
