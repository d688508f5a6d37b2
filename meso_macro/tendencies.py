"""The paper's seven stated tendencies, decided from a study folder's artifacts.

``make paper`` writes the same runs twice, on the GW mesoscale (``results/paper``) and on the
BEM (``results/paper/bem``); :func:`evaluate` decides each tendency of Ozaki et al. (2020) from
the numbers of one folder, so the report can say for each whether it holds under either
mesoscale.  A tendency whose runs are missing from the folder is left out.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Tendency(NamedTuple):
    """One stated tendency: the report ``section`` it belongs to (``nft``, ``fem``, ``loc``),
    its ``claim`` (with the paper's figure), whether it ``holds`` and the numbers (``detail``)."""

    section: str
    claim: str
    holds: bool
    detail: str


def gross_sliding_time(g) -> float:
    """Time after the end of pressing at which the node slides at half its final velocity.

    The node's sliding velocity ``|du/dt|`` (the FE history that drives the asperities) rises
    from ~0 while it sticks to the plate velocity in gross sliding (the paper's Fig. 8A).
    ``g`` is a localization's ``points/{point}`` group.
    """
    t = g["time"][()]
    u = g["u"][()]
    iA = int(g["map_steps"][0])
    v = np.linalg.norm(np.diff(u, axis=0), axis=1) / np.maximum(np.diff(t), 1e-300)
    v_end = v[-1]
    k = np.flatnonzero((np.arange(v.size) >= iA) & (v >= 0.5 * v_end))
    return float(t[k[0] + 1] - t[iA]) if k.size and v_end > 0 else float("nan")


def nft_mu(study) -> dict:
    """``{name: (fn (L,), mean mu_ss (L,), rz mm)}`` of every NFT of the study."""
    mus = {}
    for n in study.names("nft"):
        with study.open(n, "nft") as f:
            mus[n] = (f["fn"][()], f["mu_ss"][()].mean(axis=1), float(f["params"].attrs["rz"])
                      if "params" in f else float("nan"))
    return mus


def fem_steady(study) -> dict:
    """``{name: |Fx| at the end of sliding}`` of every FE run, N."""
    out = {}
    for n in study.names("fem"):
        with study.open(n, "fem") as f:
            out[n] = abs(float(f["force"][-1, 0]))
    return out


def loc_points(study) -> dict:
    """``{(name, point): {fn_C, sr_C, closure, gross}}`` of every localized point."""
    info = {}
    for n in study.names("loc"):
        with study.open(n, "localize") as f:
            for pt in f["points"]:
                g = f["points"][pt]
                iC = int(g["map_steps"][2])
                info[(n, pt)] = {"fn_C": float(g["fn"][iC]), "sr_C": float(g["sr"][iC]),
                                 "closure": float(g.attrs["closure"]),
                                 "gross": gross_sliding_time(g)}
    return info


def _nft(mus) -> list[Tendency]:
    if not mus:
        return []
    falls = all(np.all(np.diff(mu) < 0) for _, mu, _ in mus.values())
    out = [Tendency("nft", "μ falls with fn (Fig. 4)", falls,
                    "μ_ss decreases monotonically over the levels for "
                    + ("every surface" if falls else "not every surface")
                    + " (" + "; ".join(f"{n}: {mu[0]:.3f} → {mu[-1]:.3f}"
                                       for n, (_, mu, _) in mus.items()) + ")")]
    if "nft-rz20" in mus and "nft-rz56" in mus:
        a, b = mus["nft-rz20"][1], mus["nft-rz56"][1]
        ok = a.shape == b.shape and bool(np.all(a > b))
        out.append(Tendency("nft", "The smoother surface has the larger μ (Fig. 4)", ok,
                            f"Rz 20 µm over Rz 56.5 µm by a factor {np.min(a / b):.2f}–"
                            f"{np.max(a / b):.2f} across the levels"))
    return out


def _fem(steady) -> list[Tendency]:
    a, b = steady.get("fem-rz20-p0.25"), steady.get("fem-rz56-p0.25")
    if a is None or b is None:
        return []
    return [Tendency("fem", "The steady friction force decreases as the roughness increases "
                     "(Fig. 6)", a > b, f"{a:.4g} N (Rz 20 µm) vs {b:.4g} N (Rz 56.5 µm) at "
                     "press 0.25 mm")]


def _loc(info) -> list[Tendency]:
    out = []
    a, b = info.get(("loc-rz20-p0.25-center", "center")), info.get(("loc-rz20-p0.45-center",
                                                                     "center"))
    if a and b:
        out.append(Tendency("loc", "Gross sliding at the centre is delayed by deeper pressing "
                            "(Fig. 8)", b["gross"] > a["gross"],
                            f"the centre node reaches half the sliding velocity of gross "
                            f"sliding {a['gross']:.2f} s after the end of pressing at press "
                            f"0.25 mm vs {b['gross']:.2f} s at 0.45 mm"))
    pts = [info.get(("loc-rz20-p0.45-points", k)) for k in ("i", "ii", "iii")]
    if all(pts):
        fns = [p["fn_C"] for p in pts]
        srs = [p["sr_C"] for p in pts]
        out.append(Tendency("loc", "Normal stress falls toward the edge (Fig. 13)",
                            fns[0] > fns[1] > fns[2], "fn at C = " + ", ".join(
                                f"{v:.4f}" for v in fns) + " MPa at nodes (i), (ii), (iii)"))
        out.append(Tendency("loc", "The real contact area is larger at the centre (Fig. 14)",
                            srs[0] > srs[1] > srs[2],
                            "Sr at C = " + ", ".join(f"{v:.4f}" for v in srs)))
    c, d = info.get(("loc-rz20-p0.35-center", "center")), info.get(("loc-rz56-p0.35-center",
                                                                     "center"))
    if c and d:
        out.append(Tendency("loc", "The real contact area is larger for the smoother surface "
                            "(Fig. 11)", c["sr_C"] > d["sr_C"],
                            f"Sr at C = {c['sr_C']:.4f} (Rz 20 µm) vs {d['sr_C']:.4f} "
                            "(Rz 56.5 µm) at press 0.35 mm"))
    return out


#: The paper's tendencies in the order of its figures (the number the report counts).
COUNT = 7


def evaluate(study) -> list[Tendency]:
    """Every tendency whose runs the study holds, in the paper's order.

    ``study`` has ``names(kind)`` and ``open(name, stage)`` (``meso_macro.report.Study``).
    """
    return _nft(nft_mu(study)) + _fem(fem_steady(study)) + _loc(loc_points(study))
