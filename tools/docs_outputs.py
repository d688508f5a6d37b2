"""Regenerate the dataset tables of docs/outputs.md from meso_macro/outputs/tables.py
(python tools/docs_outputs.py)."""
from pathlib import Path

from meso_macro.outputs import outputs_markdown

BEGIN, END = "<!-- outputs:begin -->", "<!-- outputs:end -->"
doc = Path(__file__).resolve().parents[1] / "docs" / "outputs.md"
text = doc.read_text()
head, rest = text.split(BEGIN, 1)
_, tail = rest.split(END, 1)
doc.write_text(head + BEGIN + "\n" + outputs_markdown() + END + tail)
