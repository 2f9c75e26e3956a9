"""The world following the vehicles (``world.flown.Follower``), ROS-free: nothing credited
before a vehicle arrives, a late vehicle on its way kept at the last cell it reached and not
credited, a vehicle off its course followed, the moves checked from the corrected cells, and
every credited cell inside the footprint of a cell some vehicle was reported in."""
import numpy as np

from uav_coverage_core.scenario.loader import scenario_from_dict
from uav_coverage_core.world.flown import Follower, course_distance, vehicle_cell
from uav_coverage_core.world.grid import footprint_mask
from uav_coverage_core.world.world import World


def _world(starts=((0, 0), (9, 0)), w=10, h=4):
    return World(scenario_from_dict({
        "name": "flown", "seed": 1, "grid": {"width": w, "height": h}, "threshold": 0.99,
        "max_steps": 50,
        "uavs": [{"id": i, "radius": 1, "start": list(s)} for i, s in enumerate(starts)]}))


def _report(f: Follower, uid: int, point, t=0.0):
    f.on_position(uid, float(point[0]), float(point[1]), t)


def test_nothing_is_credited_before_the_vehicles_arrive_then_their_footprints_are():
    w = _world()
    f = Follower(w, 5.0)
    assert not w.covered.any() and w.coverage_history == [0.0]
    _report(f, 0, (0.1, 0.0))
    _report(f, 1, (9.0, 0.2))
    out = f.close_step(w, {0: 0, 1: 0})
    assert out.reached == [0, 1] and not out.lagging and not out.drifted
    expect = footprint_mask((0, 0), 1, 10, 4) | footprint_mask((9, 0), 1, 10, 4)
    assert np.array_equal(w.covered, expect)
    assert w.coverage_history[-1] == np.count_nonzero(expect) / 40
    f.apply(w, {0: (1, 1), 1: (8, 1)})          # commanded: nothing credited there yet
    assert w.uavs[0].cell == (1, 1) and np.array_equal(w.covered, expect)
    assert w.coverage_history[1] == np.count_nonzero(expect) / 40
    assert abs(f.max_error_m - 5.0 * 0.2) < 1e-9


def test_a_late_vehicle_on_its_way_is_kept_back_and_not_credited():
    w = _world()
    f = Follower(w, 5.0)
    for u, c in ((0, (0, 0)), (1, (9, 0))):
        _report(f, u, c)
    f.close_step(w, {0: 0, 1: 0})
    f.apply(w, {0: (1, 1), 1: (8, 1)})
    before = w.covered.copy()
    _report(f, 0, (1.0, 1.0))
    _report(f, 1, (8.6, 0.6))                     # halfway from (9, 0) to (8, 1)
    out = f.close_step(w, {0: 1, 1: 0})           # UAV 1's bridge still says step 0
    assert out.lagging == {1: (9, 0)} and out.reached == [0]
    assert w.uavs[1].cell == (9, 0) and w.uavs[1].path == [(9, 0), (9, 0)]
    gained = w.covered & ~before
    assert not (gained & footprint_mask((8, 1), 1, 10, 4) & ~footprint_mask((1, 1), 1, 10, 4)).any()
    # the round's moves were decided from (8, 1): one too far from (9, 0) is not flown
    f.apply(w, {0: (2, 2), 1: (7, 2)})
    assert w.uavs[1].cell == (9, 0) and w.rejected["too_far"] == 1
    assert f.credited_unreached(w) == 0 and f.lag_events[-1]["kept"] == [9, 0]


def test_a_vehicle_off_its_course_is_followed_and_a_taken_cell_is_not_taken():
    w = _world(starts=((0, 0), (3, 0)))
    f = Follower(w, 5.0)
    _report(f, 0, (0, 0))
    _report(f, 1, (3, 0))
    f.close_step(w, {0: 0, 1: 0})
    f.apply(w, {0: (0, 0), 1: (3, 0)})
    _report(f, 0, (0.1, 2.2))                     # a pilot took it 2 cells up
    _report(f, 1, (2.2, 0.1))                     # blown onto... (2, 0): free
    out = f.close_step(w, {0: 0, 1: 1})
    assert out.drifted[0] == ((0, 0), (0, 2), True) and w.uavs[0].cell == (0, 2)
    assert out.drifted[1] == ((3, 0), (2, 0), True) and w.uavs[1].cell == (2, 0)
    assert 0 not in out.reached and 1 in out.reached       # 1 had arrived before it drifted
    assert f.drift_events[0]["credited"] is False and f.drift_events[1]["credited"] is True
    assert not w.covered[3, :].any()              # (0, 2)'s footprint: not credited
    # the next step: 0 is pushed onto 1's cell -> it is not put there
    f.apply(w, {})
    _report(f, 0, (2.0, 0.3))
    out = f.close_step(w, {0: 0, 1: 2})
    assert out.drifted[0] == ((0, 2), (2, 0), False) and w.uavs[0].cell == (0, 0)
    assert w.uavs[1].cell == (2, 0) and f.credited_unreached(w) == 0


def test_the_armed_flags_changes_are_kept_at_the_tracks_time():
    w = _world()
    f = Follower(w, 5.0)
    f.on_armed(0, False, 99.0)               # before the first state: at 0
    f.started(100.0)
    f.on_armed(0, True, 101.5)
    f.on_armed(0, True, 102.0)               # no change: not kept
    f.on_armed(0, False, 130.25)
    f.on_armed(1, True, 100.5)
    armed = f.figures(w)["armed"]
    assert armed == {"0": [[0.0, False], [1.5, True], [30.25, False]], "1": [[0.5, True]]}


def test_closest_approach_of_two_tracks_in_time():
    from uav_coverage_core.world.flown import closest_approach

    # crossing paths: at the same time they meet; one second apart, 0.71 cells (3.5 m)
    a = [[0.0, 0.0, 0.0], [10.0, 10.0, 0.0]]
    b = [[0.0, 5.0, -5.0], [10.0, 5.0, 5.0]]
    assert abs(closest_approach({"0": a, "1": b}, 5.0) - 0.0) < 1e-6       # same time: meet
    late = [[1.0, 5.0, -5.0], [11.0, 5.0, 5.0]]
    assert abs(closest_approach({"0": a, "1": late}, 5.0) - 5.0 * 2 ** 0.5 / 2) < 0.05
    assert closest_approach({"0": a}, 5.0) == float("inf")


def test_geometry_helpers():
    assert vehicle_cell(2.49, -0.49) == (2, 0) and vehicle_cell(2.5, 0.5) == (3, 1)
    assert abs(course_distance((1.0, 1.0), (0, 0), (2, 0)) - 1.0) < 1e-12
    assert abs(course_distance((3.0, 0.0), (0, 0), (2, 0)) - 1.0) < 1e-12
    assert abs(course_distance((1.0, 1.0), (0, 0), (0, 0)) - 2 ** 0.5) < 1e-12


def test_summary_gets_the_flight_and_paths_png_draws_commanded_and_flown(tmp_path):
    import json

    import matplotlib.image as mpimg

    from uav_coverage_tools.runner.headless import write_outputs
    from uav_coverage_tools.runner.ros_summary import add_flight

    w = _world()
    f = Follower(w, 5.0)
    for t, (x, y) in enumerate([(0, 0), (0.4, 0.5), (0, 0)]):      # out and back
        _report(f, 0, (x, y), t)
        _report(f, 1, (9 - x, y), t)
    f.started(0.0)
    f.close_step(w, {0: 0, 1: 0}, t=2.5)
    (tmp_path / "flight.json").write_text(json.dumps(f.figures(w)))
    data = {"scenario": "flown", "policy": "greedy", "grid": {"width": 10, "height": 4},
            "threshold": 0.99, "coverage": [0.0, 0.3], "events_log": [],
            "trajectories": {"0": [[0, 0, 0], [1, 1, 1]], "1": [[0, 9, 0], [1, 8, 1]]},
            "commanded_trajectories": {"0": [[0, 0, 0], [1, 1, 0]], "1": [[0, 9, 0], [1, 8, 1]]}}
    tracks = add_flight(data, tmp_path / "flight.json")
    assert set(tracks) == {"0", "1"} and "tracks" not in data["flight"]
    assert data["flight"]["flight_time_s"] == 2.5 and data["flight"]["credited_unreached"] == 0
    assert add_flight({}, tmp_path / "none.json") is None
    plain = write_outputs(dict(data), tmp_path / "plain")["paths"]
    both = write_outputs(dict(data), tmp_path / "both", flown=tracks)["paths"]
    assert json.loads((tmp_path / "both" / "summary.json").read_text())["flight"]["drifts"] == 0
    a, b = mpimg.imread(plain), mpimg.imread(both)
    assert a.shape == b.shape and (abs(a - b) > 0.1).any()      # the flown lines are drawn


def test_bench_flight_refuses_a_bad_speed_with_one_line(tmp_path):
    from cli_helpers import run_cli

    r = run_cli("bench", "--suite", "flight", "--speed", "0", "--out", tmp_path / "f")
    assert r.returncode == 2 and "--speed 0" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_altitude_layers_are_off_by_default_and_stack_uavs_when_asked():
    from uav_mavlink_bridge.bridge_node import PARAMS, bridge_config

    p = {q.name: q.default for q in PARAMS}
    assert bridge_config({**p, "uav_id": 3}).altitude_m == 10.0          # off: one altitude
    layered = {**p, "altitude_layer_m": 4.0, "altitude_layers": 3}
    assert [bridge_config({**layered, "uav_id": i}).altitude_m for i in range(5)] == \
        [10.0, 14.0, 18.0, 10.0, 14.0]


def test_deciders_plan_with_the_separation_rule_they_are_given():
    """ROS nodes get the simulator's min_separation (a parameter; the state carries none)."""
    from types import SimpleNamespace

    from uav_coverage_core.planners.chain import IntentChain
    from uav_coverage_core.planners.registry import make_planner
    from uav_coverage_core.world.msg_codec import states_fields

    fields = states_fields(_world().snapshot(), packed=True)
    msg = SimpleNamespace(**{**fields, "agents": [SimpleNamespace(**a) for a in fields["agents"]]})
    given = IntentChain(1, make_planner("greedy"), 1.0, min_separation=2.5)
    default = IntentChain(1, make_planner("greedy"), 1.0)
    for chain in (given, default):
        chain.on_state(msg, now=0.0)
    assert given.snap.min_separation == 2.5 and default.snap.min_separation == 1.0


def test_the_ros_runner_hands_the_deciders_the_simulators_separation(tmp_path):
    from uav_coverage_tools.runner.ros_mission import RosMission

    sc = tmp_path / "sep.yaml"
    sc.write_text("name: sep\nseed: 1\ngrid: {width: 6, height: 6}\nthreshold: 0.9\n"
                  "max_steps: 10\nmin_separation: 2.0\nuavs:\n  - {id: 0, radius: 1}\n")
    assert RosMission(sc, tmp_path / "run").min_separation() == 2.0           # the scenario's
    assert RosMission(sc, tmp_path / "run", sim_params={"min_separation": 0.5}).min_separation() == 0.5
    m = RosMission(sc, tmp_path / "run", mavlink="sim", sim_params={"wait_for_arrival": True},
                   mavlink_params={"cell_size_m": "4"})
    assert m.follow_params() == {"follow_vehicles": True, "cell_size_m": 4.0,
                                 "flight_file": str(tmp_path / "run" / "flight.json")}
    assert RosMission(sc, tmp_path / "run", mavlink="sim").follow_params() == {}
