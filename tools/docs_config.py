"""Regenerate the config-key table of docs/config.md from the schema (python tools/docs_config.py).

The table between the ``keys:begin`` and ``keys:end`` markers is ``config_doc_markdown()``;
the rest of the file is kept.  tests/test_docs.py checks that the committed file equals this
output.
"""
from pathlib import Path

from meso_macro.config import config_doc_markdown

BEGIN, END = "<!-- keys:begin -->", "<!-- keys:end -->"
DOC = Path(__file__).resolve().parents[1] / "docs" / "config.md"


def render(text: str) -> str:
    """``text`` with the table between the markers replaced by the schema's."""
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + BEGIN + "\n" + config_doc_markdown() + END + tail


if __name__ == "__main__":
    DOC.write_text(render(DOC.read_text()))
