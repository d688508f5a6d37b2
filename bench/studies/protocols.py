"""Study: the fitted law under the NFT's history protocols (docs/model.md §7), per scene and level.

For each scene config: ``mmc nft`` (with ``nft.protocols``) and ``mmc fit`` with each
``fit.memory`` of :data:`MEMORIES` in a temporary folder, then fit.h5
``protocols/{name}/rms_rel`` (L,): the RMS over the history of
``|ft_macro − ft_meso|`` as a fraction of the level's steady stress.  ``quick`` runs 3
realizations on a 40 x 40 lattice (a smoke run; the committed JSON is the full run).

Run: ``python -m bench.studies protocols [--quick]`` writes ``bench/results/protocols.json``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from meso_macro.meso.protocols import PROTOCOLS
from meso_macro.progress import QUIET
from meso_macro.runner import run_stage

ROOT = Path(__file__).resolve().parents[2]
SCENES = ("paper-rz20", "wide", "scene-smooth-soft", "scene-strong", "scene-wide-fn")
TARGET = 0.02
#: fit.memory values compared: the paper's single surface, the skeleton elements and the
#: height groups (what auto resolves to on these GW NFTs).
MEMORIES = ("none", "iwan", "asperity")


def _fit(cfg, tmp, name, sets, memory):
    import h5py

    out = tmp / f"fit-{name}-{memory}.h5"
    run_stage("fit", cfg, out, sets + [f"fit.memory={memory}"], bars=QUIET,
              upstream={"nft": tmp / f"nft-{name}.h5"})
    with h5py.File(out) as f:
        return {"curve_rms_rel": [float(x) for x in f["rms_rel"][()]],
                "protocols": {p: [float(x) for x in f[f"protocols/{p}/rms_rel"][()]]
                              for p in PROTOCOLS}}, [float(x) for x in f["fn"][()]]


def _scene(name: str, tmp: Path, quick: bool) -> dict:
    cfg = ROOT / "configs" / f"{name}.yaml"
    sets = ["nft.protocols=true"] + (["nft.realizations=3", "surface.n=40"] if quick else [])
    run_stage("nft", cfg, tmp / f"nft-{name}.h5", sets, bars=QUIET)
    out = {}
    for memory in MEMORIES:
        out[memory], fn = _fit(cfg, tmp, name, sets, memory)
    return {"fn": fn, **out}


def run(quick: bool = False) -> dict:
    """Protocol errors of the law on every scene of :data:`SCENES`, per ``fit.memory``."""
    with tempfile.TemporaryDirectory(prefix="mmc-protocols-") as d:
        scenes = {s: _scene(s, Path(d), quick) for s in SCENES}
    return {"quick": bool(quick), "target": TARGET, "scenes": scenes}


def render(data: dict) -> str:
    """``## History protocols``: the worst level per scene, protocol and ``fit.memory``."""
    t = data["target"]
    L = ["## History protocols", "",
         "The fitted law along the NFT's history protocols (docs/model.md §7): the worst level's "
         "RMS of |ft_macro − ft_meso| over the steady stress, per scene, for `fit.memory: none` "
         "(the paper's single surface) / `iwan` / `asperity` (`auto`, the default, on a GW NFT), "
         "the NFT with its light levels (`nft.light_contacts`); target "
         f"≤ {t:.0%} at every level. `{data['_run']['command']}`"
         + (" (quick run)" if data["quick"] else "")
         + ".", "",
         "| scene | monotone curve | " + " | ".join(PROTOCOLS) + " |",
         "|---|---|" + "---|" * len(PROTOCOLS)]
    over = {m: 0 for m in MEMORIES}
    for s, r in data["scenes"].items():
        cells = [" / ".join(f"{max(r[m]['curve_rms_rel']):.2%}" for m in MEMORIES)]
        for p in PROTOCOLS:
            parts = []
            for m in MEMORIES:
                v = max(r[m]["protocols"][p])
                over[m] += v > t
                parts.append(f"{v:.2%}" + ("" if v <= t else " ✗"))
            cells.append(" / ".join(parts))
        L.append(f"| {s} | " + " | ".join(cells) + " |")
    n = len(data["scenes"]) * len(PROTOCOLS)
    L += ["", "Scene × protocol pairs over the target (✗): "
          + ", ".join(f"{over[m]} of {n} with `{m}`" for m in MEMORIES) + ".", ""]
    return "\n".join(L)
