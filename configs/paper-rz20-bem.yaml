# The paper's smoother surface, Rz = 20.0 um, on the boundary-element mesoscale (docs/bem.md):
# paper-rz20.yaml with nft.model bem.  The lattice is rendered as paraboloid caps on
# nft.bem.pixels per side over the 1 mm window and pressed/slid as one elastic half-space (the
# asperities interact); make paper runs it beside GW into results/paper/bem/.  pixels: auto
# picks the grid at which the lowest level's extrapolated Sr has an estimated error of at most
# nft.bem.sr_tol (docs/model.md §6.6); every level is also solved on a companion grid of half
# the pixels, and Sr and ft are extrapolated to zero pixel size.
preset: default          # -      accuracy/speed preset applied before this file: fast | default | fine

surface:
  rz: 0.020              # mm     maximum height Rz = 6 sigma (paper: 20.0 um)
  beta: 0.010            # mm     asperity tip radius, shared by all asperities (stand-in)
  n: 100                 # -      lattice side: N = n*n = 10^4 asperities (stand-in)
  side: 1.0              # mm     side L of the apparent area Aa = L*L (paper: 1 x 1 mm)
  seed: 0                # -      realization k uses numpy default_rng([seed, k])

material:
  E: 1.5                 # MPa    Young's modulus of the PDMS rubber (stand-in, paper's PDMS)
  nu: 0.49               # -      Poisson's ratio (stand-in), must be < 0.5
  tau: 0.4               # MPa    shear strength of an asperity contact (stand-in)

nft:
  fn: [0.01, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3]   # MPa  8 levels (stand-in values)
  realizations: 1        # -      one 1 mm^2 map already averages 10^4 asperities (docs/bem.md)
  u_max: 0.01            # mm     sliding distance: the BEM slides fully within ~2 um at every level
  n_u: 41                # -      0.25 um steps (one BEM increment each), as GW's 0.02 mm in 81
  method: exact          # -      GW's path (used by nft.model auto's GW only)
  model: bem             # -      gw | bem | auto: boundary elements on the height map
  protocols: false       # -      the history protocols on the BEM cost about 5 x its campaign (docs/protocols.md); true runs them
  bem:
    pixels: auto         # -      the grid for nft.bem.sr_tol (1 um on the 1 mm window: docs/bem.md)
    sr_tol: 0.02         # -      largest estimated relative error of the lowest level's Sr
    extrapolate: true    # -      Sr, ft extrapolated to zero pixel size (raw values in nft.h5 bem/grid/)
    tol: 1.0e-4          # -      BEM solver tolerance

fit:
  fn_ref: 0.25           # MPa    reference normal stress for alpha_n, alpha_t, r (paper: 0.25 MPa)
  evolution: cot         # -      U(R) = r cot(pi R / 2) (cot) | -r ln R (log)

fem:
  radius: 11.0           # mm     rubber hemisphere radius (paper)
  press: 0.25            # mm     pressing displacement of the top face (paper: 0.25, 0.35, 0.45)
  velocity: 0.1          # mm/s   plate sliding velocity along +x (paper)
  slide: 1.0             # mm     plate sliding distance
  dt: 0.1                # s      initial sliding time step (adaptive cut-back / growth)
  n_press: 10            # -      pressing increments with the plate at rest
  half: true             # -      half model y >= 0 with u_y = 0 on y = 0 (false: full model)
  mesh:
    h_contact: 0.2       # mm     element edge near the pole
    r_refine: 3.0        # mm     radius around the pole meshed at h_contact
    h_far: 1.5           # mm     element edge far from the contact
  law:
    type: subloading     # -      subloading (fitted from the NFT) | coulomb
    mu: 0.5              # -      Coulomb coefficient (only for type: coulomb)
    alpha_n: null        # MPa/mm normal contact stiffness; null = fitted value
    alpha_t: null        # MPa/mm tangential contact stiffness; null = fitted value
  newton:
    tol: 1.0e-8          # -      force residual tolerance relative to the reaction
    max_iter: 25         # -      Newton iterations per step before cut-back

localize:
  points:                # mm     evaluation points [x, y] on the contact surface
    center: [0.0, 0.0]   #        bottom centre of the hemisphere
    middle: [0.8, 0.0]   #        halfway to the edge of the contact zone (Hertz a ~ 1.66 mm)
    edge: [1.4, 0.0]     #        near the edge of the contact zone
  times: auto            # s      characteristic times A, B, C of the contact maps: auto | [t_A, t_B, t_C]
  realization: 0         # -      NFT surface realization to localize on
