"""What every bench script shares: the machine's description, JSON output, process memory,
timing, medians, child processes and command lines.  Not a test.

Every script in ``bench/`` imports it as ``from bench import harness`` and is run as a module
from the repository root (``python -m bench.<script>``, bench/README.md).

Notes
-----
Costs.  Wall time with ``time.perf_counter``.  Peak memory of a call is the growth of the
process's resident-set high-water mark over it (Linux: writing 5 to ``/proc/self/clear_refs``
resets ``VmHWM``; then ``VmHWM − VmRSS(before)``), which sees numpy, numba and CHOLMOD
allocations alike; a child process's peak resident set comes from ``os.wait4``
(``ru_maxrss``).  The machine may be shared: the scripts interleave the variants of a
comparison in one run so that their ratio, not their absolute time, is the result.
"""

from __future__ import annotations

import argparse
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


def _pack(items, indent: int, col: int, open_: str, close: str) -> str:
    """``items`` (JSON strings) packed into lines of at most :data:`WIDTH` characters, the
    first line from column ``col``, the others indented by ``indent + 1``."""
    pad = " " * (indent + 1)
    lines, cur, start = [], "", col + 1
    for it in items:
        cand = it if not cur else f"{cur}, {it}"
        if cur and start + len(cand) + 2 > WIDTH:
            lines.append(cur + ",")
            cur, start = it, len(pad)
        else:
            cur = cand
    lines.append(cur)
    return open_ + ("\n" + pad).join(lines) + close


def dumps(v, indent: int = 0, col: int | None = None) -> str:
    """``v`` as JSON, starting at column ``col`` (default ``indent``), its further lines
    indented by ``indent + 1``: what fits in :data:`WIDTH` on one line; lists and dicts whose
    items each fit on a line packed line by line, the others one item per line (a dict's
    values one more step in)."""
    col = indent if col is None else col
    v = _jsonable(v) if isinstance(v, (np.generic, np.ndarray, Path)) else v
    if isinstance(v, tuple):
        v = list(v)
    one = _one(v)
    if not isinstance(v, (dict, list)) or col + len(one) <= WIDTH:
        return one
    d = isinstance(v, dict)
    vals = list(v.values()) if d else v
    items = [f"{_one(str(k))}: {_one(x)}" for k, x in v.items()] if d else [_one(x) for x in v]
    if all(not isinstance(x, (dict, list, tuple, np.ndarray)) or indent + 3 + len(it) <= WIDTH
           for x, it in zip(vals, items)):
        return _pack(items, indent, col, *("{}" if d else "[]"))
    pad = ",\n" + " " * (indent + 1)
    if d:
        keys = [f"{_one(str(k))}: " for k in v]
        return "{" + pad.join(k + dumps(x, indent + 2, (col if i == 0 else indent) + 1 + len(k))
                              for i, (k, x) in enumerate(zip(keys, vals))) + "}"
    return "[" + pad.join(dumps(x, indent + 1, (col if i == 0 else indent) + 1)
                          for i, x in enumerate(v)) + "]"


#: Significant digits of a float in a results file (:func:`write_json`).
DIGITS = 6


def rounded(v):
    """``v`` with every finite non-zero float (numpy's too) rounded to :data:`DIGITS`
    significant digits (:func:`_round`), through dicts, lists and tuples; ints, bools,
    strings, NaN and infinity as they are."""
    if isinstance(v, dict):
        return {k: rounded(x) for k, x in v.items()}
    if isinstance(v, np.ndarray):
        return rounded(v.tolist())
    if isinstance(v, (list, tuple)):
        return [rounded(x) for x in v]
    if isinstance(v, (float, np.floating)) and np.isfinite(v) and v != 0:
        return _round(float(v))
    return v


def _round(x: float) -> float:
    """``x`` at :data:`DIGITS` significant digits, or at more while the rounded mantissa ends
    in a 5: a table that rounds that 5 away would meet a tie where ``x`` has none."""
    for d in range(DIGITS, 18):
        s = f"{x:.{d}g}"
        if float(s) == x or not s.split("e")[0].rstrip("0").endswith("5"):
            break
    return float(s)


def write_json(path, data) -> Path:
    """``data`` as JSON at ``path`` (:func:`dumps`), every finite non-zero float rounded to
    :data:`DIGITS` significant digits, the measurements' precision (:func:`rounded`; more
    where the rounded mantissa would end in a 5), written to a temporary file and renamed
    (a reader never sees half a file).  NaN and infinity are written as JSON ``NaN``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)            # mkstemp's 0600 would outlive the rename
    with os.fdopen(fd, "w") as f:
        f.write(dumps(rounded(data)) + "\n")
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


def child_json(module: str, *args, src=None, **env):
    """Run ``python -m <module> <args> <out.json>`` (:func:`child_argv`, :func:`child_env`
    with ``src`` and ``env``, in :func:`child_cwd`) and return the JSON it wrote there."""
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "out.json"
        subprocess.run(child_argv(module, *args, out), check=True, cwd=child_cwd(),
                       env=child_env(src, **env))
        return read_json(out)


def mmc(*argv, timeout=None):
    """One ``mmc <argv> -q`` process of this interpreter's environment: ``(wall s, peak RSS
    MB)`` (:func:`run_process`); a failure raises RuntimeError with the output's tail."""
    rc, wall, rss, log = run_process(
        [str(Path(sys.executable).with_name("mmc")), *map(str, argv), "-q"], timeout=timeout)
    if rc != 0:
        raise RuntimeError(f"mmc {' '.join(map(str, argv))} exited {rc}: {log[-300:]}")
    return wall, rss


# ---------------------------------------------------------------- command lines
def parser(doc: str, json: str | None = None, **options) -> argparse.ArgumentParser:
    """A script's argument parser: described by the first line of ``doc``, ``--json``
    defaulting to bench/out/<json>.json when ``json`` is given, and one ``--<option>`` (``_``
    as ``-``) per keyword, typed as its default."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    for k, v in options.items():
        ap.add_argument("--" + k.replace("_", "-"), type=type(v), default=v)
    if json:
        ap.add_argument("--json", default=str(OUT / f"{json}.json"))
    return ap
