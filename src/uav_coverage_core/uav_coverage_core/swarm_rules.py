"""The rules that the simulator, the deciding nodes, the launch files and the runners share,
each written once here (ROS-free: the runners and the CLI import it as the nodes do).

- The round's timing: the simulator waits ``intent_deadline_s`` (default ``SIM_DEADLINE_S``,
  within ``DEADLINE_RANGE_S``) for the next intent; a deciding node (policy or teacher) waits
  ``chain_wait_s`` of it for the UAVs ahead in the chain: half, so that its own intent still
  reaches the simulator before the round closes.
- Which student model file flies: ``choose_model``.
- Which UAVs a mission flies (one policy node each): ``mission_uav_ids``.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional, Union

SIM_DEADLINE_S = 1.0               # [s] the simulator's intent_deadline_s by default
DEADLINE_RANGE_S = (0.01, 60.0)    # [s] the values the simulator's intent_deadline_s takes
# [s] the mission's first round waits this long for its first intents (both coordinations):
# the first decisions are cold and, on a lossy link, the first state or intent may need a
# resend; seen: every intent of round 1 0.16-0.21 s past a 1 s deadline at 35 ms, 8 % loss,
# and onboard, policy nodes that opened their first round 2.6 to 5 s apart on 2 busy cores
# (onboard, the deciding nodes wait 0.9 of it for the UAVs ahead in that round). It costs
# only where an intent of the first round never comes (a node that is not there): once.
FIRST_ROUND_DEADLINE_S = 10.0


def chain_wait_s(sim_deadline_s: float) -> float:
    """[s] a deciding node's ``intent_deadline_s`` for a simulator deadline ``sim_deadline_s``:
    half of it."""
    return float(sim_deadline_s) / 2


CHAIN_WAIT_S = chain_wait_s(SIM_DEADLINE_S)   # [s] the deciding nodes' default

MODEL_ENV = "UAV_COVERAGE_STUDENT_MODEL"      # overrides the default model file
MODEL_FILE = Path("models") / "student.onnx"  # in a checkout, and under share/uav_policy_node
PathLike = Union[str, os.PathLike]


def checkout_model() -> Path:
    """``models/student.onnx`` in the working directory if it is there, else the source
    checkout's (the repository this package was installed from in editable mode)."""
    here = Path.cwd() / MODEL_FILE
    if here.exists():
        return here
    repo = Path(__file__).resolve().parents[3] / MODEL_FILE
    return repo if repo.exists() else here


def choose_model(given: Optional[PathLike] = None, installed: Optional[PathLike] = None) -> Path:
    """The student model file that flies: ``given`` (``--model``, a policy node's
    ``model_path``) when set, else ``$UAV_COVERAGE_STUDENT_MODEL`` when set, else
    ``installed`` when set (a policy node's ``share/uav_policy_node/models/student.onnx``),
    else ``checkout_model()``."""
    for path in (given, os.environ.get(MODEL_ENV), installed):
        if path:
            return Path(path)
    return checkout_model()


def mission_uav_ids(scenario) -> list[int]:
    """Every UAV a scenario can fly, ascending: its team and the UAVs its events join."""
    return sorted({u.id for u in scenario.uavs}
                  | {e.join.id for e in scenario.events if e.join is not None})
