"""Fuzz harness: real instrument scans and the quick scene's artifacts, mutated, read by mmc.

Mutations of each of the four scans in ``data/topography/`` and of each artifact:

* ``truncated``: cut so that 64 points of data are left (scans: ``size - (P - 64) * (size //
  P)`` bytes for ``P`` declared points; artifacts: 64 float64, 512 bytes, and half the file);
* ``flip-<i>``: ``k`` random bytes XOR a random non-zero byte (``numpy.random.default_rng([seed,
  i])``; ``k`` cycles 1, 4, 16);
* ``ext-<x>``: the file's bytes under another format's extension (scans);
* ``empty``: zero bytes.

Each mutated file is read by the command that would read it (``mmc nft`` for a scan, the
downstream stage or ``mmc info`` for an artifact) in-process through click's runner.  A case
passes when mmc exits 0, or exits 2 printing exactly one line ``mmc: error: ...``, raised no
traceback, and left no temporary file (and, on exit 2, no output).  ``python tests/fuzz.py
[--flips N]`` prints the counts as JSON (docs/reliability.md).
"""

from __future__ import annotations

import json
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCANS = ("al3d-1.al3d", "frt-1.frt", "plu-1.plu", "x3p-2.x3p")
SCAN_NFT = {"fn": [0.01], "realizations": 1, "n_u": 3}
FLIP_BYTES = (1, 4, 16)


@dataclass
class Outcome:
    """One case: its name, the exit code, stderr's lines and whether it passed."""

    name: str
    code: int
    lines: list
    ok: bool
    why: str = ""


def flipped(data: bytes, seed: int, i: int) -> bytes:
    """``data`` with ``FLIP_BYTES[i % 3]`` bytes XOR-ed (seeded by ``[seed, i]``)."""
    rng = np.random.default_rng([seed, i])
    b = bytearray(data)
    k = FLIP_BYTES[i % len(FLIP_BYTES)]
    for pos in rng.integers(0, len(b), size=k):
        b[pos] ^= int(rng.integers(1, 256))
    return bytes(b)


def declared_points(path: Path) -> int:
    """Points the scan's header declares (SurfaceTopography's reader)."""
    import SurfaceTopography as st

    return int(np.prod(st.open_topography(str(path)).default_channel.nb_grid_pts))


def scan_mutations(seed: int, flips: int):
    """``(name, file name, bytes)`` of every scan mutation."""
    for name in SCANS:
        src = ROOT / "data" / "topography" / name
        data = src.read_bytes()
        stem, ext = src.stem, src.suffix
        p = declared_points(src)
        keep = max(0, len(data) - (p - 64) * (len(data) // p))
        yield f"{name}:truncated", f"{stem}{ext}", data[:keep]
        yield f"{name}:empty", f"{stem}{ext}", b""
        for other in SCANS:
            oext = Path(other).suffix
            if oext != ext:
                yield f"{name}:ext{oext}", f"{stem}{oext}", data
        for i in range(flips):
            yield f"{name}:flip-{i}", f"{stem}{ext}", flipped(data, seed, i)


def artifact_mutations(artifacts: dict, seed: int, flips: int):
    """``(name, stage, bytes)`` of every artifact mutation (``artifacts``: stage -> path)."""
    for stage, path in artifacts.items():
        data = Path(path).read_bytes()
        yield f"{stage}.h5:truncated-64", stage, data[:64 * 8]
        yield f"{stage}.h5:truncated-half", stage, data[:len(data) // 2]
        yield f"{stage}.h5:empty", stage, b""
        for i in range(flips):
            yield f"{stage}.h5:flip-{i}", stage, flipped(data, seed, i)


def invoke(args, folder: Path, out: Path | None, name: str) -> Outcome:
    """Run ``mmc args`` in-process and judge it (module docstring)."""
    from click.testing import CliRunner

    from meso_macro.cli import main

    r = CliRunner().invoke(main, [str(a) for a in args])
    lines = [ln for ln in (r.stderr or "").splitlines() if ln.strip()]
    tmp = [p.name for p in folder.rglob("*") if p.name.endswith(".tmp") or p.name.startswith(".")]
    why = ""
    if r.exit_code not in (0, 2):
        why = f"exit {r.exit_code}: {r.exception!r}"
    elif r.exit_code == 2 and (len(lines) != 1 or not lines[0].startswith("mmc: error: ")):
        why = f"exit 2 with {len(lines)} lines: {lines[:3]}"
    elif "Traceback" in (r.stderr or "") + (r.stdout or ""):
        why = "traceback"
    elif tmp:
        why = f"left {tmp}"
    elif r.exit_code == 2 and out is not None and out.exists():
        why = f"exit 2 but {out.name} written"
    return Outcome(name, r.exit_code, lines, not why, why)


def run_scans(work: Path, seed: int = 0, flips: int = 6) -> list[Outcome]:
    """Every scan mutation read by ``mmc nft`` (one level, three sliding points)."""
    out = []
    for name, fname, data in scan_mutations(seed, flips):
        folder = work / name.replace(":", "_")
        folder.mkdir(parents=True)
        (folder / fname).write_bytes(data)
        cfg = folder / "scan.yaml"
        cfg.write_text(yaml.safe_dump({"surface": {"source": "file", "file": fname},
                                       "nft": SCAN_NFT}))
        res = folder / "nft.h5"
        out.append(invoke(["nft", cfg, "-o", res, "-q"], folder, res, name))
        shutil.rmtree(folder)
    return out


def reader_args(stage: str, path: Path, artifacts: dict, config: Path, res: Path):
    """The downstream command reading a mutated ``stage`` artifact at ``path``."""
    if stage == "nft":
        return ["fit", config, "--nft", path, "-o", res, "-q"]
    if stage == "fem":
        return ["localize", config, "--fem", path, "--nft", artifacts["nft"], "-o", res, "-q"]
    return ["info", path]


def run_artifacts(work: Path, artifacts: dict, config: Path, seed: int = 0,
                  flips: int = 6) -> list[Outcome]:
    """Every artifact mutation read by its downstream stage (nft: fit, fem: localize) or by
    ``mmc info`` (fit, whose reader, fem, takes seconds)."""
    out = []
    for name, stage, data in artifact_mutations(artifacts, seed, flips):
        folder = work / name.replace(":", "_")
        folder.mkdir(parents=True)
        path = folder / f"{stage}.h5"
        path.write_bytes(data)
        res = folder / "out.h5"
        out.append(invoke(reader_args(stage, path, artifacts, config, res), folder, res, name))
        if stage != "fit":
            out.append(invoke(["info", path], folder, None, name + ":info"))
        shutil.rmtree(folder)
    return out


def counts(outcomes) -> dict:
    """``{cases, exit_0, exit_2, failed, failures}``."""
    return {"cases": len(outcomes), "exit_0": sum(o.code == 0 for o in outcomes),
            "exit_2": sum(o.code == 2 for o in outcomes),
            "failed": sum(not o.ok for o in outcomes),
            "failures": [f"{o.name}: {o.why}" for o in outcomes if not o.ok]}


def quick_artifacts(work: Path) -> tuple[dict, Path]:
    """nft.h5, fit.h5 and fem.h5 of configs/quick.yaml (fem: 0.25 mm of sliding) in ``work``."""
    from meso_macro.runner import run_stage
    from meso_macro.progress import QUIET

    work.mkdir(parents=True, exist_ok=True)
    cfg = work / "quick.yaml"
    data = yaml.safe_load((ROOT / "configs" / "quick.yaml").read_text())
    data["fem"]["slide"] = 0.25
    cfg.write_text(yaml.safe_dump(data))
    a = {s: work / f"{s}.h5" for s in ("nft", "fit", "fem")}
    run_stage("nft", cfg, a["nft"], bars=QUIET)
    run_stage("fit", cfg, a["fit"], bars=QUIET, upstream={"nft": a["nft"]})
    run_stage("fem", cfg, a["fem"], bars=QUIET, upstream={"fit": a["fit"]})
    return a, cfg


def main(argv=None):  # pragma: no cover
    import argparse
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flips", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        arts, cfg = quick_artifacts(d / "quick")
        res = {"flips": a.flips, "seed": a.seed,
               "scans": counts(run_scans(d / "scans", a.seed, a.flips)),
               "artifacts": counts(run_artifacts(d / "arts", arts, cfg, a.seed, a.flips))}
    print(json.dumps(res, indent=1))
    return 0 if not (res["scans"]["failed"] or res["artifacts"]["failed"]) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
