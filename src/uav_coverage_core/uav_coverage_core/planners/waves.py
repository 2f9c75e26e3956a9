"""Decision waves: whom each UAV must wait for, so that chaining needs fewer sequential hops.

Strict chaining (the paper's footnote 1) has the k-th UAV of the decision order wait for the
k-1 intents before it. A UAV ``i`` needs the intent of an earlier UAV ``j`` only if ``j``'s
claim can change an input or a value of ``i``'s decision this step. The claim of ``j`` is a
cell ``c_j`` within ``r_j`` of ``j``'s cell ``p_j`` (a candidate, or staying); its footprint
lies within ``2 r_j`` of ``p_j``. ``i``'s candidates lie within ``r_i`` of ``p_i``. Distances are
Chebyshev [cells] between the UAVs' cells at the step (``d = cheb(p_i, p_j)``).

What a claim reaches, per decision input (each is checked by ``tests/test_waves.py``):

- blocked cells (``base.blocked_cells``: claimed cells, and the cells of undecided UAVs) and the
  student's ``claimed`` / ``occupied`` action features: ``c_j`` or ``p_j`` must be a candidate of
  ``i``: ``d <= r_i + r_j``.
- ``near_uav`` (within 1 of another UAV's next cell, the claim or else the current cell):
  ``d <= r_i + r_j + 1``.
- separation in the air (``world.separation``, in the blocked cells): ``i``'s move (within
  ``r_i`` of ``p_i``) against ``j``'s claimed move (within ``r_j`` of ``p_j``) is only checked
  when their boxes come closer than ``max(min_separation, 1)``: ``d < r_i + r_j +
  max(min_separation, 1)``, inside the local reach for ``min_separation <= 3`` (the loader's
  bound); a larger one widens the reach accordingly.
- the gains (greedy, expert, sweep, the student's ``gain_unclaimed``): the footprints at ``i``'s
  candidates (within ``2 r_i`` of ``p_i``) meet ``j``'s claimed footprint: ``d <= 2 r_i + 2 r_j``.
- the student's ``compactness`` (the boundary of the cells still to cover, looked at one cell
  beyond the footprint): ``d <= 2 r_i + 2 r_j + 1``.
- the expert's Q (``exp`` of the distance to the best *unblocked* value) and its best-cell
  bookkeeping: only through the gains and the blocked cells above.
- not at all: the student's spatial maps, agent rows (the GATv2 and attention inputs: the UAVs'
  current cells and last moves), ``plan_steps`` (the lane plan depends on the snapshots alone),
  ``gain``, ``overlap``, ``obstacle``, ``uncovered_dist`` and the global vector; the expert's plan
  cost ``J``; the random planner's scores.

So for the expert, the student and the random planner ("local" rule) ``i`` waits for ``j`` iff
``d <= 2 (r_i + r_j) + 1`` (``local_reach``): a fixed distance, at most 13 cells for radii 3.

The greedy planner (and the sweep baseline, which scores like greedy once its route is done)
also break ties by the distance to the *nearest* new cell, which is global: a claim far away
may remove the cell that was nearest. That input is bounded per step ("greedy" rule): let
``U`` be the union of the boxes of radius ``2 r_k`` around every UAV ``k`` before ``i`` (all the
claimed footprints there can be) and ``R`` the free uncovered cells outside ``U``. A new cell of
``R`` survives any claims, so the nearest new cell of candidate ``c`` is at most
``D(c) = dist(c, R)`` away, and a claim whose box lies ``>= D(c)`` from ``c`` cannot change it:
``i`` also waits for ``j`` iff some candidate ``c`` has ``cheb(c, p_j) <= D(c) + 2 r_j``. When ``R``
is empty (the earlier UAVs can claim every cell still to cover) ``i`` waits for all before it
(the planner then also switches to its all-covered fallback); when nothing is left to cover
the distances are 0 and only the local rule applies.

Any other decision-maker (the LLM teacher: its prompt lists every move already chosen) needs
strict chaining. The rule used must cover every backend of the swarm: ``rule_for`` names it.

Waiting only for one's own list gives the same decisions as strict chaining (by induction over
the order: every input of ``i`` depends only on the claims of its list, which were decided on
the same inputs as in strict chaining), so the same trajectories; ``decide_team_waves`` flies a
step this way headless, and ``wave_index`` gives the number of sequential hops per UAV.
"""
from __future__ import annotations

from typing import Optional, Iterable, Mapping

import numpy as np

from ..world.grid import Cell
from ..world.order import interact_reach
from ..world.snapshot import Snapshot
from .base import Decision, Planner, decide_one
from .greedy import nearest_distance, summed_area

STRICT, LOCAL, GREEDY = "strict", "local", "greedy"
RULES = (STRICT, LOCAL, GREEDY)
# the wave rule each backend's decisions need (not listed: strict)
BACKEND_RULES = {"expert": LOCAL, "student": LOCAL, "onnx": LOCAL, "random": LOCAL,
                 "greedy": GREEDY, "sweep": GREEDY}
# how much each rule covers: a rule is safe for a backend when it is at least the backend's
_COVERS = {LOCAL: 0, GREEDY: 1, STRICT: 2}


def rule_for(backends: Iterable[str]) -> str:
    """The narrowest wave rule that is safe for every backend named (strict if any is not
    known to have a bounded reach, e.g. an LLM teacher)."""
    rules = [BACKEND_RULES.get(str(b), STRICT) for b in backends] or [STRICT]
    return max(rules, key=_COVERS.__getitem__)


def local_reach(r_i: int, r_j: int) -> int:
    """The Chebyshev distance [cells] up to which a claim of a UAV of radius ``r_j`` can change
    the decision inputs of a UAV of radius ``r_i`` under the local rule (module docstring);
    the world's ``waves`` decision order colours UAVs by the same distance."""
    return interact_reach(r_i, r_j)


def _box_union(shape: tuple[int, int], cells: list[Cell], radii: list[int]) -> np.ndarray:
    h, w = shape
    mask = np.zeros(shape, dtype=bool)
    for (x, y), r in zip(cells, radii):
        mask[max(0, y - 2 * r):min(h, y + 2 * r + 1), max(0, x - 2 * r):min(w, x + 2 * r + 1)] = True
    return mask


def wait_lists(snap: Snapshot, rule: str = GREEDY,
               only: Optional[Iterable[int]] = None) -> dict[int, tuple[int, ...]]:
    """Per alive UAV (``snap.order``), the UAVs before it whose intents it must have before
    deciding, in decision order. ``rule``: ``strict`` (every UAV before it), ``local`` or
    ``greedy`` (module docstring). ``only``: compute the lists of these UAVs alone (each list
    depends only on the UAVs before it; the others come out empty), as a drone that needs
    its own list and those of the UAVs after it does."""
    if rule not in RULES:
        raise ValueError(f"unknown wave rule {rule!r}; choose one of: {', '.join(RULES)}")
    agents = snap.agents
    pos = np.asarray([a.cell for a in agents], dtype=np.int64).reshape(-1, 2)
    radii = np.asarray([a.radius for a in agents], dtype=np.int64)
    out: dict[int, tuple[int, ...]] = {}
    sep = max(float(getattr(snap, "min_separation", 0.0)), 1.0)   # [cells] world.separation
    todo = None
    if rule == GREEDY:
        todo = ~snap.obstacles & ~snap.covered
        if not todo.any():
            rule = LOCAL
    wanted = None if only is None else {int(u) for u in only}
    for k, a in enumerate(agents):
        if k == 0 or (wanted is not None and a.id not in wanted):
            out[a.id] = ()
            continue
        if rule == STRICT:
            out[a.id] = tuple(b.id for b in agents[:k])
            continue
        d = np.abs(pos[:k] - pos[k]).max(axis=1)
        need = (d <= 2 * (radii[:k] + radii[k]) + 1) | (d < radii[:k] + radii[k] + sep)
        if rule == GREEDY and not need.all():
            rest = todo & ~_box_union(todo.shape, [b.cell for b in agents[:k]],
                                      [b.radius for b in agents[:k]])
            if not rest.any():
                need[:] = True
            else:
                cells = snap.actions(a.id) or [a.cell]
                c = np.asarray(cells, dtype=np.int64)
                reach = nearest_distance(summed_area(rest), c[:, 0], c[:, 1])     # D(c)
                to_j = np.abs(c[:, None, :] - pos[None, :k, :]).max(axis=2)      # (K, k)
                need |= (to_j <= reach[:, None] + 2 * radii[None, :k]).any(axis=0)
        out[a.id] = tuple(b.id for b, n in zip(agents[:k], need) if n)
    return out


def wave_index(snap: Snapshot, waits: Mapping[int, Iterable[int]]) -> dict[int, int]:
    """Per UAV, its wave: 0 when it waits for nobody, else 1 + the latest wave it waits for.
    ``max + 1`` is the number of sequential intent hops of the step (strict: the UAV count)."""
    wave: dict[int, int] = {}
    for uid in snap.order:
        wave[uid] = 1 + max((wave[j] for j in waits.get(uid, ()) if j in wave), default=-1)
    return wave


def decide_team_waves(planner: Planner, snap: Snapshot,
                      waits: Mapping[int, Iterable[int]]) -> dict[int, Decision]:
    """Every alive UAV decides in ``snap.order``, each seeing only the claims of the UAVs in its
    wait list (what a policy node has when it decides in waves)."""
    out: dict[int, Decision] = {}
    for uav_id in snap.order:
        claimed = {j: out[j].cell for j in snap.order if j in out and j in set(waits.get(uav_id, ()))}
        out[uav_id] = decide_one(planner, snap, uav_id, claimed)
    return out


# ------------------------------------------------------------------ on the wire (AgentStates)
def flatten(order, waits: Mapping[int, Iterable[int]]) -> tuple[list[int], list[int]]:
    """``(wait_count, wait_for)`` of AgentStates: per UAV of ``order`` the length of its list,
    and the lists one after another."""
    counts, flat = [], []
    for uid in order:
        lst = [int(j) for j in waits.get(int(uid), ())]
        counts.append(len(lst))
        flat += lst
    return counts, flat


def wait_list_of(order, counts, flat, uav_id: int) -> tuple[int, ...]:
    """UAV ``uav_id``'s wait list from AgentStates fields; with no ``wait_count`` (strict
    chaining, or an older simulator) every UAV before it in ``order``."""
    order = [int(u) for u in order]
    k = order.index(int(uav_id))
    counts = [int(c) for c in counts]
    if len(counts) != len(order):
        return tuple(order[:k])
    start = sum(counts[:k])
    return tuple(int(j) for j in list(flat)[start:start + counts[k]])
