# A planner's current goal and the reward it promises.
# Published on its vehicle's <ns>/claim by every planner when it decides, and republished every
# second as the planner's heartbeat.

# stamp: the state the decision was made for; frame_id: "map".
std_msgs/Header header

# Vehicle whose planner claims the goal, e.g. "asv_0".
string agent_id

# The goal in the map frame (m).
geometry_msgs/Point goal

# The same goal in WGS-84 (degrees).
float64 latitude
float64 longitude

# Reward the planner expects at the goal; conflicting claims are arbitrated in its favour.
float64 promised_reward
