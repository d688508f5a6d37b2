"""Parameter identification of the macroscale friction law from the NFT (docs/model.md §3).

Arrays in, typed results out: :func:`identify` takes :class:`LevelData` and
:class:`FitOptions` and returns a :class:`FitResult` (:mod:`.result`); the input checks are in
:mod:`.validate`.  Reading nft.h5 is the ``fit`` stage's (:mod:`meso_macro.stages.fit`).
"""

from .identify import (FORMS, MIN_LEVELS, FitOptions, FitResult, LevelData, check_levels, fit_b,
                       fit_stiffness_r, identify, identify_forms, level_weights, macro_curves,
                       steady_mu_std)
from .result import BSolve, StiffnessSolve, form_lines, form_name

__all__ = ["FitResult", "FitOptions", "LevelData", "BSolve", "StiffnessSolve", "FORMS",
           "identify", "identify_forms", "fit_b", "fit_stiffness_r", "level_weights",
           "macro_curves", "check_levels", "MIN_LEVELS", "steady_mu_std", "form_lines",
           "form_name"]
