"""The documents state what is true of this code, not of an older one.

README.md, every page of docs/, the package's docstrings and comments and the configs'
comments name no commit (a hexadecimal word of 7–40 digits that git resolves to a commit of
this repository; without git, any such word mixing digits and letters), no issue of a tracker
the repository does not ship (``issue 22``, ``issue #10``, ``(issue``, ``#22``) and no
machine load (``load 1.7–1.9``, ``load average 11.6``). History belongs in CHANGELOG.md,
which is not scanned; docs/decisions.md is, since it explains choices, not revisions.
"""

from __future__ import annotations

import ast
import io
import re
import shutil
import subprocess
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: A hexadecimal word of 7–40 digits, not part of a longer word, a number (``2.2e-16``'s
#: mantissa digits), a colour (``#1f77b4``) or a longer digest (a SHA-256 is 64 digits).
HEX = re.compile(r"(?<![\w.#+-])[0-9a-f]{7,40}(?![\w.])")
#: An issue of a tracker: ``issue 22``, ``issues 3, 4``, ``issue #10``, ``(issue``,
#: ``the issue's``, or a bare ``#22`` (not a Markdown heading, an HTML entity or a URL anchor).
ISSUE = re.compile(r"\bissues?\s*#?\d+|\(issue\b|\bissue's|(?<![\w&/#])#\d{1,4}\b",
                   re.IGNORECASE)
#: A machine load: ``load 1.7–1.9``, ``load average 11.6``, ``loads 4-5``; not a mechanical
#: load with its unit (``load 1.5 N``, ``load 0.3 MPa``).
LOAD = re.compile(r"\bloads?(?:\s+average)?\s+(?:of\s+)?\d[\d.]*(?:\s*[–-]\s*\d[\d.]*)?"
                  r"(?![\d.]*\s*(?:N|mN|kN|MPa|kPa|Pa)\b)", re.IGNORECASE)


def _markdown():
    """``(relative path, text)`` of README.md and every Markdown page of docs/."""
    paths = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    return [(p.relative_to(ROOT).as_posix(), p.read_text(encoding="utf-8")) for p in paths]


def _python_prose(path: Path) -> str:
    """The docstrings and comments of one module, one per line group (code left out)."""
    src = path.read_text(encoding="utf-8")
    parts = []
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                parts.append(doc)
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.COMMENT:
            parts.append(tok.string)
    return "\n".join(parts)


def _yaml_comments(path: Path) -> str:
    """The comments of one YAML file (from ``#`` to the end of the line)."""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if "#" in line:
            out.append(line.split("#", 1)[1])
    return "\n".join(out)


def _sources():
    """``(relative path, prose)`` of everything the rules apply to."""
    out = _markdown()
    for p in sorted((ROOT / "meso_macro").rglob("*.py")):
        if "__pycache__" not in p.parts:
            out.append((p.relative_to(ROOT).as_posix(), _python_prose(p)))
    for p in sorted((ROOT / "configs").rglob("*.yaml")):
        out.append((p.relative_to(ROOT).as_posix(), _yaml_comments(p)))
    return out


SOURCES = _sources()


def _hits(rx, text):
    """``line: match`` of every match of ``rx`` in ``text``."""
    return [(text.count("\n", 0, m.start()) + 1, m.group(0)) for m in rx.finditer(text)]


def _commits(words):
    """The words among ``words`` that git resolves to a commit of this repository, or None
    when git or the repository is not available."""
    if not words or shutil.which("git") is None or not (ROOT / ".git").exists():
        return None
    query = "".join(f"{w}^{{commit}}\n" for w in words)
    try:
        out = subprocess.run(["git", "cat-file", "--batch-check"], cwd=ROOT, input=query,
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    lines = out.splitlines()
    # a resolved name prints "<sha> commit <size>"; an unknown one "<name> missing"
    return {w for w, line in zip(words, lines) if line.split()[1:2] == ["commit"]}


def test_the_scan_reads_the_readme_the_docs_the_package_and_the_configs():
    """The rules below read what a newcomer reads (else they pass vacuously): README.md,
    docs/model.md, the runner's docstrings and a scene's comments are among the sources."""
    names = {rel for rel, _ in SOURCES}
    assert {"README.md", "docs/model.md", "docs/decisions.md", "meso_macro/runner.py",
            "configs/quick.yaml"} <= names
    runner = dict(SOURCES)["meso_macro/runner.py"]
    assert "run_stage" in runner or "stage" in runner


def test_the_patterns_catch_history_and_leave_physics_alone():
    """Each pattern matches the phrasing it forbids and not its look-alikes: a hash but not a
    float's digits, a colour or a SHA-256; an issue number but not a Markdown heading; a
    machine load but not a mechanical one with its unit."""
    assert HEX.findall("the code before (5d06f04) took") == ["5d06f04"]
    assert not HEX.findall("eps 2.220446049250313e-16, colour #1f77b4")
    assert not HEX.findall("sha256 " + "0123456789abcdef" * 4)
    assert ISSUE.findall("Target (issue 22)") and ISSUE.findall("see #22.")
    assert ISSUE.findall("over the issue's 10 %")
    assert not ISSUE.findall("## 6.3 The Tresca problem; &#8212; x.html#22")
    assert LOAD.findall("measured at load 1.7–1.9") and LOAD.findall("load average 11.6")
    assert not LOAD.findall("a normal load 1.5 N, a load 0.3 MPa, the load steps")


@pytest.mark.parametrize("name, rx", [("issue number", ISSUE), ("machine load", LOAD)])
def test_no_document_docstring_or_config_comment_cites_an_issue_or_a_machine_load(name, rx):
    """Every number in the prose is a property of this code with the command that
    regenerates it; an issue number or the load of the machine a figure was taken on is
    neither, so none appears."""
    bad = [f"{rel}:{line}: {m}" for rel, text in SOURCES for line, m in _hits(rx, text)]
    assert not bad, f"{name}s (history goes to CHANGELOG.md):\n" + "\n".join(bad)


def test_no_document_docstring_or_config_comment_names_a_commit():
    """No hexadecimal word that is a commit of this repository (git's ``<word>^{commit}``
    resolves); without git, no hexadecimal word of 7–40 digits that mixes digits and
    letters."""
    found = [(rel, line, m) for rel, text in SOURCES for line, m in _hits(HEX, text)
             if re.search(r"\d", m) and re.search(r"[a-f]", m)]
    commits = _commits(sorted({m for _, _, m in found}))
    bad = [f"{rel}:{line}: {m}" for rel, line, m in found if commits is None or m in commits]
    assert not bad, "commit hashes (history goes to CHANGELOG.md):\n" + "\n".join(bad)
