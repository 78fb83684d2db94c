# Parameters of the whole MCSS graph (ROS 2 params file). `mcss bringup`, `ros2 launch mcss_control
# bringup.launch.py` and the fake rig all read this file; a node sees `/**` overlaid by its own section.
# Units are in the names. Every parameter is declared by its node with a descriptor and a range.
/**:
  ros__parameters:
    scenario: scenario1           # shipped scenario name or a path (spec §10.2 reference scenario)
    rig: ""                       # "" = the scenario's own rig; else a shipped rig name or a path
    udp_base_port: 47800          # loopback UDP port plan, see mcss_core.graph.UdpPorts
    device_host: 127.0.0.1        # where the devices (fake rig or real cards) listen
    # the device stream rates (the fake rig emulates them; real devices are configured to them). Every
    # freshness window follows from them: 3 periods + 0.2 s of jitter measured under load (mcss_core.freshness)
    joint_state_rate_hz: 20.0     # every motion card's JOINT_STATE
    tension_rate_hz: 50.0         # every DAQ channel's TENSION_READING
    object_rate_hz: 20.0          # the object tracker
    obstacle_rate_hz: 20.0        # the obstacle tracker
    dt_s: 0.1                     # control period (spec §6.1 Δt): the local planner's object_setpoint rate = 1/dt_s
    max_joint_speed_radps: 0.5    # the motion-card drivers enforce it on every command sent (the rig's joint limits
                                  # too); the mission slows a path whose coordination needs more than joint_speed_use of it
    # the online coordination (the coordinator runs it; the mission previews every planned path with it)
    continuity_weight: 0.1        # spec §8.3 w_c between consecutive setpoints
    speed_margin: 1.5             # commanded max joint speed = margin * |Δφ| / Δt (capped by the driver)
    max_joint_step_rad: 0.35      # a joint step above this per 0.1 s of reference is refused (branch flips, wraps)
    joint_limit_margin_rad: 0.05  # the placement keeps every joint this far inside its limits
    min_speed_radps: 0.5          # floor of the commanded joint speed (= the drivers' cap: never brake a lagging joint)
    placement_load: static        # end placement balances m*g (static) or m*(a - g) (dynamic); see mcss_control.coordination.online
    level_weight: 1.0             # w_T: the formation holds the rig's tension_target_n (spec §15.1; 0 = off, the level drifts)

/**/global_planner:
  ros__parameters:
    planner_id: sdbo              # default when a goal leaves planner_id empty
    iterations: 100
    population: 30
    n_waypoints: 4
    v_nom_mps: 0.3                # spec §4.3 time law
    a_max_mps2: 0.5
    see_dynamic: false            # the graph's global stage plans on the static obstacles; IDWA handles the moving ones
    cable_check: true             # keep the cables/ends of the least-variance formation clear of static obstacles too
    parked_speed_mps: 0.05        # a tracked moving obstacle slower than this is planned around as a static one

/**/local_planner:
  ros__parameters:
    cycle_s: 0.5                  # IDWA cycle E
    v_max_mps: 0.5
    a_max_mps2: 0.5
    v_nom_mps: 0.3
    sensing_radius_m: 2.0
    goal_tolerance_m: 0.05
    moving_obstacle_margin_m: 0.03 # moving obstacles grown by this for IDWA: the payload lags the reference
    start_tolerance_m: 0.1        # refuse a path whose start is farther than this from the measured object
    mode: idwa                    # idwa | track_only (follow the global path, ignore moving obstacles)

/**/coordinator:
  ros__parameters:
    setpoint_timeout_s: 0.5       # no setpoint for this long while moving -> hold at the measured joints
    command_rate_hz: 50.0         # joint targets interpolated between setpoints (mcss_control.coordination.interpolation.CommandInterpolator)

/**/supervisor:
  ros__parameters:
    rate_hz: 20.0
    startup_grace_s: 10.0         # STARTING: stream freshness judged only after this (the graph's start starves
                                  # processes on 2 cores); a sensor never heard from by then is a fault
    tension_debounce: 2           # consecutive out-of-limit readings before a tension fault
    check_clearance: true
    clearance_tolerance_m: 0.02   # fault when the measured system is this far inside the 5 cm safety margin
                                  # (3 cm from contact); the arms lag the reference by up to ~0.1 m
    stuck_window: 50              # identical tension readings that make a sensor stuck
    noise_window: 25              # readings of the tension noise check
    noise_limit_n: 2.0            # std of reading-to-reading changes that is noisy (judged with the joints at rest)
    rest_joint_tolerance_rad: 0.002
    max_link_loss: 0.1            # motion-card frames lost (over 2 s) that is a fault
    max_link_delay_s: 0.25        # extra delay of motion-card frames that is a fault
    link_debounce: 2              # consecutive LinkStatus reports above a limit
    max_evaluation_gap_s: 0.5     # two evaluations farther apart: supervisor_late (nothing was watched that long)

/**/mission:
  ros__parameters:
    goal_tolerance_m: 0.05
    settle_speed_mps: 0.02        # reached = within goal_tolerance_m and measured speed below this
    settle_timeout_s: 10.0        # after the setpoint reached the goal, time for the object to settle
    timeout_factor: 3.0           # abort with TIMEOUT after factor * planned duration + settle_timeout_s
    feedback_rate_hz: 5.0
    planner_seed: 1               # the global planner's seed for every goal (-1 = from the OS)
    plan_attempts: 3              # plans per goal (seeds planner_seed, +1, +2) while the coordination preview refuses the path
    joint_speed_use: 0.8          # a path is slowed until its previewed joint speeds are within this share of max_joint_speed_radps
    supervisor_wait_s: 30.0       # a goal waits this long for a supervisor that is absent or STARTING

/**/motion_card_driver:
  ros__parameters:
    heartbeat_period_s: 0.5
    motion_card_key_file: ""      # file with the cards' HMAC key (hex); "" = the environment variable MCSS_MOTION_CARD_KEY

/**/tension_sensor_driver:
  ros__parameters:
    aggregate_rate_hz: 50.0       # the aggregate `tensions` topic (published by robot 1's driver)

/**/object_tracker:
  ros__parameters: {}

/**/obstacle_tracker:
  ros__parameters:
    static_period_s: 5.0          # static_obstacles is latched; republished this often

/**/fake_rig:
  ros__parameters:
    seed: 1                       # sensor noise
    physics_rate_hz: 100.0        # emulator step rate: device ticks; the plant steps 1 ms inside each
    plant: mujoco                 # the physics: mujoco (rigid-body dynamics, issue 16) | quasi-static (statics)
    servo_natural_frequency_radps: 4.0  # a softer servo filters command timing jitter of the Python graph;
    card_max_accel_radps2: 1.0          # at 8 rad/s single-sample tension spikes below T_min were measured
    obstacle_clock: motion        # "motion": moving obstacles start when the object first moves 5 mm
                                  # (the scenario's t = 0 is the start of the motion); "boot": at start-up
    motion_threshold_m: 0.005
    motion_card_key_file: ""      # the cards' HMAC key file (hex); "" = the environment variable MCSS_MOTION_CARD_KEY
