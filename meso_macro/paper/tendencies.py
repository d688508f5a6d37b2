"""The paper's seven stated tendencies, decided from a study folder's artifacts.

``make paper`` writes the same runs twice, on the GW mesoscale (``results/paper``) and on the
BEM (``results/paper/bem``); :func:`evaluate` decides each tendency of Ozaki et al. (2020) from
the numbers of one folder, so the report can say for each whether it holds under either
mesoscale.  A tendency whose runs are missing from the folder is left out.

Each tendency is an ordering or a trend: a set of differences that must all be positive
(``μ`` of one level minus ``μ`` of the next, ...).  :func:`decide` gives one of three verdicts
(:class:`Verdict`): it **fails** when a difference is not positive; it **holds** when every
difference is positive and none is smaller than its combined estimated error
``sqrt(e1² + e2²)`` (the errors of the two figures compared, nft.h5 ``error/``:
:mod:`meso_macro.paper.nft_figures`); it is **within error** when the ordering is present in the
values but a difference that decides it is smaller than its combined error.  A difference
whose error is not estimated (NaN: an artifact without ``error/``, a localization) or that
rests on FE numbers only (no mesoscale error) decides holds or fails on its value alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .nft_figures import LevelFigures, pm, read_levels


class Verdict(StrEnum):
    """The outcome of a tendency: ``holds``, ``within error`` or ``fails``."""

    HOLDS = "holds"
    WITHIN_ERROR = "within error"
    FAILS = "fails"


@dataclass(frozen=True)
class Margin:
    """The difference that decides a tendency, against its combined estimated error.

    Attributes
    ----------
    diff : float
        The difference in the claimed direction (positive: the ordering is present); NaN
        when there is nothing to compare.
    error : float or None
        Its combined estimated error; NaN when not estimated, ``None`` when the tendency
        rests on FE numbers only (no mesoscale error applies).
    units : str
        Units of ``diff`` and ``error`` (``""``: dimensionless).
    where : str
        The comparison (e.g. ``"nft-rz20 0.1 → 0.2 MPa"``).
    """

    diff: float
    error: float | None = None
    units: str = ""
    where: str = ""

    def __str__(self) -> str:
        """``Δ = +0.01 at <where> against a combined error of 0.017`` (``, error not
        estimated`` when NaN, nothing when ``None``); ``–`` when there is no difference."""
        if not np.isfinite(self.diff):
            return "–"
        u = f" {self.units}" if self.units else ""
        text = f"Δ = {self.diff:+.3g}{u}" + (f" at {self.where}" if self.where else "")
        if self.error is None:
            return text
        if np.isfinite(self.error):
            return text + f" against a combined error of {self.error:.2g}{u}"
        return text + ", error not estimated"


@dataclass(frozen=True)
class Tendency:
    """One stated tendency of the paper, decided.

    Attributes
    ----------
    section : str
        The report section it belongs to (``nft``, ``fem``, ``loc``).
    claim : str
        The claim, with the paper's figure.
    verdict : Verdict
    detail : str
        The numbers it was decided on.
    margin : Margin
        The deciding difference and its combined error.
    """

    section: str
    claim: str
    verdict: Verdict
    detail: str
    margin: Margin


def decide(diffs, errors=None, units: str = "", where=None) -> tuple[Verdict, Margin]:
    """The verdict on differences that must all be positive, and the deciding one.

    Parameters
    ----------
    diffs : array_like
        The differences in the claimed direction.
    errors : array_like, optional
        Their combined estimated errors (NaN: not estimated); ``None``: FE numbers, no
        mesoscale error applies.
    units : str
    where : sequence of str, optional
        A label of each comparison.

    Returns
    -------
    verdict : Verdict
        ``fails`` when a difference is not positive (or NaN); else ``within error`` when a
        difference is smaller than its error; else ``holds`` (also when there is nothing to
        compare).
    margin : Margin
        The deciding comparison: the smallest difference when the verdict fails; otherwise
        the one with the smallest difference-to-error ratio among those with an estimated
        error, or the smallest difference when none has one.
    """
    d = np.asarray(diffs, float).ravel()
    e = (np.full(d.shape, np.nan) if errors is None
         else np.abs(np.asarray(errors, float).ravel()))
    labels = list(where) if where is not None else [""] * d.size
    if d.size == 0:
        return Verdict.HOLDS, Margin(float("nan"), None if errors is None else float("nan"),
                                     units)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(np.isfinite(e), d / e, np.nan)
    if not np.all(d > 0):
        verdict, k = Verdict.FAILS, int(np.argmin(np.where(np.isnan(d), -np.inf, d)))
    else:
        verdict = Verdict.WITHIN_ERROR if np.any(d < e) else Verdict.HOLDS
        k = int(np.nanargmin(ratio)) if np.isfinite(ratio).any() else int(np.argmin(d))
    err = None if errors is None else float(e[k])
    return verdict, Margin(float(d[k]), err, units, labels[k])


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


def nft_levels(study) -> dict[str, LevelFigures]:
    """``{name: LevelFigures}`` of every NFT of the study: the per-level figures and their
    relative estimated errors (:func:`meso_macro.paper.nft_figures.read_levels`)."""
    out = {}
    for n in study.names("nft"):
        with study.open(n, "nft") as f:
            out[n] = read_levels(f)
    return out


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


def _mu(lv: LevelFigures, i: int) -> str:
    return pm(lv.value["mu_ss"][i], lv.rel["mu_ss"][i], 3)


def _mu_falls(levels: dict[str, LevelFigures]) -> Tendency:
    diffs, errs, where = [], [], []
    for n, lv in levels.items():
        mu, e = lv.value["mu_ss"], lv.error("mu_ss")
        diffs += list(mu[:-1] - mu[1:])
        errs += list(np.hypot(e[:-1], e[1:]))
        where += [f"{n} {lv.fn[i]:g} → {lv.fn[i + 1]:g} MPa" for i in range(mu.size - 1)]
    verdict, margin = decide(diffs, errs, "", where)
    how = {Verdict.HOLDS: "every surface",
           Verdict.WITHIN_ERROR: "every surface, by less than the combined estimated error "
                                 "at some step",
           Verdict.FAILS: "not every surface"}[verdict]
    return Tendency("nft", "μ falls with fn (Fig. 4)", verdict,
                    f"μ_ss decreases monotonically over the levels for {how} ("
                    + "; ".join(f"{n}: {_mu(lv, 0)} → {_mu(lv, -1)}"
                                for n, lv in levels.items()) + ")", margin)


def _smoother_larger(a: LevelFigures, b: LevelFigures) -> Tendency:
    claim = "The smoother surface has the larger μ (Fig. 4)"
    if a.fn.shape != b.fn.shape:
        return Tendency("nft", claim, Verdict.FAILS, "the two NFTs have different levels",
                        Margin(float("nan"), float("nan")))
    ma, mb = a.value["mu_ss"], b.value["mu_ss"]
    verdict, margin = decide(ma - mb, np.hypot(a.error("mu_ss"), b.error("mu_ss")), "",
                             [f"fn = {f:g} MPa" for f in a.fn])
    return Tendency("nft", claim, verdict,
                    f"Rz 20 µm over Rz 56.5 µm by a factor {np.min(ma / mb):.2f}–"
                    f"{np.max(ma / mb):.2f} across the levels", margin)


def _nft(levels: dict[str, LevelFigures]) -> list[Tendency]:
    if not levels:
        return []
    out = [_mu_falls(levels)]
    if "nft-rz20" in levels and "nft-rz56" in levels:
        out.append(_smoother_larger(levels["nft-rz20"], levels["nft-rz56"]))
    return out


def _fem(steady) -> list[Tendency]:
    a, b = steady.get("fem-rz20-p0.25"), steady.get("fem-rz56-p0.25")
    if a is None or b is None:
        return []
    verdict, margin = decide([a - b], None, "N", ["Rz 20 µm − Rz 56.5 µm"])
    return [Tendency("fem", "The steady friction force decreases as the roughness increases "
                     "(Fig. 6)", verdict, f"{a:.4g} N (Rz 20 µm) vs {b:.4g} N (Rz 56.5 µm) at "
                     "press 0.25 mm", margin)]


def _edge(pts) -> list[Tendency]:
    """Figs. 13 and 14: fn (FE) and Sr (the localization, no error estimate) at C falling
    from node (i) to (iii)."""
    fns = [p["fn_C"] for p in pts]
    srs = [p["sr_C"] for p in pts]
    steps = ["(i) − (ii)", "(ii) − (iii)"]
    v_fn, m_fn = decide(-np.diff(fns), None, "MPa", steps)
    v_sr, m_sr = decide(-np.diff(srs), [np.nan, np.nan], "", steps)
    return [Tendency("loc", "Normal stress falls toward the edge (Fig. 13)", v_fn,
                     "fn at C = " + ", ".join(f"{v:.4f}" for v in fns)
                     + " MPa at nodes (i), (ii), (iii)", m_fn),
            Tendency("loc", "The real contact area is larger at the centre (Fig. 14)", v_sr,
                     "Sr at C = " + ", ".join(f"{v:.4f}" for v in srs), m_sr)]


def _loc(info) -> list[Tendency]:
    out = []
    a, b = info.get(("loc-rz20-p0.25-center", "center")), info.get(("loc-rz20-p0.45-center",
                                                                     "center"))
    if a and b:
        verdict, margin = decide([b["gross"] - a["gross"]], None, "s",
                                 ["press 0.45 mm − 0.25 mm"])
        out.append(Tendency("loc", "Gross sliding at the centre is delayed by deeper pressing "
                            "(Fig. 8)", verdict,
                            f"the centre node reaches half the sliding velocity of gross "
                            f"sliding {a['gross']:.2f} s after the end of pressing at press "
                            f"0.25 mm vs {b['gross']:.2f} s at 0.45 mm", margin))
    pts = [info.get(("loc-rz20-p0.45-points", k)) for k in ("i", "ii", "iii")]
    if all(pts):
        out += _edge(pts)
    c, d = info.get(("loc-rz20-p0.35-center", "center")), info.get(("loc-rz56-p0.35-center",
                                                                     "center"))
    if c and d:
        verdict, margin = decide([c["sr_C"] - d["sr_C"]], [np.nan], "",
                                 ["Rz 20 µm − Rz 56.5 µm"])
        out.append(Tendency("loc", "The real contact area is larger for the smoother surface "
                            "(Fig. 11)", verdict,
                            f"Sr at C = {c['sr_C']:.4f} (Rz 20 µm) vs {d['sr_C']:.4f} "
                            "(Rz 56.5 µm) at press 0.35 mm", margin))
    return out


#: The paper's tendencies in the order of its figures (the number the report counts).
COUNT = 7


def evaluate(study) -> list[Tendency]:
    """Every tendency whose runs the study holds, in the paper's order.

    ``study`` has ``names(kind)`` and ``open(name, stage)`` (``meso_macro.paper.report.Study``).
    """
    return _nft(nft_levels(study)) + _fem(fem_steady(study)) + _loc(loc_points(study))
