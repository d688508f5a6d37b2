"""Stage drivers: one module per ``mmc`` subcommand, each publishing its
:class:`~meso_macro.stages.contract.Stage` record as ``STAGE`` (the contract the runner calls:
:mod:`meso_macro.stages.contract`).

``STAGES`` maps each stage's name to its record (``{"nft": nft.STAGE, "fit": fit.STAGE,
"fem": fem.STAGE, "localize": localize.STAGE}``); it is built on first use, so importing this
package imports no stage's numerics.

:mod:`.law` is not a subcommand: it builds the FE's contact law from the fit artifact and the
config (the friction package itself takes parameters only).
"""


def __getattr__(name):
    """``STAGES``, built from the four stage modules when first asked for."""
    if name == "STAGES":
        from . import fem, fit, localize, nft

        stages = {s.name: s for s in (nft.STAGE, fit.STAGE, fem.STAGE, localize.STAGE)}
        globals()["STAGES"] = stages
        return stages
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
