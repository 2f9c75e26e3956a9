# Onboard coordination: a failure, a join or a UAV's return, applied by every world replica at
# the boundary of `step` (before that step's round), so all of them apply it at the same step.

uint8 FAIL=1             # uav_id fails
uint8 JOIN=2             # uav_id joins with radius, at (x, y) when has_start, else a seeded cell
uint8 RETURN=3           # uav_id, left out after a missed round, is awaited again

std_msgs/Header header   # [stamp: when sent; frame_id: "map"]
uint8 kind               # [-] FAIL, JOIN or RETURN
uint32 step              # [step] the step it applies from
uint32 uav_id            # [-] the UAV it is about
uint8 radius             # [cells] JOIN only: its radius
bool has_start           # [-] JOIN only: x, y name its start
int32 x                  # [grid cell, map frame] JOIN: start column
int32 y                  # [grid cell, map frame] JOIN: start row
