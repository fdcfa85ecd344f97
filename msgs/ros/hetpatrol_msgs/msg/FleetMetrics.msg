# Fleet-wide metrics after one event, for logging and curves.
# Published on /fleet/metrics by the coordinator (estimate errors by whoever knows the ground
# truth; NaN where it is not known, e.g. on a real lake).

# stamp: time of the event; frame_id: "map".
std_msgs/Header header

# Event just completed (one event = one step).
uint64 event_index

# Seconds since the start (sim time) or of the run (wall time).
float64 sim_time

# Fraction of water cells ever visited, 0..1.
float32 coverage

# Mean ASV idleness and mean total idleness over water cells, 0..1.
float32 mean_asv_idleness
float32 mean_total_idleness

# Mean weighted idleness: sum(w * importance) / number of water cells.
float32 weighted_idleness

# Vehicles the coordinator currently counts.
uint32 asvs_online
uint32 drones_online

# Estimate errors over water cells; NaN when unknown.
float32 estimate_mse
float32 estimate_rmse
float32 estimate_w_rmse
