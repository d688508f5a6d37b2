"""The package points numba at a cache folder keyed by its source tree (meso_macro/__init__.py):
a kernel that calls a changed function of another module never runs stale machine code."""

import os
import subprocess
import sys

CHILD = "import meso_macro, os; print(os.environ.get('NUMBA_CACHE_DIR'))"


def _child(env):
    return subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                          text=True, check=True).stdout.strip()


def test_the_numba_cache_folder_is_keyed_by_the_source_tree(tmp_path):
    """Without NUMBA_CACHE_DIR the folder is <XDG_CACHE_HOME>/meso_macro/numba-<digest>, the
    same for two imports of the same tree; the digest is of every module's name, mtime and
    size, so it is the one the package computes now."""
    import meso_macro

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    a, b = _child(env), _child(env)
    assert a == b
    assert a.startswith(str(tmp_path / "meso_macro" / "numba-"))
    assert os.path.isdir(a)
    old = os.environ.get("XDG_CACHE_HOME")
    try:
        os.environ["XDG_CACHE_HOME"] = str(tmp_path)
        assert meso_macro._numba_cache_dir() == a
    finally:
        if old is None:
            os.environ.pop("XDG_CACHE_HOME")
        else:
            os.environ["XDG_CACHE_HOME"] = old


def test_an_explicit_numba_cache_dir_is_kept(tmp_path):
    """NUMBA_CACHE_DIR set by the user wins."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "mine"))
    assert _child(env) == str(tmp_path / "mine")
