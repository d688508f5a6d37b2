# A scene outside the paper's: smoother and softer (Rz 10 um, E 0.8 MPa, tau 0.6 MPa, fn 0.005-0.3 MPa).
# It checks the fitted law on the NFT's history protocols (unload_reload, fn_step_up,
# fn_step_down, turn_90, fn_ramp_down_partial) and the per-node loop closure with localize.realization: all.
# Units: mm, N, s, MPa.  None of these values is the paper's.
preset: default          # -      accuracy/speed preset applied before this file: fast | default | fine

surface:
  rz: 0.010              # mm     maximum height Rz = 6 sigma (the paper's are 20.0 and 56.5 um)
  beta: 0.010            # mm     asperity tip radius, shared by all asperities (paper stand-in: 0.010)
  n: 100                 # -      lattice side: N = n*n = 10^4 asperities (stand-in)
  side: 1.0              # mm     side L of the apparent area Aa = L*L (paper: 1 x 1 mm)
  seed: 0                # -      realization k uses numpy default_rng([seed, k])

material:
  E: 0.8                 # MPa    Young's modulus
  nu: 0.49               # -      Poisson's ratio, must be < 0.5
  tau: 0.6               # MPa    shear strength of an asperity contact (paper stand-in: 0.4)

nft:
  fn: [0.005, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3]   # MPa  8 normal-stress levels
  realizations: 10       # -      surface realizations per level (paper: 10 tests per condition)
  u_max: 0.03            # mm     sliding distance of the test (full sliding at every level)
  n_u: 201               # -      sliding points recorded from 0 to u_max
  method: exact          # -      exact (sorted slip onsets, default) | incremental (time-stepped kernel)

fit:
  fn_ref: 0.15            # MPa    reference normal stress for alpha_n (the FE's penalty)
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
  realization: all       # -      every NFT realization: their mean, std and the closure split
