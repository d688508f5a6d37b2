"""meso_macro (``mmc``): meso-macro coupled analysis of rough rubber friction.

Stages: ``nft`` (mesoscale numerical friction test), ``fit`` (subloading-friction
identification), ``fem`` (macroscale hemisphere FE), ``localize`` (mesoscale model driven by
FE contact histories).  Units everywhere: mm, N, s, MPa.
"""

import os

__version__ = "0.1.0"

#: The OpenMP threads of numba's parallel regions sleep at the barriers instead of spinning
#: (unless the environment says otherwise): a BEM CG iteration runs a few regions of ~1 ms,
#: and on a machine busier than its cores a spinning thread takes the core from the thread
#: that has work (5-15 times slower kernels).  libgomp reads it when it loads, at the first
#: parallel region of any kernel (GW's included), so it is set when the package is imported.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def _numba_cache_dir() -> str:
    """A numba cache folder of this source tree: ``~/.cache/meso_macro/numba-<sha>``.

    numba checks a cached kernel against its own file's time stamp only, so a kernel that
    inlines or calls a function of another, changed module would run its old machine code.
    Keying the folder by a digest of every module's source (mtime and size, read from the file
    system in ~1 ms) makes any change of the package start from a fresh cache.  An explicit
    ``NUMBA_CACHE_DIR`` is kept; a folder that cannot be made leaves numba's default.
    """
    import hashlib
    from pathlib import Path

    root = Path(__file__).parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        st = p.stat()
        h.update(f"{p.relative_to(root)}:{st.st_mtime_ns}:{st.st_size};".encode())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return str(base / "meso_macro" / f"numba-{h.hexdigest()[:16]}")


def _set_numba_cache_dir() -> None:
    """Point numba at :func:`_numba_cache_dir` if it can be made (else numba's default)."""
    from pathlib import Path

    path = Path(_numba_cache_dir())
    try:
        fresh = not path.exists()
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    if fresh:                         # keep the KEEP_CACHES most recently used trees' caches
        _prune(path.parent)


#: Numba cache folders kept beside the current one; older ones unused for a day are removed.
KEEP_CACHES = 4


def _prune(folder) -> None:
    import shutil
    import time

    try:
        old = sorted(folder.glob("numba-*"), key=lambda p: p.stat().st_mtime, reverse=True)
        stale = [p for p in old[KEEP_CACHES:] if time.time() - p.stat().st_mtime > 86400]
    except OSError:
        return
    for p in stale:
        shutil.rmtree(p, ignore_errors=True)


if "NUMBA_CACHE_DIR" not in os.environ:
    _set_numba_cache_dir()
