"""Walks of the schema: every dotted key, the default config, the keys holding file paths."""

from __future__ import annotations

import copy

from .schema import SCHEMA, Key


def _walk(schema, prefix=""):
    for k, v in schema.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from _walk(v, name + ".")
        else:
            yield name, v


def all_keys() -> list[tuple[str, Key]]:
    """Every (dotted name, Key) of the schema, in documentation order."""
    return list(_walk(SCHEMA))


def default_config() -> dict:
    """The fully resolved default config (a fresh deep copy)."""

    def build(schema):
        return {k: build(v) if isinstance(v, dict) else copy.deepcopy(v.default)
                for k, v in schema.items()}

    return build(SCHEMA)


def path_keys() -> list[list[str]]:
    """The dotted names, split at the dots, of every key of kind ``path``."""
    return [name.split(".") for name, k in all_keys() if k.kind == "path"]
