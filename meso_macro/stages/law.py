"""The FE contact law of a run, built by the stages from a fit artifact and the config.

The friction package (:mod:`meso_macro.friction`) takes parameters only; this module reads
the fit artifact's ``/params`` (written by :mod:`meso_macro.stages.fit`) and applies the
config-derived defaults of ``fem.law`` (the Coulomb penalty ``100 E/h_contact``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ArtifactError, ConfigError
from ..friction.laws import Law, make_law
from ..friction.params import RATE_KEYS, RATE_MODES

#: The scalar parameters every fit artifact's /params carries.
FIT_KEYS = ("alpha_n", "alpha_t", "tau", "b", "r")
#: The optional form keys and tables (absent in artifacts of the exp/constant form).
FORM_KEYS = ("sliding", "stiffness", "fn_levels", "T_levels", "alpha_t_levels", "memory",
             "w_levels", "f_levels", "turn_levels", "e_levels", "kt_levels", "h_elements",
             "c_elements", "gamma")

#: The memory form's keys, left out when the fit carries the rate terms.
MEMORY_KEYS = ("memory", "w_levels", "f_levels", "turn_levels", "e_levels", "kt_levels",
               "h_elements", "c_elements", "gamma")


def _attr(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v.item() if hasattr(v, "item") else v


def fit_attrs(f, path=None) -> dict:
    """The ``/params`` attributes of an open fit artifact as plain Python values.

    Raises
    ------
    ArtifactError
        No ``/params`` group.
    """
    if "params" not in f:
        raise ArtifactError("no /params group (not a fit artifact?)", path=path, key="params")
    return {k: _attr(v) for k, v in f["params"].attrs.items()}


def law_from_fit(src, evolution: str | None = None, alpha_n: float | None = None,
                 alpha_t: float | None = None) -> Law:
    """The subloading law identified by ``mmc fit``.

    Parameters
    ----------
    src : h5py.File, path-like or mapping
        An open fit artifact, its path, or a mapping of its ``/params`` (or the fit stage's
        summary ``["params"]``).
    evolution : {"cot", "log"}, optional
        Must agree with the artifact's (``r`` was fitted for that law); None takes it.
    alpha_n, alpha_t : float, optional
        Overrides of ``fem.law.alpha_n/alpha_t``; None keeps the fitted ones.  An ``alpha_t``
        override replaces a tabulated ``αt(fn)`` by that constant.

    Returns
    -------
    Law

    Raises
    ------
    ArtifactError
        Not a fit artifact, missing parameters, or an evolution law other than the fitted one.
    """
    path = None
    if isinstance(src, (str, Path)):
        from ..artifacts import open_artifact

        path = src
        with open_artifact(src, "fit") as f:
            attrs = fit_attrs(f, path)
    elif hasattr(src, "attrs") and hasattr(src, "keys"):  # an open h5py.File / Group
        path = getattr(src, "filename", None)
        attrs = fit_attrs(src, path)
    else:
        attrs = dict(src)
    missing = [k for k in FIT_KEYS if k not in attrs]
    if missing:
        raise ArtifactError(f"missing fitted parameter(s) {', '.join(missing)}", path=path,
                            key="params")
    fitted = str(attrs.get("evolution", "cot"))
    if evolution is not None and evolution != fitted:
        raise ArtifactError(f"was fitted with evolution {fitted!r}, not {evolution!r}; refit "
                            f"with fit.evolution={evolution}", path=path, key="fit.evolution")
    prm = {k: float(attrs[k]) for k in FIT_KEYS}
    prm.update({k: attrs[k] for k in FORM_KEYS if k in attrs})
    rate = {k: float(attrs[k]) for k in RATE_KEYS if k in attrs}
    if rate and RATE_MODES in attrs:
        rate[RATE_MODES] = np.asarray(attrs[RATE_MODES], float).reshape(-1, 4).tolist()
    if rate:   # the rate and state terms carry the single surface (docs/model.md §8.6)
        prm = {k: v for k, v in prm.items() if k not in MEMORY_KEYS} | rate
    if alpha_n is not None:
        prm["alpha_n"] = float(alpha_n)
    if alpha_t is not None:
        prm["alpha_t"] = float(alpha_t)
        prm["stiffness"] = "constant"
        prm.pop("alpha_t_levels", None)
    try:
        return make_law("subloading", evolution=fitted, **prm)
    except ValueError as e:
        raise ArtifactError(str(e), path=path, key="params") from None


def law_from_config(cfg: dict, fit=None) -> Law:
    """The FE contact law of a resolved config (``fem.law``), as the schema documents.

    Parameters
    ----------
    cfg : dict
        Resolved config.
    fit : h5py.File, path-like or mapping, optional
        The fit artifact; required for ``fem.law.type = subloading``.

    Returns
    -------
    Law
        subloading: :func:`law_from_fit` with ``fit.evolution`` and the ``fem.law.alpha_n``,
        ``alpha_t`` overrides (null keeps the fitted values).  coulomb: ``μ = fem.law.mu``,
        ``αn = fem.law.alpha_n`` or ``100 E/h_contact``, ``αt = fem.law.alpha_t`` or ``αn``.

    Raises
    ------
    ConfigError
        subloading without a fit artifact.
    """
    law = cfg["fem"]["law"]
    if law["type"] == "subloading":
        if fit is None:
            raise ConfigError("the subloading law needs a fit artifact (--fit fit.h5) or "
                              "fem.law.type=coulomb", key="fem.law.type")
        return law_from_fit(fit, cfg.get("fit", {}).get("evolution"), law.get("alpha_n"),
                            law.get("alpha_t"))
    an = law.get("alpha_n")
    if an is None:
        an = 100.0 * cfg["material"]["E"] / cfg["fem"]["mesh"]["h_contact"]
    at = law.get("alpha_t")
    if at is None:
        at = an
    return make_law("coulomb", mu=law["mu"], alpha_n=an, alpha_t=at)


def nft_range(fit) -> tuple | None:
    """``(fn_1, fn_L)``: the NFT level range a fit artifact was identified on (MPa), ``fn_1``
    the lowest knot of the law's tables (the NFT's light levels included, docs/model.md §7).

    Parameters
    ----------
    fit : h5py.File or None
        The open fit artifact (its ``fn`` dataset).

    Returns
    -------
    tuple of float or None
        None without an artifact (Coulomb runs) or without ``fn``.
    """
    if fit is None or "fn" not in fit:
        return None
    fn = np.asarray(fit["fn"][()], dtype=np.float64)
    knots = fit["params"].attrs.get("fn_levels") if "params" in fit else None
    lo = float(fn[0]) if knots is None or np.size(knots) == 0 else min(float(fn[0]),
                                                                        float(np.min(knots)))
    return lo, float(fn[-1])


def count_outside(fn, fn_range) -> int:
    """Node-steps in contact (``fn > 0``) with ``fn`` outside ``fn_range`` (inclusive ends).

    Parameters
    ----------
    fn : (T, c) array_like
        Normal stress history of the candidates (MPa).
    fn_range : (float, float) or None
        ``(fn_1, fn_L)``; None counts nothing.

    Returns
    -------
    int
    """
    if fn_range is None:
        return 0
    fn = np.asarray(fn, dtype=np.float64)
    lo, hi = fn_range
    tol = 1e-12 * hi
    touching = fn > 0.0
    return int(np.count_nonzero(touching & ((fn < lo - tol) | (fn > hi + tol))))


__all__ = ["law_from_fit", "law_from_config", "fit_attrs", "nft_range", "count_outside",
           "FIT_KEYS", "FORM_KEYS"]
