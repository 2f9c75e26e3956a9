"""The decision's fast paths (issue 14) compute what their definitions say, exactly.

The encoder dilates the frontier separably, keeps the ego coverage from the last step, and the
student feeds ONNX Runtime its encoded arrays without ``collate``: each is checked here
against a brute-force count (or ``collate``) on random inputs, for equality, not closeness
(the window counts and the nearest distance: ``tests/test_window.py``).
"""
from __future__ import annotations

import numpy as np

from uav_coverage_core.features.batch import collate
from uav_coverage_core.features.encoder import encode, frontier_mask
from uav_coverage_core.features.onnx_io import INPUT_NAMES
from uav_coverage_core.planners.student import StudentPlanner
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.world import World


def _box(mask: np.ndarray, x: int, y: int, r: int) -> np.ndarray:
    return mask[max(y - r, 0):y + r + 1, max(x - r, 0):x + r + 1]


def test_frontier_is_covered_cells_next_to_a_cell_to_cover():
    rng = np.random.default_rng(1)
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(1, 14, size=2))
        covered = rng.random((h, w)) < rng.uniform(0.1, 0.9)
        free = rng.random((h, w)) < 0.8
        want = np.zeros((h, w), dtype=bool)
        for y in range(h):
            for x in range(w):
                want[y, x] = covered[y, x] and any(
                    free[y + dy, x + dx] and not covered[y + dy, x + dx]
                    for dy in (-1, 0, 1) for dx in (-1, 0, 1)
                    if (dx or dy) and 0 <= y + dy < h and 0 <= x + dx < w)
        got = frontier_mask(covered, free)
        assert got.dtype == bool and np.array_equal(got, want)


def test_student_inputs_are_the_collated_batch_of_its_encoding():
    uavs = (UavSpec(0, 3, (5, 5)), UavSpec(1, 1, (0, 0)), UavSpec(2, 2, (20, 9)))
    world = World(Scenario("fast", 0, 24, 11, uavs, max_steps=30,
                           static_obstacles=((3, 3), (4, 3), (12, 6))))
    rng = np.random.default_rng(5)
    for _ in range(4):
        snap = world.snapshot()
        claimed = {}
        for uid in snap.order:
            inputs, cells = StudentPlanner.encode_inputs(snap, uid, claimed)
            want = collate([encode(snap, uid, claimed)]).inputs()
            assert list(inputs) == list(INPUT_NAMES)
            for name in INPUT_NAMES:
                got = inputs[name]
                assert got.dtype == want[name].dtype and got.shape == want[name].shape
                assert got.flags.c_contiguous and np.array_equal(got, want[name]), name
            assert cells == tuple(snap.actions(uid))
            claimed[uid] = cells[int(rng.integers(len(cells)))]
        world.apply(claimed)


def test_student_q_mapping_clips_and_zeroes_nan(tmp_path):
    """The network's q -> Q in [0, 100]: NaN -> 0, +inf -> 100, -inf and negatives -> 0."""
    class Fixed(StudentPlanner):
        def __init__(self, q):
            self.q, self.watch, self.plan, self.name = q, False, None, "student"
            self._parts = self._ahead = None     # the whole network: q_values
            self.progress_guard_steps, self.guarded = 0, 0   # the mapping alone, unguarded

        def q_values(self, inputs):
            return self.q

    uavs = (UavSpec(0, 1, (1, 1)),)
    snap = World(Scenario("q", 0, 8, 8, uavs, max_steps=5)).snapshot()
    k = len(snap.actions(0))
    raw = np.linspace(-0.5, 1.5, k).astype(np.float32)
    raw[:3] = [np.nan, np.inf, -np.inf]
    values = Fixed(raw[None]).score(snap, 0, {})
    want = np.clip(np.nan_to_num(raw.astype(np.float64), nan=0.0), 0.0, 1.0) * 100.0
    assert values.scores == tuple(float(v) for v in want)
    assert values.scores[:3] == (0.0, 100.0, 0.0)
    assert all(type(v) is float for v in values.scores)


class _Msg:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def _states_msg(world):
    from uav_coverage_core.world.msg_codec import states_fields

    f = states_fields(world.snapshot())
    m = _Msg(**{k: v for k, v in f.items() if k != "agents"})
    m.agents = [_Msg(**a) for a in f["agents"]]
    return m


def _fly_chains(make, prepare: bool, steps: int = 12):
    """One chain per UAV (strict order), as the policy nodes: every move, value and plan
    fingerprint, and how often the planner's prepare ran."""
    from uav_coverage_core.planners.chain import IntentChain

    uavs = (UavSpec(0, 2, (0, 0)), UavSpec(1, 1, (9, 0)), UavSpec(2, 3, (4, 12)),
            UavSpec(3, 1, (17, 13)))
    world = World(Scenario("prep", 0, 18, 14, uavs, max_steps=40,
                           static_obstacles=((6, 6), (7, 6), (8, 6))))
    chains = {u.id: IntentChain(u.id, make(), deadline_s=5.0, waves=False) for u in uavs}
    prepared = {u.id: 0 for u in uavs}
    for uid, c in chains.items():
        inner = c.planner.prepare

        def spy(snap, u, inner=inner, uid=uid):
            prepared[uid] += 1
            assert snap is chains[uid].snap         # the snapshot the decision then uses
            inner(snap, u)
        c.planner.prepare = spy
    out = []
    for t in range(steps):
        msg = _states_msg(world)
        choices = {}
        for uid in msg.decision_order:
            ch = chains[uid].on_state(msg, now=float(t))
            if ch is None and prepare:
                assert chains[uid].prepare() >= 0.0
            if ch is not None:
                choices[uid] = ch
        for uid in msg.decision_order:        # intents in the order, to everyone
            ch = choices[uid]
            for other, c in chains.items():
                got = c.on_intent(t, uid, ch.decision.cell, 0, now=float(t))
                if got is not None:
                    choices[other] = got
        out.append([(u, ch.decision.cell, ch.decision.values.scores, ch.plan_fingerprint)
                    for u, ch in sorted(choices.items())])
        world.apply({u: ch.decision.cell for u, ch in choices.items()})
    return out, prepared


def test_preparing_while_waiting_leaves_every_decision_as_it_was(tmp_path):
    from uav_coverage_core.planners.expert import ExpertPlanner
    from uav_coverage_core.planners.student import default_model_path

    from uav_coverage_core.planners.student import StudentModelError

    makers = [ExpertPlanner]
    try:                                  # the shipped student, when it fits this encoder
        StudentPlanner(default_model_path(), watch=False)
        makers.append(lambda: StudentPlanner(default_model_path(), watch=False))
    except StudentModelError:
        pass
    for make in makers:
        plain, none = _fly_chains(make, prepare=False)
        ahead, done = _fly_chains(make, prepare=True)
        assert ahead == plain
        # strict chaining: every UAV but the first in the order waits, each step
        assert sum(none.values()) == 0 and sum(done.values()) == 12 * 3


def test_ego_coverage_of_a_long_path_is_the_union_of_its_footprints():
    """Past ``PATH_LOOP_MAX`` distinct cells the ego coverage map is a dilation; it equals
    the union of the clipped footprints (grids down to 1 cell, radii 0..3)."""
    from uav_coverage_core.world.grid import footprint_slices
    from uav_coverage_core.world.snapshot import PATH_LOOP_MAX, dilate

    rng = np.random.default_rng(8)
    for _ in range(400):
        w, h, r = int(rng.integers(1, 50)), int(rng.integers(1, 50)), int(rng.integers(0, 4))
        cells = {(int(rng.integers(w)), int(rng.integers(h)))
                 for _ in range(int(rng.integers(1, 3 * PATH_LOOP_MAX)))}
        want = np.zeros((h, w), dtype=bool)
        for c in cells:
            want[footprint_slices(c, r, w, h)] = True
        assert np.array_equal(dilate(cells, r, w, h), want)


def test_ego_coverage_kept_from_the_last_step_equals_the_whole_paths():
    """``Snapshot.ego_coverage`` extends its last answer when the path extends it: along two
    interleaved missions (the same UAV ids, one grid) and after a path that does not extend
    it, every answer is the union of the footprints of the whole path."""
    from uav_coverage_core.world.grid import footprint_slices

    def fresh(snap, uid):
        a, out = snap.agent(uid), np.zeros((snap.height, snap.width), dtype=bool)
        for c in a.path:
            out[footprint_slices(c, a.radius, snap.width, snap.height)] = True
        return out

    rng = np.random.default_rng(2)
    uavs = (UavSpec(0, 2, (3, 3)), UavSpec(1, 1, (10, 10)))
    worlds = [World(Scenario(f"m{i}", i, 14, 14, uavs, max_steps=60)) for i in range(2)]
    checked = 0
    for step in range(30):
        for world in worlds:
            snap = world.snapshot()
            for uid in snap.order:
                assert np.array_equal(snap.ego_coverage(uid), fresh(snap, uid))
                checked += 1
            world.apply({uid: snap.actions(uid)[int(rng.integers(len(snap.actions(uid))))]
                         for uid in snap.order})
    assert checked == 30 * 2 * 2
    first = worlds[0].snapshot()               # an earlier mission's path again: no prefix
    assert np.array_equal(first.ego_coverage(0), fresh(first, 0))


def test_obstacle_feature_is_an_obstacle_on_the_cell_or_next_to_it():
    """Action feature 12 (read only when an obstacle is near the candidates' window) is 1
    exactly where an obstacle is within Chebyshev 1 of the candidate, with and without
    obstacles nearby."""
    rng = np.random.default_rng(12)
    for trial in range(30):
        w, h = int(rng.integers(8, 30)), int(rng.integers(8, 30))
        obstacles = tuple({(int(rng.integers(w)), int(rng.integers(h)))
                           for _ in range(int(rng.integers(0, 12)))})
        free = [(x, y) for x in range(w) for y in range(h) if (x, y) not in obstacles]
        starts = [free[int(i)] for i in rng.choice(len(free), 3, replace=False)]
        uavs = tuple(UavSpec(i, int(rng.integers(1, 4)), starts[i]) for i in range(3))
        snap = World(Scenario("obst", trial, w, h, uavs, max_steps=9,
                              static_obstacles=obstacles)).snapshot()
        for uid in snap.order:
            f = encode(snap, uid, {})
            want = [float(_box(snap.obstacles, x, y, 1).any()) for x, y in f.cells]
            assert f.actions[:, 12].tolist() == want


def test_one_encoding_ahead_serves_every_set_of_claims():
    """``encode_ahead`` once, ``finish`` with several claims: each equals ``encode`` with
    those claims, and the ahead part is left as it was (a decision again reuses it)."""
    from uav_coverage_core.features.encoder import encode_ahead, finish

    uavs = (UavSpec(0, 2, (6, 5)), UavSpec(1, 1, (4, 4)), UavSpec(2, 3, (9, 7)),
            UavSpec(3, 1, (14, 2)))
    snap = World(Scenario("ahead", 0, 18, 12, uavs, max_steps=9,
                          static_obstacles=((7, 3), (8, 8)))).snapshot()
    steps = np.arange(len(snap.actions(0)), dtype=float) % 4
    ahead = encode_ahead(snap, 0, steps)
    before = ahead.features.actions.copy()
    for claimed in ({}, {1: (5, 5)}, {1: (5, 5), 2: (7, 6)}, {3: (13, 3), 2: (8, 6)}):
        got, want = finish(ahead, claimed), encode(snap, 0, claimed, steps)
        for name in INPUT_NAMES:
            assert getattr(got, name).tobytes() == getattr(want, name).tobytes(), name
        assert (got.cells, got.stay_index, got.coverage) == (want.cells, want.stay_index,
                                                            want.coverage)
    assert np.array_equal(ahead.features.actions, before)
    assert before[:, 5].sum() == 0 and finish(ahead, {1: (5, 5)}).actions[:, 5].sum() == 1
