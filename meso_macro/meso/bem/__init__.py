"""The boundary-element mesoscale (docs/model.md §6): a periodic elastic half-space pressed
and slid by a rigid flat, normal contact by Polonsky-Keer, tangential contact with Tresca
friction (the ``tau`` of the GW junctions) solved incrementally with stick/slip memory.

Public API::

    BemSurface, NormalSolution, TangentialState, StepResult,
    lattice_map, grid_bytes, solve_normal, initial_state, step, run_campaign,
    BemOptions, NormalOptions, TrescaOptions (the solvers' tuning, passed as ``options=``)
"""

from .surface import BemSurface
from .grid import contact_radius_pixels, grid_bytes, lattice_map, map_surface
from .options import BemOptions, NormalOptions, TrescaOptions
from .normal import NormalSolution, solve_normal
from .tangential import StepResult, TangentialState, initial_state, step, stick_stiffness
from .campaign import run_campaign

__all__ = ["BemSurface", "contact_radius_pixels", "NormalSolution", "TangentialState",
           "StepResult", "lattice_map",
           "grid_bytes", "map_surface", "solve_normal", "initial_state", "step",
           "stick_stiffness", "run_campaign", "BemOptions", "NormalOptions", "TrescaOptions"]
