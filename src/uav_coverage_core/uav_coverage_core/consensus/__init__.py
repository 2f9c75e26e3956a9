"""Onboard coordination, ROS-free: every drone keeps a replica of the world (the core's own
``World``), applies each round itself from the swarm's intents with the simulator's round
rules (``world.lockstep.Round``), fingerprints the state it decided on and takes the agreed
state from a peer when its own differs (``replica``, ``fingerprint``, ``world_codec``)."""
