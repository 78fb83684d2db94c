# MCSS simulation rig (spec §1.2, paper §4). SI units throughout.
# Source tags: PAPER = stated in the paper; DESIGN CHOICE = chosen by the spec where the paper is silent.
name: paper_sim
gravity_mps2: 9.81                  # m/s^2; gravity vector [0, 0, -g] (PAPER, spec §1.1)
robots:                             # n_r = 3 on an equilateral triangle, circumradius 5 m about the origin (PAPER)
  - base_m: [0.0, 5.0, 0.0]                        # m; O_1 (PAPER)
    links_m: [4.0, 3.0, 2.0]                       # m; a_k1 (vertical column), a_k2, a_k3 (PAPER)
    joint_limits_rad:                              # rad (DESIGN CHOICE, spec §2.2)
      - [-3.141592653589793, 3.141592653589793]    # phi1 in [-pi, pi]
      - [-1.5707963267948966, 1.5707963267948966]  # phi2 in [-pi/2, pi/2]
      - [-3.141592653589793, 0.0]                  # phi3 in [-pi, 0] (elbow-up)
  - base_m: [-4.330127018922193, -2.5, 0.0]        # m; O_2 = (-2.5*sqrt(3), -2.5, 0) (PAPER)
    links_m: [4.0, 3.0, 2.0]                       # m (PAPER)
    joint_limits_rad:                              # rad (DESIGN CHOICE, spec §2.2)
      - [-3.141592653589793, 3.141592653589793]
      - [-1.5707963267948966, 1.5707963267948966]
      - [-3.141592653589793, 0.0]
  - base_m: [4.330127018922193, -2.5, 0.0]         # m; O_3 = (2.5*sqrt(3), -2.5, 0) (PAPER)
    links_m: [4.0, 3.0, 2.0]                       # m (PAPER)
    joint_limits_rad:                              # rad (DESIGN CHOICE, spec §2.2)
      - [-3.141592653589793, 3.141592653589793]
      - [-1.5707963267948966, 1.5707963267948966]
      - [-3.141592653589793, 0.0]
cable:
  length_m: 5.0                     # m; L, every cable (PAPER)
  radius_m: 0.01                    # m; r_c (DESIGN CHOICE)
object:
  mass_kg: 10.0                     # kg; m (PAPER)
  shape: cylinder                   # red cylinder of the paper's figures (DESIGN CHOICE for the dimensions)
  radius_m: 0.15                    # m; r_o (DESIGN CHOICE)
  height_m: 0.30                    # m; h_o (DESIGN CHOICE); centre of mass at the cylinder centre
  attachment: lumped                # all B'_k = [0, 0, h_o/2], top centre (DESIGN CHOICE, spec §1.2/§2.4)
tension_limits_n: [5.0, 100.0]      # N; [T_min, T_max] (PAPER)
robot_end_radius_m: 0.10            # m; r_e, robot-end sphere (DESIGN CHOICE)
safety_margin_m: 0.05               # m; s_th, added to every size (DESIGN CHOICE)
min_robot_separation_m: 1.0         # m; d_safe between robot ends (DESIGN CHOICE)
tension_target_n: 40.0              # N; level at rest, cables 35° from vertical (DESIGN CHOICE, spec §15.1)
tension_band_margin: 0.1            # motion band: 10 % of T_max - T_min clear of each limit (DESIGN CHOICE, issue 17)
servo:                              # the motion cards' joint servo as the controller models it (issue 17)
  natural_frequency_radps: 4.0      # rad/s; ω_n of q̈ = ω_n²(q* − q) − 2ζω_n q̇, as the fake rig emulates (mcss.yaml)
  damping_ratio: 1.0                # ζ, critically damped (DESIGN CHOICE)
  max_accel_radps2: 1.0             # rad/s²; the cards' joint acceleration limit, as the fake rig emulates
