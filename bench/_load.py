"""``bench/<name>.py`` as a module, for bench scripts that reuse another's scenes or helpers
(the bench folder is ``sys.path[0]`` when a script in it runs)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def bench_module(name="fem"):
    """``bench/<name>.py`` loaded as a module named ``bench_<name>``."""
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "bench" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
