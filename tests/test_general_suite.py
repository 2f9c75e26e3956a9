"""The generalisation suite: the mission families outside Table II (``family_scenario``) and
``uav-coverage bench --suite general`` run as a user runs it (a fresh interpreter, one mission
per family: about a minute on a loaded 2-core machine)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from uav_coverage_tools.bench.general import GENERAL_SEED, GeneralConfig, general_scenarios
from uav_coverage_core.scenario.generator import FAMILIES, _reach, family_scenario
from uav_coverage_core.world.world import World


@pytest.mark.parametrize("name", list(FAMILIES))
def test_families_hold_their_ranges_and_are_valid(name):
    fam = FAMILIES[name]
    for seed in range(6):
        sc = family_scenario(name, GENERAL_SEED + seed)
        assert sc == family_scenario(name, GENERAL_SEED + seed)          # a pure function
        sides = sorted((sc.width, sc.height))
        if fam.short:
            assert fam.short[0] <= sides[0] <= fam.short[1]
            assert fam.sides[0] <= sides[1] <= fam.sides[1]
        else:
            assert all(fam.sides[0] <= s <= fam.sides[1] for s in sides)
        assert fam.uavs[0] <= len(sc.uavs) <= fam.uavs[1]
        assert {u.radius for u in sc.uavs} <= {1, 2, 3}
        assert sc.max_steps >= 300 and sc.threshold == 0.99
        assert (sc.dynamic.count > 0) == fam.dynamic
        assert sum(e.fail is not None for e in sc.events) == int(fam.fail)
        assert sum(e.join is not None for e in sc.events) == int(fam.join)
        blocked = np.zeros((sc.height, sc.width), dtype=bool)
        for x, y in sc.static_obstacles:
            blocked[y, x] = True
        share = blocked.mean()
        if fam.blocks:
            assert 0.03 <= share <= fam.blocks[1] + 0.05
            # blocks and walls, not single cells: every obstacle has an obstacle neighbour
            p = np.pad(blocked, 1)
            nb = p[:-2, 1:-1] | p[2:, 1:-1] | p[1:-1, :-2] | p[1:-1, 2:]
            assert (nb[blocked]).all()
            ys, xs = np.nonzero(~blocked)
            assert _reach(~blocked, (int(ys[0]), int(xs[0]))).sum() == (~blocked).sum()
        else:
            assert share == 0
        World(sc)                                                          # it starts
    other = family_scenario(name, GENERAL_SEED + 99)
    assert other != family_scenario(name, GENERAL_SEED)


def test_suite_missions_are_fixed_and_outside_the_collectors_seeds():
    cfg = GeneralConfig(missions=3)
    a = [(f, i, s.name, s.seed) for f, i, s in general_scenarios(cfg)]
    assert a == [(f, i, s.name, s.seed) for f, i, s in general_scenarios(cfg)]
    assert len(a) == 3 * len(FAMILIES) and min(s for *_, s in a) >= 2**31
    with pytest.raises(ValueError, match="unknown family"):
        family_scenario("huge", 1)


def test_general_suite_cli_writes_per_family_figures(tmp_path):
    out = tmp_path / "general"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", "bench",
                           "--suite", "general", "--missions", "1", "--quiet", "--out",
                           str(out)], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads((out / "results.json").read_text())
    s = data["summary"]
    assert list(s["families"]) == list(FAMILIES)
    assert set(s["overall"]) == {"student", "teacher", "greedy"}
    assert len(data["runs"]) == 3 * len(FAMILIES)
    for fam, per in s["families"].items():
        runs = {r["method"]: r for r in data["runs"] if r["family"] == fam}
        st, te, gr = (runs[m]["steps_counted"] for m in ("student", "teacher", "greedy"))
        assert per["student"]["vs_teacher"] == pytest.approx(st / te)
        assert per["student"]["vs_greedy"] == pytest.approx(st / gr)
        assert per["teacher"]["vs_lower_bound"] == pytest.approx(
            te / max(runs["teacher"]["lower_bound"], 1))
        assert per["teacher"]["vs_teacher"] == pytest.approx(1.0)
    assert all(r["violations"] == 0 for r in data["runs"])
    text = (out / "REPORT.md").read_text()
    assert all(f"| {fam} | 1 |" in text for fam in FAMILIES) and "**overall**" in text
    assert "Targets (student)" in text and str(out / "REPORT.md") in proc.stdout
