# The demo mission (make demo): four UAVs over a 30x30 field with a small building, two walls,
# moving obstacles and the odd transient one. Cells are [x, y]; steps are world steps.
name: demo
seed: 42
grid: {width: 30, height: 30}
threshold: 0.99
max_steps: 300
on_failure: lose_coverage
obstacles:
  static: [[12, 12], [13, 12], [14, 12], [12, 13], [13, 13], [14, 13], [12, 14], [13, 14], [14, 14],
           [5, 20], [6, 20], [7, 20], [8, 20], [22, 4], [22, 5], [22, 6], [22, 7]]
  dynamic: {count: 5, move_prob: 0.3, appear_rate: 0.001, lifetime: 8}
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 2, start: [29, 0]}
  - {id: 2, radius: 2, start: [0, 29]}
  - {id: 3, radius: 3, start: [29, 29]}
