"""Cost of the artifacts' integrity: Fletcher32 checksums and the guarded file object.

Every dataset of an existing artifact (the paper scene's fem.h5: ``make paper``, or any
``--artifact``) is rewritten in one run, side by side, in three ways, and read back as
``open_artifact`` reads it (every chunk once):

* ``plain``: h5py's own file driver, the datasets stored contiguous unless > 1 MB (chunked
  along the first axis), no checksum;
* ``fletcher32``: h5py's driver, every non-empty dataset chunked with Fletcher32, v110 headers;
* ``guarded``: as ``fletcher32``, written through :func:`meso_macro.diskio.h5_writing` (the
  file object that turns a full disk into a clean error) -- what ``mmc`` writes.

Prints a table (size, median write and read time over ``--repeat`` alternating runs, ratios to
``plain``) and writes ``bench/out/checksum_cost.json``.  ``python -m bench.checksum_cost
--artifact results/paper/fem-rz20-p0.25.h5``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from bench import harness
from meso_macro.artifacts import put
from meso_macro.diskio import LIBVER, h5_writing
from meso_macro.integrity import verify_checksums

OUT = harness.OUT / "checksum_cost.json"


def load(path) -> list[tuple[str, np.ndarray, dict]]:
    """Every dataset of ``path``: (name, data, attributes)."""
    out = []
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out.append((name, obj[()], dict(obj.attrs)))
        f.visititems(visit)
    return out


def put_plain(f, name, arr, attrs):
    """The layout without checksums: contiguous, chunked along axis 0 above 1 MB."""
    kw = {}
    if arr.ndim >= 1 and arr.nbytes > (1 << 20) and arr.shape[0] > 1:
        row = max(1, arr.nbytes // arr.shape[0])
        kw["chunks"] = (max(1, min(arr.shape[0], (1 << 20) // row)),) + arr.shape[1:]
    ds = f.create_dataset(name, data=arr, **kw)
    ds.attrs.update(attrs)


def put_checked(f, name, arr, attrs):
    ds = put(f, name, arr, str(attrs.get("units", "-")))
    ds.attrs.update(attrs)


def write(variant, data, path):
    t0 = time.perf_counter()
    if variant == "guarded":
        with h5_writing(path) as f:
            for name, arr, attrs in data:
                put_checked(f, name, arr, attrs)
    else:
        kw = {} if variant == "plain" else {"libver": LIBVER}
        fill = put_plain if variant == "plain" else put_checked
        with h5py.File(path, "w", **kw) as f:
            for name, arr, attrs in data:
                fill(f, name, arr, attrs)
    return time.perf_counter() - t0


def read(path):
    t0 = time.perf_counter()
    with h5py.File(path, "r") as f:
        verify_checksums(f, path)
    return time.perf_counter() - t0


def main(argv=None):
    ap = harness.parser(__doc__, repeat=5)
    ap.add_argument("--artifact", required=True)
    a = ap.parse_args(argv)
    data = load(a.artifact)
    variants = ("plain", "fletcher32", "guarded")
    w = {v: [] for v in variants}
    r = {v: [] for v in variants}
    size = {}
    with tempfile.TemporaryDirectory(dir=Path(a.artifact).parent) as d:
        for _ in range(a.repeat):
            for v in variants:
                p = Path(d) / f"{v}.h5"
                w[v].append(write(v, data, p))
                r[v].append(read(p))
                size[v] = p.stat().st_size
    med = {v: (harness.median(w[v]), harness.median(r[v])) for v in variants}
    res = {"artifact": str(a.artifact), "datasets": len(data), "repeat": a.repeat,
           "machine": harness.machine(),
           "variants": {v: {"size_bytes": size[v], "write_s": med[v][0], "read_s": med[v][1],
                            "size_ratio": size[v] / size["plain"],
                            "write_ratio": med[v][0] / med["plain"][0],
                            "read_ratio": med[v][1] / med["plain"][1]} for v in variants}}
    print(f"{a.artifact}: {len(data)} datasets, median of {a.repeat}")
    print(f"{'variant':<11} {'size MB':>9} {'x plain':>8} {'write s':>8} {'x plain':>8} "
          f"{'read s':>8} {'x plain':>8}")
    for v in variants:
        x = res["variants"][v]
        print(f"{v:<11} {x['size_bytes'] / 1e6:>9.3f} {x['size_ratio']:>8.4f} {x['write_s']:>8.3f} "
              f"{x['write_ratio']:>8.2f} {x['read_s']:>8.3f} {x['read_ratio']:>8.2f}")
    harness.write_json(OUT, res)


if __name__ == "__main__":
    main()
