"""Presets and the precedence that resolves a raw mapping plus overrides into a config.

Order (:func:`resolve`): schema defaults; the file's ``preset:``; the file's values; an
explicit preset (``--preset`` or ``--set preset=...``); the ``--set`` overrides in order.
Every value passes :func:`~.check.check_value` on the way in, and an unknown key is refused
with the nearest valid one suggested.
"""

from __future__ import annotations

import difflib

from ..errors import ConfigError
from .check import check_value, cross_checks
from .schema import SCHEMA
from .walk import default_config
from .yamltext import read_yaml

#: Preset values applied on top of the defaults, before the file.  The measured error and cost
#: of each preset are in docs/accuracy.md.
PRESETS: dict[str, dict] = {
    "default": {},
    "fast": {"nft": {"realizations": 3, "n_u": 101},
             "fem": {"mesh": {"h_contact": 0.4, "r_refine": 2.5, "h_far": 2.5}, "dt": 0.25}},
    "fine": {"nft": {"realizations": 40, "n_u": 401}, "fit": {"substeps": 40},
             "fem": {"mesh": {"r_refine": 4.0, "h_far": 1.0}, "dt": 0.05}},
}


def _suggest(name, options):
    m = difflib.get_close_matches(name, list(options), n=1, cutoff=0.5)
    return f" (did you mean '{m[0]}'?)" if m else ""


def merge(base: dict, new, schema: dict, where, prefix=""):
    """Merge mapping ``new`` into resolved ``base`` checking every key against ``schema``."""
    if not isinstance(new, dict):
        raise ConfigError(f"must be a mapping, got {type(new).__name__}", path=where,
                          key=prefix.rstrip(".") or None)
    for k, v in new.items():
        full = f"{prefix}{k}"
        if not isinstance(k, str) or k not in schema:
            valid = ", ".join(schema)
            raise ConfigError(f"unknown key{_suggest(str(k), schema)}; valid here: {valid}",
                              path=where, key=full)
        sub = schema[k]
        if isinstance(sub, dict):
            merge(base[k], v if v is not None else {}, sub, where, full + ".")
        else:
            base[k] = check_value(v, sub, where, full)


def parse_override(text: str, where="--set"):
    """``"section.key=value"`` -> (["section", "key"], value parsed as YAML)."""
    import yaml

    if "=" not in text:
        raise ConfigError(f"{text!r} must be section.key=value", path=where)
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key:
        raise ConfigError(f"{text!r} must be section.key=value", path=where)
    try:
        value = read_yaml(raw, where) if raw.strip() else None
    except yaml.YAMLError:
        raise ConfigError(f"value {raw!r} is not valid YAML", path=where, key=key) from None
    return key.split("."), value


def _nest(parts, value):
    d = value
    for p in reversed(parts):
        d = {p: d}
    return d


def resolve(raw: dict | None, overrides=(), where=None, preset: str | None = None) -> dict:
    """Resolve a raw mapping (from YAML) plus overrides into a checked config dict.

    Order: schema defaults; a ``preset:`` key in the mapping applies under the mapping's own
    values; then the mapping; then an explicit preset (the ``preset`` argument, i.e. the CLI's
    ``--preset``, or ``--set preset=...``), which wins over the file's values of the keys it
    sets (the user's latest word: ``mmc fem scene.yaml --preset fast`` is fast even when the
    scene file spells out every knob); then the ``--set`` overrides in order.
    """
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise ConfigError("the file must hold a YAML mapping of sections", path=where)
    ov = [(parse_override(o) if isinstance(o, str) else o) for o in overrides]
    explicit = preset
    for parts, value in ov:
        if parts == ["preset"]:
            explicit = value
    if explicit is not None:
        explicit = check_value(explicit, SCHEMA["preset"], "--preset", "preset")
    in_file = check_value(raw.get("preset", "default"), SCHEMA["preset"], where, "preset")
    cfg = default_config()
    merge(cfg, PRESETS[in_file], SCHEMA, "preset " + in_file)
    merge(cfg, raw, SCHEMA, where)
    if explicit is not None:
        merge(cfg, PRESETS[explicit], SCHEMA, "preset " + explicit)
    for parts, value in ov:
        if parts != ["preset"]:
            merge(cfg, _nest(parts, value), SCHEMA, "--set")
    cfg["preset"] = explicit if explicit is not None else in_file
    cross_checks(cfg, where)
    return cfg
