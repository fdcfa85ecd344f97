# The thesis fleet on the reference 57×60 Lake Ypacaraí grid (not shipped: pass it with --map),
# for comparisons with the thesis and its reference implementation:
#
#   hetpatrol simulate --params params/reference_ypacarai.yaml --map ypacarai_57x60.txt
#
# Same as fleet_default.yaml but for the starts, which are the thesis's cells on that grid.
/**:
  ros__parameters:
    use_sim_time: true
    # Deterministic mode: the world advances only when every node has answered for the
    # current state, so the DDS fleet reproduces the headless one bit for bit. Needs sim
    # time; a fleet with real vehicles runs with lockstep: false.
    lockstep: true
    # A vehicle whose planner (or, free running, whose pose) is silent this long, in wall
    # seconds, is taken out of the fleet until it comes back.
    vehicle_timeout_s: 5.0
    # ASV influence disk radius, in cells (2 → the 13-cell disk).
    influence_radius: 2.0
    # Drone camera square side, in cells (odd).
    influence_side: 9

world_sim:
  ros__parameters:
    # Empty: the embedded default lake. Otherwise a 0/1 text grid or a GeoJSON polygon.
    map_file: ""
    # Cell side in metres: GeoJSON maps (and the embedded lake) are rasterised at it, a text
    # grid's cells are this size.
    cell_size_m: 170.0
    seed: 0
    # The thesis's starts on the reference grid, as flat row, col pairs (ROS 2 parameters
    # hold no arrays of arrays).
    asv_starts: [42, 32, 50, 40, 43, 44, 35, 45]
    drone_starts: [16, 24]
    # Real vehicles among the starts' (asv_k, drone_k): not simulated, their poses and
    # samples come from outside (needs lockstep: false). None by default; an empty list is
    # left out because rcl gives `[]` no type.
    # external_vehicles: [asv_2]
    # One-cell mini-moves per ASV move.
    movement_length: 2
    # ASV speed in m/s: 6 km/h. One thesis time unit (an ASV cell) is cell_size_m / this.
    asv_speed_mps: 1.6666666666666667
    # Drone speed / ASV speed: 70 km/h over 6 km/h.
    speed_ratio: 11.67
    # Free running (lockstep: false): simulated vehicles report their pose this often (s).
    pose_period_s: 1.0
    ground_truth:
      max_peaks: 6
      dynamic: false
      dt: 0.1
      # Add or remove a peak every this many events; 0 = never.
      peak_change: 0

asv:
  ros__parameters:
    # random: the thesis's non-redundant mover | lawnmower: a back-and-forth sweep, lanes
    # `lane` cells apart | greedy: reward-greedy on the importance estimate (eq. 4), looking
    # `horizon` moves ahead | mcts: UCT on the same reward, `mcts_depth` moves deep with
    # `mcts_rollouts` iterations | ddqn: the learned dueling double DQN, weights from
    # `ddqn_weights` (`hetpatrol train-planner`). The guided ones (greedy, mcts, ddqn) plan in
    # consensus.
    planner: random
    horizon: 2
    mcts_depth: 10
    mcts_rollouts: 100
    # The ddqn planner's weights (safetensors), relative to the current directory.
    ddqn_weights: models/ddqn.safetensors
    lane: 4
    # Cells checked ahead along the heading (twice the move, as the thesis datasets).
    lookahead: 4
    # sim: simulated by world_sim | ros: a vehicle on <ns>/pose or <ns>/fix and <ns>/goal |
    # mavros: a MAVROS autopilot under <ns>/mavros.
    bridge: sim
    # The planner's claim goes out again this often (s): its heartbeat.
    heartbeat_s: 1.0
    # Free running: a new goal after this many times a move's time without arriving.
    goal_timeout_factor: 3.0

drone_camera:
  ros__parameters:
    # nonoise | mean | fisheye
    noise: nonoise
    fisheye_side: 5
    # random: a random water cell | idleness: the square with the most estimate-weighted
    # total idleness per second of flight.
    planner: random
    # idleness: take off a photo's worth what its own event ages the lake (τ everywhere;
    # nothing where the coordinator has update_only_with_asv, which does not age it).
    event_cost: true
    bridge: sim
    heartbeat_s: 1.0
    goal_timeout_factor: 3.0

coordinator:
  ros__parameters:
    # τ: idleness gained per update.
    forgetting_factor: 0.01
    update_only_with_asv: false
    # λ of eq. 4.
    min_information_importance: 1.0
    # Free running: the idleness maps and metrics go out this often (s).
    idleness_period_s: 1.0

estimator:
  ros__parameters:
    # none: an ASV sample writes its cell; miopic: its influence disk.
    mode: none
    # Drones mark their whole square as visited, not only the centre cell.
    influence_drone_visited_map: false
    # auto: the shipped VAE-UNet for this fleet (<models_dir>/nodrone|nonoise|mean|fisheye
    # .safetensors, by drone_starts and drone_camera noise; nonoise_dynamic, the age-aware
    # model, for nonoise on a drifting lake: lake_dynamics) when built with the `vae` feature
    # and the file exists, else miopic (with a warning); miopic | knn (the fallback without
    # libtorch) | gp | vae (the shipped model, an error if missing) | path/to/model.safetensors.
    estimator: auto
    # Where the shipped models are (relative to the current directory).
    models_dir: models
    # Cells whose last value is an exact measurement (an ASV sample cell, an unfiltered
    # snapshot cell, a fish-eye's sharp centre) keep it in the published estimate: auto (on
    # a static lake, see lake_dynamics: kept values go stale on one that changes) |
    # true | false (the estimator's output alone).
    keep_measured: auto
    # The VAE-UNet's estimate is the mean over symmetries of the grid, each one network pass:
    # none (one pass, the thesis's protocol) | flips (the 4 mirror images) | dihedral (the 8:
    # mirror images of the grid and of its transpose). Other estimators ignore it.
    symmetries: dihedral
    # Free running: at most one estimate this often (s), as soon as new data came in.
    estimate_period_s: 0.02
    # VAE-UNet: prior samples per estimate (imagine(N), the thesis's 10).
    prior_samples: 10
    # How the lake changes during the mission: auto (as world_sim's ground truth does) |
    # static | changing (patches come and go) | drifting (patches move all the time). A real
    # lake has no simulated truth: say it here.
    lake_dynamics: auto
    # On a lake that changes: the age-aware model's freshness time constant (s), 0 for the
    # one it was trained with (1800 s, on the simulator's drift). A lake drifting k times
    # slower (in variance per second) wants k times that.
    freshness_time_s: 0.0
