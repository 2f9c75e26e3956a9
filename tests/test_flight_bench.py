"""``bench --suite flight`` in wind and GNSS noise (issue 24), without flying: the grid of
conditions, the figures read from a run folder (each vehicle's end line, the geofence, the
bridges' cannot-hold lines), the table and plot, and its bad input refused with one line."""
import json

import pytest

from cli_helpers import run_cli
from uav_coverage_tools.bench.flight import (COLUMNS, conditions, ended, landed_lines,
                                            outside_fence_m, row, run_tracks, vehicle_ends)


def test_the_grid_of_conditions_starts_in_calm_air():
    full = conditions(False)
    assert full[0] == (0.0, 0.0) and len(full) == 15 and len(set(full)) == 15
    assert (12.0, 2.0) in full and (8.0, 1.0) in full
    assert conditions(True) == [(0.0, 0.0), (8.0, 2.0), (12.0, 2.0)]
    assert conditions(True, winds=[5.0], noises=[2.0]) == [(0.0, 0.0), (5.0, 2.0)]


def test_the_geofence_is_the_grid_box_plus_its_margin():
    inside = {"0": [[0.0, -0.5, 3.0], [1.0, 10.4, 3.0]]}          # on the cells' edge, 10x6
    assert outside_fence_m(inside, 10, 6, 5.0) == 0.0
    margin = {"0": [[0.0, -1.4, 3.0]]}                            # 4.5 m past the edge: in
    assert outside_fence_m(margin, 10, 6, 5.0) == 0.0
    out = {"0": [[0.0, 3.0, 3.0]], "1": [[0.0, 10.9, 6.0]]}       # 7 m right, 2.5 m up
    assert outside_fence_m(out, 10, 6, 5.0) == pytest.approx(2.0, abs=0.01)


def test_only_reports_made_while_armed_count_against_the_fence():
    tracks = {"0": [[0.0, 3.0, 3.0], [5.0, 11.2, 3.0], [30.0, 12.0, 3.0]],   # 3.5 m, then 7.5 m
              "1": [[0.0, 10.9, 6.0]]}                                     # past; no record
    armed = {"0": [[1.0, True], [20.0, False]]}        # armed from 1 s, landed and disarmed at 20 s
    assert outside_fence_m(tracks, 10, 6, 5.0) == pytest.approx(7.5, abs=0.01)
    assert outside_fence_m(tracks, 10, 6, 5.0, armed) == pytest.approx(3.5, abs=0.01)
    assert outside_fence_m({"0": tracks["0"]}, 10, 6, 5.0, {"0": [[40.0, True]]}) == 0.0


def test_a_run_folders_vehicle_ends_landings_and_tracks_are_read(tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "vehicle0.log").write_text(
        "vehicle_sim: mode LAND\nvehicle_sim: end: mode LAND, disarmed, on the ground at "
        "1.37,3.69,0.00 m (north, east, up) from home, 3.94 m from it\n")
    (logs / "vehicle1.log").write_text(
        "vehicle_sim: end: mode GUIDED, armed, airborne at -0.1,2.5,10.02 m (north, east, up) "
        "from home, 2.5 m from it\n")
    (logs / "bridge0.log").write_text(
        "[ERROR] [1.0] [uav0.mavlink_bridge]: UAV 0: cannot hold cell (0, 0): 4.0 m off and "
        "carried farther for 3 s, wind 13 m/s from 270 deg; mode LAND\n[INFO] [2.0] x: fine\n")
    (tmp_path / "flight.json").write_text(json.dumps({"tracks": {"0": [[0.0, 1.0, 2.0]]}}))
    ends = vehicle_ends(logs)
    assert ends[0] == ("LAND", False, True, pytest.approx(3.94, abs=0.01))
    assert ends[1][:3] == ("GUIDED", True, False)
    lines = landed_lines(logs)
    assert len(lines) == 1 and lines[0].startswith("UAV 0: cannot hold cell (0, 0)")
    assert run_tracks(tmp_path) == {"0": [[0.0, 1.0, 2.0]]} and run_tracks(logs) == {}
    m = {"mission": "demo", "policy": "greedy", "wind_mps": 12.0, "noise_m": 2.0, "uavs": 2,
         "steps": 3, "reached": False, "flight_time_s": 60.0, "max_position_error_m": 6.5,
         "arrival_timeouts": 2, "lagging": 2, "drifts": 1, "credited_unreached": 0,
         "violations": 0, "closest_approach_m": 24.4, "landed_in_wind": lines,
         "ends": {str(u): list(e) for u, e in ends.items()}, "outside_fence_m": 0.0,
         "wall_s": 80.0}
    assert ended(m) == "1 landed, 1 airborne (GUIDED)"
    assert len(row(m)) == len(COLUMNS) and row(m)[16] == 1


@pytest.mark.parametrize("args,needle", [
    (["--wind", "0,x"], "--wind '0,x': write comma-separated numbers in 0..30 m/s"),
    (["--gps-noise", "-1"], "--gps-noise '-1': write comma-separated numbers in 0..20 m"),
    (["--policies", "random"], "--policies 'random': write greedy, student or both"),
    (["--scenarios", "big"], "--scenarios 'big': write demo, flight50 or both")])
def test_bench_flight_refuses_bad_grid_input_with_one_line(tmp_path, args, needle):
    r = run_cli("bench", "--suite", "flight", *args, "--out", tmp_path / "f")
    assert r.returncode == 2 and needle in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
