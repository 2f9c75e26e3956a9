"""The Fast DDS profile of the namespaces: participants announce themselves less often, and on
a lossy link reliable writers announce what they hold (HEARTBEAT) often enough for a lost frame
to be sent again within a round, and readers answer at once.

Announcements: every participant sends its SPDP announcement (a few hundred bytes, multicast,
so every drone hears every participant) each 3 s by default. With 10 participants and rounds of
0.3 s that was about 950 bytes a drone and round, a quarter of its radio budget (``bench
--suite swarm``, frames counted by kind in one drone's namespace). The profile announces every
``ANNOUNCE_S`` within a lease of ``LEASE_S`` (the default lease): two announcements per lease,
so one lost frame does not drop a participant; a new or restarted participant is still found at
once (it announces itself at start, and its peers answer it).

Heartbeats: Fast DDS's defaults (a heartbeat every 3 s) were made for wired LANs: over the
radio with 5 % frame loss a lost fragment of a state or an intent waits up to 3 s for its
resend, longer than a round's deadline, so most rounds closed at the deadline with a UAV
missing (4 drones on 50x50 at 20 ms with 5 % loss, round median 0.8-1.0 s with the defaults,
0.17 s with this profile). The price is bytes: every reliable writer heartbeats each matched
reader every period (about 3 KB more per drone and round in that run), so ``heartbeats`` takes
it, in mode ``auto``, only where frames are lost: a lossy link or a partition fault.

Modes: ``radio`` (both parts), ``auto`` (the default: announcements always, heartbeats where
frames are lost), ``defaults`` (no profile: Fast DDS's own). The profile is written into the
run's work folder and handed to every node through ``FASTRTPS_DEFAULT_PROFILES_FILE`` (Fast DDS
reads it; the ROS QoS of each topic still applies on top). A user's own profile file is left
alone.
"""
from __future__ import annotations

from pathlib import Path

from .link import Link

ANNOUNCE_S = 8.0      # [s] a participant's SPDP announcement period (Fast DDS: 3 s)
LEASE_S = 20.0        # [s] how long a silent participant is kept (Fast DDS's default)
MIN_HEARTBEAT_S = 0.02
MAX_HEARTBEAT_S = 0.5
RESPONSE_S = 0.002


def wants_profile(mode: str, link: Link, faults=()) -> bool:
    """Whether a run with ``mode`` (radio, defaults, auto) takes a profile at all."""
    return mode in ("radio", "auto")


def heartbeats(mode: str, link: Link, faults=()) -> bool:
    """Whether its profile has the radio heartbeats (``radio``; ``auto`` where frames are lost)."""
    if mode == "auto":
        return link.loss > 0 or any(f.action == "partition" for f in faults)
    return mode == "radio"


def heartbeat_s(link: Link) -> float:
    """[s] twice the slowest one-way delay of ``link``, within 20..500 ms."""
    return min(MAX_HEARTBEAT_S, max(MIN_HEARTBEAT_S, 2 * (link.delay_s + link.jitter_s)))


def _duration(s: float) -> str:
    sec = int(s)
    return f"<sec>{sec}</sec><nanosec>{int(round((s - sec) * 1e9))}</nanosec>"


def profile_xml(link: Link, with_heartbeats: bool = True) -> str:
    hb, resp = _duration(heartbeat_s(link)), _duration(RESPONSE_S)
    endpoints = f"""
    <data_writer profile_name="radio_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>{hb}</heartbeatPeriod>
        <nackResponseDelay>{resp}</nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="radio_reader" is_default_profile="true">
      <times>
        <heartbeatResponseDelay>{resp}</heartbeatResponseDelay>
      </times>
    </data_reader>""" if with_heartbeats else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- written by uav_coverage_tools.hosts.dds for one run over network namespaces -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="radio_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>{_duration(LEASE_S)}</leaseDuration>
            <leaseAnnouncement>{_duration(ANNOUNCE_S)}</leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>{endpoints}
  </profiles>
</dds>
"""


def write_profile(folder: Path, link: Link, with_heartbeats: bool = True) -> Path:
    path = Path(folder) / "fastdds_radio.xml"
    path.write_text(profile_xml(link, with_heartbeats))
    return path
