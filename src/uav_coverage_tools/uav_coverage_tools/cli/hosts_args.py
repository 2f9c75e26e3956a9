"""The ``run --ros --hosts netns`` flags: ``--hosts``, ``--link``, ``--discovery-server``,
``--fault`` (added to ``uav-coverage run`` by ``cli.cmd_run``), their checks, and the mission
they make (``hosts_mission``, handed to the runner: the runner knows neither the CLI nor
``hosts/``)."""
from __future__ import annotations

import argparse

from uav_coverage_core.swarm_rules import mission_uav_ids
from .errors import CliError

HOSTS_HELP = """\
--hosts netns (with --ros) flies the swarm across hosts on this machine: one Linux network
namespace for the ground (simulator, recorder, with --discovery-server a Fast DDS discovery
server) and one per UAV (its policy node, its MAVLink bridge), each with its own address,
joined only by a user-space radio medium (a TAP device per namespace) with --link
delay=20ms,jitter=5ms,loss=5%,rate=2mbit (any subset; per frame: delay uniformly in delay
+- jitter, loss per receiver, rate of each sender's radio). DDS uses its default simple
discovery over the radio (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, UDPv4 only); --dds radio
gives Fast DDS a profile that announces participants every 8 s instead of 3 s and resends
lost frames within a round (heartbeats at twice the link delay); auto, the default: the
announcements always, the heartbeats only on a lossy link or with a partition fault;
defaults: Fast DDS's own; a FASTRTPS_DEFAULT_PROFILES_FILE of yours is used instead. Needs root;
everything it makes (namespaces, TAPs, processes) is removed at the end, also on Ctrl-C.
--fault ACTION[:HOST]@WHEN[+DURATION] (repeatable, items comma-separated): kill:uavN,
restart:uavN, partition:HOST, heal:HOST, kill-sim; WHEN stepK or Ts (after the first round);
+Ds undoes a kill (restart) or a partition (heal) D s later; an item without :HOST takes the
previous one's. Examples:
  uav-coverage run --ros --hosts netns --scenario scenarios/demo.yaml --out runs/netns \\
      --link delay=20ms,jitter=5ms,loss=5% --fault kill:uav1@step5,restart@step8 \\
      --fault partition:uav2@step4+2s
  uav-coverage run --ros --hosts netns --discovery-server --scenario scenarios/demo.yaml \\
      --out runs/netns-ds --fault kill-sim@step6
"""


def add_host_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("the swarm across hosts (--ros --hosts netns)")
    g.add_argument("--hosts", choices=("netns",), default=None,
                   help="netns: every UAV on a network namespace of its own, the simulator "
                        "and recorder on a ground namespace, joined by a radio medium "
                        "(needs root)")
    g.add_argument("--link", metavar="SPEC", default=None,
                   help="the radio between any two hosts: delay=20ms,jitter=5ms,loss=5%%,"
                        "rate=2mbit (any subset; default: no delay, no loss, no limit)")
    g.add_argument("--discovery-server", action="store_true", default=None,
                   help="DDS discovery through a Fast DDS discovery server on the ground "
                        "(default: simple discovery over multicast)")
    g.add_argument("--dds", choices=("auto", "radio", "defaults"), default=None,
                   help="Fast DDS timings: radio (participants announced every 8 s, "
                        "heartbeats at twice the link delay so that a lost frame is resent "
                        "within a round; costs bytes), defaults (Fast DDS's own: both 3 s), "
                        "auto (the 8 s announcements; the heartbeats on a lossy link or with "
                        "a partition fault; the default)")
    g.add_argument("--fault", metavar="SPEC", action="append", default=None,
                   help="a scripted fault, e.g. kill:uav1@step5,restart@step8, "
                        "partition:uav2@step4+2s, kill-sim@step6 (repeatable; see below)")


def check_host_arguments(args: argparse.Namespace, scenario) -> None:
    """Check the flags against --ros and the scenario; set ``args.hosts_link`` (a Link) and
    ``args.hosts_faults``. CliError (exit 2) with one line; namespaces that cannot be made here
    stop the run now."""
    given = [f for f, v in (("--link", getattr(args, "link", None)),
                            ("--discovery-server", getattr(args, "discovery_server", None)),
                            ("--dds", getattr(args, "dds", None)),
                            ("--fault", getattr(args, "fault", None))) if v]
    if getattr(args, "hosts", None) is None:
        if given:
            raise CliError(f"{given[0]} is for --hosts netns only (add --ros --hosts netns)")
        return
    if not args.ros:
        raise CliError("--hosts netns needs --ros: the hosts run the ROS nodes (add --ros)")
    from ..hosts.faults import FaultError, parse_faults
    from ..hosts.link import LinkError, parse_link
    from ..hosts.netns import namespaces_unavailable

    try:
        args.hosts_link = parse_link(args.link or "")
    except LinkError as e:
        raise CliError(str(e)) from None
    ids = mission_uav_ids(scenario)
    names = {"ground"} | {f"uav{u}" for u in ids}
    try:
        args.hosts_faults = parse_faults(args.fault, names)
    except FaultError as e:
        raise CliError(str(e)) from None
    why = namespaces_unavailable()
    if why:
        raise CliError(f"--hosts netns cannot run here: {why}")


def hosts_mission(mission, args, say=None):
    """The ``RosMission`` of ``run --ros`` flown across namespaces when ``--hosts netns``;
    else ``mission`` itself."""
    if getattr(args, "hosts", None) != "netns":
        return mission
    from ..hosts.mission import on_hosts

    return on_hosts(mission, args.hosts_link, bool(args.discovery_server),
                    getattr(args, "hosts_faults", []), say=say,
                    dds=getattr(args, "dds", None) or "auto")
