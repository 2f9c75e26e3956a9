"""Issue 15, item 9: a run is checked once, before anything starts, against every limit it will
meet: UAV ids in the policy node's int range (the loader), and for ``--ros`` the UAVs the
nodes' ``wait_for_subscribers`` range and the host's memory (one process per UAV) carry."""
from __future__ import annotations


import pytest
import yaml

from uav_coverage_tools.cli import run_checks
from uav_coverage_tools.cli.errors import CliError
from uav_coverage_core.scenario.loader import MAX_UAV_ID, ScenarioError, scenario_from_dict
from cli_helpers import run_cli as cli



def many(n: int, side: int = 60, first_id: int = 0) -> dict:
    return {"name": f"many-{n}", "grid": {"width": side, "height": side}, "max_steps": 5,
            "uavs": [{"id": first_id + i, "radius": 1} for i in range(n)]}




def test_the_loader_refuses_an_id_the_policy_node_cannot_take():
    assert MAX_UAV_ID == 2**31 - 1
    scenario_from_dict(many(1, first_id=MAX_UAV_ID))
    with pytest.raises(ScenarioError, match=r"uavs\[0\]\.id: out of range.*2147483647"):
        scenario_from_dict(many(1, first_id=2**31))
    bad_join = {**many(1), "events": [{"step": 2, "join": {"id": 2**40, "radius": 1}}]}
    with pytest.raises(ScenarioError, match=r"events\[0\]\.join\.id"):
        scenario_from_dict(bad_join)


def test_the_copied_limits_equal_the_nodes_declarations():
    from uav_coverage_sim.sim_params import PARAMS as SIM
    from uav_mavlink_bridge.bridge_node import PARAMS as BRIDGE
    from uav_policy_node.policy_node import PARAMS as POLICY

    def hi(params, name):
        return next(p.hi for p in params if p.name == name)

    assert hi(SIM, "wait_for_subscribers") == run_checks.MAX_WAIT_FOR_SUBSCRIBERS
    assert hi(POLICY, "wait_for_subscribers") == run_checks.MAX_WAIT_FOR_SUBSCRIBERS
    assert hi(POLICY, "uav_id") == MAX_UAV_ID
    assert hi(BRIDGE, "uav_id") == run_checks.MAX_BRIDGE_UAV_ID


def test_limits_by_subscriptions_and_by_memory():
    most, why = run_checks.ros_uav_limit("greedy", False, None)
    assert most == 998 and "wait_for_subscribers" in why
    assert run_checks.ros_uav_limit("greedy", True, None)[0] == 499
    most, why = run_checks.ros_uav_limit("greedy", False, 4096.0)
    assert most == (4096 - run_checks.FIXED_NODES_MB) // run_checks.NODE_RSS_MB
    assert "memory" in why
    assert (run_checks.ros_uav_limit("student", False, 4096.0)[0]
            < run_checks.ros_uav_limit("greedy", False, 4096.0)[0])
    sc = scenario_from_dict(many(60))
    run_checks.check_ros_limits(sc, "greedy", False, available_mb=16384.0)
    with pytest.raises(CliError, match=r"60 UAVs .* too many for --ros here: at most 48, .*memory"):
        run_checks.check_ros_limits(sc, "greedy", False, available_mb=4096.0)
    run_checks.check_ros_limits(sc, "llm", False, available_mb=4096.0)   # one teacher node
    big_id = scenario_from_dict(many(1, first_id=2_000_000))
    with pytest.raises(CliError, match="too large for --mavlink"):
        run_checks.check_ros_limits(big_id, "greedy", True, available_mb=4096.0)


def test_run_ros_refuses_too_many_uavs_before_any_process(tmp_path):
    sc = tmp_path / "many.yaml"
    sc.write_text(yaml.safe_dump(many(999)))
    out = tmp_path / "out"
    proc = cli("run", "--ros", "--scenario", sc, "--policy", "greedy", "--out", out, "--quiet")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "999 UAVs" in lines[0] and "at most" in lines[0]
    assert not out.exists()
