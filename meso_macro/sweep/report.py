"""``mmc report SWEEP_DIR``: the headline numbers of a sweep as CSV, Markdown and trend figures.

Reads the rows of :func:`meso_macro.sweep.collect.collect` and writes ``summary.csv``,
``report.md`` (one table per stage: μ_ss per level, fitted parameters and residuals, FE forces
and μ, loop closure at each point, wall times; the failed variants with their message) and
``figures/<number>-vs-<key>.png``: each headline number against each numeric swept key, one
line per combination of the other swept keys (e.g. the steady friction force against the
press, one line per roughness).
"""
from __future__ import annotations

import datetime as _dt
import os
from pathlib import Path

from ..diskio import atomic_path
from .collect import write_summary
from .plan import read_plan
from .spec import STAGES, first_stage, key_labels, value_label

#: Table title and the test selecting its columns, in report order.
_GROUPS = (
    ("NFT: steady friction coefficient μ_ss per normal stress level",
     lambda c: c.startswith("mu_ss@")),
    ("Fit: identified law and residuals", lambda c: c in ("alpha_n", "alpha_t", "r", "b", "tau")
     or c.startswith("fit_")),
    ("FE: force at the end of pressing, steady friction force, μ = Fx/Fz, steps",
     lambda c: c.startswith("fem_")),
    ("Localization: steady loop-closure error at each point", lambda c: c.startswith("closure@")),
    ("Wall times (s)", lambda c: c.startswith("wall_")),
)
#: Headline numbers drawn against the swept keys, with their axis labels.
_TRENDS = {"fem_fx_steady_N": "steady friction force Fx (N)",
           "fem_mu": "FE friction coefficient Fx/Fz (-)"}


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (bool, list, dict)):
        return value_label(v)
    return "" if v is None else str(v)


def _table(rows, columns) -> list[str]:
    out = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        out.append("| " + " | ".join(_fmt(r.get(c)) for c in columns) + " |")
    return out + [""]


def _numeric(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _series(rows, x, others, metric):
    """``{label: ([x], [y])}`` of the ok rows, one series per value of the other keys.

    ``others`` maps each other swept key to its short label (:func:`key_labels`) and unit.
    """
    lines: dict[str, tuple[list, list]] = {}
    for r in rows:
        if r["status"] != "ok" or not _numeric(r.get(x)) or not _numeric(r.get(metric)):
            continue
        label = ", ".join(f"{s}={_fmt(r[k])}" + (f" {u}" if u != "-" and _numeric(r[k]) else "")
                          for k, (s, u) in others.items()) or "all"
        xs, ys = lines.setdefault(label, ([], []))
        if float(r[x]) in xs:        # variants sharing this artifact: one point
            continue
        xs.append(float(r[x]))
        ys.append(float(r[metric]))
    return lines


def trend_figures(rows, keys, columns, outdir: Path) -> list[Path]:
    """Each trend number against each numeric swept key with >= 2 values; returns the PNGs.

    Notes
    -----
    The lines of a number are told apart by the other swept keys that its stage reads (the FE
    numbers by the keys up to ``fem``, the closure by every key): variants that share an FE
    artifact give one point.
    """
    from ..config import all_keys
    from ..plot.style import pyplot, save

    labels = key_labels(keys)
    units = {k: key.unit for k, key in all_keys()}
    metrics = dict(_TRENDS, **{c: f"loop-closure error at {c.split('@', 1)[1]} (-)"
                               for c in columns if c.startswith("closure@")})
    xkeys = [k for k in keys if len({r[k] for r in rows if _numeric(r.get(k))}) >= 2]
    pngs = []
    for x in xkeys:
        for metric, ylabel in metrics.items():
            stage = "fem" if metric.startswith("fem_") else "localize"
            reads = STAGES[:STAGES.index(stage) + 1]
            others = {k: (labels[k], units.get(k, "-")) for k in keys
                      if k != x and first_stage(k) in reads}
            lines = _series(rows, x, others, metric)
            if not lines:
                continue
            plt = pyplot()
            fig, ax = plt.subplots(figsize=(4.2, 3.0))
            for label, (xs, ys) in lines.items():
                order = sorted(range(len(xs)), key=xs.__getitem__)
                ax.plot([xs[i] for i in order], [ys[i] for i in order], "o-", label=label)
            ax.set_xlabel(f"{x} ({units[x]})" if units.get(x, "-") != "-" else x)
            ax.set_ylabel(ylabel)
            ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.2), frameon=False)
            outdir.mkdir(parents=True, exist_ok=True)
            name = f"{metric.replace('@', '-')}-vs-{labels[x]}.png"
            pngs.append(save(fig, outdir / name))
    return pngs


def _markdown(directory: Path, plan, columns, rows, pngs) -> list[str]:
    keys = plan["keys"]
    ok = sum(r["status"] == "ok" for r in rows)
    lines = [f"# Sweep {Path(plan['sweep']).name}", "",
             f"Generated {_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')} "
             f"by `mmc report`. Scene `{plan['scene']}` (relative to this folder); swept keys: "
             + (", ".join(f"`{k}`" for k in keys) or "none")
             + f". {ok} of {len(rows)} variants finished.", "",
             "## Variants", ""]
    lines += _table(rows, ["variant", *keys, "status"])
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        lines += ["## Failed variants", ""]
        lines += _table(failed, ["variant", "status", "failed_stage", "error"])
    for title, pick in _GROUPS:
        cols = [c for c in columns if pick(c)]
        if cols:
            lines += [f"## {title}", ""] + _table(rows, ["variant", *cols])
    if pngs:
        lines += ["## Trends", ""]
        lines += [f"![{p.stem}]({os.path.relpath(p, directory)})" for p in pngs] + [""]
    return lines


def write_report(directory) -> list[Path]:
    """Write ``summary.csv``, ``report.md`` and the trend figures; returns their paths."""
    directory = Path(directory)
    plan = read_plan(directory)
    csv_path, columns, rows = write_summary(directory)
    pngs = trend_figures(rows, plan["keys"], columns, directory / "figures")
    md = directory / "report.md"
    with atomic_path(md) as tmp:
        tmp.write_text("\n".join(_markdown(directory, plan, columns, rows, pngs)) + "\n")
    return [csv_path, md, *pngs]
