"""The NFT's time protocols: velocity steps, slide-hold-slide and steady sliding at several
speeds, on GW's asperities in time (docs/protocols.md, docs/model.md §8.8).

They run when the config has rate effects (Prony terms ``material.viscoelastic`` or
``material.junction: rate_state``), beside the five rate-free protocols of
:data:`meso_macro.meso.protocols.PROTOCOLS`, on :func:`meso_macro.meso.kernel_time.drive`, at
every level ``fn_l`` held constant from ``t = 0`` (applied at once: the glassy response) and
sliding along +x at ``v = nft.velocity``:

====================  ==================================================================
``velocity_step``     a leg at ``v``, a leg at ``STEP v``, a leg at ``v``
``slide_hold_slide``  a leg at ``v``, then for each hold ``t_h`` of :data:`HOLDS`: rest
                      (``Δu = 0``) for ``t_h``, then a leg at ``v``
steady (``rate/``)    a leg at each of the :data:`N_SPEEDS` speeds ``v 10^{-1.5 .. 1.5}``,
                      slowest first
====================  ==================================================================

A leg at speed ``w`` is long enough for steady sliding: its slip is
``max(u_max, N_DC D_c, N_CREEP w λ_max)`` (:func:`leg_length`), ``u_max`` the distance over
which the rate-free NFT reaches full sliding, ``D_c`` the junction's renewal length (the
velocity-step transient decays as ``e^{-s/D_c}``) and ``λ_max`` the longest retardation time of
the Prony series (the contact area creeps as ``D(t)``; after ``N_CREEP λ_max`` what is left of
the creep is below ``e^{-5}`` of its longest term), the creep term for the first leg only (the
later ones start on a crept area).  Increments start at the NFT's own spacing
``h = u_max/(n_u - 1)`` at the start of every leg and grow geometrically by :data:`GROWTH`
(the transients are resolved, the steady tail is cheap); a hold's time steps start at ``h/v``
and grow by :data:`HOLD_GROWTH`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .kernel_time import TimeMaterial, drive, new_state
from .protocols import ProtocolResult

#: The time protocols (fixed names: nft.h5 ``protocols/{name}``).
TIME_PROTOCOLS = ("velocity_step", "slide_hold_slide")
#: Velocity ratio of the step ``v -> STEP v -> v``.
STEP = 10.0
#: Holds of ``slide_hold_slide``, s.
HOLDS = (1.0, 10.0, 100.0, 1000.0)
#: Steady-sliding speeds: ``N_SPEEDS`` log-spaced over ``SPEED_DECADES`` centred on ``v``.
N_SPEEDS = 7
SPEED_DECADES = 3.0
#: A leg's slip: at least ``N_DC D_c`` and ``N_CREEP v λ_max`` (and ``u_max``).
N_DC = 20.0
N_CREEP = 5.0
#: Ratio of successive increments along a leg, and of successive time steps of a hold.
GROWTH = 1.2
HOLD_GROWTH = 1.25


def speeds(v: float) -> np.ndarray:
    """The steady-sliding speeds ``v 10^{linspace(-1.5, 1.5, 7)}`` (V,), mm/s."""
    half = SPEED_DECADES / 2.0
    return float(v) * 10.0 ** np.linspace(-half, half, N_SPEEDS)


def leg_length(w: float, u_max: float, mat: TimeMaterial, first: bool = True) -> float:
    """Slip of a leg at speed ``w`` (mm/s): ``max(u_max, N_DC D_c, N_CREEP w λ_max)``, mm;
    without the creep term for a leg after the first (``first`` False), whose contact area
    has crept for ``N_CREEP λ_max`` already."""
    n = float(u_max)
    if mat.rate_state is not None:
        n = max(n, N_DC * mat.rate_state.dc)
    if mat.prony is not None and first:
        n = max(n, N_CREEP * float(w) * float(mat.prony.retardation()[0].max()))
    return n


def _geometric(length: float, h0: float, growth: float = GROWTH) -> np.ndarray:
    """Points in ``(0, length]``, the first increment ``h0`` (or ``length`` if shorter), each
    next ``growth`` times the last, the last point exactly ``length``."""
    if h0 >= length:
        return np.array([length])
    n = int(np.ceil(np.log1p((growth - 1.0) * length / h0) / np.log(growth)))
    x = h0 * np.expm1(np.arange(1, n + 1) * np.log(growth)) / (growth - 1.0)
    x = x[x < length * (1.0 - 1e-9)]
    return np.r_[x, length]


@dataclass
class TimeHistory:
    """One time protocol's history: T points.

    Attributes
    ----------
    u : (T, 2) mm    time : (T,) s    v : (T,) mm/s, the imposed speed of the increment
    ending at each point (0 at rest and at ``t = 0``)
    t_hold : (H,) s, the holds (``slide_hold_slide``; empty otherwise)
    reslide : (H, 2) int, ``[start, stop)`` of the points of the leg after each hold
    ends : (V,) int, the last point of each leg (``steady``: one leg per speed)
    """

    u: np.ndarray
    time: np.ndarray
    v: np.ndarray
    t_hold: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reslide: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    ends: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


class _Builder:
    def __init__(self):
        self.s, self.t, self.v = [0.0], [0.0], [0.0]

    def slide(self, length, w, h0):
        x = _geometric(length, h0)
        s0, t0 = self.s[-1], self.t[-1]
        self.s += list(s0 + x)
        self.t += list(t0 + x / w)
        self.v += [w] * x.size

    def hold(self, length, dt0):
        x = _geometric(length, dt0, HOLD_GROWTH)
        self.s += [self.s[-1]] * x.size
        self.t += list(self.t[-1] + x)
        self.v += [0.0] * x.size

    def done(self, **kw) -> TimeHistory:
        s = np.asarray(self.s)
        return TimeHistory(np.c_[s, np.zeros_like(s)], np.asarray(self.t), np.asarray(self.v),
                           **kw)


def history(name: str, v: float, u_max: float, n_u: int, mat: TimeMaterial) -> TimeHistory:
    """The history of time protocol ``name`` at sliding speed ``v`` (mm/s): one of
    :data:`TIME_PROTOCOLS`, or ``steady`` (legs at the :func:`speeds` of ``v`` in increasing
    order, ``ends`` the last point of each); see the module table."""
    h = float(u_max) / (int(n_u) - 1)
    b = _Builder()
    if name == "steady":
        ends = []
        for j, w in enumerate(speeds(v)):
            b.slide(leg_length(w, u_max, mat, j == 0), w, h)
            ends.append(len(b.s) - 1)
        return b.done(ends=np.asarray(ends, np.int64))
    if name == "velocity_step":
        for j, w in enumerate((v, STEP * v, v)):
            b.slide(leg_length(w, u_max, mat, j == 0), w, h)
        return b.done()
    if name == "slide_hold_slide":
        b.slide(leg_length(v, u_max, mat), v, h)
        spans = []
        for th in HOLDS:
            b.hold(th, h / v)
            i0 = len(b.s)
            b.slide(leg_length(v, u_max, mat, False), v, h)
            spans.append((i0, len(b.s)))
        return b.done(t_hold=np.asarray(HOLDS, float), reslide=np.asarray(spans, np.int64))
    raise InputError(f"{name!r} is not allowed: choose one of {', '.join(TIME_PROTOCOLS)}",
                     key="protocol")


@dataclass
class TimeProtocolResult(ProtocolResult):
    """A time protocol over a campaign (:class:`~.protocols.ProtocolResult` plus its clock):
    ``time`` (T,) s, ``v`` (T,) mm/s, ``t_hold`` (H,) s, ``reslide`` (H, 2)."""

    time: np.ndarray = None
    v: np.ndarray = None
    t_hold: np.ndarray = None
    reslide: np.ndarray = None

    def peak(self, ft_mean) -> np.ndarray:
        """(L, H) the static peak ``max |ft_mean|`` over the leg after each hold, MPa."""
        mag = np.linalg.norm(np.asarray(ft_mean), axis=-1)
        return np.stack([mag[:, a:b].max(axis=1) for a, b in self.reslide], axis=1) \
            if len(self.reslide) else np.zeros((mag.shape[0], 0))


@dataclass
class SteadyRates:
    """Steady sliding at the speeds ``v`` (V,) mm/s: ``ft`` (L, Kp, V, 2) the friction stress
    at the end of each leg of every realization, MPa."""

    v: np.ndarray
    ft: np.ndarray

    def ft_ss(self, scale=None) -> np.ndarray:
        """(L, V) ``|mean_k ft|`` times the carry factors ``scale`` (L,) (default 1), MPa."""
        m = np.linalg.norm(self.ft.mean(axis=1), axis=-1)
        return m if scale is None else m * np.asarray(scale)[:, None]


def layout(fn, K: int, v: float, u_max: float, n_u: int, mat: TimeMaterial):
    """The empty results of the time protocols at the levels ``fn`` (L,) on ``K``
    realizations: ``(protocols, steady, rates)``, ``name -> TimeProtocolResult`` of
    :data:`TIME_PROTOCOLS` (``ft`` (L, K, T, 2), ``sr`` (L, K, T) to fill), the ``steady``
    :class:`TimeHistory` and its :class:`SteadyRates` (``ft`` (L, K, V, 2) to fill)."""
    fn = np.asarray(fn, dtype=float).reshape(-1)
    L = fn.size
    hist = {n: history(n, v, u_max, n_u, mat) for n in TIME_PROTOCOLS}
    out = {n: TimeProtocolResult(n, np.repeat(fn[:, None], h.u.shape[0], axis=1), h.u,
                                 np.empty((L, int(K), h.u.shape[0], 2)),
                                 np.empty((L, int(K), h.u.shape[0])), h.time, h.v, h.t_hold,
                                 h.reslide)
           for n, h in hist.items()}
    vs = speeds(v)
    steady = history("steady", v, u_max, n_u, mat)
    return out, steady, SteadyRates(vs, np.empty((L, int(K), vs.size, 2)))


def run_time_protocols(realize, K: int, fn, u_max: float, n_u: int, v: float,
                       mat: TimeMaterial, progress=None) -> tuple[dict, SteadyRates]:
    """Run the time protocols and the steady speeds on ``K`` realizations at every level.

    Parameters
    ----------
    realize : callable
        ``realize(k) -> (surface, params)`` (:func:`meso_macro.meso.nft.campaign`).
    K : int
        Realizations (the first ``nft.protocol_realizations``).
    fn : (L,) array_like
        Levels, MPa.
    u_max : float
        mm.
    n_u : int
    v : float
        Sliding speed, mm/s.
    mat : TimeMaterial
    progress : callable, optional
        Called with the number of (protocol or speed, level) runs just finished.

    Returns
    -------
    protocols : dict
        ``name -> TimeProtocolResult`` for :data:`TIME_PROTOCOLS`.
    rates : SteadyRates

    Notes
    -----
    Each run starts at rest (:func:`meso_macro.meso.kernel_time.new_state`) with ``fn_l``
    applied at ``t = 0`` and held; :func:`meso_macro.meso.kernel_time.drive` integrates it.
    """
    fn = np.asarray(fn, dtype=float).reshape(-1)
    L = fn.size
    out, steady, rates = layout(fn, K, v, u_max, n_u, mat)
    for k in range(int(K)):
        surf, p = realize(k)
        for l in range(L):
            for r in out.values():
                ft, sr, _ = drive(new_state(surf.z.size, mat), surf.z, r.fn[l], r.u, r.time,
                                  p, mat)
                r.ft[l, k], r.sr[l, k] = ft, sr
            ft, _, _ = drive(new_state(surf.z.size, mat), surf.z,
                             np.full(steady.time.size, fn[l]), steady.u, steady.time, p, mat)
            rates.ft[l, k] = ft[steady.ends]
            if progress is not None:
                progress(len(out) + 1)
    return out, rates
