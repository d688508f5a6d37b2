"""bench/ is one package (bench/README.md): every script imports the shared harness as a
module and none loads another by file path."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(p for p in (ROOT / "bench").glob("*.py")
                 if p.name not in ("__init__.py", "harness.py"))


def _imports(path):
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_every_bench_script_imports_the_harness_as_a_module():
    """Each ``bench/<script>.py`` imports ``bench.harness`` (machine info, JSON, timing)."""
    assert SCRIPTS
    missing = [p.name for p in SCRIPTS if "bench.harness" not in _imports(p)]
    assert not missing


def test_no_bench_script_loads_another_by_file_path():
    """No ``importlib.util.spec_from_file_location`` and no ``_load`` helper in bench/."""
    files = sorted((ROOT / "bench").rglob("*.py"))
    offenders = [str(p.relative_to(ROOT)) for p in files
                 if "spec_from_file_location" in p.read_text()
                 or any(n == "_load" or n.startswith("_load.") for n in _imports(p))]
    assert not offenders
