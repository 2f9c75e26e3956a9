# The swarm at step `step`: every UAV, the decision order for the step, and the grids it was decided on.
# The grids are copied in so a policy decides on one consistent message; /occupancy and /coverage carry them for RViz.

std_msgs/Header header   # [stamp: sim wall time; frame_id: "map"]
uint32 step              # [step] the step t these states hold for
uint32[] decision_order  # [UAV id] alive UAVs in the order they decide at this step (first decides with no projected moves)
AgentState[] agents      # [-] every UAV that has flown in the mission, alive or not
uint32 width             # [cells] grid width W
uint32 height            # [cells] grid height H
float32 threshold        # [fraction 0..1] coverage threshold tau of the mission
uint8[] obstacles        # [row-major y*width+x] 1 where an obstacle is at this step, else 0 (packed: one bit per cell, little bit order)
uint8[] covered          # [row-major y*width+x] 1 where the cell has been covered, else 0 (packed: one bit per cell, little bit order)
float32[] coverage_history  # [fraction 0..1] C(0..step)
bool packed              # [-] true: the grids hold one bit per cell (ceil(W*H/8) bytes) and each agent's path is sent as moves
bool compressed          # [-] packed states only: obstacles, covered and every agent's moves hold raw DEFLATE streams (RFC 1951) of those bytes
uint32 plan_epoch        # [step] every onboard lane plan is made anew from this step's state (0: the start); moved when the plans disagreed
uint32[] wait_count      # [-] decision waves: per UAV of decision_order, how many intents it waits for; empty: strict chaining (every UAV before it)
uint32[] wait_for        # [UAV id] those UAVs, the lists of the decision_order's UAVs one after another
