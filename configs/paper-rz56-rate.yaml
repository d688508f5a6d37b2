# The paper's rougher surface, Rz = 56.5 um (Ozaki et al. 2020, Frontiers Mech. Eng. 6:24),
# with friction in time: configs/paper-rz20-rate.yaml (its header cites where every time number
# comes from; all are stand-ins) on configs/paper-rz56.yaml's surface.  make paper-rate runs it
# beside the smoother surface to decide the paper's tendencies with rate effects on
# (docs/rate.md).  Units: mm, N, s, MPa.
preset: default          # -      accuracy/speed preset applied before this file: fast | default | fine

surface:
  rz: 0.0565             # mm     maximum height Rz = 6 sigma (paper: 56.5 um)
  beta: 0.010            # mm     asperity tip radius, shared by all asperities (stand-in)
  n: 100                 # -      lattice side: N = n*n = 10^4 asperities (stand-in)
  side: 1.0              # mm     side L of the apparent area Aa = L*L (paper: 1 x 1 mm)
  seed: 0                # -      realization k uses numpy default_rng([seed, k])

material:
  E: 1.5                 # MPa    Young's modulus of the PDMS rubber (stand-in, paper's PDMS)
  nu: 0.49               # -      Poisson's ratio (stand-in), must be < 0.5
  tau: 0.4               # MPa    shear strength of an asperity contact (stand-in; the rate-free tests)
  viscoelastic: [[0.3, 0.1], [0.15, 1.0], [0.075, 10.0]]   # MPa, s  Prony [E_k, t_k] (stand-in, header)
  junction: rate_state   # -      tresca (q <= tau A) | rate_state (material.rate_state)
  rate_state:
    tau0: 0.4            # MPa    steady junction strength at v0 (stand-in: the scene's tau)
    a: 0.012             # MPa    direct effect, 0.03 tau0 (stand-in, Baumberger & Caroli 2006)
    b: 0.006             # MPa    ageing effect, 0.015 tau0 (stand-in, Baumberger & Caroli 2006)
    v0: 0.1              # mm/s   reference slip speed (the plate velocity)
    dc: 0.001            # mm     memory length D_c = 1 um (stand-in, Bureau et al. 2002)

nft:
  fn: [0.01, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3]   # MPa  8 levels (stand-in values)
  realizations: 10       # -      surface realizations per level (paper: 10 tests per condition)
  u_max: 0.02            # mm     sliding distance of the test (stand-in)
  n_u: 201               # -      sliding points recorded from 0 to u_max
  method: exact          # -      exact (sorted slip onsets, default) | incremental (time-stepped kernel)
  velocity: null         # mm/s   speed of the time protocols; null = fem.velocity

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
