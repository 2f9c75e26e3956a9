"""A mission in wind and GNSS noise (issue 24), as a user flies it: ``uav-coverage run --ros
--mavlink sim --wait-for-arrival`` with the multicopter vehicle model in a 5 m/s wind with
1 m/s gusts and 2 m of GNSS noise, two UAVs on 8x6 (a domain of the test's own, LOCALHOST
discovery). It reaches tau; every cell credited lies around a cell a vehicle reported itself
in; nothing is violated; no vehicle is landed for the wind, none left the geofence; each
vehicle's bridge took WPNAV_RADIUS as its tolerance."""
import json
import os
import subprocess
import sys

from ros_helpers import processes_mentioning
from uav_coverage_tools.bench.flight import outside_fence_m, run_tracks, vehicle_ends
from uav_coverage_tools.runner.ros_mission import pick_domain

SCENARIO = """\
name: windy
seed: 7
grid: {width: 8, height: 6}
threshold: 0.95
max_steps: 40
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [7, 5]}
"""


def test_a_mission_in_5_mps_wind_with_gusts_and_gnss_noise_flies_to_tau(tmp_path):
    sc = tmp_path / "windy.yaml"
    sc.write_text(SCENARIO)
    out = tmp_path / "run"
    domain = pick_domain({}, ids=range(215, 220))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    sim = ["sim_wind=0,5", "sim_gust=1", "sim_gps_noise=2"]
    try:
        r = subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--ros",
                            "--scenario", str(sc), "--out", str(out), "--quiet", "--policy",
                            "greedy", "--mavlink", "sim", "--wait-for-arrival",
                            "--mavlink-linger", "1",
                            *[a for p in sim for a in ("--mavlink-param", p)]],
                           env=env, capture_output=True, text=True, timeout=240)
    finally:
        domain.release()
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "reached tau=0.95" in r.stdout and "0 violations" in r.stdout, r.stdout
    s = json.loads((out / "summary.json").read_text())
    f = s["flight"]
    assert s["reached"] and sum(s["violations"].values()) == 0
    assert f["credited_unreached"] == 0 and f["credited_without_visit"] == 0, f
    assert f["arrival_timeouts"] == 0, f
    tracks = run_tracks(out)
    assert sorted(tracks) == ["0", "1"] and outside_fence_m(tracks, 8, 6, 5.0) == 0.0
    armed = f["armed"]           # every bridge's armed flag came: armed once it took off
    assert sorted(armed) == ["0", "1"] and all(any(a for _, a in armed[u]) for u in armed), armed
    ends = vehicle_ends(out / "logs")
    assert sorted(ends) == [0, 1], ends
    for uid in (0, 1):
        vlog = (out / "logs" / f"vehicle{uid}.log").read_text()
        assert "wind (0.0, 5.0) gust 1 m/s, GNSS noise 2 m" in vlog, vlog[:400]
        blog = (out / "logs" / f"bridge{uid}.log").read_text()
        assert "arrival tolerance 2 m from WPNAV_RADIUS" in blog, blog[-2000:]
        assert "cannot hold" not in blog
    assert processes_mentioning(str(out)) == []
