# The paper's planar example (Banerjee, numerical example, Eqs. 54-73), high flexibility.
# SI values converted exactly from the paper's imperial data (1 ft = 0.3048 m,
# 1 lbf = 4.4482216152605 N, 1 slug = 1 lbf s^2/ft); the originals are in the comments.
name: paper_low_flex
description: "Banerjee's flexible rocket, EI = 36 x 1.14e9 lbf ft^2 (low flexibility)"
body:
  length_m: 18.288                      # L = 60 ft
  mass_kg: 64213.17292370799            # m1 = 4400 slug at lift-off
  bending_stiffness_Nm2: 16959915869.133902   # 36 x EI = 36 x 1.14e9 lbf ft^2
  n_modes: 2                            # two cantilever modes, Eq. (54)
  frequency_source: from_ei             # physics notes, erratum 8 (stated: 1.05, 6.6 Hz)
  stated_frequencies_hz: [6.3, 39.6]    # 6 x the stated 1.05, 6.6 Hz (frequency ~ sqrt(EI))
  modal_damping: [0.0]                  # the paper has no structural damping
nozzle:
  mass_kg: 1313.4512643485725           # m2 = 90 slug
  cg_aft_of_gimbal_m: 0.1524            # r2 = 0.5 ft
  inertia_about_gimbal_kgm2: 271.1635896662801  # J2 = 200 slug ft^2
  exit_aft_of_gimbal_m: 1.0             # not in the paper; jet-damping arm only
propulsion:
  mass_flow_kgps: 569.1622145510481     # mdot = -39 slug/s
  isp_s: 267.0                          # Isp = 267 s, Ve = -Isp g0
  burn_time_s: 70.0                     # the paper's 70 s run
  propellant_mass_kg: 39841.35501857337 # 39 slug/s x 70 s = 2730 slug (not stated: burns to 70 s)
aero:
  reference_area_m2: 4.27353984         # As = 46 ft^2
  moment_length_m: 6.52272              # Lm = 21.4 ft
  center_of_pressure_m: 13.716          # not in the paper: 0.75 L = 45 ft ('normal_force' only)
  alpha_unit: deg                       # not stated in the paper; see docs/paper-notes.md
  cx0: -0.420                           # Cx = 0.0115 alpha - 0.420
  cx_alpha: 0.0115
  cy_alpha: -0.0425                     # Cy = -0.0425 alpha
  cm_alpha: 0.149                       # Cm = 0.149 alpha
  printed_moment_alpha: 0.0212          # the 0.0212 L alpha of Eq. (64)
atmosphere:
  rho0_kgpm3: 1.225055451320627         # rho0 = 2.377e-3 slug/ft^3, Eq. (73)
  decay_per_m: 0.0001361548556430446    # 4.15e-5 per ft, Eq. (73)
gravity_mps2: 9.80665                   # g = 32.174 ft/s^2
g0_mps2: 9.80665
structure:
  # load envelope (x/L, allowable bending moment N m); the equivalent Al 2219-T87 tube of
  # EI = 1.696e10 N m^2 (t = 47 mm) yields before it buckles: F_ty = 351 MPa times the section
  # modulus 0.2008 m^3 (docs/paper-notes.md, "Load envelope")
  allowable_moment_Nm: [[0.0, 70497000.0], [1.0, 70497000.0]]
