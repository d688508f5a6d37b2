"""History protocols of the numerical friction test beyond monotone sliding (docs/model.md §7).

The standard NFT slides along +x at constant ``fn``.  The FE applies other histories to its
contact nodes: partial reversals, normal-stress changes during sliding, turns of the sliding
direction.  Each protocol here is a history ``(fn(t), u(t))`` relative to a level ``fn_l``
and the test's sliding distance ``u_max``, run on the mesoscale's own incremental kernel
(:func:`meso_macro.meso.kernel.drive`: 2-D ``u``, a normal solve per step) or, for a BEM
campaign, on the BEM surface (:func:`meso_macro.meso.bem.history.drive_histories`).  The macro
law is driven by the same histories in :mod:`meso_macro.fit.protocols`.

Every protocol first slides along +x to ``u_1 = U1 u_max`` at ``fn_l``, then:

=================  =====================================================================
``unload_reload``  back along −x by ``Δu = DU u_max``, then forward to ``u_max``
``fn_step_up``     one step ``fn_l → (1 + FN_STEP) fn_l`` at rest, then slide to ``u_max``
``fn_step_down``   one step ``fn_l → (1 − FN_STEP) fn_l`` at rest, then slide to ``u_max``
``turn_90``        slide along +y by ``u_max − u_1`` (a 90° turn of the sliding direction)
=================  =====================================================================

except ``fn_ramp_down_partial``, partial sliding under a falling normal stress: along +x to
``UP u_max`` at ``fn_l`` (partial slip), then on along +x to ``u_1`` while ``fn`` falls linearly
to ``(1 − FN_RAMP) fn_l``, then to ``u_max`` at that ``fn``.

The increments are ``h = u_max/(n_u − 1)`` (the NFT's own spacing) along every leg.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: The protocols, in the order of every table (fixed names: fit.h5 ``protocols/{name}``).
PROTOCOLS = ("unload_reload", "fn_step_up", "fn_step_down", "turn_90", "fn_ramp_down_partial")
#: First leg: slide to ``U1 u_max`` (fraction of the NFT's sliding distance).
U1 = 0.5
#: Reversal of ``unload_reload``: ``DU u_max`` back.
DU = 0.25
#: Relative size of the normal-stress steps.
FN_STEP = 0.2
#: ``fn_ramp_down_partial``: first leg to ``UP u_max``, then ``fn`` falls by ``FN_RAMP``.
UP = 0.1
FN_RAMP = 0.4


def _leg(a, b, h):
    """Points from ``a`` to ``b`` (2,) at spacing <= ``h``, ``a`` excluded, ``b`` included."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(int(np.ceil(np.linalg.norm(b - a) / h - 1e-9)), 1)
    s = np.arange(1, n + 1) / n
    return a[None, :] + s[:, None] * (b - a)[None, :]


def _ramp(u_max, h):
    """``(s, u)`` of ``fn_ramp_down_partial`` (module table)."""
    up, u1 = np.array([UP * u_max, 0.0]), np.array([U1 * u_max, 0.0])
    legs = [np.zeros((1, 2)), _leg((0.0, 0.0), up, h), _leg(up, u1, h),
            _leg(u1, (u_max, 0.0), h)]
    n0, n1 = 1 + legs[1].shape[0], legs[2].shape[0]
    s = np.ones(sum(x.shape[0] for x in legs))
    s[n0:n0 + n1] = 1.0 - FN_RAMP * np.arange(1, n1 + 1) / n1
    s[n0 + n1:] = 1.0 - FN_RAMP
    return s, np.vstack(legs)


def history(name: str, u_max: float, n_u: int):
    """The history of protocol ``name`` at unit level: ``(s, u)``.

    Parameters
    ----------
    name : str
        One of :data:`PROTOCOLS`.
    u_max : float
        Sliding distance of the NFT, mm.
    n_u : int
        Sliding points of the NFT (the increment is ``u_max/(n_u − 1)``).

    Returns
    -------
    s : ndarray, shape (T,)
        Normal stress as a multiple of the level: ``fn(t) = s(t) fn_l``.
    u : ndarray, shape (T, 2)
        Displacement of the flat relative to the rubber, mm; ``u[0] = 0``.

    Notes
    -----
    See the module table; the fn steps are one point at rest (``Δu = 0``) with the new
    ``fn``.
    """
    if name not in PROTOCOLS:
        raise InputError(f"{name!r} is not allowed: choose one of {', '.join(PROTOCOLS)}",
                         key="protocol")
    h = float(u_max) / (int(n_u) - 1)
    if name == "fn_ramp_down_partial":
        return _ramp(u_max, h)
    u1 = np.array([U1 * u_max, 0.0])
    legs = [np.zeros((1, 2)), _leg((0.0, 0.0), u1, h)]
    s_after = 1.0
    if name == "unload_reload":
        back = u1 - np.array([DU * u_max, 0.0])
        legs += [_leg(u1, back, h), _leg(back, (u_max, 0.0), h)]
    elif name == "turn_90":
        legs.append(_leg(u1, u1 + np.array([0.0, u_max - U1 * u_max]), h))
    else:
        s_after = 1.0 + FN_STEP if name == "fn_step_up" else 1.0 - FN_STEP
        legs += [u1[None, :], _leg(u1, (u_max, 0.0), h)]
    u = np.vstack(legs)
    n_first = 1 + legs[1].shape[0]
    s = np.ones(u.shape[0])
    s[n_first:] = s_after
    return s, u


@dataclass
class ProtocolResult:
    """One protocol over a campaign; L levels, K realizations, T points.

    Attributes
    ----------
    name : str
    fn : (L, T) MPa    the normal-stress history at each level
    u : (T, 2) mm      the displacement history (shared by the levels)
    ft : (L, K, T, 2) MPa   mesoscale friction stress of every realization
    sr : (L, K, T)     real contact ratio
    """

    name: str
    fn: np.ndarray
    u: np.ndarray
    ft: np.ndarray
    sr: np.ndarray

    @property
    def ft_mean(self) -> np.ndarray:
        """(L, T, 2) realization mean of ``ft``, MPa."""
        return self.ft.mean(axis=1)


def protocol_count(c: dict) -> int:
    """Realizations the history protocols run on: the first ``nft.protocol_realizations``
    (``all``: every one) of ``nft.realizations``."""
    K = int(c["realizations"])
    n = c.get("protocol_realizations", "all")
    return K if n == "all" else max(1, min(int(n), K))


def run_protocols(realize, K: int, fn, u_max: float, n_u: int, names=PROTOCOLS,
                  progress=None) -> dict:
    """Run the protocols on ``K`` realizations at every level.

    Parameters
    ----------
    realize : callable
        ``realize(k) -> (surface, params)`` as for :func:`meso_macro.meso.nft.campaign`.
    K : int
    fn : (L,) array_like
        Levels, MPa.
    u_max : float
        mm.
    n_u : int
    names : sequence of str
        Protocols to run (default all of :data:`PROTOCOLS`).
    progress : callable, optional
        Called with the number of (protocol, level) pairs just finished per realization.

    Returns
    -------
    dict
        ``name -> ProtocolResult``.

    Notes
    -----
    Per realization ``k``, level ``l`` and protocol: from rest ``q = 0``,
    :func:`meso_macro.meso.kernel.drive` with ``fn(t) = s(t) fn_l`` and ``u(t)``: ``d_t``
    solves ``fn(d_t) = fn(t)``, then trial ``q* = q + k_i(δ) Δu``, check ``|q*| ≤ τ A_i``,
    radial return (docs/model.md §1).
    """
    from .kernel import drive, new_state        # numba: loaded when a protocol runs

    fn = np.asarray(fn, dtype=float).reshape(-1)
    hist = {n: history(n, u_max, n_u) for n in names}
    out = {n: ProtocolResult(n, fn[:, None] * s[None, :], u,
                             np.empty((fn.size, int(K), u.shape[0], 2)),
                             np.empty((fn.size, int(K), u.shape[0])))
           for n, (s, u) in hist.items()}
    for k in range(int(K)):
        surf, p = realize(k)
        for n, r in out.items():
            for l in range(fn.size):
                ft, sr, _ = drive(new_state(surf.z.size), surf.z, r.fn[l], r.u, p)
                r.ft[l, k], r.sr[l, k] = ft, sr
            if progress is not None:
                progress(fn.size)
    return out
