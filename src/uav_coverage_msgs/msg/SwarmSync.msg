# Onboard coordination: a drone whose world replica differs from the swarm's asks a peer for
# its state (REQUEST), and the peer answers with it (STATE). Sent only on a disagreement.

uint8 REQUEST=1
uint8 STATE=2

std_msgs/Header header   # [stamp: when sent; frame_id: "map"]
uint8 kind               # [-] REQUEST or STATE
uint32 from_uav          # [-] the sender's UAV id; 4294967295: the ground observer
uint32 to_uav            # [-] the UAV asked (REQUEST) or answered (STATE)
uint32 step              # [step] the sender's step (REQUEST: the step it is at; STATE: of the state)
uint32 fingerprint       # [-] CRC-32 of the sender's world state at that step (consensus.fingerprint)
uint8[] state            # [-] STATE only: the world state, deflated (consensus.world_codec); empty in a REQUEST
