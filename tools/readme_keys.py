"""Regenerate the config-key table in README.md from the schema (python tools/readme_keys.py)."""
from pathlib import Path

from meso_macro.config import config_doc_markdown

BEGIN, END = "<!-- keys:begin -->", "<!-- keys:end -->"
readme = Path(__file__).resolve().parents[1] / "README.md"
text = readme.read_text()
head, rest = text.split(BEGIN, 1)
_, tail = rest.split(END, 1)
readme.write_text(head + BEGIN + "\n" + config_doc_markdown() + END + tail)
