"""The paper's Table III configurations: grid and UAV radii of the seven test scenarios, with the
steps the paper published for its LLM and its model. Starts are drawn from the seed (20 random
starts per row in the benchmarks: seeds 0..19)."""
from __future__ import annotations

from dataclasses import dataclass

from .model import Scenario, UavSpec


@dataclass(frozen=True)
class Table3Row:
    missing: int            # the UAV count left out of training in the paper
    width: int
    height: int
    radii: tuple[int, ...]
    paper_llm_steps: int
    paper_model_steps: int

    def scenario(self, seed: int, threshold: float = 0.99, max_steps: int = 300) -> Scenario:
        uavs = tuple(UavSpec(id=i, radius=r) for i, r in enumerate(self.radii))
        return Scenario(name=f"table3-{self.width}x{self.height}-r{''.join(map(str, self.radii))}-s{seed}",
                        seed=seed, width=self.width, height=self.height, uavs=uavs,
                        threshold=threshold, max_steps=max_steps)


# Table III as published: "25x20" is W x H.
TABLE3 = (
    Table3Row(2, 25, 20, (1, 2), 43, 44),
    Table3Row(2, 30, 20, (3, 3), 21, 30),
    Table3Row(4, 30, 35, (3, 3, 2, 2), 28, 18),
    Table3Row(4, 30, 25, (1, 1, 3, 3), 25, 32),
    Table3Row(5, 30, 35, (1, 3, 2, 3, 3), 20, 19),
    Table3Row(5, 30, 30, (1, 2, 3, 1, 1), 38, 41),
    Table3Row(6, 30, 25, (3, 2, 3, 2, 2, 1), 15, 21),
)


def table3_scenarios(starts: int = 20, threshold: float = 0.99, max_steps: int = 300):
    """Yield ``(row, seed, scenario)`` for every row and ``starts`` seeds 0..starts-1."""
    for row in TABLE3:
        for seed in range(starts):
            yield row, seed, row.scenario(seed, threshold, max_steps)
