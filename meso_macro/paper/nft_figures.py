"""The per-level mesoscale figures of an nft.h5 and their estimated errors.

An nft.h5 holds, besides the values, a group ``error/`` (docs/outputs.md) with the relative
estimated error of each level's ``sr`` (Sr at ``u_max``), ``ft_ss`` (the steady ft, ft at
``u_max``), ``kn`` and ``kt``, each dataset with an attribute ``method`` saying how the error
was estimated.  A NaN is an error that is not estimated; an artifact written before the
estimates has no ``error/`` and every error NaN.  ``μ_ss = ft(u_max) / fn`` at a prescribed
``fn`` carries the relative error of ``ft_ss``; the sliding stress ``T = τ Sr`` at full
sliding, the one the fit tabulates (docs/model.md §3.2), carries that of ``sr`` (without
``sr``: ``T = ft(u_max)``, that of ``ft_ss``).

:func:`read_levels` reads one artifact's figures (:class:`LevelFigures`), :func:`pm` prints
a value with its error (``0.412 ± 0.006``) and :func:`errors_sentence` says how the errors of
a set of artifacts were estimated; the report (:mod:`meso_macro.paper.report`) and the
tendencies (:mod:`meso_macro.paper.tendencies`) read them from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..artifacts import artifact_config
from ..errors import ArtifactError

#: The mesoscale figures of a level, in the report's order.
QUANTITIES = ("mu_ss", "sr", "T", "kn", "kt")
#: The ``error/`` dataset whose relative error each figure carries (``T``: with ``sr``).
ERROR_OF = {"mu_ss": "ft_ss", "sr": "sr", "T": "sr", "kn": "kn", "kt": "kt"}
#: The ``error/`` datasets of nft.h5.
ERROR_DATASETS = ("sr", "ft_ss", "kn", "kt")


@dataclass(frozen=True)
class LevelFigures:
    """The mesoscale figures of one NFT, level by level.

    Attributes
    ----------
    fn : numpy.ndarray
        (L,) normal-stress levels, MPa.
    value : dict of str to numpy.ndarray
        (L,) realization means of each of :data:`QUANTITIES`: ``mu_ss``, ``sr`` (at
        ``u_max``), ``T`` (MPa: ``τ Sr``, or ``ft(u_max)`` without ``sr``), ``kn``, ``kt``
        (MPa/mm, ``inf`` in full contact); NaN where the artifact lacks the dataset.
    rel : dict of str to numpy.ndarray
        (L,) relative estimated error of each quantity (NaN: not estimated).
    methods : dict of str to str
        ``{error dataset: method}`` of the ``error/`` datasets present; empty when the
        artifact has no ``error/``.
    rz : float
        The surface's Rz, mm (NaN when the artifact has no ``params``).
    model : str
        The mesoscale model the campaign ran on (``gw`` or ``bem``).
    wall_time_s : float
        The stage's wall time, s (NaN when not recorded).
    """

    fn: np.ndarray
    value: dict = field(default_factory=dict)
    rel: dict = field(default_factory=dict)
    methods: dict = field(default_factory=dict)
    rz: float = float("nan")
    model: str = "gw"
    wall_time_s: float = float("nan")

    def error(self, q: str) -> np.ndarray:
        """(L,) absolute estimated error of quantity ``q`` (NaN where not estimated or where
        the value is not finite)."""
        v = self.value[q]
        with np.errstate(invalid="ignore"):
            return np.where(np.isfinite(v), np.abs(v * self.rel[q]), np.nan)


def _mean(f, name, L, last=False):
    """Realization mean (axis 1) of dataset ``name`` (its last sample along axis 2 with
    ``last``), or (L,) NaN when ``f`` lacks it."""
    if name not in f:
        return np.full(L, np.nan)
    a = np.asarray(f[name][()], float)
    if last:
        a = a[..., -1]
    with np.errstate(invalid="ignore"):
        return a.mean(axis=1) if a.ndim > 1 else a


def _tau(f) -> float:
    """``material.tau`` of the artifact's recorded config (NaN when it has none)."""
    import yaml

    try:
        return float(artifact_config(f)["material"]["tau"])
    except (KeyError, TypeError, ValueError, yaml.YAMLError):
        return float("nan")


def _sliding_stress(f, value, errs, L):
    """``(T, its relative error)``: ``τ Sr`` with ``error/sr``, else ``ft(u_max)`` with
    ``error/ft_ss``."""
    tau = _tau(f) if "sr" in f else float("nan")
    if np.isfinite(tau):
        return tau * value["sr"], errs["sr"]
    T = np.asarray(f["ft_mean"][()], float)[:, -1] if "ft_mean" in f else np.full(L, np.nan)
    return T, errs["ft_ss"]


def read_levels(f) -> LevelFigures:
    """The per-level figures and relative errors of an open nft.h5 ``f``.

    Raises
    ------
    ArtifactError
        An ``error/`` dataset whose shape is not (L,).
    """
    fn = np.asarray(f["fn"][()], float)
    L = fn.size
    value = {"mu_ss": _mean(f, "mu_ss", L), "sr": _mean(f, "sr", L, last=True),
             "kn": _mean(f, "kn", L), "kt": _mean(f, "kt", L)}
    errs, methods = {}, {}
    for name in ERROR_DATASETS:
        key = f"error/{name}"
        if key not in f:
            errs[name] = np.full(L, np.nan)
            continue
        e = np.asarray(f[key][()], float)
        if e.shape != (L,):
            raise ArtifactError(f"has shape {e.shape}, expected ({L},): one relative error "
                                "per level (docs/outputs.md)", path=f.filename, key=key)
        errs[name] = np.abs(e)
        method = f[key].attrs.get("method", "not stated")
        methods[name] = method.decode() if isinstance(method, bytes) else str(method)
    rel = {q: errs[ERROR_OF[q]] for q in QUANTITIES}
    value["T"], rel["T"] = _sliding_stress(f, value, errs, L)
    rz = float(f["params"].attrs["rz"]) if "params" in f and "rz" in f["params"].attrs \
        else float("nan")
    return LevelFigures(fn, {q: value[q] for q in QUANTITIES}, rel, methods, rz,
                        str(f.attrs.get("model", "gw")),
                        float(f.attrs.get("wall_time_s", np.nan)))


def _decimals(v: float, decimals, sig: int) -> int:
    if decimals is not None:
        return decimals
    if v == 0:
        return sig - 1
    return max(0, sig - 1 - math.floor(math.log10(abs(v))))


def pm(value: float, rel: float, decimals: int | None = None, sig: int = 4) -> str:
    """``value ± error`` with the absolute error ``|value| rel``.

    Parameters
    ----------
    value : float
    rel : float
        Relative estimated error; NaN (not estimated) prints the value alone.
    decimals : int, optional
        Decimal places of the value (and of the error); by default those of ``sig``
        significant digits of the value.
    sig : int

    Returns
    -------
    str
        E.g. ``"0.412 ± 0.006"``; an error that rounds to zero at the value's decimal places
        but is not zero takes the decimal places of its first significant digit, and the
        value with it (``"0.4123 ± 0.0003"``); an exact value is ``"1.0000 ± 0"``; a
        non-finite value (``inf`` in full contact) is printed alone.
    """
    value, rel = float(value), float(rel)
    if not math.isfinite(value):
        return f"{value}"
    d = _decimals(value, decimals, sig)
    if not math.isfinite(rel):
        return f"{value:.{d}f}"
    err = abs(value * rel)
    if err == 0:
        return f"{value:.{d}f} ± 0"
    if float(f"{err:.{d}f}") == 0:          # the error's first digit decides the precision
        d = -math.floor(math.log10(float(f"{err:.0e}")))
    return f"{value:.{d}f} ± {err:.{d}f}"


def errors_sentence(levels: dict) -> str:
    """How the errors of the artifacts ``levels`` (``{label: LevelFigures}``) were estimated.

    Returns
    -------
    str
        One paragraph: each ``method`` with the artifacts and ``error/`` datasets it
        estimated, the artifacts without ``error/`` (whose figures carry no error), and how
        the figures derive theirs; empty when ``levels`` is empty.
    """
    if not levels:
        return ""
    by: dict[str, list[str]] = {}
    bare = []
    for label, lv in levels.items():
        if not lv.methods:
            bare.append(label)
            continue
        groups: dict[str, list[str]] = {}
        for ds, m in lv.methods.items():
            groups.setdefault(m, []).append(ds)
        for m, dss in groups.items():
            by.setdefault(m, []).append(f"{label} ({', '.join(dss)})")
    if not by:
        return ("Errors: no NFT of this study has `error/` (" + ", ".join(bare) + "; written "
                "before the estimates): the mesoscale figures are printed without errors and "
                "the tendencies decided on the values alone.")
    parts = ["Errors: each mesoscale figure is printed as value ± its estimated error "
             "(nft.h5 `error/`, relative; μ_ss = ft(u_max)/fn carries the steady ft's, "
             "`error/ft_ss`, and the sliding stress T = τ Sr at full sliding (docs/model.md "
             "§3.2) Sr's, `error/sr`); a figure without ± has no estimate."]
    parts += [f"Estimated by *{m}*: " + "; ".join(where) + "." for m, where in by.items()]
    if bare:
        one = len(bare) == 1
        parts.append(", ".join(bare) + (" has" if one else " have") + " no `error/` (written "
                     "before the estimates): errors unknown, the tendencies on "
                     + ("it" if one else "them") + " decided on the values alone.")
    return " ".join(parts)
