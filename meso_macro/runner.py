"""Running one stage: config in, upstream artifacts checked, one artifact published.

:func:`run_stage` is the library entry point of every ``mmc`` stage command (the click
handlers in :mod:`meso_macro.cli` only translate options) and of the tests and benchmarks.
The stage is looked up in :data:`meso_macro.stages.STAGES` (its
:class:`~meso_macro.stages.contract.Stage` record); its progress bars come from a
:class:`~meso_macro.progress.Bars` factory.  Heavy modules (h5py, the stage's numerics) are
imported when a stage runs, not on import.
"""

from __future__ import annotations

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


def stage_record(stage: str, upstream=()):
    """The :class:`~meso_macro.stages.contract.Stage` named ``stage`` in
    :data:`meso_macro.stages.STAGES`, checked to read every artifact named in ``upstream``.

    Raises
    ------
    InputError
        An unknown stage, or an upstream name the stage does not read (naming ``--<name>``
        and the allowed ones).
    """
    from .stages import STAGES

    if stage not in STAGES:
        raise InputError(f"{stage!r} is not a stage; allowed: {', '.join(STAGES)}", key="stage")
    st = STAGES[stage]
    for name in upstream:
        if name not in st.upstream:
            raise InputError(f"{stage} reads no {name} artifact; allowed: "
                             f"{', '.join('--' + n for n in st.upstream) or 'none'}",
                             key=f"--{name}")
    return st


def run_stage(stage: str, config, out, sets=(), preset=None, upstream=None, options=None,
              bars=None) -> dict:
    """Resolve the config, open the upstream artifacts, run ``stage``, publish ``out``.

    Parameters
    ----------
    stage : {"nft", "fit", "fem", "localize"}
        A key of :data:`meso_macro.stages.STAGES`.
    config : path-like
        The scene's YAML config.
    out : path-like
        The artifact to write (atomically: nothing is left there on failure).
    sets : sequence of str
        ``section.key=value`` overrides.
    preset : {"fast", "default", "fine"}, optional
    upstream : dict of str to path-like, optional
        Upstream artifacts by stage name, among the stage's ``upstream``.
    options : dict, optional
        Keywords passed to the stage's ``run``.
    bars : meso_macro.progress.Bars, optional
        The progress-bar factory handed to the stage; default ``TqdmBars()`` (bars on
        stderr), :data:`meso_macro.progress.QUIET` for none.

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
    from .progress import TqdmBars

    upstream = upstream or {}
    st = stage_record(stage, upstream)
    out = Path(out)
    check_output(out)
    cfg = load_config(config, sets, preset=preset)
    bars = TqdmBars() if bars is None else bars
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
        with atomic_artifact(out, stage, dump_config(cfg), inputs=list(upstream.values())) as h5:
            h5.attrs["lineage"] = json.dumps(lin)
            t0 = time.perf_counter()
            summary = st.run(cfg, h5, opened, bars, **(options or {}))
            h5.attrs["wall_time_s"] = time.perf_counter() - t0
    finally:
        for f in opened.values():
            f.close()
    return _finalize(st, out, cfg, summary)


def _finalize(st, out: Path, cfg: dict, summary) -> dict:
    """Run the stage's optional ``finalize(out, cfg)`` (side files) after publication."""
    if st.finalize is not None:
        try:
            extra = st.finalize(out, cfg)
        except KeyboardInterrupt:
            raise Interrupted(f"{out} was written, its side files may be incomplete; rerun "
                              "to rewrite them") from None
        if extra:
            summary = dict(summary or {}, **{"side_files": [str(x) for x in extra]})
    return summary or {}
