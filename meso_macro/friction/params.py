"""Parameters of the subloading-friction law and its pressure-dependence forms (docs/model.md §2).

:class:`SubloadingParams` validates the law's constants and builds the kernels' table of
``T(fn)`` and ``αt(fn)`` (:mod:`meso_macro.friction.tables`); the return mapping that uses
them is :mod:`meso_macro.friction.subloading`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import tables as _tab

#: Evolution-law codes used by the kernels.
EVOLUTION = {"cot": 0, "log": 1}
#: Forms of the sliding stress T(fn) and their kernel codes.
SLIDING = {"exp": 0, "table": 1}
#: Forms of the tangential stiffness αt(fn) and their kernel codes.
STIFFNESS = {"constant": 0, "table": 1}
#: Memory of the law and its kernel codes: ``none`` (the paper's single surface), ``iwan``
#: (the skeleton carried by parallel slip elements, :mod:`meso_macro.friction.iwan`) or
#: ``asperity`` (height groups following the asperities' laws,
#: :mod:`meso_macro.friction.asperity`).
MEMORY = {"none": 0, "iwan": 1, "asperity": 2}
#: Columns of the kernel table: knots, T and its slopes, αt and its slopes.
TAB_T, TAB_AT = 1, 3


def _levels(name, v):
    if v is None:
        return None
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.size < 1 or not np.all(np.isfinite(a)):
        raise ValueError(f"subloading table {name} must hold >= 1 finite values")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class SubloadingParams:
    """Parameters of the subloading-friction law and its pressure-dependence forms (§2).

    Parameters
    ----------
    alpha_n : float
        Normal elastic contact stiffness modulus αn (MPa/mm), > 0.
    alpha_t : float
        Tangential elastic contact stiffness modulus αt (MPa/mm), > 0, of the constant form
        (with ``stiffness="table"`` the kernel uses the table; the fit records αt(fn_ref)).
    tau : float
        Shear strength τ (MPa), >= 0: the exp form's ``T = τ (1 − exp(−b fn))``.
    b : float
        Pressure-dependence parameter b (1/MPa), >= 0, of the exp form.
    r : float
        Microscopic-sliding parameter r (1/mm), > 0.
    evolution : {"cot", "log"}
        ``U(R) = r cot(π R/2)`` or ``U(R) = −r ln R``.
    sliding : {"exp", "table"}
        Form of ``T(fn)``; ``"table"`` needs ``fn_levels`` and ``T_levels``.
    stiffness : {"constant", "table"}
        Form of ``αt(fn)``; ``"table"`` needs ``fn_levels`` and ``alpha_t_levels``.
    fn_levels : (L,) sequence of float, optional
        Knots of the tables (MPa), > 0, strictly increasing (the NFT's levels).
    T_levels, alpha_t_levels : (L,) sequence of float, optional
        ``T`` (MPa, > 0) and ``αt`` (MPa/mm, > 0) at the knots.
    memory : {"none", "iwan"}
        ``none``: the paper's single subloading surface; ``iwan``: its skeleton carried by
        parallel slip elements (Masing memory, :mod:`meso_macro.friction.iwan`), which needs
        ``fn_levels``, ``w_levels`` and ``f_levels``.
    w_levels, f_levels : (L, M) nested sequences of float, optional
        Stiffness and capacity fractions of the M elements at each knot (each row sums to 1).
        ``memory="asperity"`` (:mod:`meso_macro.friction.asperity`) needs ``fn_levels``,
        ``e_levels``, ``kt_levels``, ``h_elements``, ``c_elements`` and ``gamma``.
    turn_levels : (L,) sequence of float, optional
        ``memory="iwan"`` only: the element law of ``memory: curve`` (docs/model.md §7), with
        the release of every element's force as ``T`` falls and the turning factor ``φ`` at
        each knot, ``0 ≤ φ < 1`` (an element at its capacity is ``1 − φ`` as stiff across
        its force as along it; identified from ``turn_90``).  None: the plain element law.
    e_levels : (L,) sequence of float, optional
        Compression of the highest height group at the knots, mm, > 0.
    kt_levels : (L,) sequence of float, optional
        The NFT's tangential stiffness at the knots, MPa/mm, > 0 (``memory="asperity"``).
    h_elements, c_elements : (M,) sequences of float, optional
        Depth of each group below the highest (mm, ≥ 0, one of them 0) and its capacity per
        unit compression (MPa/mm, ≥ 0).
    gamma : float, optional
        Slip onset per square root of compression, mm^½ (``πτ sqrt(β)/(8G*)``).
    """

    alpha_n: float
    alpha_t: float
    tau: float
    b: float
    r: float
    evolution: str = "cot"
    sliding: str = "exp"
    stiffness: str = "constant"
    fn_levels: tuple | None = None
    T_levels: tuple | None = None
    alpha_t_levels: tuple | None = None
    memory: str = "none"
    w_levels: tuple | None = None
    f_levels: tuple | None = None
    turn_levels: tuple | None = None
    e_levels: tuple | None = None
    kt_levels: tuple | None = None
    h_elements: tuple | None = None
    c_elements: tuple | None = None
    gamma: float | None = None
    _tab: np.ndarray = field(default=None, init=False, repr=False, compare=False)
    _el: np.ndarray = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ("alpha_n", "alpha_t", "tau", "b", "r"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ValueError(f"subloading parameter {name}={v!r} is not finite")
            object.__setattr__(self, name, v)
        for name in ("alpha_n", "alpha_t", "r"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"subloading parameter {name} must be > 0, got "
                                 f"{getattr(self, name)!r}")
        for name in ("tau", "b"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"subloading parameter {name} must be >= 0, got "
                                 f"{getattr(self, name)!r}")
        for name, allowed in (("evolution", EVOLUTION), ("sliding", SLIDING),
                              ("stiffness", STIFFNESS), ("memory", MEMORY)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(allowed)}, got "
                                 f"{getattr(self, name)!r}")
        for name in ("fn_levels", "T_levels", "alpha_t_levels"):
            object.__setattr__(self, name, _levels(name, getattr(self, name)))
        object.__setattr__(self, "_tab", self._build_table())
        object.__setattr__(self, "_el", self._build_elements())

    def _build_elements(self) -> np.ndarray:
        if self.memory != "iwan" and self.turn_levels is not None:
            raise ValueError("turn_levels needs memory iwan")
        if self.memory == "none":
            return np.zeros((1, 1))
        if self.memory == "asperity":
            return self._build_asperity()
        x = self.fn_levels
        w = np.asarray(self.w_levels if self.w_levels is not None else [], np.float64)
        f = np.asarray(self.f_levels if self.f_levels is not None else [], np.float64)
        if x is None or w.ndim != 2 or w.shape != f.shape or w.shape[0] != len(x) \
                or w.shape[1] < 1 or not (np.all(w >= 0) and np.all(f >= 0)):
            raise ValueError("memory iwan needs fn_levels and w_levels, f_levels of shape "
                             "(L, M) >= 0, one row per fn_levels")
        if not (np.allclose(w.sum(axis=1), 1.0) and np.allclose(f.sum(axis=1), 1.0)):
            raise ValueError("memory iwan: every row of w_levels and f_levels must sum to 1")
        object.__setattr__(self, "w_levels", tuple(map(tuple, w.tolist())))
        object.__setattr__(self, "f_levels", tuple(map(tuple, f.tolist())))
        if self.turn_levels is None:
            return element_table(x, w, f)
        t = np.asarray(self.turn_levels, np.float64)
        if t.shape != (len(x),) or not np.all((t >= 0.0) & (t < 1.0)):
            raise ValueError("memory iwan: turn_levels must hold one value 0 <= phi < 1 per "
                             "fn_levels")
        object.__setattr__(self, "turn_levels", tuple(t.tolist()))
        return element_table(x, w, f, t)

    def _build_asperity(self) -> np.ndarray:
        from .asperity import asperity_table

        x = self.fn_levels
        e = np.asarray(self.e_levels if self.e_levels is not None else [], np.float64)
        kt = np.asarray(self.kt_levels if self.kt_levels is not None else [], np.float64)
        h = np.asarray(self.h_elements if self.h_elements is not None else [], np.float64)
        c = np.asarray(self.c_elements if self.c_elements is not None else [], np.float64)
        g = float(self.gamma) if self.gamma is not None else math.nan
        if x is None or e.shape != (len(x),) or not np.all(e > 0) or kt.shape != e.shape \
                or not np.all(kt > 0) or h.ndim != 1 \
                or h.size < 1 or c.shape != h.shape or not (np.all(h >= 0) and np.all(c >= 0)) \
                or h.min() != 0.0 or not (g > 0 and math.isfinite(g)):
            raise ValueError("memory asperity needs fn_levels, e_levels and kt_levels (L,) > 0, "
                             "h_elements >= 0 (min 0) and c_elements >= 0 of one length, "
                             "gamma > 0")
        for k, v in (("e_levels", e), ("kt_levels", kt), ("h_elements", h), ("c_elements", c)):
            object.__setattr__(self, k, tuple(v.tolist()))
        object.__setattr__(self, "gamma", g)
        return asperity_table(x, e, kt, h, c, g)

    @property
    def n_state(self) -> int:
        """State variables per point: 3, plus 2 per element with a memory."""
        if self.memory == "none":
            return 3
        m = len(self.h_elements) if self.memory == "asperity" else len(self.w_levels[0])
        return 3 + 2 * m

    def _build_table(self) -> np.ndarray:
        need = [n for n, f in (("T_levels", self.sliding), ("alpha_t_levels", self.stiffness))
                if f == "table"]
        if not need:
            return np.zeros((1, 5))
        x = self.fn_levels
        if x is None or not (x[0] > 0.0 and all(b > a for a, b in zip(x, x[1:]))):
            raise ValueError("subloading tables need fn_levels > 0, strictly increasing")
        cols = []
        for name in ("T_levels", "alpha_t_levels"):
            v = getattr(self, name)
            if name not in need:
                cols.append(np.ones(len(x)))
                continue
            if v is None or len(v) != len(x) or min(v) <= 0.0:
                raise ValueError(f"subloading table {name} must hold {len(x)} values > 0 "
                                 "(one per fn_levels)")
            cols.append(np.asarray(v))
        return _tab.build_table(x, *cols)

    def array(self) -> np.ndarray:
        """``[αn, αt, τ, b, r]`` as float64, the kernels' ``prm`` argument."""
        return np.array([self.alpha_n, self.alpha_t, self.tau, self.b, self.r], np.float64)

    def codes(self) -> np.ndarray:
        """``[evolution, sliding, stiffness, memory]`` codes (int64), the kernels' ``codes``."""
        return np.array([EVOLUTION[self.evolution], SLIDING[self.sliding],
                         STIFFNESS[self.stiffness], MEMORY[self.memory]], np.int64)

    def table(self) -> np.ndarray:
        """The kernels' ``tab``: ``(L, 5)`` = knots, ``T`` and slopes, ``αt`` and slopes."""
        return self._tab

    def kernel_args(self) -> tuple:
        """``(prm, codes, tab, el)``: the arguments after ``(p, du, state)`` of the kernel
        (``el`` the element table of ``memory="iwan"``, (1, 1) zeros otherwise)."""
        return self.array(), self.codes(), self._tab, self._el

    @property
    def code(self) -> int:
        """Integer code of the evolution law (0: cot, 1: log)."""
        return EVOLUTION[self.evolution]

    @property
    def fn_range(self) -> tuple | None:
        """``(fn_1, fn_L)`` of the tables (MPa), or None without tables."""
        return None if self.fn_levels is None else (self.fn_levels[0], self.fn_levels[-1])

    def strength(self, fn):
        """Sliding-yield stress ``T(fn)`` (MPa), vectorised; 0 for ``fn ≤ 0``."""
        fn = np.maximum(np.asarray(fn, dtype=np.float64), 0.0)
        if self.sliding == "exp":
            return -self.tau * np.expm1(-self.b * fn)
        return np.where(fn > 0.0, _tab.evaluate(self._tab, TAB_T, fn)[0], 0.0)

    def stiffness_at(self, fn):
        """Tangential stiffness ``αt(fn)`` (MPa/mm), vectorised."""
        fn = np.maximum(np.asarray(fn, dtype=np.float64), 0.0)
        if self.stiffness == "constant":
            return np.full(fn.shape, self.alpha_t)
        return _tab.evaluate(self._tab, TAB_AT, fn)[0]

    def as_dict(self) -> dict:
        """The parameters as a plain dict (tables as lists; unused tables left out)."""
        d = {k: getattr(self, k) for k in ("alpha_n", "alpha_t", "tau", "b", "r", "evolution",
                                            "sliding", "stiffness")}
        for k in ("fn_levels", "T_levels", "alpha_t_levels"):
            if getattr(self, k) is not None:
                d[k] = list(getattr(self, k))
        if self.memory == "iwan":
            d["memory"] = self.memory
            d["w_levels"] = [list(r) for r in self.w_levels]
            d["f_levels"] = [list(r) for r in self.f_levels]
            if self.turn_levels is not None:
                d["turn_levels"] = list(self.turn_levels)
        elif self.memory == "asperity":
            d["memory"] = self.memory
            for k in ("e_levels", "kt_levels", "h_elements", "c_elements"):
                d[k] = list(getattr(self, k))
            d["gamma"] = self.gamma
        return d


#: Keywords of the law's rate and state terms (:class:`RateParams`), as ``make_law`` and
#: fit.h5 ``/params`` name them.
RATE_KEYS = ("kappa", "xi", "F_s", "F_k", "rate_c", "rate_v0", "rate_vreg")
#: The rate keyword holding a table: the further modes, (J − 1, 4).
RATE_MODES = "rate_modes"


@dataclass(frozen=True)
class RateParams:
    """The rate and state terms of the subloading law (docs/model.md §8.3, §8.4).

    Parameters
    ----------
    kappa : float
        Softening per unit plastic slip κ, MPa/mm, >= 0.
    xi : float
        Recovery rate at rest ξ, MPa/s, >= 0.
    F_s, F_k : float
        Static and kinetic strengths, MPa, > 0 (in the units of ``τ``: ``T = g F φ(fn)``,
        ``φ = T_0(fn)/τ``).
    rate_c : float
        Direct rate coefficient ``c`` of ``g(V) = 1 + c ln((V + V_r)/V_0)``, >= 0.
    rate_v0 : float
        Reference speed ``V_0``, mm/s, > 0.
    rate_vreg : float
        Regularizing speed ``V_r``, mm/s, > 0 (``g(0) = 1 + c ln(V_r/V_0)``).
    rate_modes : sequence of (F_s, F_k, κ, ξ), optional
        Further modes of the strength ``F = Σ_j F_j`` (docs/model.md §8.6), each evolving
        like the first; empty: the single mode.
    """

    kappa: float
    xi: float
    F_s: float
    F_k: float
    rate_c: float = 0.0
    rate_v0: float = 1.0
    rate_vreg: float = 1e-3
    rate_modes: tuple = ()

    def __post_init__(self):
        for k in RATE_KEYS:
            object.__setattr__(self, k, float(getattr(self, k)))
        modes = np.asarray([] if self.rate_modes is None else self.rate_modes,
                           np.float64).reshape(-1, 4)
        object.__setattr__(self, "rate_modes", tuple(tuple(m) for m in modes.tolist()))

    @property
    def static(self) -> float:
        """The static strength of all modes, ``Σ_j F_sj`` (MPa)."""
        return self.F_s + sum(m[0] for m in self.rate_modes)

    @property
    def on(self) -> bool:
        """True when a rate or state term acts (``κ``, ``ξ`` or ``c`` nonzero)."""
        return self.kappa != 0.0 or self.xi != 0.0 or self.rate_c != 0.0

    def as_dict(self) -> dict:
        """The parameters as a plain dict (``make_law`` keywords; ``rate_modes`` only when
        there are further modes)."""
        d = {k: getattr(self, k) for k in RATE_KEYS}
        if self.rate_modes:
            d["rate_modes"] = [list(m) for m in self.rate_modes]
        return d


def element_table(fn_levels, w, f, turn=None) -> np.ndarray:
    """The kernels' ``el`` (L, 1 + 2M) of ``memory="iwan"``: knots, then ``w`` (L, M), then
    ``f`` (L, M) (:mod:`meso_macro.friction.iwan`); with ``turn`` (L,) the turning factors
    as a last column, (L, 2 + 2M)."""
    fn = np.asarray(fn_levels, np.float64).reshape(-1, 1)
    cols = [fn, np.asarray(w, np.float64), np.asarray(f, np.float64)]
    if turn is not None:
        cols.append(np.asarray(turn, np.float64).reshape(-1, 1))
    return np.ascontiguousarray(np.hstack(cols))


def _as_params(params) -> SubloadingParams:
    if isinstance(params, SubloadingParams):
        return params
    if isinstance(params, dict):
        return SubloadingParams(**params)
    raise TypeError("params must be a SubloadingParams or a dict of its fields")
