"""What every part of ``mmc localize`` reads: the FE history at the kept steps, the surface
and how to drive it (:class:`LocalizeContext`, built once by
:func:`meso_macro.stages.localize.run`, read-only afterwards)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class LocalizeContext:
    """The localization's inputs (T kept steps, c contact candidates).

    Attributes
    ----------
    hist : dict
        The FE history at every step (``time``, ``plate_x``, ``force``, ``fn``, ``u``, ``ft``
        (T_full, c[, 2]), the mesh's ``nodes``, ``cells``, ``contact_nodes``, ``half``).
    idx : ndarray of int, shape (T,)
        The kept steps (``localize.subsample``, the last one always).
    time, plate_x : ndarray, shape (T,)
        At the kept steps, s and mm.
    fn, u, ftm : ndarray, shape (T, c), (T, c, 2), (T, c, 2)
        The FE's normal stress, tangential displacement and friction stress (MPa, mm, MPa).
    surface, params
        Realization ``localize.realization``'s surface and asperity parameters.
    members : list of (surface, params)
        Every realization driven (one, or all with ``localize.realization: all``).
    every : bool
        ``localize.realization: all``.
    beta : ndarray or float
        Tip radii of ``surface``, mm; ``beta0`` the config's ``surface.beta``.
    cell, extra, times
        ``localize.cell``, the extra map time (``localize.map_time``, as a list) and
        ``localize.times``.
    progress : bool
        Whether bars are drawn.
    point : callable
        ``point(points, ctx, name, xy) -> (summary, (iA, iB, iC))``: the point localization.
    drive : callable
        ``drive(surface, params, fn, u, idx) -> (ft, sr, d)``: one node's GW drive.
    clock : dict or None
        The time drive's material and FE time, or None (the elastic kernel).
    bem : dict or None
        The BEM surface, its tolerance, stiffness ratio and carry (a BEM NFT), else None.
    """

    hist: dict
    idx: np.ndarray
    time: np.ndarray
    plate_x: np.ndarray
    fn: np.ndarray
    u: np.ndarray
    ftm: np.ndarray
    surface: Any
    params: Any
    members: list
    every: bool
    beta: Any
    beta0: float
    cell: Any
    extra: list
    times: Any
    progress: bool
    point: Callable
    drive: Callable
    clock: dict | None = None
    bem: dict | None = None

    @property
    def ensemble(self):
        """The realizations to average over (``localize.realization: all``), else None."""
        return self.members if self.every else None
