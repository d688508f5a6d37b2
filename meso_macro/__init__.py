"""meso_macro (``mmc``): meso-macro coupled analysis of rough rubber friction.

Stages: ``nft`` (mesoscale numerical friction test), ``fit`` (subloading-friction
identification), ``fem`` (macroscale hemisphere FE), ``localize`` (mesoscale model driven by
FE contact histories).  Units everywhere: mm, N, s, MPa.
"""

__version__ = "0.1.0"
