"""The record a stage module publishes as ``STAGE``: what :func:`meso_macro.runner.run_stage`
calls.

``run(cfg, out, upstream, bars, **options) -> dict``: ``cfg`` the resolved config
(:func:`meso_macro.config.load_config`), ``out`` the open temporary artifact (root attributes
already written; datasets go in with :func:`meso_macro.artifacts.write`), ``upstream`` the open
upstream artifacts by stage name, ``bars`` the progress-bar factory
(:class:`meso_macro.progress.Bars`); ``options`` are the stage's own keywords (``nft``:
``part``, ``merge``; ``fem``: ``output``, ``resume``).  It returns a short JSON-able summary
the CLI prints.  Bad input raises :class:`meso_macro.errors.InputError`; a numerical failure
:class:`~meso_macro.errors.NumericalError`.

``finalize(out_path, cfg) -> list of paths``, when present, runs after the artifact is
published and writes side files (XDMF).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from ..progress import Bars


class Run(Protocol):
    """A stage's ``run``: writes the artifact ``out``, returns the summary."""

    def __call__(self, cfg: dict, out, upstream: dict, bars: Bars, **options) -> dict: ...


class Finalize(Protocol):
    """A stage's ``finalize``: the side files written beside the published artifact."""

    def __call__(self, out_path: Path, cfg: dict) -> Sequence: ...


@dataclass(frozen=True)
class Stage:
    """One ``mmc`` stage.

    Parameters
    ----------
    name : str
        The subcommand and the artifact's ``stage`` attribute.
    run : callable
        ``run(cfg, out, upstream, bars, **options) -> dict`` (module docstring).
    upstream : tuple of str
        The upstream artifacts it may read, by stage name (optional ones included).
    finalize : callable, optional
        ``finalize(out_path, cfg) -> paths`` of the side files written after publication.
    """

    name: str
    run: Run
    upstream: tuple[str, ...] = ()
    finalize: Finalize | None = None
