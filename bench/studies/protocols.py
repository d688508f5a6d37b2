"""Study: the fitted law under the NFT's history protocols (model.md §7), per scene and level.

For each scene config: ``mmc nft`` (with ``nft.protocols``) and ``mmc fit`` in a temporary
folder, then fit.h5 ``protocols/{name}/rms_rel`` (L,): the RMS over the history of
``|ft_macro − ft_meso|`` as a fraction of the level's steady stress.  ``quick`` runs 3
realizations on a 40 x 40 lattice (a smoke run; the committed JSON is the full run).

Run: ``PYTHONPATH=. python bench/studies/protocols.py [--quick]`` writes
``bench/results/protocols.json``.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENES = ("paper-rz20", "wide", "scene-smooth-soft", "scene-strong", "scene-wide-fn")
TARGET = 0.02


def _scene(name: str, tmp: Path, quick: bool) -> dict:
    import h5py

    from meso_macro.cli import run_stage
    from meso_macro.meso.protocols import PROTOCOLS

    cfg = ROOT / "configs" / f"{name}.yaml"
    sets = ["nft.protocols=true"] + (["nft.realizations=3", "surface.n=40"] if quick else [])
    run_stage("nft", cfg, tmp / f"nft-{name}.h5", sets, quiet=True)
    run_stage("fit", cfg, tmp / f"fit-{name}.h5", sets, quiet=True,
              upstream={"nft": tmp / f"nft-{name}.h5"})
    with h5py.File(tmp / f"fit-{name}.h5") as f:
        out = {"fn": [float(x) for x in f["fn"][()]],
               "curve_rms_rel": [float(x) for x in f["rms_rel"][()]],
               "protocols": {p: [float(x) for x in f[f"protocols/{p}/rms_rel"][()]]
                             for p in PROTOCOLS}}
    return out


def run(quick: bool = False) -> dict:
    """Protocol errors of the default law on every scene of :data:`SCENES`."""
    with tempfile.TemporaryDirectory(prefix="mmc-protocols-") as d:
        scenes = {s: _scene(s, Path(d), quick) for s in SCENES}
    return {"quick": bool(quick), "target": TARGET, "scenes": scenes,
            "command": "PYTHONPATH=. python bench/studies/protocols.py"
                       + (" --quick" if quick else ""),
            "machine": f"{platform.node()} ({os.cpu_count()} cores)"}


def render(data: dict) -> str:
    """``## History protocols``: worst level per scene and protocol, and the levels over."""
    from meso_macro.meso.protocols import PROTOCOLS

    t = data["target"]
    L = ["## History protocols", "",
         f"The default law (fitted on monotone sliding) along the NFT's history protocols "
         f"(model.md §7): the worst level's RMS of |ft_macro − ft_meso| over the steady "
         f"stress, per scene; target ≤ {t:.0%} at every level. `{data['command']}`"
         + (" (quick run)" if data["quick"] else "") + ".", "",
         "| scene | monotone curve | " + " | ".join(PROTOCOLS) + " |",
         "|---|---|" + "---|" * len(PROTOCOLS)]
    for s, r in data["scenes"].items():
        cells = [f"{max(r['curve_rms_rel']):.2%}"]
        for p in PROTOCOLS:
            v = r["protocols"][p]
            cells.append(f"{max(v):.2%}" + ("" if max(v) <= t else " ✗"))
        L.append(f"| {s} | " + " | ".join(cells) + " |")
    over = sum(max(r["protocols"][p]) > t for r in data["scenes"].values() for p in PROTOCOLS)
    L += ["", f"{over} of {len(data['scenes']) * len(PROTOCOLS)} scene × protocol pairs miss "
          f"the {t:.0%} target (✗).", ""]
    return "\n".join(L)


if __name__ == "__main__":
    quick = "--quick" in sys.argv[1:]
    data = run(quick)
    out = ROOT / "bench" / "results" / "protocols.json"
    out.write_text(json.dumps(data, indent=1) + "\n")
    print(render(data))
