# The quick scene: the whole loop (nft -> fit -> fem -> localize) in well under a minute.
# Same physics as paper-rz20.yaml on a small lattice, few realizations and a coarse mesh.
# Units: mm, N, s, MPa.  "stand-in" marks values replacing the paper's lost Table 1.
preset: default          # -      accuracy/speed preset applied before this file: fast | default | fine

surface:
  rz: 0.020              # mm     maximum height Rz = 6 sigma (paper's smoother surface)
  beta: 0.010            # mm     asperity tip radius (stand-in)
  n: 30                  # -      lattice side: N = 900 asperities (small, for speed)
  side: 0.3              # mm     side L of Aa = L*L: 0.3 mm keeps the paper's density n^2/L^2 = 10^4 /mm^2
  seed: 0                # -      realization k uses numpy default_rng([seed, k])

material:
  E: 1.5                 # MPa    Young's modulus (stand-in, paper's PDMS)
  nu: 0.49               # -      Poisson's ratio (stand-in), must be < 0.5
  tau: 0.4               # MPa    shear strength of an asperity contact (stand-in)

nft:
  fn: [0.05, 0.1, 0.25, 0.3]   # MPa  4 normal stress levels, including fit.fn_ref
  realizations: 3        # -      surface realizations per level
  u_max: 0.02            # mm     sliding distance of the test (stand-in)
  n_u: 101               # -      sliding points recorded from 0 to u_max
  method: exact          # -      exact | incremental

fit:
  fn_ref: 0.25           # MPa    reference normal stress for alpha_n, alpha_t, r
  evolution: cot         # -      cot | log

fem:
  radius: 11.0           # mm     rubber hemisphere radius (paper)
  press: 0.25            # mm     pressing displacement of the top face
  velocity: 0.1          # mm/s   plate sliding velocity along +x
  slide: 1.0             # mm     plate sliding distance: past gross sliding at the centre
  dt: 0.25               # s      initial sliding time step
  n_press: 5             # -      pressing increments with the plate at rest
  half: true             # -      half model (u_y = 0 on y = 0)
  mesh:
    h_contact: 0.5       # mm     element edge near the pole (coarse)
    r_refine: 2.5        # mm     radius around the pole meshed at h_contact
    h_far: 3.0           # mm     element edge far from the contact
  law:
    type: subloading     # -      subloading | coulomb
    mu: 0.5              # -      Coulomb coefficient (type: coulomb only)
    alpha_n: null        # MPa/mm null = fitted value
    alpha_t: null        # MPa/mm null = fitted value
  newton:
    tol: 1.0e-8          # -      relative force residual tolerance
    max_iter: 25         # -      Newton iterations per step before cut-back

localize:
  points:                # mm     evaluation points [x, y] on the contact surface
    center: [0.0, 0.0]   #        bottom centre
    edge: [1.2, 0.0]     #        toward the edge of the contact zone
  times: auto            # s      auto | [t_A, t_B, t_C]
  realization: 0         # -      NFT surface realization to localize on
