"""The façade the FE stage calls: build a friction law, update many contact points at once.

Example
-------
>>> from meso_macro.friction.laws import make_law
>>> law = make_law("subloading", alpha_n=60.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)
>>> state = law.initial_state(2)                  # (2, 3) zeros: [ft_x, ft_y, R]
>>> p = [0.004, -0.001]                            # penetration (mm); the 2nd point is open
>>> du = [[1e-3, 0.0], [1e-3, 0.0]]                # increment of u (mm)
>>> fn, ft, C, state1 = law.update(p, du, state)   # fn (2,), ft (2, 2), C (2, 3, 3)

Conventions (docs/model.md §2.1, shared by both scales)
-------------------------------------------------------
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
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np

from . import coulomb as _coul
from . import rate_subloading as _rsub
from . import state as _st
from . import subloading as _sub
from .params import RATE_KEYS, RATE_MODES, RateParams

#: Tolerance of the slip classification: slip when ``R ≥ 1 − SLIP_TOL``.
SLIP_TOL = 1e-9


@dataclass(frozen=True)
class LawType:
    """One entry of the law registry: how a kind is parameterised and computed.

    Attributes
    ----------
    params : type
        The parameter class (``SubloadingParams``, ``CoulombParams``): ``params(**kw)``
        validates, ``.kernel_args()`` packs the kernel arguments, ``.strength(fn)``,
        ``.as_dict()``, ``.alpha_n``, ``.fn_range``.
    module : module
        Provides ``update(p, du, state, params, tangent)`` and ``kernel(tangent)``.
    code : int
        The kind's code in the point driver's jitted loop.
    """

    params: type
    module: ModuleType
    code: int


#: The law registry: kind -> :class:`LawType`.
REGISTRY: dict[str, LawType] = {
    "subloading": LawType(_sub.SubloadingParams, _sub, 0),
    "coulomb": LawType(_coul.CoulombParams, _coul, 1),
}

#: Law kinds known to :func:`make_law`.
KINDS = tuple(REGISTRY)


class LawResult(NamedTuple):
    """What :meth:`Law.update` returns (unpacks as a 4-tuple)."""

    fn: np.ndarray          #: (n,) normal stress (MPa)
    ft: np.ndarray          #: (n, 2) friction stress on the rubber (MPa)
    C: np.ndarray | None    #: (n, 3, 3) consistent tangent (MPa/mm), None without tangent
    state: np.ndarray       #: (n, 3) new state [ft_x, ft_y, R]


@dataclass(frozen=True)
class Law:
    """A friction law with fixed parameters: call :meth:`update` for many points at once.

    Build with :func:`make_law` (the stages build it from a fit artifact or the config:
    :mod:`meso_macro.stages.law`).

    Attributes
    ----------
    kind : {"subloading", "coulomb"}
    parameters : SubloadingParams or CoulombParams
    n_state : int
        Number of state variables per point (3; 3 + J with the rate terms of J modes).
    rate : RateParams or None
        The rate and state terms, None when they do not act.
    rprm : ndarray or None
        Their kernel array ``[F_s, F_k, κ, ξ, c, V_0, V_r]``.
    dt : float
        The time step (s) of :meth:`update` with the rate terms (:meth:`at_step`).
    """

    kind: str
    parameters: Any
    n_state: int = _st.N_STATE
    rate: RateParams | None = None
    rprm: np.ndarray | None = field(default=None, compare=False)
    dt: float = 0.0

    @property
    def type(self) -> LawType:
        """The registry entry of this law's kind."""
        return REGISTRY[self.kind]

    @property
    def params(self) -> dict:
        """The parameters as a plain dict (JSON-able; tables as lists; the rate terms'
        keywords only when they act)."""
        d = self.parameters.as_dict()
        if self.rate is not None:
            d.update(self.rate.as_dict())
        return d

    @property
    def timed(self) -> bool:
        """True when the law's state depends on the time step (the rate terms act)."""
        return self.rate is not None

    def at_step(self, dt: float) -> "Law":
        """This law over a step of ``dt`` seconds: a copy carrying ``dt`` when the rate
        terms act, the law itself otherwise (a rate-free law ignores time)."""
        if self.rate is None:
            return self
        return Law(self.kind, self.parameters, self.n_state, self.rate, self.rprm, float(dt))

    @property
    def fn_range(self) -> tuple | None:
        """``(fn_1, fn_L)`` of the law's tables (MPa), None without tables."""
        return self.parameters.fn_range

    def initial_state(self, n: int) -> np.ndarray:
        """Virgin state of ``n`` points, ``(n, n_state)`` zeros (3 columns, more for a law
        with memory)."""
        if self.rate is not None:
            s = np.zeros((n, self.n_state))
            s[:, 3] = self.rate.F_s          # a contact forms at the static strength
            for j, m in enumerate(self.rate.rate_modes):
                s[:, 4 + j] = m[0]
            return s
        return _st.initial_state(n, getattr(self.parameters, "n_state", _st.N_STATE))

    def strength(self, fn):
        """Steady-sliding friction stress at normal stress ``fn``: ``T(fn)`` or ``μ fn``."""
        return self.parameters.strength(fn)

    def update(self, p, du, state, tangent: bool = True, dt: float | None = None) -> LawResult:
        """Return mapping over ``n`` points (pure).

        With the rate terms (:attr:`timed`) this is
        :func:`~meso_macro.friction.rate_subloading.update` over the step ``dt`` (default
        :attr:`dt`, set by :meth:`at_step`) with the state ``[ft_x, ft_y, R, F]``; otherwise
        the rate-off kernel, which ignores ``dt``.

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
        if self.rate is not None:
            return LawResult(*_rsub.update(p, du, self.dt if dt is None else dt, state,
                                           self.parameters, self.rprm, tangent))
        return LawResult(*self.type.module.update(p, du, state, self.parameters, tangent))

    def kernels(self):
        """Jitted kernels for numba callers: ``(with_tangent, without_tangent, args)``.

        Both are called as ``k(p, du, state, *args) -> (fn, ft, C, new_state)`` with
        C-contiguous float64 arrays (``args`` as given); without the tangent ``C`` has shape
        ``(0, 3, 3)``.
        """
        if self.rate is not None:
            raise NotImplementedError("the rate and state law has no fixed-argument kernel: "
                                      "call update with the step's dt")
        mod = self.type.module
        return mod.kernel(True), mod.kernel(False), self.parameters.kernel_args()

    def stick_slip(self, state, fn=None) -> np.ndarray:
        """Classify points: 0 open, 1 stick, 2 slip (see :func:`stick_slip`)."""
        return stick_slip(state, fn)


def make_law(kind: str, **params) -> Law:
    """Build a friction law.

    Parameters
    ----------
    kind : {"subloading", "coulomb"}
        A key of :data:`REGISTRY`.
    **params
        subloading: ``alpha_n, alpha_t, tau, b, r`` and optional ``evolution`` ("cot" or
        "log"), ``sliding`` ("exp" or "table"), ``stiffness`` ("constant" or "table"),
        ``fn_levels``, ``T_levels``, ``alpha_t_levels``
        (:class:`~meso_macro.friction.subloading.SubloadingParams`) and the rate and state
        terms ``kappa, xi, F_s, F_k, rate_c, rate_v0, rate_vreg`` and ``rate_modes``
        (:class:`~meso_macro.friction.params.RateParams`: the law dispatches to
        :mod:`~meso_macro.friction.rate_subloading` only when ``kappa``, ``xi`` or ``rate_c``
        is nonzero, otherwise it is today's law with its kernels, bit for bit); coulomb:
        ``mu, alpha_n, alpha_t``.

    Returns
    -------
    Law

    Raises
    ------
    ValueError
        Unknown kind, missing/unknown or out-of-range parameters.
    """
    entry = REGISTRY.get(kind)
    if entry is None:
        raise ValueError(f"unknown friction law {kind!r}: choose one of {', '.join(KINDS)}")
    rkw = {k: params.pop(k) for k in RATE_KEYS + (RATE_MODES,) if k in params}
    try:
        prm = entry.params(**params)
    except TypeError as e:
        raise ValueError(f"{kind} law parameters: {e}") from None
    if not rkw:
        return Law(kind, prm)
    if kind != "subloading" or prm.memory != "none":
        raise ValueError("the rate and state terms need the subloading law without memory")
    try:
        rate = RateParams(**rkw)
    except TypeError as e:
        raise ValueError(f"rate and state parameters: {e}") from None
    if not rate.on:
        return Law(kind, prm)
    fr = prm.fn_range
    fn_max = 2.0 * fr[1] if fr else (5.0 / prm.b if prm.b > 0.0 else 1.0)
    rprm = _rsub.check_softening(prm, rate, fn_max)
    return Law(kind, prm, 4 + len(rate.rate_modes), rate, _rsub.rate_array(rprm))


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
    s = _st.as_state(state, None, max(np.shape(state)[-1], _st.N_STATE)
                     if np.ndim(state) == 2 else _st.N_STATE)
    out = np.where(s[:, _st.R] >= 1.0 - tol, 2, 1).astype(np.int8)
    if fn is not None:
        fn = np.asarray(fn, dtype=np.float64).reshape(-1)
        if fn.shape[0] != s.shape[0]:
            raise ValueError(f"fn has {fn.shape[0]} points, state has {s.shape[0]}")
        out[~(fn > 0.0)] = 0
    return out


def describe(law: Law) -> str:
    """One-line JSON description of a law (kind and parameters)."""
    return json.dumps({"kind": law.kind, **law.params}, sort_keys=True)


__all__ = ["Law", "LawResult", "LawType", "REGISTRY", "make_law", "stick_slip", "describe",
           "SLIP_TOL", "KINDS"]
