"""Localization numerics (model.md §5): node histories, FE interpolation, patch/zone drive.

``history``  characteristic times, loop closure, the steps that drive one node;
``faces``    the FE contact faces and the bilinear interpolation of nodal fields at
             asperity positions;
``zone``     asperities placed at their own positions (a patch or the whole contact zone),
             the per-cell local separation and the stick/slip drive.
"""
