"""Localization numerics (docs/model.md §5): node histories, FE interpolation, patch/zone drive.

``history``     characteristic times, loop closure, the steps that drive one node (point mode);
``faces``       the FE contact faces and the bilinear interpolation of nodal fields at
                asperity positions (half model mirrored);
``cells``       asperities placed at their own positions (a patch or the whole contact zone),
                grouped into cells;
``separation``  the surface realization's normal relation fn(d) and its inverse D(fn);
``zone``        the drive: one separation d_c = D(fn_c) per cell, stick/slip per asperity;
``maps``        cell maps and radial profiles from the per-cell sums.
"""
