"""The one config loader: defaults, types, ranges, units; unknown keys rejected.

A config is a YAML mapping with one section per stage plus the shared ``surface`` and
``material`` sections.  :data:`SCHEMA` (:mod:`.schema`) is the single place where every key is
documented (default, unit, allowed range, meaning); ``mmc keys`` prints it and the generated
key table is made from it (:mod:`.docs`).

:func:`load_config` (:mod:`.load`) resolves a file: fills defaults, applies a preset and
``--set section.key=value`` overrides (YAML-parsed values, nested keys with dots; the
precedence is :func:`resolve`'s, :mod:`.presets`), checks every value (one checker per kind,
:mod:`.check`), rejects unknown keys suggesting the nearest valid one, and makes file paths
absolute (:mod:`.paths`).  The resolved config (plain dict) is what stages consume and what
artifacts record (:func:`dump_config`).
"""

from .check import CHECKERS, check_value, cross_checks, range_text, type_name
from .docs import config_doc_markdown, config_doc_text
from .load import load_config
from .presets import PRESETS, merge, parse_override, resolve
from .schema import SCHEMA, Key
from .walk import all_keys, default_config, path_keys
from .yamltext import dump_config, read_yaml

__all__ = ["SCHEMA", "Key", "PRESETS", "CHECKERS", "all_keys", "default_config", "path_keys",
           "check_value", "cross_checks", "range_text", "type_name", "merge", "parse_override",
           "resolve", "load_config", "read_yaml", "dump_config", "config_doc_markdown",
           "config_doc_text"]
