# Mission progress, published once per step.

std_msgs/Header header      # [stamp: sim wall time; frame_id: "map"]
uint32 step                 # [step] current step t
float32 coverage            # [fraction 0..1] C(t) = covered free cells / free cells
float32 threshold           # [fraction 0..1] tau
bool reached                # [-] C(t) >= tau
bool done                   # [-] the mission is over (reached, max steps, or no UAV left)
int32 steps_to_threshold    # [step] first t with C(t) >= tau; -1 until reached
uint32[] alive              # [UAV id] the UAVs flying
uint32[] missing            # [UAV id] UAVs whose intent did not come by the deadline in the last round (they stayed)
uint32[] rejected           # [UAV id] UAVs with an intent rejected in the last round
float32 round_time_ms       # [ms] wall time of the last round, first state out to next state out
uint32 plan_disagreements   # [-] intents of the last round whose plan fingerprint was not the swarm's most common one (0: all plans agree)
string coordination         # [-] ground (the simulator runs the rounds) or onboard (every drone does; this is an observer's view)
uint32 state_disagreements  # [-] onboard: intents of the last round whose world fingerprint was not the agreed one
uint32 resyncs              # [-] onboard: requests for a peer's world state heard so far (drones and observer; each drone's own count of states taken is in its status file)
uint32 disagreement_rounds  # [-] onboard: rounds so far with at least one disagreement
