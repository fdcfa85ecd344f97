# The default fleet: 4 ASVs + 1 drone on the embedded Lake Ypacaraí, NoNoise camera, static
# Shekel ground truth. ROS 2 params-file form: every node reads its own section, and the
# `/**` section is broadcast to all nodes (each takes the names it declares).
#
#   hetpatrol simulate --params params/fleet_default.yaml
#   ros2 run … --ros-args --params-file params/fleet_default.yaml
/**:
  ros__parameters:
    use_sim_time: true
    # ASV influence disk radius, in cells (2 → the 13-cell disk).
    influence_radius: 2.0
    # Drone camera square side, in cells (odd).
    influence_side: 9

world_sim:
  ros__parameters:
    # Empty: the embedded default lake. Otherwise a 0/1 text grid or a GeoJSON polygon.
    map_file: ""
    seed: 0
    # Starts as [row, col] on the embedded lake (109×45 cells of 170 m), in its wide southern
    # basin like the thesis fleet; a start on land moves to the nearest free water cell.
    asv_starts: [[60, 17], [68, 24], [61, 28], [53, 24]]
    drone_starts: [[30, 12]]
    # One-cell mini-moves per ASV move.
    movement_length: 2
    # Drone speed / ASV speed: 70 km/h over 6 km/h.
    speed_ratio: 11.67
    ground_truth:
      max_peaks: 6
      dynamic: false
      dt: 0.1
      # Add or remove a peak every this many events; 0 = never.
      peak_change: 0

asv:
  ros__parameters:
    planner: random
    # Cells checked ahead along the heading (twice the move, as the thesis datasets).
    lookahead: 4

drone_camera:
  ros__parameters:
    # nonoise | mean | fisheye
    noise: nonoise
    fisheye_side: 5
    planner: random

coordinator:
  ros__parameters:
    # τ: idleness gained per update.
    forgetting_factor: 0.01
    update_only_with_asv: false
    # λ of eq. 4.
    min_information_importance: 1.0

estimator:
  ros__parameters:
    # none: an ASV sample writes its cell; miopic: its influence disk.
    mode: none
    # Drones mark their whole square as visited, not only the centre cell.
    influence_drone_visited_map: false
    # auto: the shipped VAE-UNet for this fleet (<models_dir>/nodrone|nonoise|mean|fisheye
    # .safetensors, by drone_starts and drone_camera noise) when built with the `vae` feature
    # and the file exists, else miopic (with a warning); miopic | knn (the fallback without
    # libtorch) | gp | vae (the shipped model, an error if missing) | path/to/model.safetensors.
    estimator: auto
    # Where the shipped models are (relative to the current directory).
    models_dir: models
    # Cells whose last value is an exact measurement (an ASV sample cell, an unfiltered
    # snapshot cell, a fish-eye's sharp centre) keep it in the published estimate; false:
    # the estimator's output alone (better when the truth changes: kept values go stale).
    keep_measured: true
    # The VAE-UNet's estimate is the mean over symmetries of the grid, each one network pass:
    # none (one pass, the thesis's protocol) | flips (the 4 mirror images) | dihedral (the 8:
    # mirror images of the grid and of its transpose). Other estimators ignore it.
    symmetries: dihedral
