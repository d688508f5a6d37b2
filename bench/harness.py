"""What every bench script shares: the machine's description, JSON output, process memory,
timing, medians and same-run A/B comparisons.  Not a test.

Every script in ``bench/`` imports it as ``from bench import harness`` and is run as a module
from the repository root (``python -m bench.<script>``, bench/README.md).

Notes
-----
Costs.  Wall time with ``time.perf_counter``.  Peak memory of a call is the growth of the
process's resident-set high-water mark over it (Linux: writing 5 to ``/proc/self/clear_refs``
resets ``VmHWM``; then ``VmHWM − VmRSS(before)``), which sees numpy, numba and CHOLMOD
allocations alike; a child process's peak resident set comes from ``os.wait4``
(``ru_maxrss``).  The machine may be shared: :func:`ab` interleaves the variants of a
comparison in one run so that their ratio, not their absolute time, is the result.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: Committed study data (docs/accuracy.md and meso_macro/presets.json are made from it).
RESULTS = ROOT / "bench" / "results"
#: Scratch output of the speed benchmarks and the studies' work files (not committed).
OUT = ROOT / "bench" / "out"


# ---------------------------------------------------------------- the machine
def machine() -> dict:
    """The machine and software of this run: cores, CPU model, memory (GiB), OS, Python and
    the numerics packages' versions and numba's thread count."""
    import numba
    import scipy

    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f
                        if ln.startswith("model name")), cpu)
    except OSError:
        pass
    try:
        mem = round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
    except (ValueError, OSError):
        mem = float("nan")
    return {"nproc": os.cpu_count(), "cpu": cpu, "mem_gib": mem, "host": platform.node(),
            "os": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
            "numba_threads": numba.get_num_threads()}


def utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


# ---------------------------------------------------------------- JSON
#: Lines of a results file are packed up to this width (:func:`dumps`).
WIDTH = 100


def _one(v) -> str:
    return json.dumps(v, ensure_ascii=False, default=_jsonable)


def _pack(items, indent: int, open_: str, close: str) -> str:
    """``items`` (JSON strings) packed into lines of at most :data:`WIDTH` characters."""
    pad = " " * (indent + 1)
    lines, cur = [], ""
    for it in items:
        cand = it if not cur else f"{cur}, {it}"
        if cur and len(pad) + len(cand) + 2 > WIDTH:
            lines.append(cur + ",")
            cur = it
        else:
            cur = cand
    lines.append(cur)
    return open_ + ("\n" + pad).join(lines) + close


def dumps(v, indent: int = 0) -> str:
    """``v`` as JSON: what fits in :data:`WIDTH` on one line, lists and dicts of scalars
    packed line by line, nested containers one item per line."""
    v = _jsonable(v) if isinstance(v, (np.generic, np.ndarray, Path)) else v
    if isinstance(v, tuple):
        v = list(v)
    one = _one(v)
    if not isinstance(v, (dict, list)) or indent + len(one) <= WIDTH:
        return one
    flat = all(not isinstance(x, (dict, list, tuple, np.ndarray))
               for x in (v.values() if isinstance(v, dict) else v))
    if isinstance(v, dict):
        if flat:
            return _pack([f"{_one(str(k))}: {_one(x)}" for k, x in v.items()], indent, "{", "}")
        pad = " " * (indent + 1)
        return "{" + (",\n" + pad).join(
            f"{_one(str(k))}: {dumps(x, indent + len(_one(str(k))) + 3)}"
            for k, x in v.items()) + "}"
    if flat:
        return _pack([_one(x) for x in v], indent, "[", "]")
    pad = " " * (indent + 1)
    return "[" + (",\n" + pad).join(dumps(x, indent + 1) for x in v) + "]"


def write_json(path, data) -> Path:
    """``data`` as JSON at ``path`` (:func:`dumps`), written to a temporary file and renamed
    (a reader never sees half a file).  NaN and infinity are written as JSON ``NaN``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)            # mkstemp's 0600 would outlive the rename
    with os.fdopen(fd, "w") as f:
        f.write(dumps(data) + "\n")
    os.replace(tmp, path)
    return path


def _jsonable(v):
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, Path):
        return str(v)
    raise TypeError(f"not JSON-able: {type(v).__name__}")


def read_json(path):
    return json.loads(Path(path).read_text())


def result_path(study: str) -> Path:
    return RESULTS / f"{study}.json"


def load_result(study: str, default=None):
    """The committed data of ``study`` (bench/results/<study>.json), or ``default``."""
    p = result_path(study)
    return read_json(p) if p.exists() else default


def save_result(study: str, data: dict, quick: bool, wall_s: float, command: str) -> Path:
    """Write a study's data with the run's record (``_run``: command, date, quick, wall
    time, machine) to bench/results/<study>.json."""
    out = dict(data)
    out["_run"] = {"command": command, "date": utc_now(), "quick": bool(quick),
                   "wall_s": wall_s, "machine": machine()}
    return write_json(result_path(study), out)


# ---------------------------------------------------------------- memory
def status_kb(key):
    """A ``/proc/self/status`` field in kB (``VmRSS``, ``VmHWM`` ...), or None."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def reset_peak() -> bool:
    """Reset the resident high-water mark ``VmHWM``; False if not permitted."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def peak_rss_mb() -> float:
    """This process's peak resident set so far (MB, ``getrusage``)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# ---------------------------------------------------------------- timing
def measure(fn, *args, repeat=1, **kwargs):
    """Run ``fn(*args, **kwargs)``; return ``(result, seconds, peak_mb)``.

    Time: the best of ``repeat`` runs (other jobs only slow a run down).  Memory: growth of
    the resident high-water mark over the first run (MB; NaN where it cannot be reset).
    """
    rss0 = status_kb("VmRSS")
    ok = reset_peak()
    t0 = time.perf_counter()
    res = fn(*args, **kwargs)
    best = time.perf_counter() - t0
    hwm = status_kb("VmHWM")
    mem = (hwm - rss0) / 1024.0 if (ok and hwm is not None and rss0 is not None) else float("nan")
    for _ in range(repeat - 1):
        t0 = time.perf_counter()
        res = fn(*args, **kwargs)
        best = min(best, time.perf_counter() - t0)
    return res, best, max(mem, 0.0) if mem == mem else mem


def run_process(argv, cwd=ROOT, env=None, timeout=None):
    """Run a command; return ``(returncode, wall seconds, peak RSS MB, output tail)``.

    The child's peak resident set comes from ``os.wait4``.  Past ``timeout`` seconds the
    child is killed (returncode -9)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as log:
        p = subprocess.Popen(argv, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT,
                             text=True)
        while True:
            pid, status, ru = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if timeout is not None and time.perf_counter() - t0 > timeout:
                p.kill()
                pid, status, ru = os.wait4(p.pid, 0)
                break
            time.sleep(0.05)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        log.seek(0)
        out = log.read()
    return p.returncode, wall, ru.ru_maxrss / 1024.0, out[-2000:]


def median(values) -> float:
    """Median of the finite values (NaN when there is none)."""
    v = [float(x) for x in values if x is not None and np.isfinite(x)]
    return statistics.median(v) if v else float("nan")


def ab(variants: dict, repeat: int = 3) -> dict:
    """Same-run A/B: call every ``variants[name]()`` once per round, interleaved, for
    ``repeat`` rounds; return ``{name: {"times_s", "median_s", "best_s", "ratio"}}`` with
    ``ratio`` the median over the first variant's median."""
    times = {k: [] for k in variants}
    for _ in range(repeat):
        for k, fn in variants.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    first = next(iter(times))
    base = median(times[first])
    return {k: {"times_s": v, "median_s": median(v), "best_s": min(v),
                "ratio": median(v) / base if base else float("nan")} for k, v in times.items()}


# ---------------------------------------------------------------- fits
def slope(x, y) -> float:
    """Least-squares slope of log y against log x over the finite positive points."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    m = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if m.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[m]), np.log(y[m]), 1)[0])


def order(name, x, y, expected, why, knob) -> dict:
    """A fitted convergence-order record: the observed slope beside the expected one."""
    return {"name": name, "knob": knob, "observed": slope(x, y), "expected": expected,
            "why": why}


# ---------------------------------------------------------------- child processes
def child_argv(module: str, *args) -> list:
    """``python -m <module> <args>`` with this interpreter (a bench script as a child)."""
    return [sys.executable, "-m", module, *map(str, args)]


def child_env(src=None, **extra) -> dict:
    """The environment of a child: ``PYTHONPATH`` = ``src`` (a folder holding another
    ``meso_macro`` to measure, e.g. a baseline revision) before this repository, so that
    ``bench`` is always this one's.  Run the child with ``cwd=child_cwd()``: ``python -m``
    puts the working directory first on ``sys.path``."""
    env = dict(os.environ, **{k: str(v) for k, v in extra.items()})
    env["PYTHONPATH"] = os.pathsep.join(([str(src)] if src else []) + [str(ROOT)])
    return env


def child_cwd() -> Path:
    """A working directory without a ``meso_macro`` of its own (bench/out)."""
    OUT.mkdir(parents=True, exist_ok=True)
    return OUT
