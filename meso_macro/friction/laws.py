"""The façade the FE stage calls: build a friction law, update many contact points at once.

Example
-------
>>> from meso_macro.friction.laws import make_law
>>> law = make_law("subloading", alpha_n=60.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)
>>> state = law.initial_state(2)                  # (2, 3) zeros: [ft_x, ft_y, R]
>>> p = [0.004, -0.001]                            # penetration (mm); the 2nd point is open
>>> du = [[1e-3, 0.0], [1e-3, 0.0]]                # increment of u (mm)
>>> fn, ft, C, state1 = law.update(p, du, state)   # fn (2,), ft (2, 2), C (2, 3, 3)

Conventions (spec §2, shared by both scales)
--------------------------------------------
* ``p`` (n,) mm: normal penetration of the rubber into the flat at the end of the step
  (``p > 0`` in contact, ``p ≤ 0`` open).  ``fn = αn max(p, 0) ≥ 0`` is compressive.
* ``du`` (n, 2) mm: increment over the step of ``u``, the tangential displacement of the
  flat relative to the rubber.  In the FE scene ``u = X(t) e_x − (u_x, u_y)`` of the node.
* ``ft`` (n, 2) MPa: friction stress acting on the rubber; it points along the elastic part of
  ``u`` (the flat drags the rubber).  The nodal force on the rubber node is ``ft × area``
  in-plane plus ``fn × area`` pushing the node out of the flat.
* ``C`` (n, 3, 3) MPa/mm: ``∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)``, not symmetric.  With the
  node displacement ``a``: ``∂Δu/∂a = −I`` (in-plane), so ``∂ft/∂a = −C[:, :2, :2]``.
* ``state`` (n, 3) = ``[ft_x, ft_y, R]`` (:mod:`meso_macro.friction.state`), returned new; the
  input state is never modified.  Commit it only when the FE step converges.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..errors import ArtifactError, ConfigError
from . import coulomb as _coul
from . import state as _st
from . import subloading as _sub

#: Tolerance of the slip classification: slip when ``R ≥ 1 − SLIP_TOL``.
SLIP_TOL = 1e-9

#: Law kinds known to :func:`make_law`.
KINDS = ("subloading", "coulomb")


class LawResult(NamedTuple):
    """What :meth:`Law.update` returns (unpacks as a 4-tuple)."""

    fn: np.ndarray          #: (n,) normal stress (MPa)
    ft: np.ndarray          #: (n, 2) friction stress on the rubber (MPa)
    C: np.ndarray | None    #: (n, 3, 3) consistent tangent (MPa/mm), None without tangent
    state: np.ndarray       #: (n, 3) new state [ft_x, ft_y, R]


@dataclass(frozen=True)
class Law:
    """A friction law with fixed parameters: call :meth:`update` for many points at once.

    Build with :func:`make_law`, :func:`law_from_fit` or :func:`law_from_config`.

    Attributes
    ----------
    kind : {"subloading", "coulomb"}
    parameters : SubloadingParams or CoulombParams
    n_state : int
        Number of state variables per point (3).
    """

    kind: str
    parameters: Any
    n_state: int = _st.N_STATE

    @property
    def params(self) -> dict:
        """The parameters as a plain dict (JSON-able)."""
        return self.parameters.as_dict()

    def initial_state(self, n: int) -> np.ndarray:
        """Virgin state of ``n`` points, ``(n, 3)`` zeros."""
        return _st.initial_state(n)

    def strength(self, fn):
        """Steady-sliding friction stress at normal stress ``fn``: ``T(fn)`` or ``μ fn``."""
        return self.parameters.strength(fn)

    def update(self, p, du, state, tangent: bool = True) -> LawResult:
        """Return mapping over ``n`` points (pure).

        Parameters
        ----------
        p : (n,) array_like
            Normal penetration at the end of the step (mm).
        du : (n, 2) array_like
            Increment of ``u`` over the step (mm).
        state : (n, 3) array_like
            State at the start of the step; not modified.
        tangent : bool
            Compute ``C`` (default) or not (``C`` is None, faster).

        Returns
        -------
        LawResult
            ``(fn, ft, C, state)``.
        """
        if self.kind == "subloading":
            out = _sub.update(p, du, state, self.parameters, tangent)
        else:
            out = _coul.update(p, du, state, self.parameters, tangent)
        return LawResult(*out)

    def kernels(self):
        """Jitted kernels for numba callers: ``(with_tangent, without_tangent, args)``.

        Call ``with_tangent(p, du, state, *args) -> (fn, ft, C, new_state)`` and
        ``without_tangent(p, du, state, *args) -> (fn, ft, new_state)`` with C-contiguous
        float64 arrays.
        """
        if self.kind == "subloading":
            return (_sub.update_kernel, _sub.update_kernel_notangent,
                    (self.parameters.array(), self.parameters.code))
        return _coul.update_kernel, _coul.update_kernel_notangent, (self.parameters.array(),)

    def stick_slip(self, state, fn=None) -> np.ndarray:
        """Classify points: 0 open, 1 stick, 2 slip (see :func:`stick_slip`)."""
        return stick_slip(state, fn)


def make_law(kind: str, **params) -> Law:
    """Build a friction law.

    Parameters
    ----------
    kind : {"subloading", "coulomb"}
    **params
        subloading: ``alpha_n, alpha_t, tau, b, r`` and optional ``evolution`` ("cot" or
        "log"); coulomb: ``mu, alpha_n, alpha_t``.

    Returns
    -------
    Law

    Raises
    ------
    ValueError
        Unknown kind, missing/unknown or out-of-range parameters.
    """
    if kind == "subloading":
        cls = _sub.SubloadingParams
    elif kind == "coulomb":
        cls = _coul.CoulombParams
    else:
        raise ValueError(f"unknown friction law {kind!r}: choose one of {', '.join(KINDS)}")
    try:
        prm = cls(**params)
    except TypeError as e:
        raise ValueError(f"{kind} law parameters: {e}") from None
    return Law(kind, prm)


def stick_slip(state, fn=None, tol: float = SLIP_TOL) -> np.ndarray:
    """Stick/slip classification of contact points from their state.

    Slip when ``R ≥ 1 − tol``: for the subloading law ``R`` is the normal-sliding ratio (``R = 1``
    is the sliding-yield surface); for the Coulomb law the state's ``R = |ft|/(μ fn)``, so the
    same test is ``|ft| = μ fn``.

    Parameters
    ----------
    state : (n, 3) array_like
    fn : (n,) array_like, optional
        Normal stress; points with ``fn ≤ 0`` are classified open.  Without it, open contact
        (state all zero) counts as stick.
    tol : float

    Returns
    -------
    numpy.ndarray
        (n,) int8: 0 open, 1 stick, 2 slip.
    """
    s = _st.as_state(state)
    out = np.where(s[:, _st.R] >= 1.0 - tol, 2, 1).astype(np.int8)
    if fn is not None:
        fn = np.asarray(fn, dtype=np.float64).reshape(-1)
        if fn.shape[0] != s.shape[0]:
            raise ValueError(f"fn has {fn.shape[0]} points, state has {s.shape[0]}")
        out[~(fn > 0.0)] = 0
    return out


# ----------------------------------------------------------------------------- builders
_FIT_KEYS = ("alpha_n", "alpha_t", "tau", "b", "r")


def law_from_fit(src, evolution: str | None = None, alpha_n: float | None = None,
                 alpha_t: float | None = None) -> Law:
    """The subloading law identified by ``mmc fit``.

    Parameters
    ----------
    src : h5py.File, path-like or mapping
        An open fit artifact, its path, or a mapping with ``alpha_n, alpha_t, tau, b, r`` and
        ``evolution`` (e.g. ``dict(f["params"].attrs)`` or the fit stage's summary
        ``["params"]``).
    evolution : {"cot", "log"}, optional
        Must agree with the artifact's (``r`` was fitted for that law); None takes it.
    alpha_n, alpha_t : float, optional
        Overrides of the fitted stiffnesses (``fem.law.alpha_n/alpha_t``); None keeps them.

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
            attrs = _fit_attrs(f, path)
    elif hasattr(src, "attrs") and hasattr(src, "keys"):  # an open h5py.File / Group
        path = getattr(src, "filename", None)
        attrs = _fit_attrs(src, path)
    else:
        attrs = dict(src)
    missing = [k for k in _FIT_KEYS if k not in attrs]
    if missing:
        raise ArtifactError(f"missing fitted parameter(s) {', '.join(missing)}", path=path,
                            key="params")
    fitted = str(attrs.get("evolution", "cot"))
    if evolution is not None and evolution != fitted:
        raise ArtifactError(f"was fitted with evolution {fitted!r}, not {evolution!r}; refit "
                            f"with fit.evolution={evolution}", path=path, key="fit.evolution")
    prm = {k: float(attrs[k]) for k in _FIT_KEYS}
    if alpha_n is not None:
        prm["alpha_n"] = float(alpha_n)
    if alpha_t is not None:
        prm["alpha_t"] = float(alpha_t)
    try:
        return make_law("subloading", evolution=fitted, **prm)
    except ValueError as e:
        raise ArtifactError(str(e), path=path, key="params") from None


def _fit_attrs(f, path):
    g = f["params"] if "params" in f else None
    if g is None:
        raise ArtifactError("no /params group (not a fit artifact?)", path=path, key="params")
    out = {}
    for k, v in g.attrs.items():
        out[k] = v.decode() if isinstance(v, bytes) else (v.item() if hasattr(v, "item") else v)
    return out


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


def describe(law: Law) -> str:
    """One-line JSON description of a law (kind and parameters)."""
    return json.dumps({"kind": law.kind, **law.params}, sort_keys=True)


__all__ = ["Law", "LawResult", "make_law", "stick_slip", "law_from_fit", "law_from_config",
           "describe", "SLIP_TOL", "KINDS"]
