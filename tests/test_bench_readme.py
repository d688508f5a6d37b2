"""bench/README.md lists what bench/ holds: every accuracy study of ``STUDIES`` and every
script, and names no script that does not exist."""

import re
from pathlib import Path

from bench.studies import STUDIES

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "bench" / "README.md").read_text(encoding="utf-8")
#: Modules of bench/ that are not scripts of their own (the package, the shared harness).
NOT_SCRIPTS = {"__init__", "harness"}


def _table_first_cells() -> set[str]:
    """The first cell of every Markdown table row of the README, backticks stripped."""
    return set(re.findall(r"^\| `([^`]+)` \|", README, re.M))


def test_every_study_of_STUDIES_has_a_row_in_bench_readme():
    """Every name of ``bench.studies.STUDIES`` is the first cell of a table row (the study
    with what it regenerates)."""
    cells = _table_first_cells()
    assert sorted(set(STUDIES) - cells) == []


def test_every_bench_script_is_listed_in_bench_readme():
    """Every ``bench/<script>.py`` (but the package and the harness) has a row
    ``| `bench.<script>` |``."""
    scripts = {p.stem for p in (ROOT / "bench").glob("*.py")} - NOT_SCRIPTS
    cells = _table_first_cells()
    assert sorted(f"bench.{s}" for s in scripts if f"bench.{s}" not in cells) == []


def test_every_bench_module_the_readme_names_exists():
    """Every ``bench.<name>`` or ``bench.studies.<name>`` the README names is a module of
    bench/ (a file ``bench/<name>.py`` or a package ``bench/<name>/``), and every row's
    first cell is a registered study or such a module."""
    named = set(re.findall(r"\bbench\.([a-z_][\w.]*[a-z_\d])\b", README))
    missing = [n for n in sorted(named)
               if not ((ROOT / "bench" / Path(*n.split("."))).with_suffix(".py").is_file()
                       or (ROOT / "bench" / Path(*n.split("."))).is_dir())]
    assert missing == []
    cells = _table_first_cells()
    strays = [c for c in sorted(cells)
              if c not in STUDIES and not (c.startswith("bench.")
                                           and c.removeprefix("bench.") in named)]
    assert strays == []
