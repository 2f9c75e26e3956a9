# 10 UAVs of radii 1-3 on an empty 60x60 grid, starts drawn from the seed: the 10-node
# student ROS round of issue 14 (README figures; `uav-coverage run --ros --policy student`)
name: student10-60x60
seed: 3
grid: {width: 60, height: 60}
threshold: 0.95
max_steps: 200
uavs:
  - {id: 0, radius: 2}
  - {id: 1, radius: 3}
  - {id: 2, radius: 1}
  - {id: 3, radius: 2}
  - {id: 4, radius: 3}
  - {id: 5, radius: 2}
  - {id: 6, radius: 1}
  - {id: 7, radius: 3}
  - {id: 8, radius: 2}
  - {id: 9, radius: 3}
