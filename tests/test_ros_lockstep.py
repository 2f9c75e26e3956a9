"""The ROS runtime's plain logic, without processes: the simulator's lockstep round
(uav_coverage_core.world.lockstep), a policy node's intent chaining (uav_coverage_core.planners.chain),
the raw Intent reader (uav_coverage_ros.intent_cdr) against rclpy's own serialization, and the
mission runner's command lines."""
from types import SimpleNamespace

import pytest

from uav_coverage_core.planners.base import decide_team
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.planners.chain import IntentChain
from uav_coverage_core.world.msg_codec import snapshot_roundtrip, states_fields
from uav_coverage_core.world.reasons import REASON_CODES
from uav_coverage_core.world.world import World
from uav_coverage_ros.intent_cdr import read_intent
from uav_coverage_core.world.lockstep import Round, apply_fail, apply_join


def world3():
    """8x6, one obstacle at (2, 1); UAVs 0, 1, 2 of radius 1 at (0, 0), (1, 0), (3, 0)."""
    sc = Scenario(name="t", seed=1, width=8, height=6,
                  uavs=(UavSpec(0, 1, (0, 0)), UavSpec(1, 1, (1, 0)), UavSpec(2, 1, (3, 0))),
                  static_obstacles=((2, 1),))
    return World(sc)


# ------------------------------------------------------------------------- Round
def test_round_closes_when_every_intent_is_in_and_moves_go_to_the_world():
    w = world3()
    r = Round(w, max_retries=2)
    assert r.offer(0, 0, (0, 1), 0) == "accepted" and not r.complete
    assert r.offer(0, 0, (1, 1), 0) == "ignored"          # one first intent per UAV
    assert r.offer(1, 1, (1, 1), 0) == "stale"            # another step
    assert r.offer(9, 0, (5, 5), 0) == "unknown"
    r.offer(1, 0, (1, 1), 0)
    r.offer(2, 0, (4, 1), 0)
    assert r.complete and r.next_phase(w) == [] and r.phase == "closed"
    w.apply(r.moves())
    assert w.positions() == {0: (0, 1), 1: (1, 1), 2: (4, 1)}


def test_deadline_marks_missing_uavs_which_stay():
    w = world3()
    r = Round(w, max_retries=2)
    r.offer(0, 0, (0, 1), 0)
    assert r.expire() == [1, 2] and r.missing == {1, 2}
    assert r.next_phase(w) == []
    w.apply(r.moves())
    assert w.positions() == {0: (0, 1), 1: (1, 0), 2: (3, 0)}


def test_conflicts_are_pinned_on_the_mover_and_retried_then_settled():
    w = world3()
    r = Round(w, max_retries=1)
    r.offer(0, 0, (0, 1), 0)
    r.offer(1, 0, (0, 1), 0)     # the same cell: UAV 1 (later in the order) must re-decide
    r.offer(2, 0, (2, 0), 0)
    (c,) = r.next_phase(w)
    assert (c.uav_id, c.kind, c.other, c.cell, c.attempt) == (1, "collision", 0, (0, 1), 0)
    # the others' targets, and (0, 0): flying there while UAV 0 leaves it for (0, 1) would
    # pass 0.7 cells from UAV 0 (below the 1-cell separation)
    assert set(c.blocked) == {(0, 1), (2, 0), (0, 0)} and "UAV 0" in c.detail
    assert r.phase == "retry" and r.awaiting == {1}
    assert r.offer(0, 0, (1, 1), 1) == "ignored"           # not asked again
    assert r.offer(1, 0, (1, 0), 0) == "ignored"           # an old attempt
    assert r.offer(1, 0, (1, -1), 1) == "accepted"         # outside: still wrong
    assert r.next_phase(w) == [] and r.phase == "closed"   # no retries left
    w.apply(r.moves())                                     # the world keeps UAV 1 in place
    assert w.positions() == {0: (0, 1), 1: (1, 0), 2: (2, 0)}
    assert r.rejected == {1} and len(r.conflicts) == 1


def test_a_staying_uav_is_never_asked_and_the_mover_is():
    w = world3()
    r = Round(w, max_retries=2)
    r.offer(0, 0, (1, 0), 0)      # onto UAV 1, which stays (no intent: missing)
    r.offer(2, 0, (4, 1), 0)
    r.expire()
    (c,) = r.next_phase(w)
    assert (c.uav_id, c.kind, c.other) == (0, "collision", 1) and r.missing == {1}


@pytest.mark.parametrize("moves,kind,cell", [
    ({0: (1, 0), 1: (0, 0)}, "swap", (0, 0)),          # UAVs 0 and 1 trade cells
    ({0: (1, 1), 1: (0, 1)}, "separation", (0, 1))])   # their diagonals cross
def test_a_swap_or_a_crossing_is_refused_re_asked_then_settled_by_staying(moves, kind, cell):
    """Separation in the air over ROS: the simulator's round refuses the later mover with the
    new kind and asks it again; proposed once more, both UAVs are kept where they were."""
    w = world3()
    r = Round(w, max_retries=1)
    for uid, target in {**moves, 2: (3, 0)}.items():
        r.offer(uid, 0, target, 0)
    (c,) = r.next_phase(w)
    assert (c.uav_id, c.kind, c.other, c.cell) == (1, kind, 0, cell), c
    assert cell in c.blocked and r.phase == "retry" and r.awaiting == {1}
    assert r.offer(1, 0, cell, 1) == "accepted"         # the same move again
    assert r.next_phase(w) == [] and r.phase == "closed"
    w.apply(r.moves())
    assert w.positions() == {0: (0, 0), 1: (1, 0), 2: (3, 0)}
    assert w.rejected[kind] == 1 and not w.check_moves(w.positions())


def test_rule_kinds_and_reason_codes():
    w = world3()
    r = Round(w, max_retries=2)
    r.offer(0, 0, (-1, 0), 0)
    r.offer(1, 0, (2, 1), 0)
    r.offer(2, 0, (3, 2), 0)
    kinds = {c.uav_id: c.kind for c in r.next_phase(w)}
    assert kinds == {0: "outside", 1: "obstacle", 2: "too_far"}
    import uav_coverage_msgs.msg as ros
    R = ros.Rejection
    assert REASON_CODES == {"collision": R.COLLISION, "obstacle": R.OBSTACLE,
                            "outside": R.OUTSIDE, "too_far": R.TOO_FAR, "stale": R.STALE,
                            "swap": R.SWAP, "separation": R.SEPARATION}


def test_service_requests_at_a_boundary():
    w = world3()
    assert apply_fail(w, 1)["success"] and 1 not in w.alive_ids()
    assert not apply_fail(w, 1)["success"] and not apply_fail(w, 7)["success"]
    bad = apply_join(w, 0, 1, None)
    assert not bad["success"] and "already flying" in bad["message"]
    assert "radius" in apply_join(w, 5, 11, None)["message"]
    assert "outside" in apply_join(w, 5, 1, (8, 0))["message"]
    ok = apply_join(w, 5, 2, (0, 0))     # taken by UAV 0: the nearest free cell
    assert ok["success"] and (ok["x"], ok["y"]) != (0, 0) and w.uavs[5].radius == 2
    assert ok["step"] == w.step == 0


# ---------------------------------------------------------------------- the chain
class _Msg(SimpleNamespace):
    pass


def states_msg(world):
    f = states_fields(world.snapshot())
    m = _Msg(**{k: v for k, v in f.items() if k != "agents"})
    m.agents = [_Msg(**a) for a in f["agents"]]
    return m


def test_chain_waits_for_the_uavs_ahead_and_matches_decide_team():
    w = world3()
    expected = decide_team(GreedyPlanner(), snapshot_roundtrip(w.snapshot()))
    chains = {u: IntentChain(u, GreedyPlanner(), deadline_s=0.5) for u in (0, 1, 2)}
    msg = states_msg(w)
    first = chains[0].on_state(msg, now=0.0)
    assert first is not None and first.decision.cell == expected[0].cell
    assert chains[1].on_state(msg, now=0.0) is None and chains[1].pending == (0,)
    assert chains[2].on_state(msg, now=0.0) is None
    # UAV 1's intent before UAV 0's reaches UAV 2: it keeps waiting
    c1 = chains[1].on_intent(0, 0, first.decision.cell, 0, now=0.01)
    assert chains[2].on_intent(0, 1, c1.decision.cell, 0, now=0.02) is None
    c2 = chains[2].on_intent(0, 0, first.decision.cell, 0, now=0.03)
    assert [first.decision.cell, c1.decision.cell, c2.decision.cell] == \
        [expected[u].cell for u in (0, 1, 2)]
    assert chains[2].on_intent(0, 0, (5, 5), 0, now=0.04) is None    # decided already


def test_chain_deadline_and_rejection():
    w = world3()
    c = IntentChain(2, GreedyPlanner(), deadline_s=0.5)
    assert c.on_state(states_msg(w), now=10.0) is None
    assert c.on_deadline(now=10.2) is None                 # still within the wait
    choice = c.on_deadline(now=10.6)
    assert choice is not None and choice.attempt == 0
    assert c.on_rejection(1, 0, []) is None                # another step
    again = c.on_rejection(0, 0, [choice.decision.cell])
    assert again.attempt == 1 and again.decision.cell != choice.decision.cell
    assert c.on_rejection(0, 0, []) is None                # an old attempt


def test_chain_wait_restarts_with_each_awaited_intent():
    """A chain of slow but alive deciders is not cut short: UAV 2's wait of 0.5 s restarts
    when UAV 0's intent comes at 0.4 s, so it still has UAV 1's at 0.8 s (1.3 s after the state
    it would have decided without it), and decides as the whole team does. An intent it does
    not wait for (another step) restarts nothing; a silent UAV costs one wait."""
    w = world3()
    expected = decide_team(GreedyPlanner(), snapshot_roundtrip(w.snapshot()))
    c = IntentChain(2, GreedyPlanner(), deadline_s=0.5, waves=False)
    assert c.on_state(states_msg(w), now=0.0) is None
    assert c.on_intent(0, 0, expected[0].cell, 0, now=0.4) is None and c.progressed
    assert c.on_deadline(now=0.6) is None and c.time_left(now=0.6) == pytest.approx(0.3)
    assert c.on_intent(1, 1, (5, 5), 0, now=0.7) is None and not c.progressed   # step 1
    choice = c.on_intent(0, 1, expected[1].cell, 0, now=0.8)
    assert choice is not None and choice.decision.cell == expected[2].cell
    # UAV 1 silent: UAV 2 decides 0.5 s after the last intent it heard, without it
    late = IntentChain(2, GreedyPlanner(), deadline_s=0.5, waves=False)
    late.on_state(states_msg(w), now=0.0)
    late.on_intent(0, 0, expected[0].cell, 0, now=0.4)
    assert late.on_deadline(now=0.85) is None
    assert late.on_deadline(now=0.91) is not None


def test_chain_in_waves_waits_for_its_list_only():
    """UAVs 0 and 2 far apart on 40 x 10, UAV 1 next to 0: UAV 2 waits for nobody; UAV 0
    does not take UAV 2's claim (UAV 2 is behind it and did not wait for it), as under strict
    chaining; a strict chain (the teacher's) still waits for both."""
    from uav_coverage_core.planners import waves
    sc = Scenario(name="w", seed=1, width=40, height=10,
                  uavs=(UavSpec(0, 1, (0, 0)), UavSpec(1, 1, (2, 0)), UavSpec(2, 1, (39, 9))))
    w = World(sc)
    msg = states_msg(w)
    msg.wait_count, msg.wait_for = waves.flatten(
        msg.decision_order, waves.wait_lists(snapshot_roundtrip(w.snapshot()), "greedy"))
    assert list(msg.wait_count) == [0, 1, 0]
    c2 = IntentChain(2, GreedyPlanner(), deadline_s=0.5)
    first = c2.on_state(msg, now=0.0)
    assert first is not None                         # decides at once, in the first wave
    strict = IntentChain(2, GreedyPlanner(), deadline_s=0.5, waves=False)
    assert strict.on_state(msg, now=0.0) is None and strict.pending == (0, 1)
    c0 = IntentChain(0, GreedyPlanner(), deadline_s=0.5)
    c0.on_intent(0, 2, first.decision.cell, 0, now=0.0)   # heard before its own state
    d0 = c0.on_state(msg, now=0.0)
    assert d0 is not None and c0.claimed() == {}
    expected = decide_team(GreedyPlanner(), snapshot_roundtrip(w.snapshot()))
    assert (d0.decision.cell, first.decision.cell) == (expected[0].cell, expected[2].cell)
    assert d0.plan_fingerprint == 0                  # greedy keeps no plan


def test_chain_idles_when_its_uav_is_not_flying():
    w = world3()
    c = IntentChain(7, GreedyPlanner(), deadline_s=0.5)
    assert c.on_state(states_msg(w)) is None and not c.waiting


def test_chain_drops_a_state_older_than_one_it_has():
    """A state repaired or replayed after a newer one is stale: no decision, the round kept;
    after a mission's final state (no order) a new mission may start again at step 0."""
    w = world3()
    c = IntentChain(0, GreedyPlanner(), deadline_s=0.5)
    old, new = states_msg(w), states_msg(w)
    new.step = old.step + 1
    assert c.on_state(new, now=0.0) is not None and c.step == new.step
    assert c.on_state(old, now=0.1) is None and c.step == new.step
    over = states_msg(w)
    over.step, over.decision_order = new.step + 1, []
    assert c.on_state(over, now=0.2) is None
    assert c.on_state(old, now=0.3) is not None and c.step == old.step


def test_chain_refuses_a_state_that_does_not_decode():
    """A deflated grid that does not inflate: ValueError, and the chain keeps what it had (the
    policy node logs it and this UAV stays the round)."""
    w = world3()
    c = IntentChain(0, GreedyPlanner(), deadline_s=0.5)
    good = states_msg(w)
    assert c.on_state(good, now=0.0) is not None
    bad = states_msg(w)
    bad.step, bad.packed, bad.compressed, bad.covered = good.step + 1, True, True, b"\xff\x13"
    with pytest.raises(ValueError, match="does not inflate"):
        c.on_state(bad, now=0.1)
    assert c.step == good.step and not c.waiting


# -------------------------------------------------------------- the raw Intent reader
def test_read_intent_matches_rclpy_serialization():
    import rclpy.serialization as ser
    import uav_coverage_msgs.msg as msgs
    for frame_id, step in (("", 0), ("m", 1), ("map", 4_000_000_000), ("frame-17", 12)):
        for values in ([msgs.ActionValue(x=1, y=2, score=50.0, reason="r")], []):
            m = msgs.Intent(step=step, uav_id=42, x=-3, y=17, attempt=3, source="greedy",
                            plan_fingerprint=0xDEADBEEF, values=values)
            m.header.frame_id = frame_id
            k = read_intent(ser.serialize_message(m))
            assert (k.step, k.uav_id, k.x, k.y, k.attempt, k.plan_fingerprint) == \
                (step, 42, -3, 17, 3, 0xDEADBEEF)
    with pytest.raises(ValueError):
        read_intent(b"\x00\x01\x00\x00" + b"\x00" * 8)


# ------------------------------------------------------------- the runner's commands
def test_ros_values_read_back_as_yaml():
    import yaml

    from uav_coverage_tools.runner.ros_mission import ros_value
    for v in (True, False, 3, 1.0, 0.25, "/tmp/a b.yaml", [1, 2]):
        assert yaml.safe_load(ros_value(v)) == v
