# A measured surface through the whole loop: the Sensofar confocal scan plu-1.plu
# (768 x 576 px over 1.27 x 0.96 mm, shipped in data/topography/, see its README).
#   mmc nft configs/measured-plu.yaml -o nft.h5      (then fit, fem, localize as usual)
# The scan's sizes and unit come from the file; it is levelled (a 2.8 um tilt removed: the
# roughness left is 18 nm rms), its spikes and missing points interpolated (recorded in
# nft.h5 surface/repairs), and its ~21,000 strict 8-neighbour summits are the asperities,
# each with its own tip radius beta_i = 1/kappa_i.
# Such a smooth scan against soft PDMS comes into full contact at low pressure.  Greenwood-
# Williamson holds only while Sr stays well below 1 (docs/surfaces.md; here up to fn ~ 0.01
# MPa): GW warns "Sr > 1" from 0.02 MPa on and finds Sr 9.5, mu 12.6 at 0.3 MPa.  nft.model
# auto therefore runs the boundary-element mesoscale (docs/bem.md): the scan is in contact at
# 81 % of its pixels at 0.005 MPa, 98 % at 0.01, within 2e-4 of full contact from 0.05 MPa
# and in full contact (a rigid-plastic interface: ft = tau, kn = kt = inf) from 0.2 MPa.  The
# fit caps kn, kt at fit.k_max and fits alpha_t, r on the levels whose stick-to-slip rise the
# sliding path resolves (here the lowest one, hence fn_ref; docs/model.md §3.6).  The levels
# span the FE's contact pressures (up to ~0.3 MPa) so that the fit is not extrapolated.
# GW on the same scan: --set nft.model=gw.
# Units: mm, N, s, MPa.
preset: default

surface:
  source: file           # -      gaussian | self_affine | file
  file: ../data/topography/plu-1.plu        # relative to this file: the repository's data/topography
  detrend: plane         # -      none | height | plane | curvature (levelling of the scan)
  missing: fill          # -      fill (harmonic interpolation) | refuse
  spikes: 10.0           # -      robust std beyond which a point is a spike (0: off)
  lowpass: 0.0           # mm     Gaussian low-pass wavelength before the summit search (0: off)
  beta: 0.010            # mm     unused by a file source (each summit has its own beta_i)

material:
  E: 1.5                 # MPa    Young's modulus (stand-in, paper's PDMS)
  nu: 0.49               # -      Poisson's ratio (stand-in), must be < 0.5
  tau: 0.4               # MPa    shear strength of an asperity contact (stand-in)

nft:
  fn: [0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3]   # MPa  Sr < 1 only up to ~0.01 MPa
  realizations: 1        # -      a scan is one realization
  u_max: 0.002           # mm     sliding distance of the test (the rise at 0.005 MPa: ~0.2 um)
  n_u: 41                # -      sliding points recorded from 0 to u_max
  method: exact          # -      exact | incremental (GW)
  model: auto            # -      gw | bem | auto (auto picks bem on this scan, above)
  protocols: false       # -      the history protocols on the BEM cost about 5 x its campaign (docs/protocols.md); true runs them
  bem:
    tol: 1.0e-4          # -      BEM solver tolerance (the scan's own 768 x 576 pixels are solved)

fit:
  fn_ref: 0.005          # MPa    reference normal stress for alpha_n, alpha_t, r (a resolved rise)

fem:
  radius: 11.0           # mm     rubber hemisphere radius (paper)
  press: 0.25            # mm     pressing displacement of the top face
  velocity: 0.1          # mm/s   plate sliding velocity along +x
  slide: 0.5             # mm     plate sliding distance
  dt: 0.25               # s      initial sliding time step
  n_press: 5             # -      pressing increments with the plate at rest
  half: true             # -      half model (u_y = 0 on y = 0)
  mesh:
    h_contact: 0.5       # mm     element edge near the pole (coarse, as configs/quick.yaml)
    r_refine: 2.5        # mm     radius around the pole meshed at h_contact
    h_far: 3.0           # mm     element edge far from the contact

localize:
  points:
    center: [0.0, 0.0]   # mm     bottom centre
  times: auto            # s      auto | [t_A, t_B, t_C]
  realization: 0         # -      the scan
