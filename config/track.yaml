# Parameters of track_node and their defaults (ros2 run wheelrail_ros track_node
#   --ros-args --params-file config/track.yaml; `track_node --help` lists them too).
# SI units; vertical values in messages are z up (REP 103). Read-only parameters need
# a restart (they fix the Green matrix or the stepper's structure). Keyed /** so the
# file applies whatever the node's name or namespace (a remapped or second node).
/**:
  ros__parameters:
    # Green matrix .npz from `wheelrail precompute`; empty: the built-in default from the cache (computed on first use) (read-only)
    green_matrix_file: ""
    # track preset (uic60, uic60-inhibitive-pad) or a YAML file (read-only)
    track: "uic60"
    # offsets of the wheels behind the leading wheel, m (first 0.0, increasing, at most 16);
    # more than one: the wheels are coupled through the rail and every topic is per wheel
    # under wheel_<i>/ (write each as a double: [0.0, 2.5]) (read-only)
    wheel_offsets: [0.0]
    # wheel speed V, m/s; must equal the matrix file's (0: take the file's); with a varying
    # speed, the speed at t = 0 (0: speed_min) (read-only)
    speed: 24.0
    # varying speed (wheel coupling): the lowest speed the node serves, m/s; the stamped
    # wheel_position drives the contact point (speed_min = speed_max = 0: the constant speed
    # of the matrix) (read-only)
    speed_min: 0.0
    # varying speed: the highest speed the node serves, m/s; a step needing a speed outside
    # [speed_min, speed_max] is rejected and counted (read-only)
    speed_max: 0.0
    # time step, s; must equal the matrix file's (0: take the file's) (read-only)
    dt: 2.5e-05
    # Green function memory T, s (0: take the file's) (read-only)
    memory: 0.1
    # local support defects, each X:KEY=VALUE[,KEY=VALUE...] as the CLI's --support-defect
    # (X a sleeper position, m; e.g. ["0.6:voided", "1.2:gap=2e-4"]); empty: the periodic
    # track (read-only)
    support_defects: []
    # zone of influence of the support defects, m: a wheel and a defect sleeper farther
    # apart do not interact (read-only)
    defect_zone: 9.0
    # wheel and unsprung mass M_w, kg
    wheel_mass: 550.0
    # static wheel load P0, N; a static_load message sets it too
    static_load: 100000.0
    # Hertz constant C_H, N/m^1.5
    hertz_constant: 118600000000.0
    # hertz or linear (about the static point) (read-only)
    contact_law: "hertz"
    # k_H for the linear law, N/m (0: Hertz tangent at P0) (read-only)
    linear_stiffness: 0.0
    # wheel (mass inside) or displacement (z_w is an input) (read-only)
    coupling: "wheel"
    # rest (the paper's) or preloaded (read-only)
    initial_state: "preloaded"
    # contact position at t = 0, m (0: above a sleeper) (read-only)
    start_position: 0.0
    # timer or lockstep (read-only)
    stepping_mode: "timer"
    # steps of dt per timer tick (without use_sim_time)
    steps_per_tick: 400
    # timer ticks per second, Hz
    tick_rate: 100.0
    # frame of the published messages (x along the track, z up)
    frame_id: "rail"
    # CSV of x, z_r (m, z_r positive for a dip) evaluated at every sub-step; empty: none (read-only)
    irregularity_profile: ""
    # allowed wheel_position mismatch, m
    position_tolerance: 0.001
    # lockstep: a request further ahead of the simulated time than this, s, is rejected
    max_lockstep_advance: 10.0
    # lockstep, wheel coupling: the stamped message(s) of each wheel that complete a step:
    # any (the first of wheel_position, static_load_stamped), wheel_position,
    # static_load_stamped, or both (read-only)
    lockstep_trigger: "any"
    # lockstep: a step still missing a wheel's message after this many s of wall time is
    # dropped, logged and counted (0: wait for ever)
    lockstep_timeout: 10.0
    # period of /diagnostics, s (read-only)
    diagnostics_period: 1.0
    # hardware_id of the /diagnostics status
    hardware_id: "wheelrail_track"
    # period of the INFO status line (simulated time, force, real-time factor), s; 0: none (read-only)
    status_period: 5.0
    # rclpy executor: events (experimental, faster) or single_threaded (read-only)
    executor: "events"
