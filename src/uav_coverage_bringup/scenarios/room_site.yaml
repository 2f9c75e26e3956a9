# A public MovingAI map (maps/movingai/room-32-32-4.map: rooms of 3x3 cells joined by one-cell
# doors) with the team launched from one site, as drones leave one pad: the four UAVs start on
# the free cells nearest [1, 1] over the free cells (scenario.maps.launch). docs/maps.md has
# every map field; `uav-coverage run --scenario scenarios/room_site.yaml --policy expert
# --out runs/room` flies it.
name: room-site
seed: 3
map:
  file: ../maps/movingai/room-32-32-4.map   # relative to this file
launch:
  site: [1, 1]
max_steps: 600
uavs:
  - {id: 0, radius: 1}
  - {id: 1, radius: 2}
  - {id: 2, radius: 1}
  - {id: 3, radius: 3}
