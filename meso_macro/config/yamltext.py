"""YAML text in and out of the config: the one place that parses YAML for it.

:func:`read_yaml` parses a config file's text and every ``--set`` value; :func:`dump_config`
writes the resolved config that artifacts record.
"""

from __future__ import annotations


def read_yaml(text: str, path=None):
    """The YAML document ``text`` (read from ``path``, the file or ``--set``) as Python
    objects (``yaml.YAMLError`` when malformed; :class:`~meso_macro.errors.ConfigError` naming
    the key and both lines when a mapping repeats a key, :func:`meso_macro.yamlio.safe_load`)."""
    from ..yamlio import safe_load

    return safe_load(text, path)


def dump_config(cfg: dict) -> str:
    """The resolved config as YAML text (what artifacts record; stable key order)."""
    import yaml

    return yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None)
