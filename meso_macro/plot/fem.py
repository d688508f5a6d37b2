"""Figures of the ``fem`` stage: analogs of the paper's Figs. 6, 7 and 8A / 10A / 13A.

* ``<stem>_friction_force.png`` (one artifact) or ``fem_friction_force.png`` (several, on one
  plot): friction force ``F_x`` of the plate on the whole hemisphere against time (Fig. 6),
  one curve per artifact labelled by its roughness, pressing and law; the normal force as a
  thin line.
* ``<stem>_mu_fn.png``: the friction coefficient ``μ = ft_x / fn`` at the centre node against
  its normal stress ``fn`` over the history (Fig. 7), with the law's steady-sliding limit
  ``T(fn)/fn`` (subloading) or ``μ`` (Coulomb).
* ``<stem>_histories.png``: normal stress ``fn`` and sliding velocity ``du_x/dt`` against time
  at evaluation nodes (Figs. 8A, 10A, 13A): the centre and two nodes toward the edge of the
  contact zone along +x (at 40 % and 75 % of the contact radius at the end of pressing).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import save, shared_name, start

from ..artifacts import artifact_config, open_artifact


def _load(path):
    with open_artifact(path, "fem") as f:
        cfg = artifact_config(f)
        d = {k: f[k][()] for k in ("time", "press", "plate_x", "force")}
        for k in ("fn", "ft", "u", "velocity"):
            if f"contact/{k}" in f:
                d[k] = f[f"contact/{k}"][()]
        d["nodes"] = f["mesh/nodes"][()][f["mesh/contact_nodes"][()]]
        d["law"] = {k: (v.decode() if isinstance(v, bytes) else v)
                    for k, v in f["law"].attrs.items()} if "law" in f else {}
    if "velocity" not in d:
        d["velocity"] = np.zeros_like(d["u"])
        d["velocity"][1:] = np.diff(d["u"], axis=0) / np.diff(d["time"])[:, None, None]
    d["stem"] = Path(path).stem
    d["t_press"] = float(cfg["fem"]["t_press"])
    d["label"] = (f"Rz = {cfg['surface']['rz'] * 1e3:.1f} µm, press {cfg['fem']['press']:g} mm"
                  f", {d['law'].get('kind', cfg['fem']['law']['type'])}")
    return d


def _centre(d):
    """Index of the candidate nearest to the pole's axis."""
    return int(np.argmin(np.hypot(d["nodes"][:, 0], d["nodes"][:, 1])))


def _evaluation_nodes(d):
    """(name, candidate index) of the centre and two nodes toward the edge along +x."""
    k_end = int(np.searchsorted(d["time"], d["t_press"] - 1e-12))
    touching = d["fn"][min(k_end, len(d["time"]) - 1)] > 0
    xy = d["nodes"][:, :2]
    a = float(np.max(np.hypot(xy[touching, 0], xy[touching, 1]))) if touching.any() else 1.0
    out = [("centre", _centre(d))]
    for frac in (0.4, 0.75):
        j = int(np.argmin(np.hypot(xy[:, 0] - frac * a, xy[:, 1])))
        out.append((f"x = {xy[j, 0]:.2f} mm", j))
    return out


def _fig_friction(plt, ds, outdir):
    fig, ax = plt.subplots(figsize=(7.2, 4.4))
    cmap = plt.get_cmap("tab10")
    for i, d in enumerate(ds):
        col = cmap(i % 10)
        ax.plot(d["time"], d["force"][:, 0], color=col, lw=1.8, label=d["label"])
        ax.plot(d["time"], d["force"][:, 2], color=col, lw=0.8, ls=":")
    ax.axvline(ds[0]["t_press"], color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("friction force $F_x$ on the hemisphere (N)")
    ax.set_title("Friction force over time (dotted: normal force $F_z$; dashed line: end of "
                 "pressing)", fontsize=9)
    ax.set_xlim(left=0.0)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, outdir / shared_name(ds, "friction_force", "fem_friction_force.png"))


def _law_limit(law, fn):
    """Steady-sliding friction coefficient of the law at fn (NaN if unknown)."""
    if law.get("kind") == "coulomb":
        return np.full_like(fn, float(law["mu"]))
    if "tau" in law and "b" in law:
        return float(law["tau"]) * -np.expm1(-float(law["b"]) * fn) / fn
    return np.full_like(fn, np.nan)


def _fig_mu_fn(plt, d, outdir):
    j = _centre(d)
    fn, ftx = d["fn"][:, j], d["ft"][:, j, 0]
    on = fn > 0
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    sliding = on & (d["plate_x"] > 0)
    ax.plot(fn[on & ~sliding], ftx[on & ~sliding] / fn[on & ~sliding], "o", ms=3,
            color="0.5", label="pressing")
    ax.plot(fn[sliding], ftx[sliding] / fn[sliding], "o-", ms=3, lw=1.0, color="C0",
            label="sliding")
    if on.any():
        grid = np.linspace(0.5 * fn[on].min(), 1.2 * fn[on].max(), 100)
        ax.plot(grid, _law_limit(d["law"], grid), color="C3", lw=1.2,
                label="steady-sliding limit of the law")
    ax.set_xlabel("normal stress $f_n$ at the centre node (MPa)")
    ax.set_ylabel(r"friction coefficient $\mu = f_{t,x} / f_n$")
    ax.set_title(f"Friction coefficient at the centre node\n{d['label']}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = outdir / f"{d['stem']}_mu_fn.png"
    return save(fig, p)


def _fig_histories(plt, d, outdir):
    fig, ax = plt.subplots(figsize=(7.2, 5.0))
    ax2 = ax.twinx()
    for i, (name, j) in enumerate(_evaluation_nodes(d)):
        ax.plot(d["time"], d["fn"][:, j], color=f"C{i}", lw=1.6, label=f"$f_n$, {name}")
        ax2.plot(d["time"], d["velocity"][:, j, 0], color=f"C{i}", lw=1.0, ls="--",
                 label=f"du/dt, {name}")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("normal stress $f_n$ (MPa), solid")
    ax2.set_ylabel("sliding velocity $du_x/dt$ (mm/s), dashed")
    ax.set_title(f"Normal stress and sliding velocity at evaluation nodes\n{d['label']}",
                 fontsize=9)
    ax.set_xlim(left=0.0)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    fig.tight_layout(rect=(0.0, 0.09, 1.0, 1.0))
    fig.legend(h1 + h2, l1 + l2, fontsize=7, loc="lower center", ncol=3, frameon=False)
    p = outdir / f"{d['stem']}_histories.png"
    return save(fig, p)


def plot(paths, outdir) -> list[Path]:
    """Write the fem figures of one or more artifacts.

    Parameters
    ----------
    paths : list of path-like
        fem artifacts (several share the friction-force plot).
    outdir : path-like
        Output folder (created).

    Returns
    -------
    list of Path
        The PNG files written.
    """
    plt, outdir = start(outdir)
    ds = [_load(p) for p in paths]
    out = [_fig_friction(plt, ds, outdir)]
    for d in ds:
        out.append(_fig_mu_fn(plt, d, outdir))
        out.append(_fig_histories(plt, d, outdir))
    return out
