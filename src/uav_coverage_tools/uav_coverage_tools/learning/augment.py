"""Mirrored training rows (numpy): the world's rules do not change when the grid is mirrored in
x or in y, so an encoded decision mirrored is the encoding of the mirrored decision.

``mirror(f, flip_x, flip_y)`` maps ``Features`` as ``encode`` would have encoded the mirrored
snapshot (held equal by ``tests/test_augment.py``): the grid part of every spatial map is
flipped (the padding stays where it is), positions become ``1 - p`` (they are scaled by
``max(W - 1, 1)``), and moves and offsets change sign. Every other feature (claims, gains,
overlap, obstacle flags, distances, the plan cost, compactness, the global context) is the
same for a mirrored candidate. The candidate order follows the original rows, so targets need
no change. The plan cost is carried over as it is: the mirrored row is what a mirrored plan
would give, not what the plan maker would make of the mirrored map (it is not symmetric).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from uav_coverage_core.features.encoder import ACTION_NAMES, AGENT_NAMES, GRID_NORM, Features

_AG = {n: i for i, n in enumerate(AGENT_NAMES)}
_AC = {n: i for i, n in enumerate(ACTION_NAMES)}
# per axis: (agent position, agent sign-flipped features, action position, action sign-flipped)
_AXES = {"x": ("x", ("move_dx", "rel_dx"), "x", ("dx",)),
         "y": ("y", ("move_dy", "rel_dy"), "y", ("dy",))}


def grid_shape(f: Features) -> tuple[int, int]:
    """``(W, H)`` [cells] of the decision's grid, from the global context."""
    return int(round(float(f.global_ctx[0]) * GRID_NORM)), int(round(float(f.global_ctx[1]) * GRID_NORM))


def mirror(f: Features, flip_x: bool, flip_y: bool) -> Features:
    """``f`` mirrored in x (``x -> W - 1 - x``) and/or in y; see the module docstring."""
    if not (flip_x or flip_y):
        return f
    w, h = grid_shape(f)
    spatial, agents, actions = f.spatial.copy(), f.agents.copy(), f.actions.copy()
    cells = np.asarray(f.cells, dtype=np.int64).reshape(-1, 2)
    for axis, flip, size in (("x", flip_x, w), ("y", flip_y, h)):
        if not flip:
            continue
        a_pos, a_sign, c_pos, c_sign = _AXES[axis]
        part = spatial[:, :h, :w]
        spatial[:, :h, :w] = part[:, :, ::-1] if axis == "x" else part[:, ::-1, :]
        if size > 1:
            agents[:, _AG[a_pos]] = 1.0 - agents[:, _AG[a_pos]]
            actions[:, _AC[c_pos]] = 1.0 - actions[:, _AC[c_pos]]
        for name in a_sign:
            agents[:, _AG[name]] = -agents[:, _AG[name]]
        for name in c_sign:
            actions[:, _AC[name]] = -actions[:, _AC[name]]
        k = 0 if axis == "x" else 1
        cells[:, k] = size - 1 - cells[:, k]
    agents[np.abs(agents) == 0] = 0.0            # no -0.0: bit-equal to a fresh encoding
    actions[np.abs(actions) == 0] = 0.0
    return replace(f, spatial=spatial, agents=agents, actions=actions,
                   cells=tuple((int(x), int(y)) for x, y in cells))


def random_mirror(f: Features, rng: np.random.Generator) -> Features:
    """``f`` mirrored in x and in y, each with probability 1/2."""
    fx, fy = rng.random(2) < 0.5
    return mirror(f, bool(fx), bool(fy))
