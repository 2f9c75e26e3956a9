"""The radio medium between network namespaces, without ROS: real namespaces, real TAP
devices and the real forwarder process; UDP between two namespaces shows the configured delay,
loss and rate, a partition cuts a host off and healing brings it back, a change of the link at
run time takes effect, and everything goes away at the end. Also the --link and --fault
syntax, and the one-line refusal where namespaces cannot be made."""
import os
import subprocess
import sys
import textwrap

import pytest

from uav_coverage_tools.hosts.faults import FaultError, parse_faults
from uav_coverage_tools.hosts.link import Link, LinkError, parse_link
from uav_coverage_tools.hosts.netns import Hosts, leftovers, namespaces_unavailable

WHY = namespaces_unavailable()
needs_netns = pytest.mark.skipif(WHY is not None,
                                 reason=f"network namespaces cannot be made here: {WHY}")

# echo server (``srv``) or a client sending N datagrams of SIZE bytes one at a time: prints
# "received median_ms" (a datagram not back within TIMEOUT s is lost)
PROBE = textwrap.dedent("""
    import socket, statistics, sys, time
    mode, addr = sys.argv[1], sys.argv[2]
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    if mode == "srv":
        s.bind((addr, 9999)); s.settimeout(30)
        while True:
            data, peer = s.recvfrom(65536); s.sendto(data, peer)
    s.settimeout(float(sys.argv[5])); rtts = []
    for i in range(int(sys.argv[3])):
        t = time.monotonic(); s.sendto(b"x" * int(sys.argv[4]), (addr, 9999))
        try:
            s.recvfrom(65536); rtts.append((time.monotonic() - t) * 1e3)
        except socket.timeout:
            pass
    print(len(rtts), statistics.median(rtts) if rtts else -1)
""")


@pytest.fixture
def hosts(tmp_path):
    (tmp_path / "probe.py").write_text(PROBE)
    h = Hosts(["ground", "uav0"], parse_link("delay=15ms"), workdir=tmp_path / "hosts").up()
    server = subprocess.Popen([*h.prefix("ground"), sys.executable, str(tmp_path / "probe.py"),
                               "srv", h.addr["ground"]])
    try:
        yield h, tmp_path / "probe.py"
    finally:
        server.kill()
        server.wait()
        manifest = h.manifest()
        h.down()
        assert leftovers(manifest) == []


def probe(h, script, n, size=64, timeout_s=1.0):
    p = subprocess.run([*h.prefix("uav0"), sys.executable, str(script), "cli", h.addr["ground"],
                        str(n), str(size), str(timeout_s)], capture_output=True, text=True,
                       timeout=120)
    got, median = p.stdout.split()
    return int(got), float(median)


@needs_netns
def test_delay_loss_rate_and_partition_between_two_namespaces(hosts):
    h, script = hosts
    got, rtt = probe(h, script, 10, timeout_s=3.0)
    assert got == 10 and rtt >= 30                 # 15 ms each way (more on a busy machine)
    h.set_link(parse_link("delay=1ms,loss=30%"))
    got, _ = probe(h, script, 60, timeout_s=0.4)   # 1 - 0.7^2 = 51 % of round trips lost
    assert 12 <= got <= 45
    h.set_link(parse_link("rate=1mbit"))
    got, rtt = probe(h, script, 4, size=12000, timeout_s=3.0)   # 12 kB at 1 Mbit/s: 96 ms a way
    assert got == 4 and rtt >= 180
    h.set_link(Link())
    h.partition("uav0")
    assert probe(h, script, 3, timeout_s=0.3)[0] == 0
    h.heal("uav0")
    assert probe(h, script, 3)[0] == 3
    rx = h.rx_bytes()
    assert rx["uav0"] > 48000 and rx["ground"] > 48000    # the radios' own counters
    stats = h.client().call(cmd="stats")["ports"]
    assert stats["uav0"]["partition_drops"] >= 3 and stats["ground"]["lost"] > 0


@needs_netns
def test_only_the_run_namespaces_are_joined(hosts):
    h, _ = hosts
    routes = subprocess.run([*h.prefix("uav0"), "ip", "route"], capture_output=True, text=True)
    assert "default" not in routes.stdout          # nothing outside is reachable
    assert h.addr["uav0"] != h.addr["ground"]
    names = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert h.ns["uav0"] in names and h.ns["ground"] in names


def test_link_syntax():
    link = parse_link("delay=20ms,jitter=5ms,loss=5%,rate=2mbit")
    assert link == Link(0.02, 0.005, 0.05, 2e6)
    assert parse_link("loss=0.1,delay=0.5s") == Link(0.5, 0.0, 0.1, 0.0)
    for bad, word in (("delay=fast", "unit"), ("loss=120%", "0..100"), ("speed=1", "KEY"),
                      ("rate=3parsecs", "unit")):
        with pytest.raises(LinkError, match=word):
            parse_link(bad)


def test_fault_syntax():
    f = parse_faults(["kill:uav1@step5,restart@step8", "partition:uav2@step4+2s",
                      "kill-sim@12.5s"], hosts={"ground", "uav1", "uav2"})
    assert [(x.action, x.host, x.step, x.after_s, x.duration_s) for x in f] == [
        ("kill", "uav1", 5, None, None), ("restart", "uav1", 8, None, None),
        ("partition", "uav2", 4, None, 2.0), ("kill-sim", "", None, 12.5, None)]
    for bad, word in (("kill@step3", "name the host"), ("kill:uav9@step3", "no host"),
                      ("explode:uav1@step3", "ACTION"), ("heal:uav1@step3+2s", "kill and "),
                      ("kill:ground@step2", "kill-sim")):
        with pytest.raises(FaultError, match=word):
            parse_faults([bad], hosts={"ground", "uav1"})


def test_without_root_the_run_stops_at_start_with_one_line(tmp_path):
    """As a user without root the CLI refuses --hosts netns at once: exit 2, one line."""
    sc = tmp_path / "s.yaml"
    sc.write_text("name: s\nseed: 1\ngrid: {width: 6, height: 6}\nthreshold: 0.9\n"
                  "max_steps: 5\nuavs:\n  - {id: 0, radius: 1, start: [0, 0]}\n")
    code = ("import os, sys; os.geteuid = lambda: 1000; "
            "from uav_coverage_tools.cli.main import main; sys.exit(main(sys.argv[1:]))")
    p = subprocess.run([sys.executable, "-c", code, "run", "--ros", "--hosts", "netns",
                        "--scenario", str(sc), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "root" in lines[0], p.stderr
    assert not (tmp_path / "out" / "hosts").exists()


def test_bench_swarm_without_root_stops_with_one_line(tmp_path):
    code = ("import os, sys; os.geteuid = lambda: 1000; "
            "from uav_coverage_tools.cli.main import main; sys.exit(main(sys.argv[1:]))")
    p = subprocess.run([sys.executable, "-c", code, "bench", "--suite", "swarm", "--quick",
                        "--out", str(tmp_path / "b")], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "root" in lines[0] and "--suite swarm" in lines[0]


def test_swarm_table_and_picture_from_rows(tmp_path):
    """The suite's table names every column and says why a row failed; the PNG is written."""
    from uav_coverage_tools.bench.swarm import plot_rounds, report_table

    row = {"drones": 8, "link": "20±5ms", "chaining": "strict", "discovery": "simple",
           "dds": "defaults", "median_ms": 320.0, "p95_ms": 390.0, "missing_rounds": 0,
           "rx_bytes_per_drone_round": 16000.0, "rx_bytes_per_drone_round_max": 17000.0,
           "steps": 34, "violations": 0, "equal_to_loopback": True, "first_round_s": 12.0}
    bad = {"drones": 12, "link": "0ms", "chaining": "strict", "discovery": "server",
           "dds": "defaults", "error": "RosMissionError: node sim exited"}
    coloured = dict(row, chaining="waves", order="waves", median_ms=190.0)
    result = {"waves_supported": False, "rows": [row, dict(row, drones=4, median_ms=170.0), bad,
                                                 dict(row, dds_comparison=True), coloured]}
    table = report_table(result)
    assert "| 8 | 20±5ms | strict | id | simple | defaults | 320.0 | 390.0 | 0 | 16000 (17000) " \
        "| 34" in table
    assert "| 8 | 20±5ms | waves | waves | simple | defaults | 190.0 |" in table
    assert "error: RosMissionError" in table and "waves: not run" in table
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")       # e.g. a legend without lines: nothing plotted
        plot_rounds(result, tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 5000
