"""The Markdown rendering of the output table: the generated section of ``docs/outputs.md``
(``python tools/docs_outputs.py`` writes it; a test compares the file with it)."""

from __future__ import annotations

from .tables import ATTRIBUTES, OUTPUTS


def _readers(row) -> str:
    r = list(row.required_by) + [f"{s} (if present)" for s in row.optional_for]
    return ", ".join(r) or "-"


def _when(row) -> str:
    return f" (only when `{row.when}`)" if row.when else ""


def outputs_markdown() -> str:
    """The Markdown section listing every dataset of every stage (``docs/outputs.md``)."""
    lines = []
    for stage, rows in OUTPUTS.items():
        lines += [f"### `{stage}`", "", "| dataset | units | shape | read by | meaning |",
                  "|---|---|---|---|---|"]
        for o in rows:
            shape = f"{o.shape} {o.dtype}".rstrip()
            lines.append(f"| `{o.name}` | {o.units} | {shape} | {_readers(o)} | "
                         f"{o.doc}{_when(o)} |")
        attrs = ATTRIBUTES.get(stage, ())
        if attrs:
            lines += ["", "| attribute | units | read by | meaning |", "|---|---|---|---|"]
            for a in attrs:
                lines.append(f"| `/{a.group.strip('/')}` `{a.name}` | {a.units} | {_readers(a)} | "
                             f"{a.doc}{_when(a)} |")
        lines.append("")
    return "\n".join(lines)
