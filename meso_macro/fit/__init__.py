"""Parameter identification of the macroscale friction law from the NFT (spec §3)."""

from .identify import (FORMS, MIN_LEVELS, FitOptions, FitResult, LevelData, check_levels, fit_b,
                       fit_stiffness_r, identify, identify_forms, identify_nft, level_weights,
                       macro_curves)

__all__ = ["FitResult", "FitOptions", "LevelData", "FORMS", "identify", "identify_forms",
           "identify_nft", "fit_b",
           "fit_stiffness_r", "level_weights", "macro_curves", "check_levels", "MIN_LEVELS"]
