"""Read a sweep's artifacts back: one row of headline numbers per variant (``summary.csv``).

A row holds the variant's name, the value of every swept key (the scene's value where the
variant does not set it), its status, the headline numbers of each stage and, for a variant
that did not finish, the stage that failed and its one-line ``mmc`` message from the job's log.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

from ..diskio import atomic_path
from .plan import read_plan
from .spec import STAGES

#: The summary's file name inside the sweep directory.
SUMMARY = "summary.csv"
_ERROR_PREFIX = "mmc: error:"
_NO_OUTPUT = "no output (killed?)"


def _nft_numbers(f) -> dict:
    fn, mu = f["fn"][()], f["mu_ss"][()].mean(axis=1)
    return {f"mu_ss@fn={x:g}": float(m) for x, m in zip(fn, mu)}


def _fit_numbers(f) -> dict:
    p, r = f["params"].attrs, f["residuals"].attrs
    out = {k: float(p[k]) for k in ("alpha_n", "alpha_t", "r", "b", "tau")}
    out.update({f"fit_{k}": float(r[k]) for k in ("rms_ref_rel", "rms_ss_rel", "rms_rel_max")
                if k in r})
    return out


def _fem_numbers(f) -> dict:
    """Fz at the end of pressing, the last step's Fx (steady friction force) and Fx/Fz.

    Notes
    -----
    The end of pressing is the last step with the plate at ``x <= 0``; ``force`` is
    ``(n_steps, 3)`` in N, ``plate_x`` ``(n_steps,)`` in mm (the definitions of the paper
    report, :mod:`meso_macro.paper.report`).
    """
    import numpy as np

    force, px = f["force"][()], f["plate_x"][()]
    i_a = int(np.flatnonzero(px <= 0)[-1]) if np.any(px <= 0) else 0
    fx_end, fz_end = abs(float(force[-1, 0])), abs(float(force[-1, 2]))
    return {"fem_fz_press_N": abs(float(force[i_a, 2])), "fem_fx_steady_N": fx_end,
            "fem_mu": fx_end / max(fz_end, 1e-300), "fem_steps": int(px.size),
            "fem_newton_iterations": int(np.sum(f["newton/iterations"][()]))}


def _loc_numbers(f) -> dict:
    """The points' closure; with ``field/`` (``localize.all_nodes``) its node count and the
    95th percentile and largest of ``field/closure`` over the nodes where it is defined."""
    import numpy as np

    out = {f"closure@{pt}": float(f["points"][pt].attrs["closure"]) for pt in f["points"]}
    if "field/closure" in f:
        c = f["field/closure"][()]
        c = c[np.isfinite(c)]
        out["field_nodes"] = int(f["field/nodes"].shape[0])
        if c.size:
            out.update(field_closure_p95=float(np.percentile(c, 95)),
                       field_closure_worst=float(c.max()))
    return out


_READERS = {"nft": _nft_numbers, "fit": _fit_numbers, "fem": _fem_numbers,
            "localize": _loc_numbers}


def stage_numbers(path, stage: str) -> dict:
    """The headline numbers of one artifact plus its ``wall_<stage>_s``."""
    from ..artifacts import open_artifact

    with open_artifact(path, stage) as f:
        out = _READERS[stage](f)
        out[f"wall_{stage}_s"] = float(f.attrs.get("wall_time_s", float("nan")))
    return out


def log_error(log: Path) -> str | None:
    """The job's ``mmc: error: ...`` line (the last one), else its last line, else None."""
    if not log.is_file():
        return None
    lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith(_ERROR_PREFIX)]
    if errors:
        return errors[-1][len(_ERROR_PREFIX):].strip()
    return lines[-1] if lines else _NO_OUTPUT


def interrupted(msg: str) -> bool:
    """Whether a job's last word says it was stopped rather than that it failed: mmc's
    ``interrupted; ...`` (exit 130, Ctrl-C or SIGTERM: a cluster's pre-emption or the sweep's
    own Ctrl-C), a ``KeyboardInterrupt`` that arrived before mmc's handler was installed, or no
    output at all (killed before it wrote a line).  Such a job is *missing* (the rerun makes
    it), not *failed*."""
    return (msg.startswith("interrupted") or "KeyboardInterrupt" in msg
            or msg == _NO_OUTPUT)


def _status(directory: Path, variant: dict) -> tuple[dict, dict]:
    """(numbers, status columns) of one variant, walking its stages in loop order."""
    numbers = {}
    for stage in STAGES:
        art = directory / variant["artifacts"][stage]
        if not art.is_file():
            log = directory / "logs" / stage / (Path(art).stem + ".log")
            msg = log_error(log)
            state = "failed" if msg is not None and not interrupted(msg) else "missing"
            return numbers, {"status": state, "failed_stage": stage, "error": msg or ""}
        numbers.update(stage_numbers(art, stage))
    return numbers, {"status": "ok", "failed_stage": "", "error": ""}


def _dotted(cfg: dict, key: str):
    for part in key.split("."):
        cfg = cfg[part]
    return cfg


def _cell(v):
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    if isinstance(v, bool) or v is None:
        return json.dumps(v)
    return v


def collect(directory) -> tuple[list[str], list[dict]]:
    """``(columns, rows)`` over the variants of the sweep in ``directory``.

    Columns: ``variant``, the swept keys (their values as given), ``status`` (ok | failed | missing), the headline
    numbers (``mu_ss@fn=...``, fitted parameters and residuals, ``fem_*``, ``closure@<point>``,
    ``field_*`` with ``localize.all_nodes``, then ``wall_<stage>_s``) in order of first appearance, then ``failed_stage`` and ``error``.
    """
    from ..config import load_config

    directory = Path(directory)
    plan = read_plan(directory)
    scene = load_config(directory / plan["scene"])
    keys = plan["keys"]
    rows, numbered = [], {}
    for v in plan["variants"]:
        numbers, status = _status(directory, v)
        row = {"variant": v["name"]}
        for k in keys:
            row[k] = v["values"][k] if k in v["values"] else _dotted(scene, k)
        row["status"] = status["status"]
        row.update(numbers)
        numbered.update(dict.fromkeys(numbers))
        row.update({"failed_stage": status["failed_stage"], "error": status["error"]})
        rows.append(row)
    walls = [c for c in numbered if c.startswith("wall_")]
    heads = [c for c in numbered if c not in walls]
    columns = ["variant", *keys, "status", *heads, *walls, "failed_stage", "error"]
    return columns, rows


def write_summary(directory) -> tuple[Path, list[str], list[dict]]:
    """Write ``directory/summary.csv`` (atomically); returns its path, columns and rows."""
    columns, rows = collect(directory)
    out = Path(directory) / SUMMARY
    with atomic_path(out) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, restval="")
        w.writeheader()
        w.writerows({c: _cell(x) for c, x in r.items()} for r in rows)
    return out, columns, rows
