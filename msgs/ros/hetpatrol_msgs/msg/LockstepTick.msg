# The end of one state in lockstep simulation.
# Published on /lockstep/tick by the world, in lockstep mode only, after all messages of one
# state. It carries no positions and no waiting flags: nodes compare their intake with
# next_sequence to know that the state's data is complete.

# stamp: the state (its sim time); frame_id: "map".
std_msgs/Header header

# Every agent of the run, e.g. "asv_0", "drone_0"; no id twice.
string[] agent_ids

# Per agent, same order as agent_ids: how many data messages (ASV water samples, drone
# captures) the world has published for it so far. Sequences count from 0, so this is also the
# sequence its next data message will carry.
uint32[] next_sequence
