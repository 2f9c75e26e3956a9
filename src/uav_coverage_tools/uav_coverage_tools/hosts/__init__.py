"""The swarm across hosts on one machine: a Linux network namespace per drone and one for the
ground, joined by a user-space radio medium (``medium``) with per-link delay, jitter, loss,
rate and partitions; scripted faults; the ``run --ros --hosts netns`` mission.

ROS-free: everything here is processes, sockets and ``ip`` commands."""
