"""meso_macro (``mmc``): meso-macro coupled analysis of rough rubber friction.

Stages: ``nft`` (mesoscale numerical friction test), ``fit`` (subloading-friction
identification), ``fem`` (macroscale hemisphere FE), ``localize`` (mesoscale model driven by
FE contact histories).  Units everywhere: mm, N, s, MPa.
"""

import os

__version__ = "0.1.0"

#: The OpenMP threads of numba's parallel regions sleep at the barriers instead of spinning
#: (unless the environment says otherwise): a BEM CG iteration runs a few regions of ~1 ms,
#: and on a machine busier than its cores a spinning thread takes the core from the thread
#: that has work (5-15 times slower kernels).  libgomp reads it when it loads, at the first
#: parallel region of any kernel (GW's included), so it is set when the package is imported.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
