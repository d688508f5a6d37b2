"""Which NFT protocol a contact node's FE history resembles over the closure window.

The law is identified on monotone sliding at constant ``fn`` and checked on the protocols of
:mod:`meso_macro.meso.protocols` (docs/model.md §7).  A node where the closure is poor is named by
the protocol its own history over the window looks like, from its ``fn(t)``, ``u(t)`` and the
FE's normal-sliding ratio ``R(t)``.  Pure functions of arrays.
"""

from __future__ import annotations

import numpy as np

#: Relative change of fn over the window above which it counts as an fn step.
FN_CHANGE = 0.05
#: Turn of the sliding direction over the window (degrees) that counts as a turn.
TURN_DEG = 30.0
#: R below this over the window: not in full sliding.
R_FULL = 0.95


def resemble(fn, u, R=None) -> str:
    """The protocol the history ``fn`` (T,) MPa, ``u`` (T, 2) mm (and ``R`` (T,)) resembles.

    Returns
    -------
    str
        ``unload_reload`` (some increment runs against the mean sliding direction, or
        ``R < R_FULL`` on average: partial sliding, the asperities' memory matters),
        ``fn_step_up``/``fn_step_down`` (``fn`` changes by more than ``FN_CHANGE`` of its
        mean, by the sign of end minus start), ``turn_90`` (the increment direction turns by
        more than ``TURN_DEG``) or ``monotone`` (the standard NFT).

    Notes
    -----
    With ``du_t = u_{t+1} − u_t`` and ``e`` the direction of the first non-zero increment:
    reversal iff ``min_t du_t · e < −1e-12 max |du|``; turn iff the angle between the first
    and the last non-zero increment exceeds ``TURN_DEG``.  The first test that holds names
    the node, in the order reversal, partial sliding, fn change, turn.
    """
    fn = np.asarray(fn, float)
    du = np.diff(np.asarray(u, float), axis=0)
    scale = np.abs(du).max() if du.size else 0.0
    nz = du[np.linalg.norm(du, axis=1) > 1e-12 * max(scale, 1e-300)]
    if len(nz) and np.min(nz @ (nz[0] / np.linalg.norm(nz[0]))) < -1e-12 * scale:
        return "unload_reload"
    if R is not None and np.mean(R) < R_FULL:
        return "unload_reload"
    m = float(np.mean(fn))
    if m > 0 and (fn.max() - fn.min()) > FN_CHANGE * m:
        return "fn_step_up" if fn[-1] > fn[0] else "fn_step_down"
    if len(nz) >= 2:
        a, b = nz[0] / np.linalg.norm(nz[0]), nz[-1] / np.linalg.norm(nz[-1])
        if np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))) > TURN_DEG:
            return "turn_90"
    return "monotone"
