# One water-quality sample taken by an ASV.
# Published on /<agent_id>/water_sample by the ASV (its probe, or the world's ground truth in
# simulation). The sample says where it was taken, not in which cell: the receiver derives the
# cell from latitude/longitude when both are given, else from position.

# stamp: when the sample was taken; frame_id: the frame of position, normally "map".
std_msgs/Header header

# Vehicle that took the sample, also its namespace, e.g. "asv_0".
string agent_id

# Where the sample was taken, in header.frame_id (m). Used when latitude/longitude are NaN.
geometry_msgs/Point position

# WGS-84 latitude and longitude of where the sample was taken (degrees); both NaN when not
# given. When both are given the receiver uses them, not position.
float64 latitude
float64 longitude

# Normalised measurement (importance, e.g. algae concentration), nominally 0..1.
float32 value

# Per-agent counter, +1 for every sample, so gaps show lost samples.
uint32 sequence
