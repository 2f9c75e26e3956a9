# A UAV's intended move for one step, published on the swarm's sequencing topic (intent chaining).

std_msgs/Header header      # [stamp: when decided; frame_id: "map"]
uint32 step                 # [step] the step t this move is for (the move takes the UAV to its cell at t+1)
uint32 uav_id               # [-] the deciding UAV
int32 x                     # [grid cell, map frame] chosen cell column
int32 y                     # [grid cell, map frame] chosen cell row
uint8 attempt               # [-] 0 for the first decision, k after the k-th rejection
uint32 plan_fingerprint     # [-] CRC-32 of the onboard lane plan the decision was made on; 0: the backend keeps no plan
uint32 state_fingerprint    # [-] onboard coordination: CRC-32 of the world replica's state the decision was made on; 0: ground coordination
string source               # [-] the backend that decided: greedy, random, expert, onnx, gemini, openai, ...
float32 decision_time_ms    # [ms] wall time the backend took to decide
ActionValue[] values        # [-] the values of every candidate action; empty on /swarm/intents from drones (they go on /swarm/intent_values)
