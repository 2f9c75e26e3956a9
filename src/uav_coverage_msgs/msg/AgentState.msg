# One UAV of the swarm as the simulator sees it at one step.

uint32 id              # [-] UAV id, unique in the mission
int32 x                # [grid cell, map frame] column of the UAV's cell, 0 <= x < width
int32 y                # [grid cell, map frame] row of the UAV's cell, 0 <= y < height
uint8 radius           # [cells] Chebyshev coverage radius; also the most it may move per step
bool alive             # [-] false once the UAV has failed (then x, y are its last cell)
int32[] path           # [row-major cell index y*width+x] every cell occupied since its start, oldest first; last = (x, y); empty in packed states
int8[] moves           # [cells] packed states (AgentStates.packed): dx, dy of every move since its start, oldest first; the start is (x, y) less their sum
