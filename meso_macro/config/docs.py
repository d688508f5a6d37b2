"""Rendering the schema as documentation: the Markdown key table and ``mmc keys``'s text."""

from __future__ import annotations

from .check import range_text
from .walk import all_keys

#: The "allowed" column of kinds without numeric bounds (Markdown).
_ALLOWED = {"bool": "true \\| false", "times": "auto \\| [t_A, t_B, t_C]"}


def _allowed_markdown(k) -> str:
    if k.kind == "choice":
        return " \\| ".join(map(str, k.choices))
    if k.kind in ("float", "int", "floats", "float_or_null", "pairs"):
        return range_text(k)
    if k.kind in ("int_or_all", "int_or_auto"):
        return range_text(k) + " \\| " + k.kind.rsplit("_", 1)[1]
    return _ALLOWED.get(k.kind, "")


def config_doc_markdown() -> str:
    """A Markdown table of every key: name, default, unit, allowed values, meaning."""
    rows = ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for name, k in all_keys():
        d = k.default
        ds = "null" if d is None else (str(d).lower() if isinstance(d, bool) else str(d))
        rows.append(f"| `{name}` | `{ds}` | {k.unit} | {_allowed_markdown(k)} | {k.doc} |")
    return "\n".join(rows) + "\n"


def config_doc_text() -> str:
    """Every key as two plain-text lines (``mmc keys``): name, default, unit, allowed values;
    then the meaning."""
    lines = []
    for name, k in all_keys():
        allowed = ("one of " + ", ".join(map(str, k.choices))) if k.choices else range_text(k)
        lines.append(f"{name:<24} default {k.default!s:<14} [{k.unit}] {allowed}")
        lines.append(f"{'':<24} {k.doc}")
    return "\n".join(lines) + "\n"
