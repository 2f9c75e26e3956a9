# The simulator's answer to an intent that would break a rule: decide again (the paper's corrective re-query).

uint8 COLLISION=1           # another UAV holds or claimed the cell
uint8 OBSTACLE=2            # the cell holds an obstacle at this step
uint8 OUTSIDE=3             # the cell is outside the grid
uint8 TOO_FAR=4             # the cell is farther than the UAV's radius
uint8 STALE=5               # the intent was for another step
uint8 SWAP=6                # the UAV would swap cells with another (they meet half way)
uint8 SEPARATION=7          # the move would pass closer than the minimum separation to another UAV's move

std_msgs/Header header      # [stamp: sim wall time; frame_id: "map"]
uint32 step                 # [step] the step of the rejected intent
uint32 uav_id               # [-] the UAV that must decide again
int32 x                     # [grid cell, map frame] rejected cell column
int32 y                     # [grid cell, map frame] rejected cell row
uint8 reason                # [-] one of the constants above
int32 other_uav_id          # [-] the UAV it conflicts with; -1 when none
uint8 attempt               # [-] the attempt that was rejected
int32[] blocked             # [row-major cell index] cells the UAV must not pick on its next attempt
string detail               # [-] a sentence naming the conflict
