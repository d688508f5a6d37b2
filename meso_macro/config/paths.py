"""Path rewriting of the config's ``path`` keys: relative to the config file, then absolute."""

from __future__ import annotations

import copy
from pathlib import Path

from .walk import path_keys


def relative_to(raw, folder: Path):
    """``raw`` with its relative ``path`` values taken relative to ``folder`` (the config
    file's); ``--set`` values stay relative to the working directory."""
    if not isinstance(raw, dict):
        return raw
    raw = copy.deepcopy(raw)
    for parts in path_keys():
        sec = raw
        for q in parts[:-1]:
            sec = sec.get(q) if isinstance(sec, dict) else None
        v = sec.get(parts[-1]) if isinstance(sec, dict) else None
        if isinstance(v, str) and v.strip() and not Path(v).expanduser().is_absolute():
            sec[parts[-1]] = str(folder / v)
    return raw


def absolute_paths(cfg: dict) -> dict:
    """Every ``path`` value made absolute, so that artifacts record where it was read."""
    for parts in path_keys():
        sec = cfg
        for q in parts[:-1]:
            sec = sec[q]
        if sec[parts[-1]]:
            sec[parts[-1]] = str(Path(sec[parts[-1]]).expanduser().resolve())
    return cfg
