# MCSS laboratory rig (spec §1.3, paper §4.4). SI units throughout.
# Source tags: PAPER = stated in the paper; DESIGN CHOICE = chosen by the spec where the paper is silent.
name: lab_rig
gravity_mps2: 9.81                  # m/s^2; gravity vector [0, 0, -g] (PAPER, spec §1.1)
robots:                             # equilateral triangle, side 2 m, circumradius 1.1547 m (PAPER)
  - base_m: [0.0, -1.1547005383792515, 0.0]        # m; O_1 = (0, -2*sqrt(3)/3, 0) (PAPER)
    links_m: [0.92, 0.69, 0.46]                    # m; simulation arm x 0.231 (DESIGN CHOICE, spec §1.3)
    joint_limits_rad:                              # rad; same form as the simulation rig (DESIGN CHOICE, §2.2)
      - [-3.141592653589793, 3.141592653589793]    # phi1 in [-pi, pi]
      - [-1.5707963267948966, 1.5707963267948966]  # phi2 in [-pi/2, pi/2]
      - [-3.141592653589793, 0.0]                  # phi3 in [-pi, 0] (elbow-up)
  - base_m: [-1.0, 0.5773502691896257, 0.0]        # m; O_2 = (-1, sqrt(3)/3, 0) (PAPER)
    links_m: [0.92, 0.69, 0.46]                    # m (DESIGN CHOICE)
    joint_limits_rad:                              # rad (DESIGN CHOICE)
      - [-3.141592653589793, 3.141592653589793]
      - [-1.5707963267948966, 1.5707963267948966]
      - [-3.141592653589793, 0.0]
  - base_m: [1.0, 0.5773502691896257, 0.0]         # m; O_3 = (1, sqrt(3)/3, 0) (PAPER)
    links_m: [0.92, 0.69, 0.46]                    # m (DESIGN CHOICE)
    joint_limits_rad:                              # rad (DESIGN CHOICE)
      - [-3.141592653589793, 3.141592653589793]
      - [-1.5707963267948966, 1.5707963267948966]
      - [-3.141592653589793, 0.0]
cable:
  length_m: 1.25                    # m; L, all three cables (PAPER)
  radius_m: 0.005                   # m; r_c (DESIGN CHOICE)
object:
  mass_kg: 2.0                      # kg (PAPER)
  shape: sphere                     # (PAPER)
  radius_m: 0.07                    # m (PAPER)
  attachment: lumped                # all B'_k = [0, 0, r], top of the sphere (DESIGN CHOICE, spec §1.2/§2.4)
tension_limits_n: [0.5, 20.0]       # N; [T_min, T_max] (DESIGN CHOICE, spec §1.3)
robot_end_radius_m: 0.03            # m; r_e (DESIGN CHOICE)
safety_margin_m: 0.01               # m; s_th (DESIGN CHOICE, spec §10.7 lab D_C = 0.07 + 0.01)
min_robot_separation_m: 0.2         # m; d_safe in the lab (DESIGN CHOICE, spec §1.2)
tension_target_n: 8.0               # N; level at rest, cables 35° from vertical (DESIGN CHOICE, spec §15.1)
tension_band_margin: 0.1            # motion band: 10 % of T_max - T_min clear of each limit (DESIGN CHOICE, issue 17)
servo:                              # the motion cards' joint servo as the controller models it (issue 17)
  natural_frequency_radps: 4.0      # rad/s; ω_n of q̈ = ω_n²(q* − q) − 2ζω_n q̇; to be identified on the lab's cards (the fake rig's until then)
  damping_ratio: 1.0                # ζ, critically damped (DESIGN CHOICE)
  max_accel_radps2: 1.0             # rad/s²; the cards' joint acceleration limit, as the fake rig emulates
