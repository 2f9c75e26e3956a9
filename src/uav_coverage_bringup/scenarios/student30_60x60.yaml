# 30 UAVs of radii 1-3 (1 + id mod 3) on an empty 60x60 grid, starts drawn from the seed: the
# 30-node student deadline case of issue 14 (README figures; `uav-coverage run --ros --policy
# student --intent-deadline 1`)
name: student30-60x60
seed: 3
grid: {width: 60, height: 60}
threshold: 0.95
max_steps: 200
uavs:
  - {id: 0, radius: 1}
  - {id: 1, radius: 2}
  - {id: 2, radius: 3}
  - {id: 3, radius: 1}
  - {id: 4, radius: 2}
  - {id: 5, radius: 3}
  - {id: 6, radius: 1}
  - {id: 7, radius: 2}
  - {id: 8, radius: 3}
  - {id: 9, radius: 1}
  - {id: 10, radius: 2}
  - {id: 11, radius: 3}
  - {id: 12, radius: 1}
  - {id: 13, radius: 2}
  - {id: 14, radius: 3}
  - {id: 15, radius: 1}
  - {id: 16, radius: 2}
  - {id: 17, radius: 3}
  - {id: 18, radius: 1}
  - {id: 19, radius: 2}
  - {id: 20, radius: 3}
  - {id: 21, radius: 1}
  - {id: 22, radius: 2}
  - {id: 23, radius: 3}
  - {id: 24, radius: 1}
  - {id: 25, radius: 2}
  - {id: 26, radius: 3}
  - {id: 27, radius: 1}
  - {id: 28, radius: 2}
  - {id: 29, radius: 3}
