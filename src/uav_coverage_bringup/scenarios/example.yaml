# The scenario format by example (cells are [x, y]; steps are world steps).
name: example
seed: 7
grid: {width: 30, height: 25}
threshold: 0.99
max_steps: 300
on_failure: lose_coverage        # or keep_coverage
min_separation: 1.0              # [cells] closest two UAVs may pass in the air (0: swaps only)
obstacles:
  static: [[3, 4], [3, 5]]       # cells [x, y]
  dynamic: {count: 4, move_prob: 0.3, appear_rate: 0.01, lifetime: 10}
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 3}           # no start: a free cell drawn from the seed
events:
  - {step: 15, fail: 1}
  - {step: 20, join: {id: 2, radius: 2, start: [29, 24]}}
# Obstacles from a map file instead of grid + obstacles.static (docs/maps.md; example:
# scenarios/room_site.yaml): a MovingAI .map, a ROS map_server map.yaml or a GeoJSON area.
# map: {file: ../maps/movingai/room-32-32-4.map, cell_size: 1}
# launch: {site: [1, 1]}           # UAVs without a start: the free cells nearest this one
# ground: {cell_size_m: 5.0, origin_lat: 47.3977, origin_lon: 8.5456, heading_deg: 90}
