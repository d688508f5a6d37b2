# The paper's study (Ozaki et al. 2020) as a sweep: `mmc sweep configs/sweeps/paper.yaml -d DIR`.
# The same runs as `make paper`: NFT + fit for Rz 20 and 56.5 um, FE at press 0.25/0.35/0.45 mm
# (Rz 20) and 0.25/0.35 mm (Rz 56.5), the centre localizations and, at 0.45 mm, the three
# points (i)-(iii) toward the edge with the whole contact zone (Sr field).  One extra: the
# centre localization of Rz 56.5 um at 0.25 mm (a grid variant; it costs seconds).
# Shared: 2 NFTs, 2 fits, 5 FE runs (the two 0.45 mm variants share one), 6 localizations.
scene: ../paper-rz20.yaml          # paper-rz56.yaml differs only in surface.rz
grid:
  surface.rz: [0.020, 0.0565]       # mm   the paper's two roughness levels
  fem.press: [0.25, 0.35]           # mm
  localize.points: [{center: [0.0, 0.0]}]
variants:
  - {surface.rz: 0.020, fem.press: 0.45, localize.points: {center: [0.0, 0.0]}}
  - surface.rz: 0.020
    fem.press: 0.45
    localize.points: {i: [0.0, 0.0], ii: [1.0, 0.0], iii: [1.8, 0.0]}
    localize.all_nodes: true
