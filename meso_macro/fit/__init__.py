"""Parameter identification of the macroscale friction law from the NFT (spec §3)."""

from .identify import (MIN_LEVELS, FitResult, check_levels, fit_alpha_t_r, fit_b, identify,
                       identify_nft, macro_curves)

__all__ = ["FitResult", "identify", "identify_nft", "fit_b", "fit_alpha_t_r", "macro_curves",
           "check_levels", "MIN_LEVELS"]
