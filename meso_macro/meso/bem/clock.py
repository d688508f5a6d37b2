"""The BEM surface in time: one increment of a drive with rate effects (docs/model.md §8.7,
§8.10).

:class:`SurfaceClock` carries between increments what a history in time needs besides the
tangential memory (:class:`~.tangential.TangentialState`): the Prony fields of the normal
solve and of the tangential traction, the junctions' ages and the last normal solution.  The
NFT's time protocols (:mod:`meso_macro.stages._bem_time`) and the point localization in time
(:mod:`meso_macro.localization.bem_point`) step the surface through it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .history import slide_cut
from .normal import solve_normal
from .rate_state import JunctionStep
from .surface import BemSurface
from .viscoelastic import initial_state, shear_advance, shear_initial, shear_step, step_normal

__all__ = ["SurfaceClock"]


class SurfaceClock:
    """A BEM surface's histories in time.

    Parameters
    ----------
    surface : BemSurface
        At the relaxed modulus ``E_inf`` (``material.E``).
    mat : meso_macro.meso.kernel_time.TimeMaterial
        Its Prony series (None: elastic) and junction (``rate_state`` None: Tresca).

    Attributes
    ----------
    visco : ViscoState or None
        The normal solve's history (None without Prony terms).
    shear : ShearState or None
        The tangential traction's history (None without Prony terms).
    theta : ndarray (ny, nx) or None
        The junctions' ages, s (None with Tresca).
    normal : NormalSolution or None
        The last increment's normal solution.
    """

    def __init__(self, surface: BemSurface, mat):
        self.surface, self.mat = surface, mat
        self.reset()

    def reset(self) -> None:
        """The rubber at rest and every junction fresh (``D_c/v0``): a history's start, or a
        contact that forms again."""
        s, p, rs = self.surface, self.mat.prony, self.mat.rate_state
        self.visco = None if p is None else initial_state(s, p)
        self.shear = None if p is None else shear_initial(s, p)
        self.theta = None if rs is None else np.full(s.shape, rs.dc / rs.v0)
        self.normal = None

    def step(self, tstate, fn: float, s, dt: float, tol: float, share: float = 1.0,
             scale: float = 1.0):
        """The increment to ``(fn, s)`` over ``dt`` s from ``tstate``.

        Parameters
        ----------
        tstate : TangentialState
        fn : float
            Mean pressure, MPa.
        s : array_like (2,)
            The flat's slide at the step's end, mm.
        dt : float
            The step, s (0: instantaneous, glassy).
        tol : float
            The solvers' tolerance (``nft.bem.tol``).
        share : float
            The share of ``dt`` the slide takes (a capped slide of the NFT's drive,
            :func:`meso_macro.stages._bem_time.drive_time`); the junctions age over the rest
            at the rate they slipped.
        scale : float
            The carry's factor on the slide: a junction's ``D_c`` and ``v0`` times it.

        Returns
        -------
        (StepResult, TangentialState)

        Notes
        -----
        1. *Normal.*  With Prony terms :func:`~.viscoelastic.step_normal` over ``dt``;
           without, one elastic solve per ``fn`` (warm-started from the last).
        2. *Tangential.*  On the contact set of the moment
           (:func:`~.history.slide_cut`): Tresca or the junctions, on the step's hereditary
           compliance (:func:`~.viscoelastic.shear_step`) with Prony terms.
        3. *Histories.*  The tangential fields advance with the step's displacement
           (:func:`~.viscoelastic.shear_advance`); the ages are the junctions'.
        """
        surface, p, rs = self.surface, self.mat.prony, self.mat.rate_state
        if p is not None:
            self.normal, self.visco = step_normal(surface, p, self.visco, fn, dt, tol)
        elif self.normal is None or tstate.fn != fn:
            warm = None if self.normal is None else self.normal.pressure
            self.normal = solve_normal(surface, fn, tol, p0=warm)
        comp = None if p is None else shear_step(surface, p, self.shear, dt)
        law = comp
        if rs is not None:
            if scale != 1.0:
                rs = replace(rs, v0=rs.v0 * scale, dc=rs.dc * scale)
            law = JunctionStep(rs, self.theta, dt * share, dt * (1.0 - share), comp)
        res, tstate, theta = slide_cut(surface, tstate, self.normal, fn, s, tol, law)
        self.theta = theta
        if comp is not None:
            self.shear = shear_advance(self.shear, tstate.u, comp)
        return res, tstate
