# Parameters of every policy node (`ros2 run uav_policy_node policy_node --ros-args
# -r __ns:=/uav0 --params-file <share>/uav_coverage_bringup/params/policy.yaml -p uav_id:=0`). `/**` matches every
# namespace, so one file serves the whole swarm; uav_id comes per node.
/**:
  ros__parameters:
    backend: greedy           # [-] greedy, random, ... (planners.registry), onnx (student)
    model_path: ""            # [path] model file of a learned backend; "": the installed student
    ort_threads: 1            # [threads] ONNX Runtime intra-op threads (spinning off)
    # intent_deadline_s [s], the wait for the UAVs ahead: by default half the simulator's
    # default (uav_coverage_core.swarm_rules); set it to half of the simulator's own value
    seed: 0                   # [-] seed of seeded backends
    prepare_while_waiting: true  # [-] work ahead while the UAVs ahead decide (own computer)
    wait_for_subscribers: 0   # [-] /swarm/intents subscriptions to wait for before joining
    start_timeout_s: 30.0     # [s] join anyway after this long
