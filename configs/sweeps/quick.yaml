# A small sweep of the quick scene (`make sweep`): 2 roughness levels x 3 presses = 6 variants,
# 2 NFTs and 2 fits shared by the presses, 6 FE runs and localizations; about a minute on 2 cores.
scene: ../quick.yaml
grid:
  surface.rz: [0.020, 0.0565]       # mm
  fem.press: [0.2, 0.25, 0.3]       # mm
