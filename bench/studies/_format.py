"""Number formatting, Markdown tables and log-log figures of the studies' ``render`` and
``figures`` (bench/studies).  Every number they print comes from a study's data."""

from __future__ import annotations

import math

import numpy as np

# ---------------------------------------------------------------- formatting
def g(v, d=3):
    if v is None:
        return "–"
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return f"{v:,}".replace(",", " ")
    if not math.isfinite(v):
        return "–"
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 1e4 or a < 1e-3:
        return f"{v:.{max(d - 1, 1)}e}"
    return f"{v:.{d}g}"


def pct(v, d=2):
    if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
        return "–"
    a = abs(v) * 100
    if a != 0 and a < 0.01:
        return f"{v * 100:.1e} %"
    return f"{v * 100:.{d}f} %" if a < 10 else f"{v * 100:.1f} %"


def sec(v):
    if v is None or not math.isfinite(v):
        return "–"
    if v < 1e-3:
        return f"{v * 1e6:.0f} µs"
    if v < 1:
        return f"{v * 1e3:.1f} ms"
    if v < 120:
        return f"{v:.2f} s" if v < 10 else f"{v:.1f} s"
    return f"{v / 60:.1f} min"


def mb(v):
    if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
        return "–"
    return f"{v:.0f} MB" if v < 1024 else f"{v / 1024:.1f} GB"


class Safe(dict):
    """A row whose missing keys read as None (a failed run has only its error)."""

    def __missing__(self, key):
        return None


def tsum(r, *keys):
    v = [r.get(k) for k in keys]
    return None if any(x is None for x in v) else sum(v)


def sgn(v, d=2):
    return "–" if v is None or not math.isfinite(v) else f"{v:+.{d}f}"


def safe_rows(rows):
    return [Safe(r) for r in rows]


def _cell(c):
    return str(c).replace("|", "\\|")


def table(header, rows):
    out = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------- plots
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def fig_link(name, alt):
    """The Markdown image of ``docs/accuracy/<name>`` (relative to docs/accuracy.md)."""
    return f"![{alt}](accuracy/{name})\n"


def orders_table(orders):
    """A study's fitted convergence orders (harness.order records) as a Markdown table."""
    rows = [[o["name"], f"`{o['knob']}`", g(o["observed"], 3), g(o["expected"], 3), o["why"]]
            for o in orders]
    return table(["quantity", "knob", "observed", "expected", "why expected"], rows)


def loglog(path, title, xlabel, ylabel, series, guides=()):
    """series: [(label, x, y)], guides: [(slope, x0, y0, label)]."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.4, 3.9), dpi=110)
    for lab, x, y in series:
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        m = np.isfinite(x) & np.isfinite(y) & (y > 0) & (x > 0)
        if m.any():
            ax.loglog(x[m], y[m], "o-", label=lab, ms=4)
    for s, lo, hi, x0, y0, lab in guides:
        xs = np.geomspace(lo, hi, 2)
        ax.loglog(xs, y0 * (xs / x0) ** s, "k--", lw=0.8)
        ax.text(xs[-1], y0 * (xs[-1] / x0) ** s, lab, fontsize=8, va="bottom", ha="right")
    from matplotlib.ticker import FuncFormatter, NullFormatter
    lo, hi = ax.get_xlim()
    if hi / lo < 30:                     # less than ~1.5 decades: label the minor ticks too
        ax.xaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.tick_params(axis="x", which="minor", labelsize=7)
    else:
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def guide(x, y, s):
    """A dashed line of slope ``s`` over the data's x range, through its largest-error point."""
    pts = [(a, b) for a, b in zip(x, y) if b and b > 0 and math.isfinite(b) and a and a > 0]
    if not pts:
        return []
    xa, ya = max(pts, key=lambda t: t[1])
    xs = [a for a, _ in pts]
    return [(s, min(xs), max(xs), xa, ya, f"slope {s:g}")]
