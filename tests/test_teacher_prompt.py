"""The teacher's prompt: every component of the paper's Section III-C, in order; the safety
section only when due; deterministic text; corrective and feedback sections."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest

from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.teacher.prompt import (CORRECTION_TITLE, FEEDBACK_TITLE, SECTION_TITLES,
                                              answer_schema, build_prompt, nearest_uncovered,
                                              safety_due)
from uav_coverage_core.world.snapshot import AgentView, Snapshot
from uav_coverage_core.world.world import World

OBSTACLES = ((5, 5), (6, 5), (7, 5), (12, 3))


def world3() -> World:
    sc = Scenario("prompt", 3, 16, 12, (UavSpec(0, 1, (2, 2)), UavSpec(1, 2, (10, 8)),
                                       UavSpec(2, 1, (14, 1))), static_obstacles=OBSTACLES)
    return World(sc)


def sections(text: str) -> dict[str, str]:
    parts = re.split(r"^## (.+)$", text, flags=re.MULTILINE)
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts), 2)}


def titles(text: str) -> list[str]:
    return re.findall(r"^## (.+)$", text, flags=re.MULTILINE)


def test_all_components_in_the_papers_order():
    w = world3()
    for _ in range(3):  # some movement history
        w.apply({0: (3, 3), 1: (9, 8), 2: (13, 2)} if w.step == 0 else
                {0: (4, 3), 1: (8, 8), 2: (13, 3)} if w.step == 1 else
                {0: (4, 4), 1: (8, 7), 2: (14, 4)})
    snap = w.snapshot()
    claimed = {0: (3, 4)}
    p = build_prompt(snap, 1, claimed, history_len=2)
    got = titles(p.user)
    # safety is not due (coverage is low and growing): the other six, in order
    assert got == [t for t in SECTION_TITLES if t != "Safety information"]
    s = sections(p.user)
    assert "16 x 12" in s["Goal and context"] and "99.0%" in s["Goal and context"]
    env = s["Environment"]
    assert "grid size: 16 x 12" in env
    assert f"current coverage: {snap.coverage * 100:.1f}%" in env
    assert "number of UAVs: 3" in env
    assert "obstacle cells (4): [12,3], [5,5], [6,5], [7,5]" in env  # row-major order
    me = s["Self"]
    assert "position: [8,7]" in me and "coverage radius: 2" in me
    # the last 2 moves: three cells, oldest first
    assert "recent positions, oldest first: [9,8], [8,8], [8,7]" in me
    listed = [(int(x), int(y)) for x, y in re.findall(r"^\s+\[(\d+),(\d+)\]:", me, re.MULTILINE)]
    assert listed == snap.actions(1) and list(p.actions) == snap.actions(1)
    assert f"reachable cells next step ({len(snap.actions(1))})" in me
    assert "[8,7]: " in me and "stay (current cell)" in me
    others = s["Other UAVs"]
    assert "UAV 0: position [4,4], radius 1, has chosen to move to [3,4]" in others
    assert "UAV 2: position [14,4], radius 1, has not chosen yet" in others
    assert "UAV 1:" not in others
    guide = s["Scoring guidelines"].lower()
    for principle in ("new coverage", "overlap", "obstacle", "collision", "repeated visits",
                      "spread out"):
        assert principle in guide
    out = s["Output format"]
    example = json.loads(out.strip().splitlines()[1])
    assert set(example) == {"uav_id", "current_position", "q_values"}
    assert set(example["q_values"][0]) == {"cell", "score", "reason"}
    assert example["uav_id"] == 1 and example["current_position"] == [8, 7]


def test_new_cell_counts_in_the_self_section_are_right():
    w = world3()
    snap = w.snapshot()
    p = build_prompt(snap, 0, {})
    rows = re.findall(r"^\s+\[(\d+),(\d+)\]: (\d+) new cells", sections(p.user)["Self"],
                      re.MULTILINE)
    new = snap.free & ~snap.covered
    for x, y, n in rows:
        x, y = int(x), int(y)
        assert int(n) == int(new[max(0, y - 1):y + 2, max(0, x - 1):x + 2].sum())
    # a claim by an earlier UAV removes its footprint's cells from the count
    p2 = build_prompt(snap, 1, {0: (4, 4)})
    assert "has chosen to move to [4,4]" in p2.user


def test_first_uav_sees_no_projected_moves():
    snap = world3().snapshot()
    other = sections(build_prompt(snap, 0, {}).user)["Other UAVs"]
    assert "no UAV has chosen its move for this step yet" in other
    assert other.count("has not chosen yet") == 2


def _snapshot(covered_fraction: float, history=(), width=10, height=10) -> Snapshot:
    covered = np.zeros((height, width), dtype=bool)
    covered.flat[:int(round(covered_fraction * width * height))] = True
    obstacles = np.zeros_like(covered)
    agents = (AgentView(0, (1, 1), 1, ((1, 1),)), AgentView(1, (8, 1), 1, ((8, 1),)))
    hist = tuple(history) or (covered_fraction,)
    return Snapshot(len(hist) - 1, width, height, 0.99, obstacles, covered, agents, hist)


def test_safety_section_only_when_due():
    low = build_prompt(_snapshot(0.5, (0.2, 0.3, 0.4, 0.5)), 0, {})
    assert "## Safety information" not in low.user
    high = build_prompt(_snapshot(0.93, (0.8, 0.9, 0.93)), 0, {})
    assert "## Safety information" in high.user
    t = titles(high.user)
    assert t.index("Safety information") == t.index("Scoring guidelines") + 1
    assert t.index("Output format") == t.index("Safety information") + 1
    stalled = build_prompt(_snapshot(0.5, (0.3, 0.5, 0.5, 0.5, 0.5)), 0, {})
    assert "## Safety information" in stalled.user
    # grew within the last 3 steps: not stalled
    grew = build_prompt(_snapshot(0.5, (0.3, 0.4, 0.5, 0.5, 0.5)), 0, {})
    assert "## Safety information" not in grew.user
    # thresholds are parameters
    assert "## Safety information" in build_prompt(_snapshot(0.5, (0.4, 0.5)), 0, {},
                                                   safety_coverage=0.5).user
    assert "## Safety information" not in build_prompt(
        _snapshot(0.5, (0.3, 0.5, 0.5, 0.5, 0.5)), 0, {}, stagnation_steps=5).user


def test_safety_lists_the_nearest_uncovered_cells():
    snap = _snapshot(0.93, (0.8, 0.93))  # cells 93..99 (row 9, x 3..9) uncovered
    text = sections(build_prompt(snap, 1, {}, safety_cells=3).user)["Safety information"]
    listed = re.findall(r"- \[(\d+),(\d+)\] at distance (\d+)", text)
    assert len(listed) == 3
    ys, xs = np.nonzero(~snap.covered)
    brute = sorted((max(abs(x - 8), abs(y - 1)), y, x) for x, y in zip(xs, ys))[:3]
    assert [(int(x), int(y), int(d)) for x, y, d in listed] == [(x, y, d) for d, y, x in brute]
    assert nearest_uncovered(snap, (8, 1), 3)[0] == ((brute[0][2], brute[0][1]), brute[0][0])


def test_safety_due_rules():
    assert not safety_due((), 0.9, 3)
    assert safety_due((0.95,), 0.9, 3)
    assert not safety_due((0.5, 0.5, 0.5), 0.9, 3)  # not enough history yet
    assert safety_due((0.5, 0.5, 0.5, 0.5), 0.9, 3)


def test_same_inputs_same_prompt_and_hash():
    a = build_prompt(world3().snapshot(), 1, {0: (3, 3)})
    b = build_prompt(world3().snapshot(), 1, {0: (3, 3)})
    assert a.user == b.user and a.system == b.system and a.schema == b.schema
    assert a.digest("gemini-2.5-flash") == b.digest("gemini-2.5-flash")
    assert a.digest("gemini-2.5-flash") != a.digest("other-model")
    c = build_prompt(world3().snapshot(), 1, {0: (3, 2)})
    assert c.digest("m") != a.digest("m")


def test_correction_and_feedback_are_appended_after_the_output_format():
    snap = world3().snapshot()
    p = build_prompt(snap, 1, {0: (3, 3)}, correction="Your move to [9,7] collides with UAV 0.",
                     feedback="uav_id was 3; it must be the integer 1")
    t = titles(p.user)
    assert t[-3:] == ["Output format", CORRECTION_TITLE, FEEDBACK_TITLE]
    s = sections(p.user)
    assert "[9,7] collides with UAV 0" in s[CORRECTION_TITLE]
    assert "uav_id was 3" in s[FEEDBACK_TITLE]
    assert p.digest("m") != build_prompt(snap, 1, {0: (3, 3)}).digest("m")


def test_schema_describes_the_answer():
    snap = world3().snapshot()
    p = build_prompt(snap, 0, {})
    sch = p.schema
    assert sch["required"] == ["uav_id", "current_position", "q_values"]
    q = sch["properties"]["q_values"]
    assert q["minItems"] == q["maxItems"] == len(snap.actions(0))
    item = q["items"]["properties"]
    assert item["score"] == {"type": "number", "minimum": 0, "maximum": 100}
    assert item["cell"]["minItems"] == item["cell"]["maxItems"] == 2
    assert answer_schema()["properties"]["q_values"]["minItems"] == 1
    json.dumps(sch)  # plain JSON


def test_unknown_uav_is_a_clear_error():
    with pytest.raises(ValueError, match="UAV 7 is not alive"):
        build_prompt(world3().snapshot(), 7, {})


def test_plain_candidate_list_without_annotations():
    snap = world3().snapshot()
    text = sections(build_prompt(snap, 0, {}, annotate_candidates=False).user)["Self"]
    assert "new cells" not in text
    cells = [(int(x), int(y)) for x, y in re.findall(r"\[(\d+),(\d+)\]", text.split("(9):")[1])]
    assert cells == snap.actions(0)
