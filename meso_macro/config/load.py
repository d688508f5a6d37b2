"""Reading a config file: the text, its YAML, the precedence and the paths."""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from .paths import absolute_paths, relative_to
from .presets import resolve
from .yamltext import read_yaml


def load_config(path, overrides=(), preset: str | None = None) -> dict:
    """Read a YAML config file and resolve it (see :func:`~.presets.resolve`).

    Raises
    ------
    ConfigError
        Missing or unreadable file, malformed YAML, an unknown key, a value of the wrong type
        or out of range.  The message is one line naming the file and the key.
    """
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ConfigError("no such config file", path=p)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"cannot read: {e.__class__.__name__}", path=p) from None
    try:
        raw = read_yaml(text, p)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        prob = getattr(e, "problem", None) or "syntax error"
        raise ConfigError(f"malformed YAML{at}: {prob}", path=p) from None
    cfg = resolve(relative_to(raw, p.parent), overrides, where=p, preset=preset)
    return absolute_paths(cfg)
