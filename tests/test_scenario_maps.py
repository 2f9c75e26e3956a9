"""Scenarios from map files (issue 21, "Maps users have"): MovingAI ``.map``, the ROS
map_server format (map.yaml + PGM/PNG) resampled to the cell size, GeoJSON survey areas in
WGS-84 with holes and no-fly zones, launch sites, the ground frame handed to the MAVLink
bridges, and one-line errors naming the file and the field. Every map file is written here.
"""
import json
import subprocess
import sys
from argparse import Namespace
from pathlib import Path

import numpy as np
import pytest
import yaml

from uav_coverage_core.scenario.loader import ScenarioError, load_scenario, save_scenario
from uav_coverage_core.scenario.maps.launch import launch_cells
from uav_coverage_core.world.world import World

ROOT = Path(__file__).resolve().parents[1]
WALLED = ["...@...", "...@...", "...@...", "...@...", "......."]   # a wall with a gap below


def movingai(path: Path, rows: list[str]) -> Path:
    path.write_text(f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n"
                    + "\n".join(rows) + "\n")
    return path


def scenario(tmp: Path, body: dict, name: str = "mission.yaml") -> Path:
    path = tmp / name
    path.write_text(yaml.safe_dump(body))
    return path


def blocked_of(sc) -> np.ndarray:
    b = np.zeros((sc.height, sc.width), dtype=bool)
    for x, y in sc.static_obstacles:
        b[y, x] = True
    return b


def one_line_error(path: Path, *words: str) -> str:
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    msg = str(e.value)
    assert "\n" not in msg, msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


# ------------------------------------------------------------------------- MovingAI
def test_movingai_map_keeps_the_benchmark_coordinates_and_launches_around_walls(tmp_path):
    movingai(tmp_path / "walled.map", WALLED)
    sc = load_scenario(scenario(tmp_path, {
        "map": {"file": "walled.map"}, "launch": {"site": [2, 0]},
        "uavs": [{"id": i, "radius": 1} for i in range(6)]}))
    assert (sc.width, sc.height) == (7, 5)
    assert set(sc.static_obstacles) == {(3, y) for y in range(4)}   # x column, y row from top
    starts = [u.start for u in sc.uavs]
    assert starts[0] == (2, 0) and len(set(starts)) == 6
    # the cells right of the wall are 2 away in a straight line but 7 steps round the wall
    assert all(x <= 2 for x, _ in starts), starts
    again = load_scenario(tmp_path / "mission.yaml")
    assert [u.start for u in again.uavs] == starts                  # deterministic


def test_launch_skips_given_starts_and_reports_a_too_small_piece():
    blocked = np.array([[False, False, True, False]])
    assert launch_cells(blocked, (0, 0), 2) == [(0, 0), (1, 0)]
    assert launch_cells(blocked, (0, 0), 1, frozenset({(0, 0)})) == [(1, 0)]
    assert launch_cells(blocked, (2, 0), 1) in ([(1, 0)], [(3, 0)])   # a site on a wall
    with pytest.raises(ValueError, match="only 2 free cells"):
        launch_cells(blocked, (0, 0), 3)


def test_movingai_cell_size_merges_map_cells(tmp_path):
    movingai(tmp_path / "m.map", ["....", ".@..", "....", "...T", "...."])
    sc = load_scenario(scenario(tmp_path, {"map": {"file": "m.map", "cell_size": 2},
                                           "uavs": [{"id": 0, "radius": 1}]}))
    # 4 x 5 map cells -> 2 x 3 cells; the last row of cells reaches past the map: blocked
    assert (sc.width, sc.height) == (2, 3)
    assert blocked_of(sc).tolist() == [[True, False], [False, True], [True, True]]


def test_saved_map_scenario_loads_without_the_map_file(tmp_path):
    movingai(tmp_path / "walled.map", WALLED)
    sc = load_scenario(scenario(tmp_path, {"map": {"file": "walled.map"},
                                           "launch": {"site": [0, 4]},
                                           "uavs": [{"id": 0, "radius": 2}, {"id": 1, "radius": 1}],
                                           "obstacles": {"static": [[6, 0]]}}))
    assert (6, 0) in sc.static_obstacles and len(sc.static_obstacles) == 5
    saved = save_scenario(sc, tmp_path / "flown" / "scenario.yaml")
    (tmp_path / "walled.map").unlink()
    assert load_scenario(saved) == sc and "map" not in sc.to_dict()


# ------------------------------------------------------------------------- ROS map_server
def ros_map(tmp: Path, pixels, *, image="map.pgm", **meta) -> Path:
    from PIL import Image

    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(tmp / image)
    body = {"image": image, "resolution": 0.1, "origin": [-1.0, -2.0, 0.0], "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.25, **meta}
    (tmp / "map.yaml").write_text(yaml.safe_dump(body))
    return tmp / "map.yaml"


def test_pgm_resampled_to_a_coarser_cell_with_unknown_pixels_blocked(tmp_path):
    F, O, U = 254, 0, 205           # what slam_toolbox writes: free, occupied, unknown
    ros_map(tmp_path, [[F, F, F, F, F, U],       # image row 0 is the top: y = 1 in cells
                       [F, F, F, F, F, F],
                       [F, O, F, F, F, F],
                       [F, F, F, F, F, F]], free_thresh=0.196)   # 205: occ 0.196, unknown
    sc = load_scenario(scenario(tmp_path, {"map": {"file": "map.yaml", "cell_size": 0.2},
                                           "uavs": [{"id": 0, "radius": 1, "start": [1, 1]}]}))
    assert (sc.width, sc.height) == (3, 2) and sc.ground.cell_size_m == 0.2
    assert blocked_of(sc).tolist() == [[True, False, False], [False, False, True]]
    world = World(sc)                 # blocked cells are neither entered nor counted
    assert world.obstacles[1, 2] and int((~world.obstacles).sum()) == 4


def test_a_cell_size_that_is_not_a_multiple_of_the_resolution(tmp_path):
    F, O = 254, 0
    body = {"map": {"file": "map.yaml", "cell_size": 0.25}, "uavs": [{"id": 0, "radius": 1}]}
    # 5 x 5 pixels of 0.1 m, cells of 0.25 m: cell 0 holds pixels 0-2, cell 1 pixels 2-4
    ros_map(tmp_path, [[F, O, F, F, F]] + [[F] * 5] * 4)
    sc = load_scenario(scenario(tmp_path, body))
    # the occupied pixel (x 1, top row) lies in cell 0 only; the top row of cells is y = 1
    assert (sc.width, sc.height) == (2, 2)
    assert blocked_of(sc).tolist() == [[False, False], [True, False]]
    ros_map(tmp_path, [[F, F, O, F, F]] + [[F] * 5] * 4)
    sc = load_scenario(tmp_path / "mission.yaml")
    assert blocked_of(sc).tolist() == [[False, False], [True, True]]   # straddles both
    # 5 x 4 pixels in cells of 0.2 m: the third column of cells reaches past the image
    ros_map(tmp_path, [[F] * 5] * 4)
    sc = load_scenario(scenario(tmp_path, {**body, "map": {"file": "map.yaml",
                                                           "cell_size": 0.2}}))
    assert (sc.width, sc.height) == (3, 2)
    assert blocked_of(sc).tolist() == [[False, False, True], [False, False, True]]


def test_png_with_negate_and_thresholds(tmp_path):
    # negate 1: dark is free. occ = shade: 20 -> 0.08 free, 128 -> 0.5 unknown, 240 -> 0.94
    ros_map(tmp_path, [[20, 128, 240], [20, 20, 20]], image="map.png", negate=1,
            occupied_thresh=0.9, free_thresh=0.1)
    sc = load_scenario(scenario(tmp_path, {"map": {"file": "map.yaml"},
                                           "uavs": [{"id": 0, "radius": 1}]}))
    assert sc.ground.cell_size_m == 0.1           # default: the map's resolution
    assert blocked_of(sc).tolist() == [[False, False, False], [False, True, True]]
    # the same image without negate: 20 -> occ 0.92 occupied, 240 -> 0.06 free
    ros_map(tmp_path, [[20, 128, 240], [20, 20, 20]], image="map.png", negate=0,
            occupied_thresh=0.9, free_thresh=0.1)
    sc = load_scenario(tmp_path / "mission.yaml")
    assert blocked_of(sc).tolist() == [[True, True, True], [True, True, False]]


def test_rgba_png_in_scale_mode_makes_transparent_pixels_unknown(tmp_path):
    px = np.zeros((1, 3, 4), dtype=np.uint8)
    px[0, :, :3] = 255                      # white: free
    px[0, :, 3] = [255, 0, 255]             # the middle one transparent
    from PIL import Image

    Image.fromarray(px, mode="RGBA").save(tmp_path / "rgba.png")
    (tmp_path / "map.yaml").write_text(yaml.safe_dump(
        {"image": "rgba.png", "resolution": 1.0, "origin": [0, 0, 0], "mode": "scale"}))
    sc = load_scenario(scenario(tmp_path, {"map": {"file": "map.yaml"},
                                           "uavs": [{"id": 0, "radius": 1}]}))
    assert blocked_of(sc).tolist() == [[False, True, False]]


# ------------------------------------------------------------------------- GeoJSON
LAT0, LON0 = 47.3977, 8.5456           # a field near Zurich


def lonlat(east: float, north: float) -> list[float]:
    from uav_coverage_core.geo import GridFrame

    lat, lon = GridFrame(LAT0, LON0, 1.0).local_to_geodetic(east, north)
    return [lon, lat]


def ring(x0, y0, x1, y1) -> list:
    return [lonlat(x0, y0), lonlat(x1, y0), lonlat(x1, y1), lonlat(x0, y1), lonlat(x0, y0)]


def survey(tmp: Path, roles: bool = False) -> Path:
    """A 100 m x 60 m field with a 20 m square hole at (20..40, 20..40) and a separate no-fly
    polygon at (70..90, 0..20) [m east, north of the corner]."""
    area = {"type": "Polygon", "coordinates": [ring(0, 0, 100, 60), ring(20, 20, 40, 40)]}
    nofly = {"type": "Polygon", "coordinates": [ring(70, 0, 90, 20)]}
    feats = [{"type": "Feature", "properties": {"role": "survey"} if roles else {},
              "geometry": area},
             {"type": "Feature", "properties": {"name": "mast"}, "geometry": nofly},
             {"type": "Feature", "properties": {}, "geometry": {"type": "Point",
                                                                  "coordinates": lonlat(5, 5)}}]
    if roles:
        feats.reverse()
        feats[1]["properties"]["role"] = "no_fly"
    path = tmp / "field.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path


@pytest.mark.parametrize("roles", [False, True])
def test_geojson_area_with_a_hole_and_a_no_fly_zone(tmp_path, roles):
    from uav_coverage_core.geo import GridFrame
    from shapely.geometry import Point, Polygon

    survey(tmp_path, roles)
    sc = load_scenario(scenario(tmp_path, {"map": {"file": "field.geojson", "cell_size": 10},
                                           "launch": {"lat": LAT0, "lon": LON0},
                                           "uavs": [{"id": i, "radius": 1} for i in range(3)]}))
    assert (sc.width, sc.height) == (10, 6)
    b = blocked_of(sc)
    assert b[2:4, 2:4].all() and b[0:2, 7:9].all()      # the hole, the no-fly polygon
    assert int(b.sum()) == 8                            # and nothing else
    g = sc.ground
    assert (g.cell_size_m, g.heading_deg) == (10.0, 90.0)
    frame = GridFrame(g.origin_lat, g.origin_lon, g.cell_size_m, g.heading_deg)
    field = Polygon([p for p in ring(0, 0, 100, 60)])
    # every cell centre the bridge would fly to lies in the field; (0, 0) is 5 m in
    for y in range(sc.height):
        for x in range(sc.width):
            lat, lon = frame.cell_to_geodetic(x, y)
            assert field.contains(Point(lon, lat))
    east, north = GridFrame(LAT0, LON0, 1.0).geodetic_to_local(g.origin_lat, g.origin_lon)
    assert abs(east - 5) < 0.01 and abs(north - 5) < 0.01
    assert sc.uavs[0].start == (0, 0)                   # launched at the field's corner


def test_geojson_heading_turns_the_grid_and_auto_finds_the_long_side(tmp_path):
    survey(tmp_path)
    north = load_scenario(scenario(tmp_path, {
        "map": {"file": "field.geojson", "cell_size": 10, "heading_deg": 0},
        "uavs": [{"id": 0, "radius": 1}]}))
    assert (north.width, north.height) == (6, 10)       # x north, y west
    auto = load_scenario(scenario(tmp_path, {
        "map": {"file": "field.geojson", "cell_size": 10, "heading_deg": "auto"},
        "uavs": [{"id": 0, "radius": 1}]}))
    assert abs(auto.ground.heading_deg % 180 - 90) < 0.5 and auto.width == 10


def test_ground_goes_to_the_mavlink_bridges_and_the_summary(tmp_path):
    from uav_coverage_tools.cli.cmd_run import check_mavlink
    from uav_coverage_core.planners.registry import make_planner
    from uav_coverage_tools.runner.headless import run_mission, summary

    survey(tmp_path)
    sc = load_scenario(scenario(tmp_path, {"map": {"file": "field.geojson", "cell_size": 10},
                                           "uavs": [{"id": 0, "radius": 2}], "max_steps": 5}))
    args = Namespace(mavlink="udpout:127.0.0.1:14550", mavlink_param=["heading_deg=45"],
                     mavlink_linger=None, wait_for_arrival=None, ros=True)
    check_mavlink(args, sc)
    p = args.mavlink_params
    assert float(p["origin_lat"]) == sc.ground.origin_lat and float(p["cell_size_m"]) == 10.0
    assert p["heading_deg"] == "45"                     # the user's flag wins
    data = summary(run_mission(sc, make_planner("greedy")))
    assert data["ground"] == sc.ground.params()


# ------------------------------------------------------------------------- errors
def test_bad_map_files_give_one_line_naming_file_and_field(tmp_path):
    movingai(tmp_path / "short.map", ["....", "..."])
    path = scenario(tmp_path, {"map": {"file": "short.map"}, "uavs": [{"id": 0, "radius": 1}]})
    one_line_error(path, "mission.yaml", "map.file", "short.map", "line 6", "width 4")
    movingai(tmp_path / "odd.map", ["..x."])
    uav = [{"id": 0, "radius": 1}]
    one_line_error(scenario(tmp_path, {"map": {"file": "odd.map"}, "uavs": uav}),
                   "odd.map", "line 5", "'x'")
    one_line_error(scenario(tmp_path, {"map": {"file": "nope.map"}, "uavs": uav}),
                   "nope.map", "cannot read")

    F = 254
    for meta, words in (({"negate": "yes"}, ("negate", "0 or 1")),
                        ({"resolution": -1}, ("resolution", "positive")),
                        ({"free_thresh": 0.9}, ("free_thresh", "occupied_thresh")),
                        ({"mode": "fancy"}, ("mode", "trinary"))):
        ros_map(tmp_path, [[F, F]], **meta)
        one_line_error(scenario(tmp_path, {"map": {"file": "map.yaml"},
                                           "uavs": [{"id": 0, "radius": 1}]}),
                       "map.yaml", *words)
    (tmp_path / "map.yaml").write_text("image: gone.pgm\nresolution: 1\norigin: [0, 0, 0]\n")
    one_line_error(tmp_path / "mission.yaml", "map.yaml", "image", "gone.pgm")
    (tmp_path / "map.yaml").write_text("image: map.pgm\norigin: [0, 0, 0]\n")
    one_line_error(tmp_path / "mission.yaml", "map.yaml", "resolution", "missing")
    ros_map(tmp_path, [[F] * 8] * 8, resolution=0.01)
    one_line_error(scenario(tmp_path, {"map": {"file": "map.yaml", "cell_size": 0.0001},
                                       "uavs": [{"id": 0, "radius": 1}]}),
                   "map.cell_size", "more than 500 cells a side")


def test_bad_geojson_gives_one_line_naming_the_feature(tmp_path):
    def write(data) -> Path:
        (tmp_path / "a.geojson").write_text(json.dumps(data))
        return scenario(tmp_path, {"map": {"file": "a.geojson"}, "uavs": [{"id": 0, "radius": 1}]})

    good = ring(0, 0, 50, 50)
    bad_lon = [list(p) for p in good]
    bad_lon[2] = [190.0, bad_lon[2][1]]
    one_line_error(write({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon",
                                                           "coordinates": [bad_lon]}}]}),
        "a.geojson", "features[0].geometry.coordinates[0][2]", "longitude first")
    bow = [lonlat(0, 0), lonlat(50, 50), lonlat(50, 0), lonlat(0, 50), lonlat(0, 0)]
    one_line_error(write({"type": "Feature", "properties": {},
                          "geometry": {"type": "Polygon", "coordinates": [bow]}}),
                   "a.geojson", "(feature).geometry.coordinates", "Self-intersection")
    one_line_error(write({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": "keep_out"},
         "geometry": {"type": "Polygon", "coordinates": [good]}}]}),
        "features[0].properties.role", "survey or no_fly")
    one_line_error(write({"type": "LineString", "coordinates": good}), "type", "Polygon")
    (tmp_path / "a.geojson").write_text("{not json")
    one_line_error(tmp_path / "mission.yaml", "a.geojson", "not valid JSON")


def test_bad_scenario_fields_around_a_map(tmp_path):
    movingai(tmp_path / "walled.map", WALLED)
    uav = [{"id": 0, "radius": 1}]
    one_line_error(scenario(tmp_path, {"map": {"file": "walled.map"},
                                       "grid": {"width": 7, "height": 5}, "uavs": uav}),
                   "grid", "comes from map.file")
    one_line_error(scenario(tmp_path, {"map": {"file": "walled.map"},
                                       "uavs": [{"id": 0, "radius": 1, "start": [3, 1]}]}),
                   "uavs[0].start", "blocked in map.file walled.map")
    one_line_error(scenario(tmp_path, {"map": {"file": "walled.map"},
                                       "launch": {"lat": 47.0, "lon": 8.0}, "uavs": uav}),
                   "launch.lat", "GeoJSON")
    one_line_error(scenario(tmp_path, {"map": {"file": "walled.map"},
                                       "launch": {"site": [9, 0]}, "uavs": uav}),
                   "launch.site", "outside the grid")
    one_line_error(scenario(tmp_path, {"map": {"file": "walled.map", "size": 2}, "uavs": uav}),
                   "map.size", "unknown key")
    one_line_error(scenario(tmp_path, {"map": {"file": "walled.txt"}, "uavs": uav}),
                   "map.format", "cannot tell")
    one_line_error(scenario(tmp_path, {"map": {"file": "walled.map", "pieces": "some"},
                                       "uavs": uav}), "map.pieces", "largest")


def test_launch_site_without_a_map_and_ground_read_back(tmp_path):
    sc = load_scenario(scenario(tmp_path, {
        "grid": {"width": 4, "height": 3}, "obstacles": {"static": [[1, 0], [1, 1]]},
        "launch": {"site": [0, 0]}, "ground": {"cell_size_m": 2.5},
        "uavs": [{"id": 0, "radius": 1}, {"id": 1, "radius": 1}, {"id": 2, "radius": 1}]}))
    assert [u.start for u in sc.uavs] == [(0, 0), (0, 1), (0, 2)]
    assert sc.ground.params() == {"cell_size_m": 2.5}
    one_line_error(scenario(tmp_path, {"grid": {"width": 4, "height": 3},
                                       "ground": {"origin_lat": 47.0}, "uavs": [
                                           {"id": 0, "radius": 1}]}), "ground.origin_lon")


def test_a_plain_scenario_needs_neither_pillow_nor_shapely():
    code = ("import sys\nfrom uav_coverage_core.scenario.loader import load_scenario\n"
            "from uav_coverage_core.world.world import World\n"
            f"World(load_scenario({str(ROOT / 'scenarios' / 'example.yaml')!r}))\n"
            "print(sorted(m for m in ('PIL', 'shapely') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_the_shipped_room_scenario_loads_and_flies_to_tau():
    from uav_coverage_core.planners.registry import make_planner
    from uav_coverage_tools.runner.headless import run_mission

    sc = load_scenario(ROOT / "scenarios" / "room_site.yaml")
    assert (sc.width, sc.height, len(sc.static_obstacles)) == (32, 32, 342)
    assert sc.uavs[0].start == (1, 1)
    assert all(max(abs(u.start[0] - 1), abs(u.start[1] - 1)) <= 2 for u in sc.uavs)
    world = run_mission(sc, make_planner("greedy")).world
    assert world.steps_to_threshold() is not None


def test_a_launch_beside_bad_fields_leaves_them_to_the_checker(tmp_path):
    for body, field in (({"grid": {"width": 10 ** 9, "height": 3}}, "grid.width"),
                        ({"grid": {"width": 4, "height": 3},
                          "obstacles": {"static": [[1, 2, 3], [9, 9]]}}, "obstacles.static[0]"),
                        ({"grid": {"width": 4, "height": 3}, "ground": "here"}, "ground")):
        path = scenario(tmp_path, {**body, "launch": {"site": [0, 0]},
                                   "uavs": [{"id": 0, "radius": 1}]})
        with pytest.raises(ScenarioError) as e:
            load_scenario(path)
        assert field in str(e.value)


def test_geojson_auto_heading_follows_a_turned_field(tmp_path):
    import math

    b = math.radians(30.0)                          # the long side points 30 deg east of north
    u, v = (math.sin(b), math.cos(b)), (-math.cos(b), math.sin(b))

    def at(s, t):
        return lonlat(s * u[0] + t * v[0], s * u[1] + t * v[1])

    field = [at(0, 0), at(100, 0), at(100, 40), at(0, 40), at(0, 0)]
    (tmp_path / "turned.geojson").write_text(json.dumps(
        {"type": "Polygon", "coordinates": [field]}))
    sc = load_scenario(scenario(tmp_path, {
        "map": {"file": "turned.geojson", "cell_size": 10, "heading_deg": "auto"},
        "uavs": [{"id": 0, "radius": 1}]}))
    assert abs(sc.ground.heading_deg - 30.0) < 0.1
    assert (sc.width, sc.height) == (10, 4) and not blocked_of(sc).any()
