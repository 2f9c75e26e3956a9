"""The rollout teacher's flights in worker processes and reused within a step
(``planners.rollout_pool``): the same decisions, values and reasons as flying every rollout
here, one by one."""
from __future__ import annotations

import multiprocessing
import pickle

import pytest

from uav_coverage_core.planners import rollout_pool
from uav_coverage_core.planners.rollout import RolloutPlanner
from uav_coverage_core.planners.rollout_pool import RolloutPool, StepFlights, auto_workers
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_tools.runner.headless import audit, run_mission


def mission(seed, radii):
    uavs = tuple(UavSpec(id=i, radius=r) for i, r in enumerate(radii))
    return Scenario(name=f"pool-{seed}", seed=seed, width=12, height=11, uavs=uavs,
                    threshold=0.99, max_steps=120)


def flown(sc, planner):
    """The mission's paths and every score the planner gave (values and reasons)."""
    seen = []
    score = planner.score

    def spy(snap, uav_id, claimed):
        v = score(snap, uav_id, claimed)
        seen.append((snap.step, uav_id, v.cells, v.scores, v.reasons))
        return v

    planner.score = spy
    try:
        result = run_mission(sc, planner)
    finally:
        planner.close()
    return result, seen


@pytest.mark.parametrize("opts", [{}, {"replan": True}], ids=["default", "replan"])
def test_workers_and_reused_flights_decide_as_one_by_one(monkeypatch, opts):
    sc = mission(4, (2, 1, 1))
    one = RolloutPlanner(k=3, horizon=12, workers=1, reuse=False, **opts)   # every one flown
    base, base_seen = flown(sc, one)
    reuse = RolloutPlanner(k=3, horizon=12, workers=1, **opts)
    r_reuse, reuse_seen = flown(sc, reuse)
    monkeypatch.setattr(rollout_pool, "PARALLEL_MIN_DECISIONS", 0)   # every decision to workers
    two = RolloutPlanner(k=3, horizon=12, workers=2, **opts)
    used = []
    run = RolloutPool.run

    def spy_run(self, jobs):
        out = run(self, jobs)
        used.append(self._executor is not None)
        return out

    monkeypatch.setattr(RolloutPool, "run", spy_run)
    r_two, two_seen = flown(sc, two)
    assert base.world.reached and sum(audit(base).values()) == 0
    assert r_reuse.positions == base.positions == r_two.positions
    assert reuse_seen == base_seen == two_seen and len(base_seen) > 10
    assert reuse.reused > 0 and one.reused == 0
    assert reuse.rollouts + reuse.reused == one.rollouts
    assert any(used) and two.pool._executor is None  # flown in workers, stopped by close()


def test_a_flight_is_reused_only_where_its_first_moves_are_the_claims():
    f = StepFlights()
    key = (object(), object())
    f.at(*key)
    outcome = (3.2, 3, True, {0: (1, 1), 1: (2, 2), 2: (5, 5)})
    f.keep({0: (1, 1)}, outcome)
    assert f.find({0: (1, 1)}) is outcome
    assert f.find({0: (1, 1), 1: (2, 2)}) is outcome      # UAV 1 flew there in it
    assert f.find({0: (1, 1), 1: (2, 3)}) is None
    assert f.find({1: (2, 2)}) is None                    # UAV 0 was claimed, not decided
    assert f.find({0: (1, 0)}) is None
    f.at(*key)
    assert f.find({0: (1, 1)}) is outcome                 # the same snapshot and plan
    f.at(key[0], object())
    assert f.find({0: (1, 1)}) is None                    # another plan: forgotten


def _child_workers(q, pool):
    q.put((auto_workers(), pool.workers))


def test_workers_checked_and_one_in_a_worker_process():
    with pytest.raises(ValueError, match="workers must be"):
        RolloutPool(0)
    with pytest.raises(ValueError, match="workers must be"):
        RolloutPlanner(workers=0)
    assert auto_workers() >= 1
    pool = RolloutPool()                  # copied into the child: one worker there, itself
    assert pool.workers == auto_workers() and pickle.loads(pickle.dumps(pool))._executor is None
    ctx = multiprocessing.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_child_workers, args=(q, pool))
    p.start()
    assert q.get(timeout=60) == (1, 1)
    p.join(timeout=30)
