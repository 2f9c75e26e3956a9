# Parameters of the teacher node (`ros2 run llm_teacher_node teacher_node --ros-args
# --params-file <share>/uav_coverage_bringup/params/teacher.yaml -p backend:=gemini -p bag_dir:=DIR`). `/**` matches
# any node name and namespace. Units: s = seconds, KiB = 1024 bytes; ranges in the node's
# parameter descriptors (`ros2 param describe /teacher_node <name>`). No API key here: the
# backends read GEMINI_API_KEY / GOOGLE_API_KEY (gemini) or OPENAI_API_KEY (openai) from the
# environment. uav_ids is left out (= every UAV); set it per run, e.g. -p uav_ids:=[0,2].
/**:
  ros__parameters:
    backend: gemini           # [-] gemini, openai (OpenAI-compatible server) or expert (no network)
    model: ""                 # [-] "": gemini-2.5-flash for gemini; openai needs the served name
    base_url: ""              # [URL] "": the SDK's default or GOOGLE_GEMINI_BASE_URL / OPENAI_BASE_URL
    api_version: ""           # [-] Gemini API version (v1, v1beta); "": the SDK's default
    cache_dir: ""             # [path] on-disk answer cache (LLM backends); "": none
    price_file: ""            # [path] {model: {input: $, output: $}} per million tokens; "": built in
    timeout_s: 30.0           # [s] one HTTP try
    attempts: 4               # [-] HTTP tries per question (429/5xx retried with backoff)
    retries: 2                # [-] re-asks after an invalid answer, then the expert answers
    decision_budget_s: 60.0   # [s] one UAV's decision, all tries; the simulator's
                              #     intent_deadline_s must exceed the sum over the UAVs taught
    max_output_tokens: 0      # [tokens] 0: the server's default
    # intent_deadline_s [s], the wait for intents of UAVs ahead that this node does not
    # teach: by default half the simulator's default (uav_coverage_core.swarm_rules)
    seed: 0                   # [-] handed to the teacher at a mission's start
    bag_dir: ""               # [path] record into a new bag under it; "": no recording
    chunk_kib: 32             # [KiB] MCAP chunk: about the most a SIGKILL loses
    flush_s: 0.5              # [s] a chunk older than this is written out
