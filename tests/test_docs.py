"""The documentation stands alone: every reference resolves inside the repository.

Read from the tracked text (``.py``, ``.md``, ``.yaml``, ``.toml``, ``Makefile``, ``Snakefile``,
``.sh``): no file cites a document that is not in the repository (the model is
``docs/model.md``, cited as ``docs/model.md §N[.M]``, and every cited section is a heading
there), no file names a path outside the repository, every repository path a file names
exists, every Markdown link resolves, the key table of docs/config.md is the schema's, and
the README is a short path whose Layout list is the tree.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Directories never scanned: caches, environments, run outputs.
SKIP_DIRS = {".git", ".venv", "venv", "results", "__pycache__", ".pytest_cache", "build", "dist",
             "node_modules"}
#: Generated at run time, so named before they exist.
RUN_OUTPUTS = ("bench/out/",)
SUFFIXES = {".py", ".md", ".yaml", ".yml", ".toml", ".sh", ".cfg"}
NAMES = {"Makefile", "Snakefile"}
#: Files that must spell the patterns they look for (this test; the rewriting tool).
EXEMPT = {"tests/test_docs.py", "tools/fix_refs.py"}
TOP_DIRS = ("docs", "tools", "bench", "tests", "configs", "meso_macro", "data", "profiles",
            "workflow")
EXTENSIONS = ("md", "py", "yaml", "yml", "json", "png", "toml", "sh", "txt", "csv", "plu",
              "frt", "al3d", "x3p")


def _text_files():
    """``(relative posix path, text)`` of every scanned file under the repository."""
    out = []
    for dirpath, dirnames, filenames in os.walk(ROOT):
        rel_dir = Path(dirpath).relative_to(ROOT)
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS and not d.endswith(".egg-info")
                       and (rel_dir / d).as_posix() + "/" not in RUN_OUTPUTS]
        for name in filenames:
            p = Path(dirpath) / name
            if p.suffix in SUFFIXES or name in NAMES:
                rel = p.relative_to(ROOT).as_posix()
                out.append((rel, p.read_text(encoding="utf-8", errors="replace")))
    return out


FILES = _text_files()


def _hits(pattern, exempt=EXEMPT):
    """``file:line: match`` of every match of ``pattern`` outside the exempt files."""
    rx = re.compile(pattern)
    found = []
    for rel, text in FILES:
        if rel in exempt:
            continue
        for m in rx.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            found.append((rel, line, m))
    return found


def test_the_scan_covers_the_package_the_docs_and_the_tests():
    """The scan reads the sources it is meant to guard (else every check below passes
    vacuously)."""
    names = {rel for rel, _ in FILES}
    assert {"README.md", "docs/model.md", "meso_macro/meso/kernel.py", "Makefile",
            "tests/test_docs.py", "configs/quick.yaml"} <= names
    assert len(names) > 100


def test_no_file_cites_a_model_or_interface_document_that_is_not_in_the_repository():
    """``spec §N`` and a bare ``model.md``/``interface.md``/``environment.md`` name documents
    outside the repository; a Markdown file under docs/ may say ``model.md`` (its sibling)."""
    bad = [f"{r}:{n}: {m.group(0)}" for r, n, m in _hits(r"\bspec §")]
    rx = r"(?<![\w/.-])((?:[\w.-]+/)*)(model|interface|environment)\.md\b"
    for rel, line, m in _hits(rx):
        target = m.group(1) + m.group(2) + ".md"
        here = (ROOT / rel).parent / target
        if not ((ROOT / target).is_file() or (rel.endswith(".md") and here.is_file())):
            bad.append(f"{rel}:{line}: {m.group(0)}")
    assert not bad, "cite docs/model.md §N (or docs/outputs.md):\n" + "\n".join(bad)


def test_no_file_names_a_path_outside_the_repository():
    """No absolute path of a machine (``/work/``, ``/root/``, ``/home/``, ``/Users/``,
    ``/mnt/``) and no ``../shared``: a clone elsewhere must run and test unchanged."""
    rx = r"(?<![\w.$~-])(?:/(?:work|root|home|Users|mnt)/[\w.-]|\.\./shared\b)"
    bad = [f"{r}:{n}: {m.group(0)}" for r, n, m in _hits(rx)]
    assert not bad, "paths outside the repository:\n" + "\n".join(bad)


def test_every_repository_path_a_file_names_exists():
    """A path such as ``docs/outputs.md`` or ``bench/fem.py`` named in any scanned file is a
    file (or folder) of the repository (run outputs under bench/out/ and placeholders such as
    ``profiles/NAME/config.yaml`` or ``configs/my-scene.yaml``, excepted)."""
    rx = (r"(?<![\w/.$<-])((?:" + "|".join(TOP_DIRS) + r")/(?:[\w.-]+/)*[\w-][\w.-]*\.(?:"
          + "|".join(EXTENSIONS) + r"))\b")
    bad = []
    for rel, line, m in _hits(rx, exempt=set()):
        path = m.group(1)
        if path.startswith(RUN_OUTPUTS) or any(s.isupper() or s.startswith(("my-", "my_"))
                                               for s in path.split("/")):
            continue
        if not (ROOT / path).exists():
            bad.append(f"{rel}:{line}: {path}")
    assert not bad, "named but not in the repository:\n" + "\n".join(bad)


def test_every_markdown_link_resolves_to_a_file_of_the_repository():
    """``[text](target)`` and ``![alt](image)`` in every Markdown file: a relative target
    (anchor stripped) exists relative to that file."""
    rx = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
    bad = []
    for rel, text in FILES:
        if not rel.endswith(".md"):
            continue
        for m in rx.finditer(text):
            target = m.group(1).split("#", 1)[0]
            if not target or re.match(r"^[a-z]+:", target):
                continue
            if not ((ROOT / rel).parent / target).exists():
                bad.append(f"{rel}: {m.group(1)}")
    assert not bad, "broken links:\n" + "\n".join(bad)


def _model_sections():
    text = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    return {m.group(1) for m in re.finditer(r"^#{2,4} (\d+(?:\.\d+)*)\.?\s", text, re.M)}


def test_docs_model_numbers_its_sections_for_citation():
    """docs/model.md has the numbered stage sections §1–§5, each with numbered subsections
    (``## N. Title``, ``### N.M Title``), in order."""
    secs = _model_sections()
    assert {"1", "2", "3", "4", "5"} <= secs
    for top in ("1", "2", "3", "4", "5"):
        assert f"{top}.1" in secs, f"§{top} has no §{top}.1"
    text = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    order = [tuple(int(x) for x in m.group(1).split("."))
             for m in re.finditer(r"^#{2,4} (\d+(?:\.\d+)*)\.?\s", text, re.M)]
    assert order == sorted(order), "sections out of order"


def test_every_cited_model_section_is_a_heading_of_docs_model():
    """Every ``docs/model.md §N[.M]`` (and the ``§…`` that follow it in one list, ``§1, §5``)
    anywhere, and every ``§N.M`` inside docs/model.md, names a heading there."""
    secs = _model_sections()
    cites = []
    rx = r"docs/model\.md((?:\s*(?:,|and|or|to|–|-)?\s*§\s?\d+(?:\.\d+)*)+)"
    for rel, line, m in _hits(rx, exempt=set()):
        cites += [(rel, line, s) for s in re.findall(r"§\s?(\d+(?:\.\d+)*)", m.group(1))]
    model = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    for m in re.finditer(r"§(\d+(?:\.\d+)*)", model):
        cites.append(("docs/model.md", model.count("\n", 0, m.start()) + 1, m.group(1)))
    assert len(cites) > 20
    bad = [f"{r}:{n}: §{s}" for r, n, s in cites if s not in secs]
    assert not bad, "no such section in docs/model.md:\n" + "\n".join(bad)


def _load_tool(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_config_key_table_of_docs_config_is_the_schema():
    """docs/config.md's table is generated from the schema by tools/docs_config.py: the
    committed file equals the tool's output (run ``python tools/docs_config.py`` after a key
    changes), and every key of the schema is a row."""
    from meso_macro.config import all_keys

    tool = _load_tool("docs_config")
    text = tool.DOC.read_text(encoding="utf-8")
    assert text == tool.render(text), "run: python tools/docs_config.py"
    for name, _ in all_keys():
        assert f"| `{name}` |" in text


def _layout():
    """``(top-level entries, meso_macro entries)`` of the README's Layout block, in order."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("<!-- layout:begin -->", 1)[1].split("<!-- layout:end -->", 1)[0]
    top, pkg = [], []
    for line in block.splitlines():
        m = re.match(r"^( *)([\w.-]+/?)(?:\s{2,}|$)", line)
        if not m or line.startswith("```"):
            continue
        indent, name = len(m.group(1)), m.group(2)
        if indent == 0:
            top.append(name)
        elif indent == 2:
            pkg.append(name)
    return top, pkg


def _tracked_top_dirs():
    """Top-level directories holding tracked files (git), else those on disk."""
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
        dirs = {p.split("/", 1)[0] for p in out if "/" in p}
    except (OSError, subprocess.CalledProcessError):
        dirs = {p.name for p in ROOT.iterdir() if p.is_dir() and p.name not in SKIP_DIRS}
    return {d for d in dirs if not d.startswith(".")}


def test_the_readme_layout_lists_every_directory_and_module_once():
    """The Layout block of README.md lists every top-level directory and every package and
    public module of ``meso_macro/`` exactly once (private ``_*.py`` helpers may be left
    out), and nothing that does not exist."""
    top, pkg = _layout()
    assert len(top) == len(set(top)), f"listed twice: {sorted(n for n in top if top.count(n) > 1)}"
    assert len(pkg) == len(set(pkg)), f"listed twice: {sorted(n for n in pkg if pkg.count(n) > 1)}"
    want_top = {d + "/" for d in _tracked_top_dirs()}
    assert set(top) == want_top, f"missing {want_top - set(top)}, extra {set(top) - want_top}"
    base = ROOT / "meso_macro"
    want_pkg = {p.name + "/" for p in base.iterdir() if (p / "__init__.py").is_file()}
    want_pkg |= {p.name for p in base.glob("*.py") if not p.name.startswith("_")}
    listed = set(pkg)
    assert want_pkg <= listed, f"not listed: {sorted(want_pkg - listed)}"
    missing = [n for n in listed if not (base / n.rstrip("/")).exists()]
    assert not missing, f"listed but absent: {missing}"


def test_the_readme_is_a_short_path_that_links_every_document():
    """README.md: at most 150 lines; links the model, outputs, config, accuracy, surfaces,
    sweeps, performance, BEM and reliability documents; has a Reliability section pointing at
    docs/reliability.md; shows one committed figure, kept small (< 150 kB)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 150
    for doc in ("model", "outputs", "config", "accuracy", "surfaces", "sweeps", "performance",
                "bem", "reliability"):
        assert f"](docs/{doc}.md)" in text, doc
    rel = text.split("## Reliability", 1)
    assert len(rel) == 2 and "docs/reliability.md" in rel[1].split("\n## ", 1)[0]
    images = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert len(images) == 1
    png = ROOT / images[0]
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size < 150_000


@pytest.mark.parametrize("doc, must", [
    ("sweeps", ("mmc sweep", "profiles/slurm/config.yaml", "summary.csv", "make paper")),
    ("surfaces", ("surface.source", "surface.detrend", "data/topography/", "Nayak")),
    ("performance", ("MMC_THREADS", "threadpool_limits", "CHOLMOD", "cache=True")),
    ("config", ("mmc keys", "--set", "fit.sliding", "localize.mode", "<!-- keys:begin -->")),
])
def test_the_topics_moved_out_of_the_readme_have_their_documents(doc, must):
    """Each topic cut from the README lives in its docs/ page: a titled page that holds the
    topic's commands and keys."""
    text = (ROOT / "docs" / f"{doc}.md").read_text(encoding="utf-8")
    assert text.startswith("# ")
    missing = [m for m in must if m not in text]
    assert not missing, f"docs/{doc}.md lacks {missing}"
